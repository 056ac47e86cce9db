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
    evaluate_readouts, readout_grid, select, select_folds, select_many, sliding_majority, subjects,
    validation_folds, Candidate, Evaluation, LabelledSequence, Schedule, Selection,
    SelectionProgress, Validation, DEFAULT_GRID, FRAME_WINDOWS, READOUT_NEIGHBOURS, WINDOW_FRAMES,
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

/// The CAD-60 protocols' choice among `grid` by leave-one-training-person-out with successive halving
/// ([`Schedule::Halving`]: every candidate on the first fold, the better half on the others), as the
/// cross-subject protocols choose; `cad60-locations` makes the same choice as `cad60-new-person` (and
/// reuses its trainings from the memo).
pub fn select_halving(
    ctx: &Context,
    grid: &[Candidate],
    classes: &[String],
    train: &[&LabelledSequence],
) -> Result<Selection> {
    let mut s = select_many(
        ctx,
        &[("", grid)],
        classes,
        train,
        usize::MAX,
        Schedule::Halving,
    )?;
    Ok(s.pop().expect("one selection a grid"))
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
