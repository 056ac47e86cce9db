//! The deep image hierarchy (the chapter's Section 5): `deep-silhouettes` on silhouettes rendered from real
//! skeleton recordings (CAD-60 activities, UI-PRMD movements), and `weizmann-loso` and `kth` on the
//! chapter's own benchmarks when they are installed under `SOM_DATASETS`.
//!
//! Also the clip sets the continual-learning protocol shares: 28-frame clips (the length of the chapter's
//! Weizmann protocol) cut from the skeleton recordings, their silhouettes, and the synthetic fallback.
//! - CAD-60: each recording of one of the 12 activities (not `still` or `random`) is cut into
//!   non-overlapping 28-frame clips (1.9 s at 15 Hz); `per_recording` of them are taken evenly spaced
//!   over the recording. Split by time: the first two thirds of a recording's clips train, the last third
//!   tests (same persons, later moments, no overlap).
//! - UI-PRMD: each correct repetition is resampled to 28 frames evenly spaced in time; persons 1-7
//!   train, 8-10 test (new persons).
//! - Synthetic (no data): the generator's 8 actions, resampled to 28 frames; the last person tests.
//! - Silhouettes: rendered at 180 x 144 (the Weizmann size) in a front view with one projection per clip
//!   (`features::silhouette`), then downscaled by area averaging to the architecture's 60 x 48.

use std::time::Instant;

use anyhow::{Context as _, Result};
use features::silhouette::{render_silhouettes, to_unit, SilhouetteConfig};
use features::skeleton::resample;
use features::synth::{generate, Action, SynthConfig};
use features::SkeletonSequence;
use hierarchy::deep::pool::resize_area;
use hierarchy::deep::{Clip, DeepConfig, DeepModel};
use ndarray::{Array3, Axis};
use serde_json::json;

use super::{markdown_table, parallel_map, Context, Outcome, SummaryRow};
use datasets::{cad60, kth, ui_prmd, weizmann, ImageDataset};

mod silhouettes;
pub use silhouettes::*;

/// Frames per clip (the chapter's Weizmann protocol: 28, the shortest sequence).
pub const CLIP_FRAMES: usize = 28;

/// One line on `deep-silhouettes`.
pub const SILHOUETTES_TITLE: &str =
    "Deep self-organization on silhouettes rendered from real skeletons (Section 5)";
/// One line on `weizmann-loso`.
pub const WEIZMANN_TITLE: &str =
    "Deep self-organization on Weizmann, leave one person out (Section 5)";
/// One line on `kth`.
pub const KTH_TITLE: &str =
    "Deep self-organization on KTH, 16 persons train, 9 test, 5 trials (Section 5)";

/// One 28-frame skeleton clip.
#[derive(Debug, Clone)]
pub struct SkeletonClip {
    /// The joints.
    pub skeleton: SkeletonSequence,
    /// The person.
    pub subject: u32,
    /// Class id (index into [`ClipSet::classes`]).
    pub label: u32,
    /// Whether the clip belongs to the test split.
    pub test: bool,
}

/// A set of clips and where it came from.
#[derive(Debug, Clone)]
pub struct ClipSet {
    /// Short name (`CAD-60`, `UI-PRMD`, `synthetic`).
    pub name: String,
    /// Class names by id.
    pub classes: Vec<String>,
    /// The clips.
    pub clips: Vec<SkeletonClip>,
    /// Where the data came from, for results files.
    pub source: String,
    /// How train and test were split.
    pub split: String,
    /// Real recordings (false: the synthetic generator).
    pub real: bool,
}

/// CAD-60 clips (None when the folder is absent).
pub fn cad60_clips(ctx: &Context, per_recording: usize) -> Result<Option<ClipSet>> {
    let Some(dir) = ctx.dataset_dir(datasets::DatasetId::Cad60) else {
        return Ok(None);
    };
    let data = cad60::load(&dir).with_context(|| format!("loading {}", dir.display()))?;
    let classes: Vec<String> = cad60::ACTIVITIES[..12]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut clips = Vec::new();
    let mut recordings = 0;
    for seq in &data.sequences {
        let Some(label) = seq
            .label
            .as_deref()
            .and_then(|l| classes.iter().position(|c| c == l))
        else {
            continue;
        };
        let whole = seq
            .skeleton()
            .with_context(|| format!("CAD-60 {}", seq.id))?;
        let available = seq.frames() / CLIP_FRAMES;
        if available == 0 {
            continue;
        }
        recordings += 1;
        let take = per_recording.min(available);
        for i in 0..take {
            let k = if take == 1 {
                0
            } else {
                i * (available - 1) / (take - 1)
            };
            clips.push(SkeletonClip {
                skeleton: whole.slice_frames(k * CLIP_FRAMES, (k + 1) * CLIP_FRAMES),
                subject: seq.subject,
                label: label as u32,
                test: 3 * (i + 1) > 2 * take,
            });
        }
    }
    Ok(Some(ClipSet {
        name: "CAD-60".into(),
        classes,
        source: format!(
            "CAD-60 (real Kinect skeletons, `$SOM_DATASETS/cad60`): {recordings} recordings of the 12 \
             activities, {} clips of {CLIP_FRAMES} frames ({per_recording} a recording, evenly spaced)",
            clips.len()
        ),
        split: "per recording, the first two thirds of its clips train and the last third tests".into(),
        clips,
        real: true,
    }))
}

/// UI-PRMD clips: correct repetitions resampled to 28 frames (None when the folder is absent).
pub fn ui_prmd_clips(ctx: &Context, repetitions: u32) -> Result<Option<ClipSet>> {
    let Some(dir) = ctx.dataset_dir(datasets::DatasetId::UiPrmd) else {
        return Ok(None);
    };
    let data = ui_prmd::load(&dir).with_context(|| format!("loading {}", dir.display()))?;
    let classes: Vec<String> = ui_prmd::MOVEMENTS.iter().map(|s| s.to_string()).collect();
    let mut clips = Vec::new();
    for seq in &data.sequences {
        if seq.correct != Some(true) || seq.repetition.is_some_and(|r| r > repetitions) {
            continue;
        }
        let Some(label) = seq
            .label
            .as_deref()
            .and_then(|l| classes.iter().position(|c| c == l))
        else {
            continue;
        };
        let skeleton = resample(
            &seq.skeleton()
                .with_context(|| format!("UI-PRMD {}", seq.id))?,
            CLIP_FRAMES,
        )?;
        clips.push(SkeletonClip {
            skeleton,
            subject: seq.subject,
            label: label as u32,
            test: seq.subject >= 8,
        });
    }
    Ok(Some(ClipSet {
        name: "UI-PRMD".into(),
        classes,
        source: format!(
            "UI-PRMD (real Kinect skeletons, `$SOM_DATASETS/ui-prmd`): {} correct repetitions (the first \
             {repetitions} of each person and movement), each resampled to {CLIP_FRAMES} frames",
            clips.len()
        ),
        split: "persons 1-7 train, persons 8-10 test".into(),
        clips,
        real: true,
    }))
}

/// The synthetic fallback: the generator's 8 actions, `subjects` persons (the last tests).
pub fn synthetic_clips(seed: u64, subjects: usize, repetitions: usize) -> Result<ClipSet> {
    let config = SynthConfig {
        subjects,
        repetitions,
        actions: Action::ALL.to_vec(),
        include_mistakes: false,
        seed,
        ..SynthConfig::default()
    };
    let classes: Vec<String> = Action::ALL.iter().map(|a| a.name().to_string()).collect();
    let mut clips = Vec::new();
    for s in generate(&config)? {
        let label = classes.iter().position(|c| *c == s.action).unwrap_or(0) as u32;
        clips.push(SkeletonClip {
            skeleton: resample(&s.skeleton, CLIP_FRAMES)?,
            subject: s.subject as u32,
            label,
            test: s.subject + 1 == subjects,
        });
    }
    Ok(ClipSet {
        name: "synthetic".into(),
        classes,
        source: format!(
            "SYNTHETIC (SOM_DATASETS has neither cad60 nor ui-prmd): features::synth, {subjects} persons x \
             {repetitions} repetitions x 8 actions, seed {seed}, resampled to {CLIP_FRAMES} frames; not a \
             real-data result"
        ),
        split: format!("persons 0-{} train, person {} tests", subjects - 2, subjects - 1),
        clips,
        real: false,
    })
}

/// The skeleton clip sets of a run: CAD-60 and UI-PRMD when present, else the synthetic set. Quick: only
/// the first present, with fewer clips.
pub fn clip_sets(ctx: &Context) -> Result<Vec<ClipSet>> {
    let mut sets = Vec::new();
    if let Some(s) = cad60_clips(ctx, if ctx.quick { 2 } else { 9 })? {
        sets.push(s);
    }
    if !ctx.quick || sets.is_empty() {
        if let Some(s) = ui_prmd_clips(ctx, if ctx.quick { 1 } else { 5 })? {
            sets.push(s);
        }
    }
    if sets.is_empty() {
        let (subjects, reps) = if ctx.quick { (3, 2) } else { (5, 4) };
        sets.push(synthetic_clips(ctx.seed, subjects, reps)?);
    }
    Ok(sets)
}

/// Silhouettes of one clip: rendered at 180 x 144 from the joints, downscaled to `width` x `height`,
/// values in [0, 1].
pub fn render_clip(
    skeleton: &SkeletonSequence,
    width: usize,
    height: usize,
) -> Result<Array3<f64>> {
    let masks = render_silhouettes(skeleton, &SilhouetteConfig::default())?;
    Ok(resize_area(to_unit(&masks).view(), height, width))
}

/// Silhouettes of every clip, rendered in parallel (the result does not depend on the thread count).
pub fn render_all(set: &ClipSet, width: usize, height: usize) -> Result<Vec<Array3<f64>>> {
    parallel_map(&set.clips, &|c: &SkeletonClip| {
        render_clip(&c.skeleton, width, height)
    })
    .into_iter()
    .collect()
}

/// Accuracy and per-class correct/total counts of a model on clips.
fn evaluate(
    model: &DeepModel,
    frames: &[&Array3<f64>],
    labels: &[u32],
    classes: usize,
) -> Result<(f64, Vec<(usize, usize)>)> {
    let mut per = vec![(0usize, 0usize); classes];
    for (x, &l) in frames.iter().zip(labels) {
        let p = model.predict_sequence(x.view())?;
        per[l as usize].1 += 1;
        if p.label == Some(l) {
            per[l as usize].0 += 1;
        }
    }
    let right: usize = per.iter().map(|p| p.0).sum();
    let total: usize = per.iter().map(|p| p.1).sum();
    Ok((right as f64 / total.max(1) as f64, per))
}

/// One train/test run of the deep model.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// Accuracy on the test clips.
    pub accuracy: f64,
    /// Per class: (right, test clips).
    pub per_class: Vec<(usize, usize)>,
    /// Training clips.
    pub train_clips: usize,
    /// Test clips.
    pub test_clips: usize,
    /// Seconds of `fit`.
    pub seconds: f64,
    /// The trained model's node counts.
    pub nodes: hierarchy::deep::NodeCounts,
}

fn run_split(
    config: &DeepConfig,
    frames: &[Array3<f64>],
    labels: &[u32],
    test: &[bool],
    classes: usize,
    ctx: &Context,
) -> Result<RunResult> {
    let clips: Vec<Clip> = frames
        .iter()
        .zip(labels)
        .zip(test)
        .filter(|(_, t)| !**t)
        .map(|((f, l), _)| Clip {
            frames: f.view(),
            label: Some(*l),
        })
        .collect();
    let start = Instant::now();
    let (model, _report) = DeepModel::fit(config, &clips, &mut |m| ctx.say(m))?;
    let seconds = start.elapsed().as_secs_f64();
    let (tf, tl): (Vec<&Array3<f64>>, Vec<u32>) = frames
        .iter()
        .zip(labels)
        .zip(test)
        .filter(|(_, t)| **t)
        .map(|((f, l), _)| (f, *l))
        .unzip();
    let (accuracy, per_class) = evaluate(&model, &tf, &tl, classes)?;
    Ok(RunResult {
        accuracy,
        per_class,
        train_clips: clips.len(),
        test_clips: tf.len(),
        seconds,
        nodes: model.node_counts(),
    })
}

fn config_text(config: &DeepConfig) -> String {
    config
        .to_toml_string()
        .unwrap_or_else(|e| format!("(could not print: {e})"))
}

/// The architecture the protocols use: the defaults, the run's seed, and fewer STS epochs in quick mode.
pub fn protocol_config(ctx: &Context) -> DeepConfig {
    let mut config = DeepConfig {
        seed: ctx.seed,
        ..DeepConfig::default()
    };
    if ctx.quick {
        config.sts.epochs = 1;
    }
    config
}

fn skipped(
    ctx: &Context,
    id: &str,
    title: &str,
    folder: &str,
    how: &str,
    chapter: &str,
) -> Result<Outcome> {
    let md = format!(
        "# {id}: {title}\n\nCommand: `{}`.\n\nSkipped: dataset not present (no `{folder}/` under \
         `SOM_DATASETS`). To run it: {how}.\n\nThe chapter: {chapter}.\n",
        ctx.command(id)
    );
    crate::output::write_file(&ctx.out_dir.join(format!("{id}.md")), md)?;
    Ok(Outcome {
        rows: vec![SummaryRow {
            protocol: id.into(),
            measure: "accuracy".into(),
            chapter: chapter.into(),
            ours: "skipped: dataset not present".into(),
            data: format!("{folder} (absent)"),
        }],
        files: vec![format!("{id}.md")],
        metrics: json!({"skipped": "dataset not present"}),
    })
}

/// Image sequences of a loaded dataset as model input: the first 28 frames, scaled to [0, 1]
/// (`invert`: 1 - v, for dark people on a bright background), resized to the architecture.
fn image_clips(
    data: &ImageDataset,
    config: &DeepConfig,
    scale: f64,
    invert: bool,
) -> (Vec<Array3<f64>>, Vec<u32>, Vec<u32>, Vec<String>) {
    let mut classes: Vec<String> = data.sequences.iter().map(|s| s.label.clone()).collect();
    classes.sort();
    classes.dedup();
    let mut frames = Vec::new();
    let mut labels = Vec::new();
    let mut subjects = Vec::new();
    for s in data.sequences.iter().filter(|s| s.frame_count() >= 2) {
        let n = s.frame_count().min(CLIP_FRAMES);
        let x = s
            .frames
            .slice_axis(Axis(0), ndarray::Slice::from(0..n))
            .mapv(|v| {
                let u = f64::from(v) * scale;
                if invert {
                    1.0 - u
                } else {
                    u
                }
            });
        frames.push(resize_area(x.view(), config.height, config.width));
        labels.push(classes.iter().position(|c| *c == s.label).unwrap_or(0) as u32);
        subjects.push(s.subject);
    }
    (frames, labels, subjects, classes)
}

/// `weizmann-loso`.
pub fn run_weizmann(ctx: &Context) -> Result<Outcome> {
    let chapter = "98.7% (leave one person out; best quoted 99.64%)";
    let Some(dir) = ctx.dataset_dir(datasets::DatasetId::Weizmann) else {
        return skipped(
            ctx,
            "weizmann-loso",
            WEIZMANN_TITLE,
            "weizmann",
            weizmann::HOW_TO_GET,
            chapter,
        );
    };
    let data = weizmann::load(&dir).with_context(|| format!("loading {}", dir.display()))?;
    let config = protocol_config(ctx);
    // Masks are 0/1.
    let (frames, labels, subjects, classes) = image_clips(&data, &config, 1.0, false);
    image_protocol(
        ctx,
        "weizmann-loso",
        WEIZMANN_TITLE,
        chapter,
        &config,
        &frames,
        &labels,
        &classes,
        &{
            let mut persons = subjects.clone();
            persons.sort_unstable();
            persons.dedup();
            persons
                .into_iter()
                .map(|p| {
                    (
                        format!("person {p} out"),
                        subjects.iter().map(|s| *s == p).collect(),
                    )
                })
                .collect::<Vec<(String, Vec<bool>)>>()
        },
        "Weizmann (real, official masks)",
    )
}

/// `kth`.
pub fn run_kth(ctx: &Context) -> Result<Outcome> {
    let chapter = "98.7% (16 persons train, 9 test, mean of 5 trials; best quoted 95.6%)";
    let Some(dir) = ctx.dataset_dir(datasets::DatasetId::Kth) else {
        return skipped(ctx, "kth", KTH_TITLE, "kth", kth::HOW_TO_GET, chapter);
    };
    let data = kth::load(&dir).with_context(|| format!("loading {}", dir.display()))?;
    let config = DeepConfig {
        width: 64,
        ..protocol_config(ctx)
    };
    let (frames, labels, subjects, classes) = image_clips(&data, &config, 1.0 / 255.0, true);
    let splits: Vec<(String, Vec<bool>)> = kth_trials(&subjects, ctx.seed)
        .into_iter()
        .map(|(name, test_persons)| {
            let test = subjects.iter().map(|s| test_persons.contains(s)).collect();
            (name, test)
        })
        .collect();
    image_protocol(
        ctx,
        "kth",
        KTH_TITLE,
        chapter,
        &config,
        &frames,
        &labels,
        &classes,
        &splits,
        "KTH (real, extracted frames)",
    )
}

/// The five KTH trials: the standard split of Schuldt et al. (persons [`kth::TEST_PERSONS`] test) and
/// four more of the same size (9 of 25 persons, scaled to the persons present) drawn with the seed. With
/// fewer persons installed than the standard split needs, all five are drawn. Each trial is (name, test
/// persons, sorted).
pub fn kth_trials(subjects: &[u32], seed: u64) -> Vec<(String, Vec<u32>)> {
    use rand::seq::SliceRandom;
    use rand::SeedableRng;
    let mut persons = subjects.to_vec();
    persons.sort_unstable();
    persons.dedup();
    if persons.len() < 2 {
        return Vec::new();
    }
    let size = ((persons.len() * 9) as f64 / 25.0).round() as usize;
    let size = size.clamp(1, persons.len() - 1);
    let standard: Vec<u32> = persons
        .iter()
        .copied()
        .filter(|p| kth::TEST_PERSONS.contains(p))
        .collect();
    let mut trials = Vec::new();
    if !standard.is_empty() && standard.len() < persons.len() {
        let names: Vec<String> = standard.iter().map(u32::to_string).collect();
        trials.push((
            format!(
                "trial 1: the standard split (persons {} test)",
                names.join(", ")
            ),
            standard,
        ));
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x6b74_685f_7472_6961);
    while trials.len() < 5 {
        let mut order = persons.clone();
        order.shuffle(&mut rng);
        let mut test = order[..size].to_vec();
        test.sort_unstable();
        let names: Vec<String> = test.iter().map(u32::to_string).collect();
        trials.push((
            format!(
                "trial {}: persons {} test (drawn with the seed)",
                trials.len() + 1,
                names.join(", ")
            ),
            test,
        ));
    }
    trials
}

#[allow(clippy::too_many_arguments)]
fn image_protocol(
    ctx: &Context,
    id: &str,
    title: &str,
    chapter: &str,
    config: &DeepConfig,
    frames: &[Array3<f64>],
    labels: &[u32],
    classes: &[String],
    splits: &[(String, Vec<bool>)],
    data: &str,
) -> Result<Outcome> {
    if splits.is_empty() {
        anyhow::bail!(
            "{id}: {data} needs sequences of at least two persons to split train from test"
        );
    }
    let mut table = Vec::new();
    let mut accs = Vec::new();
    let mut metrics = Vec::new();
    for (name, test) in splits {
        let r = run_split(config, frames, labels, test, classes.len(), ctx)?;
        table.push(vec![
            name.clone(),
            r.train_clips.to_string(),
            r.test_clips.to_string(),
            format!("{:.1}%", 100.0 * r.accuracy),
            format!("{:.1}", r.seconds),
        ]);
        metrics.push(json!({"split": name, "accuracy": r.accuracy, "seconds": r.seconds, "per_class": r.per_class}));
        accs.push(r.accuracy);
    }
    let mean = accs.iter().sum::<f64>() / accs.len().max(1) as f64;
    let md = format!(
        "# {id}: {title}\n\nCommand: `{}`. Seed {}.\n\nData: {data}; {} sequences, {} classes, the first \
         {CLIP_FRAMES} frames of each, resized to {} x {}.\n\nMean accuracy over the {} splits {:.1}% (the chapter: {chapter}).\n\n{}\n\
         ## Architecture\n\n```toml\n{}```\n",
        ctx.command(id),
        ctx.seed,
        frames.len(),
        classes.len(),
        config.width,
        config.height,
        splits.len(),
        100.0 * mean,
        markdown_table(&["split", "train", "test", "accuracy", "fit s"], &table),
        config_text(config)
    );
    crate::output::write_file(&ctx.out_dir.join(format!("{id}.md")), md)?;
    Ok(Outcome {
        rows: vec![SummaryRow {
            protocol: id.into(),
            measure: "accuracy".into(),
            chapter: chapter.into(),
            ours: format!("{:.1}%", 100.0 * mean),
            data: data.into(),
        }],
        files: vec![format!("{id}.md")],
        metrics: json!(metrics),
    })
}
