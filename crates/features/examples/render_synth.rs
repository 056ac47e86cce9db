//! Renders synthetic sequences as skeleton drawings, silhouettes and GIFs, to look at them.
//!
//! `cargo run -p features --example render_synth -- OUT_DIR [LAYOUT]` writes, for each action and mistake,
//! a contact sheet of six frames (`<action>.png`), the silhouette of the middle frame (`<action>_sil.png`)
//! and an animated GIF (`<action>.gif`).

use std::fs::File;
use std::io::BufWriter;

use features::draw::{encode_gif, encode_gray_png, encode_png, Canvas, DrawOptions, PoseStyle};
use features::projection::{BoundingBox, View};
use features::silhouette::SilhouetteConfig;
use features::synth::{generate, SynthConfig};
use features::Layout;
use image::Rgb;
use ndarray::Axis;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = args.next().unwrap_or_else(|| "/tmp/synth".into());
    let layout = match args.next() {
        Some(name) => Layout::from_name(&name)?,
        None => Layout::KinectV2,
    };
    std::fs::create_dir_all(&out)?;
    let config = SynthConfig {
        subjects: 1,
        repetitions: 1,
        layout,
        ..SynthConfig::default()
    };
    for seq in generate(&config)? {
        let name = match &seq.mistake {
            Some(m) => format!("{}_{m}", seq.action),
            None => seq.action.clone(),
        };
        let skeleton = &seq.skeleton;
        // Contact sheet: six frames side by side with one projection, front view above, side view below.
        let frames = skeleton.frames();
        let picks: Vec<usize> = (0..6).map(|k| k * (frames - 1) / 5).collect();
        let mut sheet = image::RgbImage::from_pixel(6 * 160, 2 * 200, Rgb([255, 255, 255]));
        for (row, view) in [View::Front, View::Side].into_iter().enumerate() {
            let bbox = BoundingBox::of_sequence(skeleton, view)?;
            for (k, &t) in picks.iter().enumerate() {
                let mut canvas = Canvas::fitted(bbox, view, 160, 200, 8.0, Rgb([255, 255, 255]))?;
                canvas.draw_pose(
                    skeleton.positions().index_axis(Axis(0), t),
                    layout,
                    &PoseStyle::by_side(layout),
                )?;
                image::imageops::replace(
                    &mut sheet,
                    canvas.image(),
                    (k * 160) as i64,
                    (row * 200) as i64,
                );
            }
        }
        encode_png(
            &sheet,
            BufWriter::new(File::create(format!("{out}/{name}.png"))?),
        )?;
        let silhouettes = seq.silhouettes(&SilhouetteConfig::default())?;
        encode_gray_png(
            silhouettes.index_axis(Axis(0), frames / 2),
            BufWriter::new(File::create(format!("{out}/{name}_sil.png"))?),
        )?;
        let drawn = features::draw::draw_sequence(
            skeleton,
            &DrawOptions {
                width: 200,
                height: 200,
                ..DrawOptions::default()
            },
        )?;
        encode_gif(
            &drawn,
            33,
            BufWriter::new(File::create(format!("{out}/{name}.gif"))?),
        )?;
    }
    println!("wrote {out}");
    Ok(())
}
