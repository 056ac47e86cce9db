//! The confusion-matrix picture. The metrics themselves (confusion matrix, precision, recall and F1 per
//! class and macro, and their JSON names) are the hierarchy's ([`hierarchy::metrics`]), shared with its
//! model selection.

use std::path::Path;

use anyhow::{anyhow, Result};
use plotters::prelude::*;

pub use hierarchy::metrics::{ClassMetrics, ConfusionMatrix, Metrics};

/// A confusion matrix drawn as a picture.
pub trait ConfusionPicture {
    /// Draws the row-normalised matrix (rows = true class, columns = predicted) as a PNG heat map with the
    /// percentages written in the cells and a colour scale; the picture is as wide as its title needs.
    /// `synthetic` adds the "synthetic data" mark.
    fn to_png(&self, path: &Path, title: &str, synthetic: bool) -> Result<()>;
}

impl ConfusionPicture for ConfusionMatrix {
    fn to_png(&self, path: &Path, title: &str, synthetic: bool) -> Result<()> {
        crate::plot::ensure_font();
        let n = self.classes.len().max(1);
        let cell = 46u32;
        let label_w = 230u32;
        let scale_w = 90u32;
        let font = crate::plot::FONT_FAMILY;
        let title_style = (font, 20).into_font().color(&BLACK);
        let title_w = {
            // Measured on a scratch canvas: the title decides the width when the grid is narrower.
            let mut scratch = vec![255u8; 3];
            let area = BitMapBackend::with_buffer(&mut scratch, (1, 1)).into_drawing_area();
            area.estimate_text_size(title, &title_style)
                .map_err(|e| anyhow!("{e}"))?
                .0
        };
        let mark_h = if synthetic { 34 } else { 0 };
        let w = (label_w + cell * n as u32 + scale_w)
            .max(title_w + 30)
            .max(460);
        let h = mark_h + 60 + cell * n as u32 + 200;
        let mut buffer = crate::output::rgb_buffer(w, h);
        {
            let root = BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area();
            root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
            if synthetic {
                crate::plot::synthetic_mark(&root)?;
            }
            root.draw(&Text::new(
                title.to_string(),
                (10, 12 + mark_h as i32),
                title_style,
            ))
            .map_err(|e| anyhow!("{e}"))?;
            let top = 50i32 + mark_h as i32;
            // The colour scale: 0 % (white) to 100 % (blue) of the row, beside the grid.
            let sx = label_w as i32 + (cell * n as u32) as i32 + 20;
            let sh = (cell * n as u32).min(300) as i32;
            for k in 0..sh {
                let share = 1.0 - k as f64 / (sh - 1).max(1) as f64;
                let shade = (255.0 * (1.0 - share)) as u8;
                root.draw(&Rectangle::new(
                    [(sx, top + k), (sx + 18, top + k + 1)],
                    RGBColor(shade, shade, 255).filled(),
                ))
                .map_err(|e| anyhow!("{e}"))?;
            }
            root.draw(&Rectangle::new(
                [(sx, top), (sx + 18, top + sh)],
                RGBColor(150, 150, 150),
            ))
            .map_err(|e| anyhow!("{e}"))?;
            for (text, y) in [
                ("100 %", top),
                ("50 %", top + sh / 2 - 6),
                ("0 %", top + sh - 12),
            ] {
                root.draw(&Text::new(
                    text,
                    (sx + 24, y),
                    (font, 13).into_font().color(&BLACK),
                ))
                .map_err(|e| anyhow!("{e}"))?;
            }
            for (t, row) in self.counts.iter().enumerate() {
                let support: u64 = row.iter().sum::<u64>() + self.unassigned[t];
                for (p, &c) in row.iter().enumerate() {
                    let share = if support > 0 {
                        c as f64 / support as f64
                    } else {
                        0.0
                    };
                    let x0 = label_w as i32 + (p as u32 * cell) as i32;
                    let y0 = top + (t as u32 * cell) as i32;
                    let shade = (255.0 * (1.0 - share)) as u8;
                    let color = RGBColor(shade, shade, 255);
                    root.draw(&Rectangle::new(
                        [(x0, y0), (x0 + cell as i32, y0 + cell as i32)],
                        color.filled(),
                    ))
                    .map_err(|e| anyhow!("{e}"))?;
                    root.draw(&Rectangle::new(
                        [(x0, y0), (x0 + cell as i32, y0 + cell as i32)],
                        RGBColor(200, 200, 200),
                    ))
                    .map_err(|e| anyhow!("{e}"))?;
                    if c > 0 {
                        let text_color = if share > 0.5 { WHITE } else { BLACK };
                        root.draw(&Text::new(
                            format!("{:.0}", 100.0 * share),
                            (x0 + 10, y0 + 15),
                            (font, 14).into_font().color(&text_color),
                        ))
                        .map_err(|e| anyhow!("{e}"))?;
                    }
                }
                root.draw(&Text::new(
                    short(&self.classes[t]),
                    (6, top + (t as u32 * cell) as i32 + 15),
                    (font, 14).into_font().color(&BLACK),
                ))
                .map_err(|e| anyhow!("{e}"))?;
            }
            let bottom = top + (n as u32 * cell) as i32 + 8;
            for (p, name) in self.classes.iter().enumerate() {
                let x = label_w as i32 + (p as u32 * cell) as i32 + cell as i32 / 2 - 6;
                root.draw(&Text::new(
                    short(name),
                    (x, bottom),
                    (font, 14)
                        .into_font()
                        .transform(FontTransform::Rotate90)
                        .color(&BLACK),
                ))
                .map_err(|e| anyhow!("{e}"))?;
            }
            root.draw(&Text::new(
                "rows: true class, columns: predicted (% of the row)".to_string(),
                (10, h as i32 - 20),
                (font, 13).into_font().color(&BLACK),
            ))
            .map_err(|e| anyhow!("{e}"))?;
            root.present().map_err(|e| anyhow!("{e}"))?;
        }
        crate::output::write_png(path, w, h, buffer)
    }
}

fn short(name: &str) -> String {
    if name.chars().count() > 26 {
        name.chars().take(25).collect::<String>() + "."
    } else {
        name.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_is_written() {
        let names: Vec<String> = ["walk", "wave"].iter().map(|s| s.to_string()).collect();
        let mut m = ConfusionMatrix::new(&names);
        m.add(0, Some(0));
        m.add(1, Some(0));
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cm.png");
        m.to_png(&path, "test", true).unwrap();
        assert!(crate::plot::has_synthetic_mark(&path));
        // A title wider than the grid widens the picture instead of being cut.
        let long = "a title much longer than a three-class grid is wide, which must still fit in the picture";
        m.to_png(&path, long, false).unwrap();
        assert!(!crate::plot::has_synthetic_mark(&path));
        let (w, _) = image::image_dimensions(&path).unwrap();
        assert!(w > 700, "{w}");
        let img = image::open(&path).unwrap();
        assert!(img.width() > 200 && img.height() > 100);
    }
}
