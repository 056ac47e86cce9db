//! What the exploration examples share (each example includes it with `mod shared;`).
#![allow(dead_code)]

use bench_eval::protocols::recognition::{cad60, prepare, Encoding};
use bench_eval::protocols::Context;
use hierarchy::select::{
    candidate_sets, candidates, train_candidate, Candidate, LabelledSequence, DEFAULT_GRID,
};
use hierarchy::Hierarchy;

/// The class names and the training subjects' sequences of `which`: `cad60` (persons 1-3; person 4
/// is the chapter split's test person) or UI-PRMD (subjects 1-7; 8-10 test), joints as the protocols
/// encode them.
pub fn training_sequences(
    ctx: &Context,
    which: &str,
) -> anyhow::Result<(Vec<String>, Vec<LabelledSequence>)> {
    if which == "cad60" {
        let d = cad60(ctx, Encoding::Joints)?;
        let s = d.sequences.into_iter().filter(|s| s.subject != 4).collect();
        return Ok((d.classes, s));
    }
    let dir = ctx
        .dataset_dir(datasets::DatasetId::UiPrmd)
        .ok_or_else(|| anyhow::anyhow!("no ui-prmd/ under SOM_DATASETS"))?;
    let ds = datasets::ui_prmd::load(&dir)?;
    let (c, s) = prepare(&ds.sequences, Encoding::Joints, &|_| true)?;
    Ok((c, s.into_iter().filter(|s| s.subject < 8).collect()))
}

/// A node's label histogram normalised to sum 1 (all zeros for a node without labels).
pub fn normalised_histogram(labels: &hierarchy::LabelTable, node: usize) -> Vec<f64> {
    let h = labels.histogram(node);
    let t: f64 = h.iter().sum();
    h.iter()
        .map(|v| if t > 0.0 { v / t } else { 0.0 })
        .collect()
}

/// The candidate `SPEC` names (the variant language; the default grid's first), architecture A,
/// seed 7.
pub fn spec_candidate() -> anyhow::Result<Candidate> {
    let spec = std::env::var("SPEC").unwrap_or_else(|_| DEFAULT_GRID[0].to_string());
    Ok(candidates(
        &hierarchy::ArchitectureConfig::architecture_a(),
        &[spec],
        false,
        7,
    )?
    .remove(0))
}

/// One candidate trained on a validation split of the training subjects only.
pub struct Trained {
    /// Class names.
    pub classes: Vec<String>,
    /// The training sequences as the candidate trains on them (mirrored copies added when it says so).
    pub train: Vec<LabelledSequence>,
    /// The validation sequences.
    pub test: Vec<LabelledSequence>,
    /// The trained hierarchy.
    pub model: Hierarchy,
}

/// `DATA=ui-prmd` (the default; subjects 2, 3, 5, 6 train, 1, 4, 7 validate) or `DATA=cad60` (persons
/// 1-3, `VAL` of them validates, 3 by default; person 4 never used); the candidate `SPEC` (the variant
/// language; the default grid's first), architecture A, seed 7.
pub fn trained_on_validation_split() -> anyhow::Result<Trained> {
    let ctx = Context::exploration();
    let which = std::env::var("DATA").unwrap_or_else(|_| "ui-prmd".into());
    let (classes, seqs) = training_sequences(&ctx, &which)?;
    let val = if which == "cad60" {
        match std::env::var("VAL") {
            Ok(v) => vec![v.parse()?],
            Err(_) => vec![3],
        }
    } else {
        vec![1, 4, 7]
    };
    let train: Vec<&LabelledSequence> = seqs.iter().filter(|s| !val.contains(&s.subject)).collect();
    let test: Vec<&LabelledSequence> = seqs.iter().filter(|s| val.contains(&s.subject)).collect();
    let cand = spec_candidate()?;
    let (model, _, _) = train_candidate(&cand, &classes, &train)?;
    let (train, test) = candidate_sets(&cand, &train, &test);
    Ok(Trained {
        classes,
        train,
        test,
        model,
    })
}

/// The baselines' frame 5-NN (standardised, every training frame) over folds of `prepared` (each fold
/// the subjects it tests; the others train): F per frame and sequence accuracy (majority), percent,
/// over the merged folds.
pub fn frame_knn_over_folds(
    classes: &[String],
    prepared: &[LabelledSequence],
    folds: &[Vec<u32>],
) -> anyhow::Result<(f64, f64)> {
    use hierarchy::metrics::ConfusionMatrix;
    let mut frame = ConfusionMatrix::new(classes);
    let mut seq = ConfusionMatrix::new(classes);
    for f in folds {
        let tr: Vec<&LabelledSequence> = prepared
            .iter()
            .filter(|s| !f.contains(&s.subject))
            .collect();
        let te: Vec<&LabelledSequence> =
            prepared.iter().filter(|s| f.contains(&s.subject)).collect();
        let (fc, sc) = bench_eval::protocols::recognition_probes::frame_knn(classes, &tr, &te, 1)?;
        frame.merge(&fc);
        seq.merge(&sc);
    }
    Ok((
        100.0 * frame.metrics().f_score,
        100.0 * seq.metrics().accuracy,
    ))
}
