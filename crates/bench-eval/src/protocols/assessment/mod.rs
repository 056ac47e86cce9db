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
use features::synth::Mistake;
use features::SkeletonSequence;
use plotters::prelude::*;
use serde::Serialize;
use serde_json::json;

use super::prose::Prose;
use super::{markdown_table, Context, Outcome};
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

/// The repetitions, their loader and the synthetic substitute are the datasets crate's
/// ([`datasets::exercises`]).
pub use datasets::exercises::{
    fold_split, synthetic_mistake, ExerciseData, Repetition, SYNTHETIC_ACTIONS,
};

/// Loads UI-PRMD from the context's dataset root, or generates the synthetic substitute.
pub fn load_data(ctx: &Context) -> Result<ExerciseData> {
    match ctx.dataset_dir(datasets::DatasetId::UiPrmd) {
        Some(dir) => load_ui_prmd(&dir),
        None => synthetic_data(ctx.seed, if ctx.quick { 3 } else { 5 }),
    }
}

/// Loads every UI-PRMD repetition below `dir` ([`datasets::exercises::load_ui_prmd`]).
pub fn load_ui_prmd(dir: &Path) -> Result<ExerciseData> {
    datasets::exercises::load_ui_prmd(dir).with_context(|| format!("loading {}", dir.display()))
}

/// The synthetic substitute ([`datasets::exercises::synthetic`]).
pub fn synthetic_data(seed: u64, subjects: usize) -> Result<ExerciseData> {
    Ok(datasets::exercises::synthetic(seed, subjects)?)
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
