//! The protocols' side of the model selection, which is the hierarchy's ([`hierarchy::select`]): the
//! default grid with its `SOM_RECOG_GRID` override, progress through [`Context`], the quick configuration.

use super::*;

/// The mirror image of a hip-relative joint sequence is the features crate's ([`features::encode::mirrored`]).
pub use features::encode::mirrored;
/// The variant language of the candidate grid is the hierarchy's ([`hierarchy::config::variant`]).
pub use hierarchy::config::variant::{
    activity_threshold_mut, scale_thresholds, variant, with_subsample,
};
/// Evaluation, candidates, readouts and the leave-one-training-person-out choice are the hierarchy's.
pub use hierarchy::select::{
    candidate_sets, candidates, evaluate, evaluate_candidate, evaluate_candidate_readouts,
    evaluate_readouts, readout_grid, select, select_folds, select_many, select_scheduled,
    sliding_majority, subjects, validation_folds, Candidate, Evaluation, LabelledSequence,
    Schedule, Selection, SelectionProgress, Validation, DEFAULT_GRID, FRAME_WINDOWS,
    READOUT_NEIGHBOURS, WINDOW_FRAMES,
};

impl SelectionProgress for Context {
    fn stage(&self, what: &str, total: usize) {
        Context::stage(self, what, total);
    }
    fn say(&self, line: String) {
        Context::say(self, line);
    }
    fn advance(&self) {
        Context::advance(self);
    }
}

/// The tuning grid for architecture A (or B): [`candidates`] of [`DEFAULT_GRID`] (quick: the preset
/// alone); `SOM_RECOG_GRID` (`;`-separated specs) replaces it for exploration.
pub fn grid(base: &ArchitectureConfig, quick: bool, seed: u64) -> Result<Vec<Candidate>> {
    let specs: Vec<String> = match std::env::var("SOM_RECOG_GRID") {
        Ok(v) if !v.trim().is_empty() => v.split(';').map(|s| s.trim().to_string()).collect(),
        _ if quick => vec!["preset".into()],
        _ => DEFAULT_GRID.iter().map(|s| s.to_string()).collect(),
    };
    Ok(candidates(base, &specs, quick, seed)?)
}

pub(super) fn quick_config(mut c: ArchitectureConfig) -> ArchitectureConfig {
    for l in &mut c.layers {
        l.epochs = 1;
    }
    c
}
