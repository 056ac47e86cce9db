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

/// The tuning grid for architecture A (or B) on `data`: [`candidates`] of [`DEFAULT_GRID`] (quick: the
/// preset alone); `SOM_RECOG_GRID` (`;`-separated specs) replaces it for exploration. Candidates that
/// read the feet ([`Candidate::feet`]) are left out of the default grid when a sequence of `data` has
/// no feet (a layout without them, or the body model); asked for by name, they are an error there.
pub fn grid(
    base: &ArchitectureConfig,
    quick: bool,
    seed: u64,
    data: &[LabelledSequence],
) -> Result<Vec<Candidate>> {
    let feet = hierarchy::select::all_have_feet(&data.iter().collect::<Vec<_>>());
    let (specs, named): (Vec<String>, bool) = match std::env::var("SOM_RECOG_GRID") {
        Ok(v) if !v.trim().is_empty() => {
            (v.split(';').map(|s| s.trim().to_string()).collect(), true)
        }
        _ if quick => (vec!["preset".into()], false),
        _ => (DEFAULT_GRID.iter().map(|s| s.to_string()).collect(), false),
    };
    let all = candidates(base, &specs, quick, seed)?;
    if named {
        check_feet(&all, feet)?;
        return Ok(all);
    }
    Ok(all.into_iter().filter(|c| feet || !c.feet).collect())
}

/// The chosen candidate's architecture file as the results print it: its TOML, after a comment line
/// when the candidate reads the feet (which the architecture file does not hold: the model's width
/// says it, and an overlay for `fit --candidate` says `feet = true`).
pub fn chosen_file(candidate: &Candidate) -> String {
    let toml = candidate.config.to_toml_string();
    if candidate.feet {
        format!(
            "# The candidate reads both feet beside the 13 joints: 45 values a frame \
             (`feet = true` in an overlay for `bench-eval fit --candidate`).\n{toml}"
        )
    } else {
        toml
    }
}

/// An error naming the first candidate of `grid` that reads the feet when the data has none.
pub fn check_feet(grid: &[Candidate], data_has_feet: bool) -> Result<()> {
    if let Some(c) = grid.iter().find(|c| c.feet && !data_has_feet) {
        anyhow::bail!(
            "candidate {:?} reads the feet (`feet`), and some sequences of the data have none (a layout \
             without ankles or feet, such as common13, or the body model)",
            c.name
        );
    }
    Ok(())
}

pub(super) fn quick_config(mut c: ArchitectureConfig) -> ArchitectureConfig {
    for l in &mut c.layers {
        l.epochs = 1;
    }
    c
}
