//! `ui-prmd-assessment`: the chapter's motion-assessment evaluation (Section 4, Tables 1 and 2) on UI-PRMD.
//!
//! - **Single-subject**: per person and movement, the 10 correct repetitions are split into 3 folds
//!   (repetition index mod 3); a model is trained on two folds and tests the third fold's correct
//!   repetitions and the same fold of that person's 10 incorrect ones, so every repetition is tested once.
//! - **Multi-subject**: per person and movement, a model is trained on the correct repetitions of the other
//!   nine people and tests the person's 10 correct and 10 incorrect repetitions.
//!
//! Positive = incorrect repetition. A repetition is flagged when its peak windowed feedback (f above the
//! threshold for `window` consecutive frames, [`assess::detect`]) exceeds the threshold. Thresholds: the
//! chapter's fixed f_T = 0.7, and the calibrated one chosen on held-out *training* repetitions only (inner
//! folds; by person in the multi-subject case). Also the area under the ROC curve over the threshold.
//! Without the real dataset it runs on synthetic squats and shoulder abductions and says so.

use std::path::Path;

use anyhow::{Context as _, Result};
use assess::render::{contact_sheet, render_repetition, RenderOptions};
use assess::{
    auc, roc_curve, AssessParams, AssessmentModel, Confusion, RepetitionScore, SharedFits,
};
use features::draw::{encode_gif, encode_png};
use features::synth::{generate_sequence, Action, Mistake, SynthConfig};
use features::{Layout, SkeletonSequence};
use plotters::prelude::*;
use serde::Serialize;
use serde_json::json;

use super::{markdown_table, Context, Outcome, SummaryRow};
use crate::plot::{ensure_font, FONT_FAMILY};
use datasets;

mod evaluate;
mod localisation;
mod pictures;
mod report;
mod tables;

pub use evaluate::*;
use localisation::*;
pub use pictures::pictures;
pub use report::*;
use tables::*;

/// One line on the protocol.
pub const TITLE: &str =
    "Motion assessment (the chapter's Tables 1-2): single- and multi-subject TPR, TNR, PPV and ROC AUC";

/// The protocol id.
pub const ID: &str = "ui-prmd-assessment";

/// One repetition of the evaluation.
#[derive(Debug, Clone)]
pub struct Repetition {
    /// Movement (UI-PRMD m01..m10 as 1..10; synthetic exercises 1, 2).
    pub movement: u32,
    /// Person.
    pub subject: u32,
    /// Repetition number.
    pub repetition: u32,
    /// Correct execution.
    pub correct: bool,
    /// The joints.
    pub skeleton: SkeletonSequence,
}

/// The data of a run.
#[derive(Debug, Clone)]
pub struct AssessmentData {
    /// Every repetition.
    pub repetitions: Vec<Repetition>,
    /// Movement names, index = movement - 1.
    pub movements: Vec<String>,
    /// Unit of the positions.
    pub unit: String,
    /// What the data is.
    pub source: String,
    /// Real data.
    pub real: bool,
}

/// Loads UI-PRMD from the context's dataset root, or generates the synthetic substitute.
pub fn load_data(ctx: &Context) -> Result<AssessmentData> {
    match ctx.dataset_dir(datasets::DatasetId::UiPrmd) {
        Some(dir) => load_ui_prmd(&dir),
        None => synthetic_data(ctx.seed, if ctx.quick { 3 } else { 5 }),
    }
}

/// Loads every UI-PRMD repetition below `dir`.
pub fn load_ui_prmd(dir: &Path) -> Result<AssessmentData> {
    let ds = datasets::ui_prmd::load(dir).with_context(|| format!("loading {}", dir.display()))?;
    let mut repetitions = Vec::with_capacity(ds.sequences.len());
    for s in ds.sequences {
        let movement = s
            .movement
            .with_context(|| format!("sequence {} has no movement number", s.id))?;
        let skeleton = SkeletonSequence::new(s.layout, s.positions, None)
            .with_context(|| format!("sequence {}", s.id))?;
        repetitions.push(Repetition {
            movement,
            subject: s.subject,
            repetition: s.repetition.unwrap_or(0),
            correct: s.correct.unwrap_or(true),
            skeleton,
        });
    }
    Ok(AssessmentData {
        repetitions,
        movements: datasets::ui_prmd::MOVEMENTS
            .iter()
            .map(|m| m.to_string())
            .collect(),
        unit: "cm".into(),
        source: "UI-PRMD Kinect (real)".into(),
        real: true,
    })
}

/// The data `assess-train` and `recognise-train` name: `ui-prmd` (below `datasets`, else `SOM_DATASETS`)
/// or `synthetic` (seeded, five people).
pub fn load_named(dataset: &str, datasets: Option<&Path>, seed: u64) -> Result<AssessmentData> {
    match dataset {
        "ui-prmd" => {
            let root = datasets
                .map(Path::to_path_buf)
                .or_else(datasets::dataset_root)
                .ok_or_else(|| anyhow::anyhow!("UI-PRMD: set SOM_DATASETS or pass --datasets"))?;
            load_ui_prmd(&datasets::DatasetId::UiPrmd.dir(&root))
        }
        "synthetic" => synthetic_data(seed, 5),
        other => anyhow::bail!("--dataset: expected ui-prmd or synthetic, got '{other}'"),
    }
}

/// Synthetic substitute: squats and shoulder abductions, `subjects` people, 10 correct and 10 incorrect
/// repetitions each (the mistakes in turn), UI-PRMD layout, 1 cm sensor noise.
pub fn synthetic_data(seed: u64, subjects: usize) -> Result<AssessmentData> {
    let config = SynthConfig {
        layout: Layout::UiPrmd,
        seed,
        noise_std: 0.01,
        ..SynthConfig::default()
    };
    let mut repetitions = Vec::new();
    for (m, action) in SYNTHETIC_ACTIONS.into_iter().enumerate() {
        for subject in 0..subjects {
            for r in 0..10 {
                let ok = generate_sequence(&config, subject, action, None, r)?;
                let Some(mistake) = synthetic_mistake(m as u32 + 1, r as u32 + 1) else {
                    anyhow::bail!("{} has no mistakes to simulate", action.name());
                };
                let bad = generate_sequence(&config, subject, action, Some(mistake), r)?;
                for (seq, correct) in [(ok, true), (bad, false)] {
                    repetitions.push(Repetition {
                        movement: m as u32 + 1,
                        subject: subject as u32 + 1,
                        repetition: r as u32 + 1,
                        correct,
                        skeleton: seq.skeleton,
                    });
                }
            }
        }
    }
    Ok(AssessmentData {
        repetitions,
        movements: vec![
            "squat (synthetic)".into(),
            "shoulder abduction (synthetic)".into(),
        ],
        unit: "m".into(),
        source: "synthetic squats and shoulder abductions (features::synth), not real data".into(),
        real: false,
    })
}

/// The exercises of the synthetic substitute, movement 1 and 2.
pub const SYNTHETIC_ACTIONS: [Action; 2] = [Action::Squat, Action::ShoulderAbduction];

/// The mistake of the synthetic substitute's incorrect repetition `repetition` (from 1) of `movement`
/// (from 1): the exercise's mistakes in turn. None for another movement.
pub fn synthetic_mistake(movement: u32, repetition: u32) -> Option<Mistake> {
    let action = SYNTHETIC_ACTIONS.get((movement as usize).checked_sub(1)?)?;
    let mistakes: &[Mistake] = action.mistakes();
    let r = (repetition as usize).checked_sub(1)?;
    mistakes.get(r % mistakes.len().max(1)).copied()
}

/// One tested repetition.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Tested {
    /// Movement.
    pub movement: u32,
    /// Person.
    pub subject: u32,
    /// Repetition.
    pub repetition: u32,
    /// Correct execution.
    pub correct: bool,
    /// Enrolled repetitions of the tested person (0 outside the enrolment setting).
    pub enrolled: usize,
    /// The repetition score in force for f_Omega (the trajectory score with the protocol's parameters).
    pub score: f64,
    /// The same for f_b.
    pub score_baseline: f64,
    /// The model's calibrated f_Omega threshold on that score.
    pub threshold: f64,
    /// The model's calibrated f_b threshold on that score.
    pub threshold_baseline: f64,
    /// Peak windowed f_Omega (the chapter's rule) and its calibrated threshold.
    pub peak: (f64, f64),
    /// Peak windowed f_b and its calibrated threshold.
    pub peak_baseline: (f64, f64),
    /// Thresholds at other percentiles of the same held-out training scores ([`SWEEP`]), f_Omega.
    pub sweep: Vec<f64>,
    /// The same for f_b.
    pub sweep_baseline: Vec<f64>,
    /// The joint group the localisation of f_Omega ranks first for the repetition ([`assess::localise`]: the
    /// largest share of f^2 over its detected mistake, or the peak window), from the model before any
    /// enrolment (enrolment changes no per-frame feedback); None without feedback.
    #[serde(default)]
    pub located: Option<String>,
    /// The joint of that group with the largest share.
    #[serde(default)]
    pub located_joint: Option<String>,
    /// The joint group ranked first when each joint's f_j is divided by its calibrated threshold
    /// ([`assess::localise_scaled`]).
    pub located_scaled: Option<String>,
}

/// (percentile, margin) of the held-out correct training scores reported beside the default (100, 1).
pub const SWEEP: [(f64, f64); 6] = [
    (50.0, 1.0),
    (75.0, 1.0),
    (90.0, 1.0),
    (100.0, 1.0),
    (100.0, 1.1),
    (100.0, 1.2),
];

/// Runs the protocol.
pub fn run(ctx: &Context) -> Result<Outcome> {
    let data = load_data(ctx)?;
    let params = AssessParams::protocol(ctx.seed, ctx.quick);
    let mut movements: Vec<u32> = data.repetitions.iter().map(|r| r.movement).collect();
    movements.sort_unstable();
    movements.dedup();
    let (movements, people): (Vec<u32>, Option<Vec<u32>>) = if ctx.quick && data.real {
        (vec![1], Some(vec![1, 2, 3]))
    } else {
        (movements, None)
    };
    let start = std::time::Instant::now();
    let single = single_subject(&data, &movements, people.as_deref(), &params, ctx)?;
    let single_seconds = start.elapsed().as_secs_f64();
    let start = std::time::Instant::now();
    let with_enrolment = multi_subject(&data, &movements, people.as_deref(), &params, ctx)?;
    let multi_seconds = start.elapsed().as_secs_f64();
    let picture_files = pictures(ctx, &data, &params)?;
    report(
        ctx,
        &data,
        &params,
        &movements,
        &single,
        &with_enrolment,
        (single_seconds, multi_seconds),
        picture_files,
    )
}
