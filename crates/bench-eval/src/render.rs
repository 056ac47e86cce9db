//! `bench-eval render`: draws frames of one sequence of a dataset, so that anyone can see that the data
//! looks like a person doing the action.
//!
//! A sequence is named by its dataset and its id ([`RenderArgs`]): the real datasets under `SOM_DATASETS`
//! (`cad60`, `ui-prmd`, `msr-action3d`, `utkinect`, `kinect-v2`, `weizmann`, `kth`, and `csv:PATH` for the
//! project's generic skeleton CSV) or `synthetic`, the seeded generator of [`features::synth`], which needs no
//! data (ids `squat-s1-r1`, `squat-knees-in-s1-r1`, ... see [`synthetic_sequence`]). Only the files of the
//! requested sequence are read where the loader allows it (UI-PRMD's two files of a repetition, CAD-60's one
//! skeleton file and `labels.csv`); the other loaders read their whole folder.
//!
//! # What is drawn
//! Skeletons as [`features::draw`]'s sequence drawings show them ([`features::draw::prepare`]: metres, missing
//! joints filled and drawn light grey, sensor-frame data turned to face the viewer in the front view; the
//! synthetic data is drawn as it is); image datasets (Weizmann masks, KTH frames) as their pixels (masks
//! white on black), resized to `--size` when it is given.
//!
//! Outputs: one frame as PNG, a strip of evenly spaced frames side by side as one PNG, or the sequence as an
//! endlessly looping animated GIF of at most [`GIF_MAX_FRAMES`] frames (longer sequences are subsampled
//! evenly; the frame delay keeps real time).

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context as _, Result};
use features::draw::{draw_skeleton_frames, encode_gif, encode_png, image_frame, side_by_side};
use features::projection::View;
use features::synth::{generate_sequence, SynthConfig};
use features::Layout;
use image::RgbImage;
use ndarray::Axis;

use datasets::{DatasetId, ImageSequence, Sequence, Units};

/// The most frames an animated GIF gets; longer sequences are subsampled evenly.
pub const GIF_MAX_FRAMES: usize = 60;

/// The drawing of a sequence is `features::draw`'s; its sizes and its missing-joint threshold, and the
/// synthetic ids of `features::synth`, are re-exported under their old paths.
pub use features::draw::{Prepared, CONFIDENCE_THRESHOLD, DEFAULT_SIZE, MAX_SIDE};
pub use features::synth::{parse_synthetic_id, synthetic_ids};

/// The dataset names `bench-eval render` knows (besides `csv:PATH`): `synthetic` and every dataset of
/// [`DatasetId::ALL`] but Iris.
pub fn render_datasets() -> Vec<&'static str> {
    std::iter::once("synthetic")
        .chain(
            DatasetId::ALL
                .into_iter()
                .filter(|id| *id != DatasetId::Iris)
                .map(DatasetId::name),
        )
        .collect()
}

/// What to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Output {
    /// One frame (0-based); `None` draws the middle frame.
    Frame(Option<usize>),
    /// This many evenly spaced frames (first to last) side by side, one panel of `--size` each.
    Strip(usize),
    /// The whole sequence as an animated GIF, subsampled to at most [`GIF_MAX_FRAMES`] frames.
    Gif,
}

/// The arguments of `bench-eval render`.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderArgs {
    /// The dataset (see [`render_datasets`]) or `csv:PATH`.
    pub dataset: String,
    /// The sequence id as the dataset's loader names it.
    pub sequence: String,
    /// What to draw.
    pub output: Output,
    /// Front (as seen from the sensor) or side (from the person's left).
    pub view: View,
    /// Width and height of one drawing; `None` gives [`DEFAULT_SIZE`] (image datasets: their own size).
    pub size: Option<(u32, u32)>,
    /// The dataset root; `None` uses `SOM_DATASETS`.
    pub datasets: Option<PathBuf>,
    /// The layout of synthetic sequences (default Kinect v2); an error for other datasets.
    pub layout: Option<Layout>,
    /// The seed of synthetic sequences (default 0, as [`SynthConfig::default`]).
    pub seed: Option<u64>,
    /// The file written (PNG, or GIF for [`Output::Gif`]).
    pub out: PathBuf,
}

/// What [`render`] drew.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// The file written.
    pub out: PathBuf,
    /// The sequence id.
    pub id: String,
    /// Its label, if any.
    pub label: Option<String>,
    /// The frames drawn (0-based), in order.
    pub frames_drawn: Vec<usize>,
    /// The sequence's frame count.
    pub frames: usize,
    /// Width and height of the file's image.
    pub width: u32,
    /// Height of the file's image.
    pub height: u32,
    /// Joint positions filled by the missing-joint policy in the frames drawn.
    pub filled: usize,
    /// Where the data came from (a file, a folder, or the synthetic generator and its seed).
    pub source: String,
}

/// Parses `WxH` (e.g. `320x240`), each side 1 to [`MAX_SIDE`] pixels.
pub fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let bad = || format!("expected WIDTHxHEIGHT in pixels such as 320x320, got '{text}'");
    let (w, h) = text.trim().split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
        return Err(format!(
            "size {w}x{h}: each side must be 1 to {MAX_SIDE} pixels"
        ));
    }
    Ok((w, h))
}

/// Parses a view name: `front` or `side`.
pub fn parse_view(text: &str) -> Result<View, String> {
    match text.trim().to_ascii_lowercase().as_str() {
        "front" => Ok(View::Front),
        "side" => Ok(View::Side),
        _ => Err(format!("expected front or side, got '{text}'")),
    }
}

/// Generates the synthetic sequence `id` (see [`synthetic_ids`]) in `layout` with `seed`, as a
/// [`Sequence`] in metres (label = the action name; `correct` = false when it has a mistake). This is the
/// same data the protocols fall back to when no dataset is found, named so that one sequence can be shown.
pub fn synthetic_sequence(id: &str, layout: Layout, seed: u64) -> Result<Sequence> {
    let (action, mistake, subject, repetition) = parse_synthetic_id(id)?;
    let config = SynthConfig {
        layout,
        seed,
        ..SynthConfig::default()
    };
    let generated = generate_sequence(&config, subject, action, mistake, repetition)
        .with_context(|| format!("generating synthetic sequence {id}"))?;
    let exercise = !action.mistakes().is_empty();
    let (layout, positions, confidence) = generated.skeleton.into_parts();
    Ok(Sequence {
        id: id.to_string(),
        subject: u32::try_from(subject + 1).unwrap_or(u32::MAX),
        label: Some(generated.action),
        layout,
        frame_rate: generated.frame_rate,
        units: Units::Metres,
        positions,
        confidence,
        correct: exercise.then_some(mistake.is_none()),
        repetition: u32::try_from(repetition + 1).ok(),
        movement: None,
    })
}

/// A sequence to draw.
enum Loaded {
    Skeleton(Box<Sequence>),
    Images(ImageSequence),
}

fn dataset_dir(root: Option<&Path>, id: DatasetId) -> Result<PathBuf> {
    let root = root.ok_or_else(|| {
        anyhow!(
            "{id}: SOM_DATASETS is not set and no --datasets DIR was given; the real datasets live in \
             folders below that root ({id}/: {}); use --dataset synthetic to draw generated data",
            id.how_to_get()
        )
    })?;
    let dir = id.dir(root);
    if !dir.is_dir() {
        bail!("{id}: not found at {} ({})", dir.display(), id.how_to_get());
    }
    Ok(dir)
}

/// Loads the sequence to draw, and says where it came from.
fn load(args: &RenderArgs) -> Result<(Loaded, String)> {
    let root = args.datasets.clone().or_else(datasets::dataset_root);
    let id = args.sequence.as_str();
    if args.dataset != "synthetic" && (args.layout.is_some() || args.seed.is_some()) {
        bail!("--layout and --seed only apply to --dataset synthetic");
    }
    if let Some(path) = args.dataset.strip_prefix("csv:") {
        let path = Path::new(path);
        let dataset = datasets::generic_csv::load(path, &Default::default())?;
        let source = path.display().to_string();
        let Some(seq) = dataset.get(id) else {
            let ids = datasets::some_ids(dataset.sequences.iter().map(|s| s.id.as_str()), id);
            bail!(
                "csv: no sequence '{id}' in {}; valid ids: {ids}",
                path.display()
            );
        };
        return Ok((Loaded::Skeleton(Box::new(seq.clone())), source));
    }
    if args.dataset == "synthetic" {
        let layout = args.layout.unwrap_or(SynthConfig::default().layout);
        let seed = args.seed.unwrap_or(SynthConfig::default().seed);
        let seq = synthetic_sequence(id, layout, seed)?;
        let source = format!("synthetic generator (features::synth, seed {seed}, layout {layout})");
        return Ok((Loaded::Skeleton(Box::new(seq)), source));
    }
    let dataset = match args.dataset.parse::<DatasetId>() {
        Ok(dataset) if dataset != DatasetId::Iris => dataset,
        _ => bail!(
            "unknown dataset '{}'; expected one of {} or csv:PATH",
            args.dataset,
            render_datasets().join(", ")
        ),
    };
    let dir = dataset_dir(root.as_deref(), dataset)?;
    if dataset.is_image() {
        let seq = dataset.load_image_sequence(&dir, id)?;
        Ok((Loaded::Images(seq), dir.display().to_string()))
    } else {
        let (seq, source) = dataset.load_sequence(&dir, id)?;
        Ok((Loaded::Skeleton(Box::new(seq)), source))
    }
}

/// Loads the skeleton sequence that `args` names (dataset, sequence, root, synthetic layout and seed), with
/// a description of where it came from; an error for the image datasets (Weizmann, KTH).
pub fn load_skeleton(args: &RenderArgs) -> Result<(Sequence, String)> {
    match load(args)? {
        (Loaded::Skeleton(seq), source) => Ok((*seq, source)),
        (Loaded::Images(seq), source) => bail!(
            "{}: {} is a sequence of images ({source}), not a skeleton",
            args.dataset,
            seq.id
        ),
    }
}

/// Converts a loaded sequence into what is drawn ([`features::draw::prepare`] on its positions in metres):
/// the missing-joint policy applied, and sensor-frame data turned to face `+z` when `turn_sensor_frame`.
pub fn prepare(seq: &Sequence, turn_sensor_frame: bool) -> Result<Prepared> {
    let positions = seq.positions_in_metres();
    let confidence = seq.confidence.as_ref();
    Ok(features::draw::prepare(
        &seq.id,
        seq.layout,
        positions,
        confidence,
        turn_sensor_frame,
    )?)
}

/// The frames an output draws, 0-based, checked against the frame count.
pub fn frames_to_draw(output: Output, frames: usize, id: &str) -> Result<Vec<usize>> {
    if frames == 0 {
        bail!("{id}: the sequence has no frames");
    }
    Ok(match output {
        Output::Frame(None) => vec![frames / 2],
        Output::Frame(Some(n)) => {
            if n >= frames {
                bail!(
                    "{id}: --frame {n} is out of range: the sequence has {frames} frames (0 to {})",
                    frames - 1
                );
            }
            vec![n]
        }
        Output::Strip(n) => {
            if n == 0 || n > 32 {
                bail!("--strip {n}: expected 1 to 32 frames");
            }
            if n == 1 {
                vec![frames / 2]
            } else {
                let mut picks: Vec<usize> = (0..n).map(|k| k * (frames - 1) / (n - 1)).collect();
                picks.dedup();
                picks
            }
        }
        Output::Gif => {
            let step = frames.div_ceil(GIF_MAX_FRAMES);
            (0..frames).step_by(step).collect()
        }
    })
}

/// Encodes into memory, then writes atomically: a failed write leaves an existing picture as it was.
fn write_file(out: &Path, encode: impl FnOnce(&mut Vec<u8>) -> features::Result<()>) -> Result<()> {
    let mut bytes = Vec::new();
    encode(&mut bytes).with_context(|| format!("encoding {}", out.display()))?;
    crate::output::write_file(out, bytes)
}

/// Draws what `args` asks for and writes it to `args.out` (see the module documentation).
pub fn render(args: &RenderArgs) -> Result<Rendered> {
    let (loaded, source) = load(args)?;
    let (id, label, frames, frame_rate) = match &loaded {
        Loaded::Skeleton(s) => (s.id.clone(), s.label.clone(), s.frames(), s.frame_rate),
        Loaded::Images(s) => (
            s.id.clone(),
            Some(s.label.clone()),
            s.frame_count(),
            s.frame_rate,
        ),
    };
    let picks = frames_to_draw(args.output, frames, &id)?;
    let mut filled = 0;
    let images: Vec<RgbImage> = match &loaded {
        Loaded::Skeleton(seq) => {
            let prepared = prepare(seq, args.dataset != "synthetic")?;
            filled = picks
                .iter()
                .map(|&t| prepared.filled.row(t).iter().filter(|&&f| f).count())
                .sum();
            draw_skeleton_frames(
                &prepared,
                &picks,
                args.view,
                args.size.unwrap_or(DEFAULT_SIZE),
                matches!(args.output, Output::Strip(_)),
            )?
        }
        Loaded::Images(seq) => picks
            .iter()
            .map(|&t| image_frame(&seq.id, seq.frames.index_axis(Axis(0), t), args.size))
            .collect::<features::Result<_>>()?,
    };
    let image = match args.output {
        Output::Gif => {
            let step = picks.get(1).map_or(1, |&second| second - picks[0]);
            let delay_ms = (1000.0 * step as f64 / frame_rate)
                .round()
                .clamp(10.0, 10_000.0) as u32;
            write_file(&args.out, |w| encode_gif(&images, delay_ms, w))?;
            images[0].clone()
        }
        Output::Frame(_) => {
            write_file(&args.out, |w| encode_png(&images[0], w))?;
            images[0].clone()
        }
        Output::Strip(_) => {
            let strip = side_by_side(&images)?;
            write_file(&args.out, |w| encode_png(&strip, w))?;
            strip
        }
    };
    Ok(Rendered {
        out: args.out.clone(),
        id,
        label,
        frames_drawn: picks,
        frames,
        width: image.width(),
        height: image.height(),
        filled,
        source,
    })
}

/// The command-line flags of `bench-eval render`.
#[derive(Debug, Clone, clap::Args)]
#[command(group(clap::ArgGroup::new("what").args(["frame", "gif", "strip"])))]
pub struct RenderCmd {
    /// The dataset: synthetic (no data needed), cad60, ui-prmd, msr-action3d, utkinect, kinect-v2,
    /// weizmann, kth, or csv:PATH (the generic skeleton CSV, a file or a folder).
    #[arg(long)]
    pub dataset: String,
    /// The sequence id as the loader names it: UI-PRMD m01_s01_e01 (correct) or m01_s01_e01_inc
    /// (incorrect); CAD-60 the 10-digit take id such as 0510160858; synthetic
    /// ACTION[-MISTAKE]-sS-rR (S 1-4, R 1-3) such as squat-s1-r1 or squat-knees-in-s1-r1.
    #[arg(long)]
    pub sequence: String,
    /// Draw this frame (0-based) as PNG [default: the middle frame].
    #[arg(long)]
    pub frame: Option<usize>,
    /// Draw the whole sequence as a looping animated GIF. Sequences longer than 60 frames are subsampled
    /// evenly to at most 60 frames (every k-th frame), with the frame delay keeping real time.
    #[arg(long)]
    pub gif: bool,
    /// Draw N evenly spaced frames, first to last, side by side in one PNG (each panel --size).
    #[arg(long, value_name = "N")]
    pub strip: Option<usize>,
    /// front (as the sensor sees the person) or side (from the person's left).
    #[arg(long, default_value = "front", value_parser = parse_view)]
    pub view: View,
    /// Size of one drawing, WIDTHxHEIGHT pixels [default: 320x320; image datasets: their own size].
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// The dataset root [default: $SOM_DATASETS].
    #[arg(long, value_name = "DIR")]
    pub datasets: Option<PathBuf>,
    /// Synthetic only: the joint layout (kinect-v2, kinect-v1, cad60, msr-action3d, ui-prmd, common13)
    /// [default: kinect-v2].
    #[arg(long, value_parser = |s: &str| Layout::from_name(s).map_err(|e| e.to_string()))]
    pub layout: Option<Layout>,
    /// Synthetic only: the generator's seed [default: 0].
    #[arg(long)]
    pub seed: Option<u64>,
    /// The file to write (PNG, or GIF with --gif).
    #[arg(long)]
    pub out: PathBuf,
}

impl RenderCmd {
    /// The arguments of [`render`].
    pub fn to_args(&self) -> RenderArgs {
        let output = if self.gif {
            Output::Gif
        } else if let Some(n) = self.strip {
            Output::Strip(n)
        } else {
            Output::Frame(self.frame)
        };
        RenderArgs {
            dataset: self.dataset.clone(),
            sequence: self.sequence.clone(),
            output,
            view: self.view,
            size: self.size,
            datasets: self.datasets.clone(),
            layout: self.layout,
            seed: self.seed,
            out: self.out.clone(),
        }
    }
}

/// Runs `bench-eval render` and prints what was drawn.
pub fn run_render(cmd: &RenderCmd) -> Result<()> {
    let r = render(&cmd.to_args())?;
    let frames = match r.frames_drawn.as_slice() {
        [one] => format!("frame {one}"),
        many => format!(
            "{} frames ({}..{})",
            many.len(),
            many.first().copied().unwrap_or(0),
            many.last().copied().unwrap_or(0)
        ),
    };
    crate::outln!(
        "wrote {} ({} x {} pixels): {} {}{}, {frames} of {}; {} joint positions filled; from {}",
        r.out.display(),
        r.width,
        r.height,
        cmd.dataset,
        r.id,
        r.label
            .as_deref()
            .map(|l| format!(" ({l})"))
            .unwrap_or_default(),
        r.frames,
        r.filled,
        r.source
    );
    Ok(())
}
