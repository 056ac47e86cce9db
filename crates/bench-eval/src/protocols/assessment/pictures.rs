//! The feedback pictures of the results file (the chapter's Figs. 7 and 9): a held-out correct and an
//! incorrect repetition, as a strip of six frames (PNG) and as an animation (GIF). Each picture reads
//! alone: a title (data, movement, person, ground truth), the verdict with the score and the threshold,
//! every frame's number and its feedback value, and a legend of what the colours mean.

use super::*;
use image::RgbImage;

/// Strip frames: portrait, since a person is taller than wide; with the text the strip is 610 px tall.
const STRIP_FRAME: (u32, u32) = (300, 510);
/// Animation frames: with the text 600 px tall, wide enough for the legend.
const GIF_FRAME: (u32, u32) = (600, 500);
/// Rows of text above the drawing (the synthetic mark, title, verdict, frame labels) and below it (the
/// legend).
const MARK: u32 = 34;
const HEADER: u32 = 64;
const FRAME_LABEL: u32 = 22;
const FOOTER: u32 = 36;

/// What every picture of one repetition says.
struct Caption {
    title: String,
    verdict: String,
    flagged: bool,
    synthetic: bool,
}

/// Pictures of a held-out correct and an incorrect repetition of movement 1, person 1 (single-subject model
/// trained on the other correct repetitions): PNG strips and GIFs. Returns the files written.
pub fn pictures(ctx: &Context, data: &ExerciseData, params: &AssessParams) -> Result<Vec<String>> {
    let correct = of(data, 1, |r| r.subject == 1 && r.correct);
    let incorrect = of(data, 1, |r| r.subject == 1 && !r.correct);
    let (Some(test_ok), Some(test_bad)) = (correct.last(), incorrect.first()) else {
        return Ok(Vec::new());
    };
    let train: Vec<SkeletonSequence> = correct[..correct.len() - 1]
        .iter()
        .map(|r| r.skeleton.clone())
        .collect();
    let model = AssessmentModel::fit(params, &train, &data.unit)?;
    // The repetition's verdict compares its score (of the kind the parameters choose) with that score's
    // threshold; the per-frame feedback f has its own threshold (the red joints).
    let threshold = model.thresholds().repetition(params.score, false);
    let movement = data.movements.first().map_or("movement 1", |m| m.as_str());
    let source = if data.real {
        "UI-PRMD"
    } else {
        "Synthetic data:"
    };
    let mut files = Vec::new();
    let prefix = if data.real {
        "ui-prmd-assessment"
    } else {
        "ui-prmd-assessment-synthetic"
    };
    for (name, article, rep) in [("correct", "a", test_ok), ("incorrect", "an", test_bad)] {
        let strip_options = RenderOptions {
            width: STRIP_FRAME.0,
            height: STRIP_FRAME.1,
            ..RenderOptions::default()
        };
        let drawn = render_repetition(&model, &rep.skeleton, &strip_options)?;
        let a = &drawn.assessment;
        let caption = Caption {
            title: format!(
                "{source} {movement}, person 1: {article} {name} repetition (its label), assessed by a \
                 model of the person's other correct ones"
            ),
            verdict: if a.flagged {
                format!("verdict: flagged as incorrect (score {:.3} above the threshold {threshold:.3})", a.score)
            } else {
                format!("verdict: not flagged (score {:.3}, threshold {threshold:.3})", a.score)
            },
            flagged: a.flagged,
            synthetic: !data.real,
        };
        let n = drawn.frames.len();
        let label = |t: usize| {
            let f = a.feedback.get(t).copied().unwrap_or(f64::NAN);
            let red = !drawn.red_joints[t].is_empty();
            // No feedback before the model has seen enough frames to predict.
            let f = if f.is_finite() {
                format!("{f:.2}")
            } else {
                "-".into()
            };
            (format!("frame {} of {n}, f {f}", t + 1), red)
        };
        let picks: Vec<usize> = (0..6).map(|k| (k * n.saturating_sub(1)) / 5).collect();
        let strip: Vec<_> = picks.iter().map(|&i| drawn.frames[i].clone()).collect();
        let sheet = contact_sheet(&strip, 6, image::Rgb([255, 255, 255]));
        let labels: Vec<(u32, String, bool)> = picks
            .iter()
            .enumerate()
            .map(|(k, &t)| {
                let (text, red) = label(t);
                (k as u32 * STRIP_FRAME.0, text, red)
            })
            .collect();
        let png = format!("{prefix}-{name}.png");
        let mut bytes = Vec::new();
        encode_png(&annotate(&sheet, &caption, &labels)?, &mut bytes)?;
        crate::output::write_file(&ctx.out_dir.join(&png), bytes)?;
        files.push(png);
        // Every fourth frame at 133 ms keeps real time (30 frames a second) and the file small.
        let gif_options = RenderOptions {
            width: GIF_FRAME.0,
            height: GIF_FRAME.1,
            ..RenderOptions::default()
        };
        let animated = render_repetition(&model, &rep.skeleton, &gif_options)?;
        let mut frames = Vec::new();
        for t in (0..animated.frames.len()).step_by(4) {
            let (text, red) = label(t);
            frames.push(annotate(&animated.frames[t], &caption, &[(0, text, red)])?);
        }
        let gif = format!("{prefix}-{name}.gif");
        let mut bytes = Vec::new();
        encode_gif(&frames, 133, &mut bytes)?;
        crate::output::write_file(&ctx.out_dir.join(&gif), bytes)?;
        files.push(gif);
        ctx.say(format!(
            "{name}: score {:.3} (threshold {threshold:.3}), flagged {}, {} frames with red joints",
            a.score,
            a.flagged,
            drawn.red_joints.iter().filter(|r| !r.is_empty()).count()
        ));
    }
    Ok(files)
}

/// `drawing` with the caption above it, a label over each frame (x offset, text, red when the frame has a
/// flagged joint) and the legend below; the synthetic mark when the data are synthetic.
fn annotate(
    drawing: &RgbImage,
    caption: &Caption,
    labels: &[(u32, String, bool)],
) -> Result<RgbImage> {
    ensure_font();
    let mark = if caption.synthetic { MARK } else { 0 };
    let header = mark + HEADER;
    let top = header + FRAME_LABEL;
    // Wide enough for the title and the legend even when the drawing is a single narrow frame.
    let (w, h) = (drawing.width().max(420), drawing.height() + top + FOOTER);
    let mut canvas = RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
    image::imageops::overlay(&mut canvas, drawing, 0, i64::from(top));
    let mut rgb = canvas.into_raw();
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        let err = |e: &dyn std::fmt::Display| anyhow::anyhow!("assessment picture: {e}");
        let black = (FONT_FAMILY, 15).into_font().color(&BLACK);
        let red = RGBColor(200, 30, 30);
        let title = fit_text(&root, &caption.title, w.saturating_sub(12), 16)?;
        let y0 = mark as i32;
        root.draw(&Text::new(
            title,
            (6, y0 + 6),
            (FONT_FAMILY, 16).into_font().color(&BLACK),
        ))
        .map_err(|e| err(&e))?;
        let verdict_colour = if caption.flagged {
            red
        } else {
            RGBColor(20, 120, 40)
        };
        let verdict = fit_text(&root, &caption.verdict, w.saturating_sub(12), 15)?;
        root.draw(&Text::new(
            verdict,
            (6, y0 + 32),
            (FONT_FAMILY, 15).into_font().color(&verdict_colour),
        ))
        .map_err(|e| err(&e))?;
        for (x, text, flagged) in labels {
            let colour = if *flagged { red } else { RGBColor(60, 60, 60) };
            root.draw(&Text::new(
                text.clone(),
                (*x as i32 + 6, header as i32),
                (FONT_FAMILY, 13).into_font().color(&colour),
            ))
            .map_err(|e| err(&e))?;
        }
        // The legend: observed pose (left / right side), predicted poses, flagged joint.
        let y = (h - FOOTER / 2) as i32;
        let mut x = 6;
        let swatch = |x: i32, colour: RGBColor| {
            PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(3))
        };
        let (l, r) = (
            features::draw::LEFT_COLOUR.0,
            features::draw::RIGHT_COLOUR.0,
        );
        let violet = RGBColor(140, 50, 200);
        let items: [(&[RGBColor], &str); 3] = [
            (
                &[RGBColor(l[0], l[1], l[2]), RGBColor(r[0], r[1], r[2])],
                "observed (left, right side)",
            ),
            (&[violet], "predicted next poses (fading)"),
            (&[red], "flagged joint"),
        ];
        for (colours, text) in items {
            for &c in colours {
                root.draw(&swatch(x, c)).map_err(|e| err(&e))?;
                x += 22;
            }
            root.draw(&Text::new(text, (x, y - 8), black.clone()))
                .map_err(|e| err(&e))?;
            let (tw, _) = root.estimate_text_size(text, &black).map_err(|e| err(&e))?;
            x += tw as i32 + 16;
        }
        if caption.synthetic {
            crate::plot::synthetic_mark(&root)?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    RgbImage::from_raw(w, h, rgb).ok_or_else(|| anyhow::anyhow!("assessment picture: buffer size"))
}

/// `text` shortened with an ellipsis to fit `width` pixels at `size`.
fn fit_text<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    text: &str,
    width: u32,
    size: u32,
) -> Result<String> {
    let style = (FONT_FAMILY, size).into_font().color(&BLACK);
    let fits = |t: &str| -> Result<bool> {
        let (tw, _) = area
            .estimate_text_size(t, &style)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        Ok(tw <= width)
    };
    if fits(text)? {
        return Ok(text.to_string());
    }
    let chars: Vec<char> = text.chars().collect();
    let mut keep = chars.len();
    while keep > 0 {
        keep -= 1;
        let candidate: String = chars[..keep].iter().collect::<String>() + "...";
        if fits(&candidate)? {
            return Ok(candidate);
        }
    }
    Ok(String::new())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_annotated_frame_is_tall_enough_and_marked_when_synthetic() {
        let dir = tempfile::tempdir().expect("temporary folder");
        let frame = RgbImage::from_pixel(GIF_FRAME.0, GIF_FRAME.1, image::Rgb([255, 255, 255]));
        for synthetic in [true, false] {
            let caption = Caption {
                title: "a title".into(),
                verdict: "verdict: not flagged".into(),
                flagged: false,
                synthetic,
            };
            let picture = annotate(&frame, &caption, &[(0, "frame 1 of 9, f -".into(), false)])
                .expect("draws");
            assert!(picture.height() >= 600, "{}", picture.height());
            let path = dir.path().join("a.png");
            picture.save(&path).expect("saves");
            assert_eq!(crate::plot::has_synthetic_mark(&path), synthetic);
        }
        assert!(STRIP_FRAME.1 + HEADER + FRAME_LABEL + FOOTER >= 600);
    }
}
