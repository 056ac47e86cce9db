//! What the exploration examples share (each example includes it with `mod shared;`).
#![allow(dead_code)]

use bench_eval::protocols::recognition::{cad60, prepare, Encoding};
use bench_eval::protocols::Context;
use datasets::Sequence;
use hierarchy::select::{
    candidate_sets, candidates, train_candidate, Candidate, LabelledSequence, DEFAULT_GRID,
};
use hierarchy::Hierarchy;
use ndarray::Array2;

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

/// The validation folds of the exploration examples: CAD-60 leaves one of persons 1-3 out at a time;
/// UI-PRMD leaves out the subjects of each of `ui_prmd` (training subjects 1-7 only).
pub fn folds_of(which: &str, ui_prmd: &[&[u32]]) -> Vec<Vec<u32>> {
    if which == "cad60" {
        vec![vec![1], vec![2], vec![3]]
    } else {
        ui_prmd.iter().map(|f| f.to_vec()).collect()
    }
}

/// The first of `names` the layout has.
pub fn joint(layout: features::Layout, names: &[&str]) -> anyhow::Result<usize> {
    names
        .iter()
        .find_map(|n| layout.joint_index(n))
        .ok_or_else(|| anyhow::anyhow!("layout {} has none of {names:?}", layout.name()))
}

/// The class names and, per sequence of a subject `subject_ok` keeps, its 39-value encoding (the
/// protocols' own classes, labels and values) and beside it what `extra` makes of the raw sequence.
pub type Beside = (Vec<String>, Vec<(LabelledSequence, Array2<f64>)>);

/// See [`Beside`].
pub fn prepare_beside(
    sequences: &[Sequence],
    keep: &dyn Fn(&str) -> bool,
    subject_ok: &dyn Fn(u32) -> bool,
    extra: &dyn Fn(&Sequence) -> anyhow::Result<Array2<f64>>,
) -> anyhow::Result<Beside> {
    let (classes, base) = prepare(sequences, Encoding::Joints, keep)?;
    let mut out = Vec::new();
    for b in base.into_iter().filter(|b| subject_ok(b.subject)) {
        let s = sequences
            .iter()
            .find(|s| s.id == b.id)
            .expect("prepare keeps the ids");
        let e = extra(s)?;
        out.push((b, e));
    }
    Ok((classes, out))
}

/// What the chosen candidates read, as one frame for a frame classifier: the torso-scaled 39 values,
/// the hands minus the head (6) and 13 joint speeds over 5 frames.
pub fn candidate_frame(p: &Array2<f64>) -> Array2<f64> {
    let t = hierarchy::scaling::torso_scaled(p.view());
    let n = t.nrows();
    let mut out = Array2::zeros((n, 39 + 6 + 13));
    for i in 0..n {
        for j in 0..39 {
            out[[i, j]] = t[[i, j]];
        }
        for (k, hand) in [5usize, 8].into_iter().enumerate() {
            for c in 0..3 {
                out[[i, 39 + 3 * k + c]] = t[[i, 3 * hand + c]] - t[[i, c]];
            }
        }
        let f = i.saturating_sub(5);
        for j in 0..13 {
            let d: f64 = (0..3)
                .map(|c| (t[[i, 3 * j + c]] - t[[f, 3 * j + c]]).powi(2))
                .sum();
            out[[i, 45 + j]] = d.sqrt();
        }
    }
    out
}

/// What [`on_both_beside`] runs on each data set: (its name, the classes, the sequences with what was
/// made beside them, the folds).
pub type BesideRun =
    dyn Fn(&str, &[String], &[(LabelledSequence, Array2<f64>)], &[Vec<u32>]) -> anyhow::Result<()>;

/// The frame 5-NN ([`frame_knn_over_folds`]) on what `encode` makes of each sequence and what was made
/// beside it: F per frame and sequence accuracy, percent.
pub fn knn_beside(
    classes: &[String],
    seqs: &[(LabelledSequence, Array2<f64>)],
    folds: &[Vec<u32>],
    encode: &dyn Fn(&LabelledSequence, &Array2<f64>) -> Array2<f64>,
) -> anyhow::Result<(f64, f64)> {
    let prepared: Vec<LabelledSequence> = seqs
        .iter()
        .map(|(s, beside)| LabelledSequence {
            poses: encode(s, beside),
            ..s.clone()
        })
        .collect();
    frame_knn_over_folds(classes, &prepared, folds)
}

/// CAD-60 persons 1-3 (one a fold; person 4 never used) and UI-PRMD subjects 1-7 (1, 4 and 7 validate;
/// 8-10 never used), each sequence with what `extra` makes of it beside it ([`prepare_beside`]), and
/// `run` on each: (its name, the classes, the sequences, the folds).
pub fn on_both_beside(
    extra: &dyn Fn(&Sequence) -> anyhow::Result<Array2<f64>>,
    run: &BesideRun,
) -> anyhow::Result<()> {
    let root = datasets::dataset_root().ok_or_else(|| anyhow::anyhow!("SOM_DATASETS"))?;
    let cad = datasets::cad60::load(&root.join("cad60"))?;
    let (c, s) = prepare_beside(
        &cad.sequences,
        &|l| l != "still" && !l.eq_ignore_ascii_case("unlabeled"),
        &|p| p != 4,
        extra,
    )?;
    run("CAD-60 persons 1-3", &c, &s, &folds_of("cad60", &[]))?;
    let ui = datasets::ui_prmd::load(&root.join("ui-prmd"))?;
    let (c, s) = prepare_beside(&ui.sequences, &|_| true, &|p| p < 8, extra)?;
    run(
        "UI-PRMD subjects 1-7",
        &c,
        &s,
        &folds_of("ui-prmd", &[&[1, 4, 7]]),
    )
}

/// The head of the frame 5-NN tables the `*_beside` examples print (`name`: the data and its split).
pub fn print_encoding_table_head(name: &str) {
    println!("| {name}: frame encoding | F per frame | sequence accuracy (majority) |");
    println!("| --- | --- | --- |");
}
