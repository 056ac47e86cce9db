//! The models `serve` runs: loaded from files, or trained for `--demo`; and `bench-eval recognise-train`,
//! which trains the action recogniser the page shows.
//!
//! A recogniser is a [`Hierarchy`] over the 39 hip-relative joint values of the 13 common joints
//! (`features::encode::hip_relative`, unscaled, in the recording's unit), one class per movement of the
//! data it was trained on (UI-PRMD's ten exercises, or the synthetic squat and shoulder abduction).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context as _, Result};
use clap::Args;
use features::encode::{hip_relative, PoseScaling};
use hierarchy::{ArchitectureConfig, Hierarchy, TrainingSequence};
use serde::Serialize;

use super::engine::Models;
use super::replay::Recording;
use super::ServeCmd;
use crate::assess_cli::load_named as load_data;
use crate::assess_cli::{load_model, run_assess_train, AssessTrainCmd};

/// `bench-eval recognise-train`.
#[derive(Debug, Clone, Args)]
pub struct RecogniseTrainCmd {
    /// `ui-prmd` (needs SOM_DATASETS or --datasets; its ten exercises) or `synthetic` (squat, shoulder
    /// abduction).
    #[arg(long, default_value = "ui-prmd")]
    pub dataset: String,
    /// Leave this person out of training (e.g. the person a demo replays).
    #[arg(long)]
    pub exclude_subject: Option<u32>,
    /// Where to save the model.
    #[arg(long)]
    pub out: PathBuf,
    /// The dataset root (default: $SOM_DATASETS).
    #[arg(long)]
    pub datasets: Option<PathBuf>,
    /// Seed of the networks' initialisation.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
}

/// What `recognise-train` did.
#[derive(Debug, Clone, Serialize)]
pub struct RecogniseSummary {
    /// The model file.
    pub model: String,
    /// The data.
    pub data: String,
    /// The classes, in label order.
    pub classes: Vec<String>,
    /// Repetitions and frames trained on.
    pub repetitions: usize,
    /// Frames trained on.
    pub frames: usize,
    /// Nodes per layer.
    pub nodes: Vec<(String, usize)>,
    /// Seconds of training.
    pub seconds: f64,
}

/// The recogniser's architecture: the chapter's Architecture B (GWR pose and motion layers, a Gamma-GWR
/// integration layer carrying the labels), one decision every 5 frames, smoothed over the last 3.
pub fn recogniser_config(seed: u64) -> ArchitectureConfig {
    let mut config = ArchitectureConfig::architecture_b();
    config.seed = seed;
    config.decision_interval = 5;
    config
}

/// Trains a recogniser and saves it.
pub fn run_recognise_train(cmd: &RecogniseTrainCmd) -> Result<RecogniseSummary> {
    let data = load_data(&cmd.dataset, cmd.datasets.as_deref(), cmd.seed)?;
    let mut poses = Vec::new();
    let mut labels = Vec::new();
    for r in &data.repetitions {
        if Some(r.subject) == cmd.exclude_subject {
            continue;
        }
        poses.push(hip_relative(&r.skeleton, PoseScaling::None)?);
        labels.push(r.movement - 1);
    }
    if poses.is_empty() {
        bail!("no repetitions to train on in {}", data.source);
    }
    let seqs: Vec<_> = poses
        .iter()
        .zip(&labels)
        .map(|(p, &l)| TrainingSequence::labelled(p.view(), l))
        .collect();
    let start = Instant::now();
    let mut last = Instant::now();
    let (model, report) = Hierarchy::train(
        &recogniser_config(cmd.seed),
        &data.movements,
        &seqs,
        &mut |p| {
            if last.elapsed().as_secs_f64() > 5.0 {
                last = Instant::now();
                eprintln!(
                    "recognise-train: layer {} ({}/{}), epoch {}, {}/{} rows, {} nodes",
                    p.layer,
                    p.layer_index + 1,
                    p.layers,
                    p.epoch,
                    p.rows,
                    p.rows_per_epoch,
                    p.nodes
                );
            }
        },
    )?;
    let seconds = start.elapsed().as_secs_f64();
    model
        .save(&cmd.out)
        .with_context(|| format!("saving {}", cmd.out.display()))?;
    Ok(RecogniseSummary {
        model: cmd.out.display().to_string(),
        data: data.source.clone(),
        classes: data.movements.clone(),
        repetitions: seqs.len(),
        frames: report.frames,
        nodes: report
            .layers
            .iter()
            .map(|l| (l.name.clone(), l.nodes))
            .collect(),
        seconds,
    })
}

/// Reads a recogniser and checks that it reads 39 hip-relative joint values (or 45, with the feet).
pub fn load_recogniser(path: &Path) -> Result<Hierarchy> {
    let model = Hierarchy::load(path).with_context(|| format!("loading {}", path.display()))?;
    if model.pose_dim() != features::encode::POSE_DIM
        && model.pose_dim() != features::encode::FEET_POSE_DIM
    {
        bail!(
            "{}: the recogniser reads {} values a frame; serve gives it the 39 hip-relative joint values \
             of `recognise-train` (or 45 with the feet, the models `fit` chooses with `feet`)",
            path.display(),
            model.pose_dim()
        );
    }
    Ok(model)
}

/// The demo's files under `demo_dir`: the dataset it uses (UI-PRMD when SOM_DATASETS has it, otherwise
/// synthetic), the assessor, the recording it replays, the recogniser.
pub fn demo_files(demo_dir: &Path) -> (&'static str, PathBuf, PathBuf, PathBuf) {
    let root = datasets::dataset_root();
    let real = root
        .as_ref()
        .is_some_and(|r| datasets::DatasetId::UiPrmd.dir(r).is_dir());
    let dataset = if real { "ui-prmd" } else { "synthetic" };
    let dir = demo_dir.join(dataset);
    (
        dataset,
        dir.join("deep-squat-person1.model"),
        dir.join("deep-squat-person1.csv"),
        dir.join("recogniser-without-person1.model"),
    )
}

/// The models (and the demo's recording) of a `serve` command.
pub fn prepare(cmd: &ServeCmd) -> Result<(Models, Option<Recording>)> {
    let mut recording = None;
    let mut description = Vec::new();
    let (assessor_path, recogniser_path) = if cmd.demo {
        let (dataset, assessor, replay, recogniser) = demo_files(&cmd.demo_dir);
        let real = dataset == "ui-prmd";
        let dir = cmd.demo_dir.join(dataset);
        if cmd.assessor.is_none() && !(assessor.is_file() && replay.is_file()) {
            eprintln!(
                "serve --demo: training an assessor on person 1's correct deep squats ({dataset}; \
                 once, kept in {})",
                dir.display()
            );
            let summary = run_assess_train(&AssessTrainCmd {
                dataset: dataset.into(),
                movement: 1,
                subject: Some(1),
                exclude_subject: None,
                holdout: 1,
                out: assessor.clone(),
                export_csv: Some(replay.clone()),
                datasets: None,
                seed: cmd.seed,
                enrol: Vec::new(),
                enrol_name: None,
                calibrate: crate::assess_cli::CalibrateWith::WithIncorrect,
            })?;
            eprintln!(
                "serve --demo: {} repetitions, {:.1} s",
                summary.repetitions, summary.seconds
            );
        }
        if cmd.recogniser.is_none() && !recogniser.is_file() {
            eprintln!(
                "serve --demo: training a recogniser of the {dataset} exercises on everyone but person 1"
            );
            let summary = run_recognise_train(&RecogniseTrainCmd {
                dataset: dataset.into(),
                exclude_subject: Some(1),
                out: recogniser.clone(),
                datasets: None,
                seed: cmd.seed,
            })?;
            eprintln!(
                "serve --demo: {} frames, {:.1} s",
                summary.frames, summary.seconds
            );
        }
        if cmd.replay.is_none() && replay.is_file() {
            let bytes =
                std::fs::read(&replay).with_context(|| format!("reading {}", replay.display()))?;
            recording = Some(Recording::parse(&bytes, &replay.display().to_string())?);
        }
        description.push(format!(
            "demo: {} deep squat, person 1",
            if real { "UI-PRMD" } else { "synthetic" }
        ));
        (
            cmd.assessor.clone().unwrap_or(assessor),
            Some(cmd.recogniser.clone().unwrap_or(recogniser)),
        )
    } else {
        let Some(a) = cmd.assessor.clone() else {
            bail!("give --assessor MODEL (from assess-train), or --demo");
        };
        (a, cmd.recogniser.clone())
    };
    let assessor = load_model(&assessor_path)?;
    description.push(format!("assessor {}", assessor_path.display()));
    let recogniser = match &recogniser_path {
        Some(p) => {
            description.push(format!("recogniser {}", p.display()));
            Some(load_recogniser(p)?)
        }
        None => None,
    };
    if cmd.from_first_pose && recogniser.is_none() {
        bail!(
            "--from-first-pose reads the recogniser's input: give --recogniser MODEL (or --demo)"
        );
    }
    Ok((
        Models {
            assessor,
            recogniser,
            predict: cmd.predict,
            recognise_from_first_pose: cmd.from_first_pose,
            description: description.join("; "),
        },
        recording,
    ))
}
