//! Plain baselines beside the hierarchy, and per-layer probes that find where the hierarchy loses
//! information (issue 10, sections 2 and 3).
//!
//! - **Frame k-NN** ([`frame_knn`]): every frame a sample, standardised on the training frames (mean and
//!   standard deviation per value), k = 5 nearest training frames by Euclidean distance (the exact scan
//!   of the top layer's readout, `hierarchy::nearest_blocked`; ties to the earlier training frame),
//!   majority of the k labels (ties to the class of the nearest neighbour among the tied); a sequence's
//!   label is the majority of its frames' labels.
//! - **Sequence-level linear classifier** ([`sequence_linear`]): per recording, for each of the pose's
//!   values its mean, standard deviation, minimum, maximum and the means of three equal segments
//!   (7 x 39 = 273 features), standardised on the training recordings; multinomial logistic regression
//!   (linfa-logistic, L-BFGS, L2 penalty alpha chosen by leave-one-training-person-out among
//!   [`ALPHAS`]).
//! - **Probes** ([`probes`]): leave-one-training-person-out inside the training persons; in each fold the
//!   hierarchy is trained, and the same frame k-NN is run on each representation of the same frames (the
//!   input, each layer's BMU weights, each stream alone); beside it each layer's BMUs labelled by the
//!   majority of the training frames they won (what the top layer does, tried at every layer). The
//!   hierarchy's own decision is scored on the same frames, with the sequence vote by hard majority and by
//!   summed label histograms.
//!
//! All of it is deterministic: no randomness, fixed tie rules, results in input order whatever the thread
//! count.

use anyhow::Result;
use linfa::prelude::*;
use linfa_logistic::MultiLogisticRegression;
use ndarray::Array2;
use ndarray16 as nd16;

use super::prose::Prose;
use super::recognition::{subjects, LabelledSequence};
use super::try_parallel_map as parallel_map;
use crate::metrics::{ConfusionMatrix, Metrics};

mod probes;
pub use probes::*;

/// The L2 penalties the sequence-level logistic regression chooses from.
pub const ALPHAS: [f64; 4] = [0.01, 0.1, 1.0, 10.0];

/// k of the frame k-NN (baseline and probes).
pub const K: usize = 5;

/// Per-column mean and 1/std of training rows (constant columns: factor 1).
fn standardiser(rows: &Array2<f64>) -> (Vec<f64>, Vec<f64>) {
    let n = rows.nrows().max(1) as f64;
    let d = rows.ncols();
    let mut mean = vec![0.0; d];
    let mut sq = vec![0.0; d];
    for r in rows.rows() {
        for (j, &v) in r.iter().enumerate() {
            mean[j] += v;
            sq[j] += v * v;
        }
    }
    let mut inv = vec![1.0; d];
    for j in 0..d {
        mean[j] /= n;
        let var = (sq[j] / n - mean[j] * mean[j]).max(0.0);
        if var.sqrt() > 1e-12 {
            inv[j] = 1.0 / var.sqrt();
        }
    }
    (mean, inv)
}

fn to_nd16(rows: &Array2<f64>, mean: &[f64], inv: &[f64]) -> nd16::Array2<f64> {
    nd16::Array2::from_shape_vec((rows.nrows(), rows.ncols()), standardised(rows, mean, inv))
        .expect("shape")
}

/// The rows standardised (`(x - mean) * inv`), row-major.
fn standardised(rows: &Array2<f64>, mean: &[f64], inv: &[f64]) -> Vec<f64> {
    let mut v = Vec::with_capacity(rows.len());
    for r in rows.rows() {
        for (j, &x) in r.iter().enumerate() {
            v.push((x - mean[j]) * inv[j]);
        }
    }
    v
}

/// k-NN labels of `test` rows from `train` rows (standardised on `train`): the k nearest training rows
/// by Euclidean distance (`hierarchy::nearest_with_ties`, the exact scan the top layer's readout runs)
/// vote for their labels. Training rows exactly as far as the k-th nearest share its place: when `b`
/// rows are nearer and `t` rows tie at the k-th distance, each of the `t` has weight `(k - b) / t` (so
/// the vote never depends on the order of equally near rows, as with many frames sharing one BMU's
/// weights); the label is the heaviest class, ties to the class of the nearest among the tied.
/// Deterministic; the thread count changes only the wall time.
pub fn knn_classify(
    train: &Array2<f64>,
    labels: &[u32],
    test: &Array2<f64>,
    k: usize,
    classes: usize,
) -> Result<Vec<u32>> {
    let d = train.ncols();
    anyhow::ensure!(d > 0, "k-NN over rows of no values");
    anyhow::ensure!(
        test.ncols() == d,
        "k-NN: test rows have {} values, training rows {d}",
        test.ncols()
    );
    anyhow::ensure!(
        labels.len() == train.nrows(),
        "k-NN: {} labels for {} training rows",
        labels.len(),
        train.nrows()
    );
    if let Some(&l) = labels.iter().find(|&&l| l as usize >= classes) {
        anyhow::bail!("k-NN: label {l} of a training row, but only {classes} classes");
    }
    let (mean, inv) = standardiser(train);
    let tr = standardised(train, &mean, &inv);
    let te = standardised(test, &mean, &inv);
    let index = hierarchy::NodeBlocks::build(train.nrows(), d, |j| &tr[j * d..(j + 1) * d]);
    let chunk = 256;
    let starts: Vec<usize> = (0..test.nrows()).step_by(chunk).collect();
    let parts = parallel_map(&starts, &|&s| {
        let mut out = Vec::new();
        let mut nn = Vec::with_capacity(k);
        let mut votes = vec![0usize; classes];
        for i in s..(s + chunk).min(test.nrows()) {
            hierarchy::nearest_with_ties(&index, &te[i * d..(i + 1) * d], k, &mut nn);
            votes.iter_mut().for_each(|v| *v = 0);
            // Integer votes in units of 1 / t: a nearer row counts t, a tied row k - b.
            let kth = nn.get(k.max(1) - 1).map_or(f64::INFINITY, |e| e.1);
            let nearer = nn.iter().filter(|e| e.1 < kth).count();
            let tied = nn.len() - nearer;
            for &(j, dist) in &nn {
                votes[labels[j] as usize] += if dist < kth {
                    tied.max(1)
                } else {
                    k.max(1) - nearer
                };
            }
            let best = votes.iter().copied().max().unwrap_or(0);
            // Ties: the class of the nearest neighbour among the tied classes.
            let label = nn
                .iter()
                .map(|&(j, _)| labels[j])
                .find(|&l| votes[l as usize] == best)
                .unwrap_or(0);
            out.push(label);
        }
        Ok(out)
    })?;
    Ok(parts.into_iter().flatten().collect())
}

/// Frame k-NN over one split: per-frame and per-sequence (majority) confusions. Training frames are
/// every `train_step`-th frame of each training sequence; every test frame is classified.
pub fn frame_knn(
    classes: &[String],
    train: &[&LabelledSequence],
    test: &[&LabelledSequence],
    train_step: usize,
) -> Result<(ConfusionMatrix, ConfusionMatrix)> {
    let d = train.first().map_or(0, |s| s.poses.ncols());
    let mut x = Vec::new();
    let mut y = Vec::new();
    for s in train {
        for t in (0..s.poses.nrows()).step_by(train_step.max(1)) {
            x.extend(s.poses.row(t).iter().copied());
            y.push(s.label);
        }
    }
    let x = Array2::from_shape_vec((y.len(), d), x)?;
    let mut te = Vec::new();
    for s in test {
        te.extend(s.poses.iter().copied());
    }
    let n_te: usize = test.iter().map(|s| s.poses.nrows()).sum();
    let te = Array2::from_shape_vec((n_te, d), te)?;
    let pred = knn_classify(&x, &y, &te, K, classes.len())?;
    let mut frame = ConfusionMatrix::new(classes);
    let mut seq = ConfusionMatrix::new(classes);
    let mut off = 0;
    for s in test {
        let p = &pred[off..off + s.poses.nrows()];
        off += s.poses.nrows();
        for &l in p {
            frame.add(s.label, Some(l));
        }
        seq.add(
            s.label,
            hierarchy::majority(p.iter().map(|&l| Some(l)), classes.len()),
        );
    }
    Ok((frame, seq))
}

/// The 7 x D sequence features: per value mean, std, min, max and the means of three equal segments.
pub fn sequence_features(poses: &Array2<f64>) -> Vec<f64> {
    let (n, d) = poses.dim();
    let mut out = Vec::with_capacity(7 * d);
    for j in 0..d {
        let col = poses.column(j);
        let m = col.iter().sum::<f64>() / n.max(1) as f64;
        let var = col.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n.max(1) as f64;
        let lo = col.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = col.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        out.extend([m, var.sqrt(), lo, hi]);
        for seg in 0..3 {
            let (a, b) = (seg * n / 3, ((seg + 1) * n / 3).max(seg * n / 3 + 1).min(n));
            let part = col.slice(ndarray::s![a..b]);
            out.push(part.iter().sum::<f64>() / part.len().max(1) as f64);
        }
    }
    out
}

fn logistic_predict(
    classes: usize,
    train: &[&LabelledSequence],
    test: &[&LabelledSequence],
    alpha: f64,
) -> Result<Vec<u32>> {
    let feats = |s: &[&LabelledSequence]| -> Result<Array2<f64>> {
        let rows: Vec<Vec<f64>> = s.iter().map(|p| sequence_features(&p.poses)).collect();
        let d = rows.first().map_or(0, Vec::len);
        Ok(Array2::from_shape_vec(
            (rows.len(), d),
            rows.into_iter().flatten().collect(),
        )?)
    };
    let labels: Vec<u32> = train.iter().map(|s| s.label).collect();
    let _ = classes;
    logistic_rows(&feats(train)?, &labels, &feats(test)?, alpha)
}

/// linfa's multinomial logistic regression (L2 penalty `alpha`, 300 iterations) on rows standardised
/// by the training rows' mean and spread: the label of each test row. One training label only: that
/// label for every test row.
pub fn logistic_rows(
    train: &Array2<f64>,
    labels: &[u32],
    test: &Array2<f64>,
    alpha: f64,
) -> Result<Vec<u32>> {
    let (mean, inv) = standardiser(train);
    let xtr = to_nd16(train, &mean, &inv);
    let xte = to_nd16(test, &mean, &inv);
    let y = nd16::Array1::from_iter(labels.iter().map(|&l| l as usize));
    let distinct = {
        let mut l: Vec<usize> = y.iter().copied().collect();
        l.sort();
        l.dedup();
        l
    };
    if distinct.len() < 2 {
        return Ok(vec![
            distinct.first().copied().unwrap_or(0) as u32;
            test.nrows()
        ]);
    }
    let data = Dataset::new(xtr, y);
    let model = MultiLogisticRegression::default()
        .alpha(alpha)
        .max_iterations(300)
        .fit(&data)
        .map_err(|e| anyhow::anyhow!("logistic regression: {e}"))?;
    Ok(model.predict(&xte).iter().map(|&l| l as u32).collect())
}

/// The sequence-level linear baseline on one split: alpha chosen by leave-one-training-person-out
/// (mean sequence accuracy; ties to the first of [`ALPHAS`]), then trained on all training sequences.
/// Returns the test confusion, the chosen alpha and the validation accuracy per alpha.
pub fn sequence_linear(
    classes: &[String],
    train: &[&LabelledSequence],
    test: &[&LabelledSequence],
) -> Result<(ConfusionMatrix, f64, Vec<f64>)> {
    let persons = subjects(train);
    let mut scores = Vec::new();
    for &alpha in &ALPHAS {
        let mut acc = 0.0;
        let mut folds = 0.0;
        for &p in &persons {
            let tr: Vec<&LabelledSequence> =
                train.iter().copied().filter(|s| s.subject != p).collect();
            let te: Vec<&LabelledSequence> =
                train.iter().copied().filter(|s| s.subject == p).collect();
            if tr.is_empty() || te.is_empty() {
                continue;
            }
            let pred = logistic_predict(classes.len(), &tr, &te, alpha)?;
            let right = te.iter().zip(&pred).filter(|(s, &l)| s.label == l).count();
            acc += right as f64 / te.len() as f64;
            folds += 1.0;
        }
        scores.push(if folds > 0.0 { acc / folds } else { 0.0 });
    }
    let best = scores
        .iter()
        .enumerate()
        .fold(0, |b, (i, &s)| if s > scores[b] { i } else { b });
    let pred = logistic_predict(classes.len(), train, test, ALPHAS[best])?;
    let mut conf = ConfusionMatrix::new(classes);
    for (s, &l) in test.iter().zip(&pred) {
        conf.add(s.label, Some(l));
    }
    Ok((conf, ALPHAS[best], scores))
}

/// What the two baselines measured on one split.
#[derive(Debug, Clone)]
pub struct Baselines {
    /// Frame k-NN, per frame.
    pub frame: Metrics,
    /// Frame k-NN, per sequence (majority of the frames).
    pub sequence: Metrics,
    /// The sequence-level logistic regression.
    pub linear: Metrics,
    /// The L2 penalty it chose.
    pub alpha: f64,
    /// Its validation accuracy per alpha of [`ALPHAS`].
    pub scores: Vec<f64>,
    /// Frame k-NN, per sequence: the confusion (which sequences it got wrong).
    pub sequence_confusion: ConfusionMatrix,
    /// The logistic regression's confusion.
    pub linear_confusion: ConfusionMatrix,
    /// Frame k-NN, per frame: the confusion (to merge folds).
    pub frame_confusion: ConfusionMatrix,
}

/// The off-diagonal cells of `c`, most first (ties in class order): "truth -> predicted xN", joined by
/// "; "; "none" when every sample is right (unassigned samples are counted as "-> none").
pub fn errors_line(c: &ConfusionMatrix) -> String {
    let mut cells: Vec<(u64, usize, String)> = Vec::new();
    for (t, row) in c.counts.iter().enumerate() {
        for (p, &n) in row.iter().enumerate() {
            if p != t && n > 0 {
                cells.push((
                    n,
                    t * (row.len() + 1) + p,
                    format!("{} -> {} x{n}", c.classes[t], c.classes[p]),
                ));
            }
        }
        let u = c.unassigned.get(t).copied().unwrap_or(0);
        if u > 0 {
            cells.push((
                u,
                t * (row.len() + 1) + row.len(),
                format!("{} -> none x{u}", c.classes[t]),
            ));
        }
    }
    if cells.is_empty() {
        return "none".into();
    }
    cells.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    cells
        .into_iter()
        .map(|c| c.2)
        .collect::<Vec<_>>()
        .join("; ")
}

/// Runs the two baselines on one split.
pub fn measure_baselines(
    ctx: &crate::protocols::Context,
    classes: &[String],
    train: &[&LabelledSequence],
    test: &[&LabelledSequence],
) -> Result<Baselines> {
    ctx.stage(
        format!(
            "the baselines on the same split (frame {K}-NN over {} training sequences, then the sequence \
             logistic regression)",
            train.len()
        ),
        2,
    );
    compute_baselines(ctx, classes, train, test)
}

/// The most baselines [`compute_baselines`] remembers (each a few confusion matrices; the least recently
/// used leaves first).
const REMEMBERED_BASELINES: usize = 64;

/// Baselines computed in this process, by the digest of their inputs ([`baseline_key`]).
static BASELINES: std::sync::Mutex<hierarchy::memo::Recent<Baselines>> =
    std::sync::Mutex::new(hierarchy::memo::Recent::new());

/// The SHA-256 digest of everything the baselines read: the class names and, of every training and test
/// sequence, its id, subject, label and the bits of its poses.
fn baseline_key(
    classes: &[String],
    train: &[&LabelledSequence],
    test: &[&LabelledSequence],
) -> [u8; 32] {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    h.update((classes.len() as u64).to_le_bytes());
    for c in classes {
        h.update((c.len() as u64).to_le_bytes());
        h.update(c.as_bytes());
    }
    h.update(hierarchy::memo::sequences_digest(train));
    h.update(hierarchy::memo::sequences_digest(test));
    h.finalize().into()
}

/// [`measure_baselines`] as two units of `progress`'s current stage (no stage of its own): to run beside
/// other work of a protocol. The baselines are deterministic, so the same inputs give the same result:
/// it is remembered (at most [`REMEMBERED_BASELINES`]), and the protocols that measure them on the same
/// split as another (the two CAD-60 architectures, GWR against GNG on the chapter split) reuse it.
pub fn compute_baselines(
    progress: &dyn hierarchy::select::SelectionProgress,
    classes: &[String],
    train: &[&LabelledSequence],
    test: &[&LabelledSequence],
) -> Result<Baselines> {
    let key = baseline_key(classes, train, test);
    let memo = || BASELINES.lock().unwrap_or_else(|e| e.into_inner());
    let remembered = memo().get(&key);
    if let Some(b) = remembered {
        progress.advance();
        progress.advance();
        return Ok(b);
    }
    let b = computed_baselines(progress, classes, train, test)?;
    memo().put(key, b.clone(), REMEMBERED_BASELINES);
    Ok(b)
}

/// [`compute_baselines`] without the memory.
fn computed_baselines(
    progress: &dyn hierarchy::select::SelectionProgress,
    classes: &[String],
    train: &[&LabelledSequence],
    test: &[&LabelledSequence],
) -> Result<Baselines> {
    let (frame, seq) = frame_knn(classes, train, test, 1)?;
    progress.advance();
    let (lin, alpha, scores) = sequence_linear(classes, train, test)?;
    progress.advance();
    Ok(Baselines {
        frame: frame.metrics(),
        sequence: seq.metrics(),
        linear: lin.metrics(),
        alpha,
        scores,
        sequence_confusion: seq,
        linear_confusion: lin,
        frame_confusion: frame,
    })
}

/// The words of the baselines and probes (prose/recognition-probes.toml).
pub const PROSE: &str = include_str!("../prose/recognition-probes.toml");

fn prose() -> Result<Prose> {
    Prose::parse(PROSE, "prose/recognition-probes.toml")
}

/// The two baselines' rows of a results table (name, per-frame P, R, F, per-sequence accuracy): the
/// frame k-NN per frame (`frame`) and per sequence (`sequence`), the logistic regression (`linear`).
pub fn baseline_table_rows(
    frame: &Metrics,
    sequence: &Metrics,
    linear: &Metrics,
) -> Result<Vec<Vec<String>>> {
    let prose = prose()?;
    Ok(vec![
        vec![
            prose.text("baseline_knn", &[("k", K.to_string())])?,
            pct(frame.precision_macro),
            pct(frame.recall_macro),
            pct(frame.f_score),
            pct(sequence.accuracy),
        ],
        vec![
            prose.text("baseline_logistic", &[])?,
            String::new(),
            String::new(),
            String::new(),
            pct(linear.accuracy),
        ],
    ])
}

/// The two baselines as rows of a results table (name, per-frame P, R, F, per-sequence accuracy), a
/// note on the logistic regression's choice, and their JSON.
pub fn report_baselines(b: &Baselines) -> Result<(Vec<Vec<String>>, String, serde_json::Value)> {
    let prose = prose()?;
    let (fm, sm, lm) = (&b.frame, &b.sequence, &b.linear);
    let (alpha, scores) = (b.alpha, &b.scores);
    let rows = baseline_table_rows(fm, sm, lm)?;
    let note = prose.text(
        "baseline_note",
        &[
            ("alphas", format!("{ALPHAS:?}")),
            (
                "scores",
                scores
                    .iter()
                    .map(|s| pct(*s))
                    .collect::<Vec<_>>()
                    .join(" / "),
            ),
            ("alpha", alpha.to_string()),
        ],
    )?;
    let json = serde_json::json!({
        "frame_knn": {"k": K, "per_frame_f": fm.f_score, "per_frame_precision": fm.precision_macro,
            "per_frame_recall": fm.recall_macro, "per_sequence_accuracy": sm.accuracy},
        "sequence_logistic": {"alpha": alpha, "validation_accuracy": scores, "per_sequence_accuracy": lm.accuracy},
    });
    Ok((rows, note, json))
}

/// The two baselines on one split, as rows of a results table (name, per-frame F, per-sequence
/// accuracy) and a note on the logistic regression's choice: [`measure_baselines`], then
/// [`report_baselines`].
pub fn baseline_rows(
    ctx: &crate::protocols::Context,
    classes: &[String],
    train: &[&LabelledSequence],
    test: &[&LabelledSequence],
) -> Result<(Vec<Vec<String>>, String, serde_json::Value)> {
    report_baselines(&measure_baselines(ctx, classes, train, test)?)
}

fn pct(v: f64) -> String {
    format!("{:.1}", 100.0 * v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The remembered baselines are the computed ones, and other inputs are computed anew.
    #[test]
    fn remembered_baselines_equal_computed_ones_and_are_keyed_by_the_inputs() {
        let classes = vec!["a".to_string(), "b".to_string()];
        let seq = |subject: u32, label: u32, k: usize| LabelledSequence {
            id: format!("s{subject}-{label}-{k}"),
            subject,
            label,
            poses: Array2::from_shape_fn((12, 6), |(t, j)| {
                let wobble = ((t * 7 + j * 3 + k + subject as usize) % 5) as f64 * 0.1;
                label as f64 * 2.0 + j as f64 * 0.25 + wobble
            }),
            feet: None,
        };
        let all: Vec<LabelledSequence> = (1..=4)
            .flat_map(|s| (0..2).flat_map(move |l| (0..2).map(move |k| seq(s, l, k))))
            .collect();
        let train: Vec<&LabelledSequence> = all.iter().filter(|s| s.subject < 4).collect();
        let test: Vec<&LabelledSequence> = all.iter().filter(|s| s.subject == 4).collect();
        let plain = computed_baselines(&(), &classes, &train, &test).unwrap();
        let first = compute_baselines(&(), &classes, &train, &test).unwrap();
        let again = compute_baselines(&(), &classes, &train, &test).unwrap();
        for b in [&first, &again] {
            assert_eq!(b.frame_confusion, plain.frame_confusion);
            assert_eq!(b.sequence_confusion, plain.sequence_confusion);
            assert_eq!(b.linear_confusion, plain.linear_confusion);
            assert_eq!(b.alpha.to_bits(), plain.alpha.to_bits());
        }
        // One test sequence fewer: its frames and sequences are counted, not the full set's.
        let fewer = compute_baselines(&(), &classes, &train, &test[1..]).unwrap();
        assert_eq!(
            fewer.sequence_confusion.metrics().samples,
            test.len() as u64 - 1
        );
        assert_eq!(
            fewer.frame_confusion.metrics().samples,
            12 * (test.len() as u64 - 1)
        );
        assert_ne!(
            baseline_key(&classes, &train, &test),
            baseline_key(&classes, &train, &test[1..])
        );
        assert_ne!(
            baseline_key(&classes, &train, &test),
            baseline_key(&classes, &test, &train)
        );
    }

    /// Every placeholder of prose/recognition-probes.toml is given a value and every value is used.
    #[test]
    fn the_baseline_report_fills_its_text() {
        let classes = vec!["a".to_string(), "b".to_string()];
        let mut c = ConfusionMatrix::new(&classes);
        c.add(0, Some(0));
        c.add(1, Some(0));
        let m = c.metrics();
        let b = Baselines {
            frame: m.clone(),
            sequence: m.clone(),
            linear: m,
            alpha: 0.1,
            scores: vec![0.5; 4],
            sequence_confusion: c.clone(),
            linear_confusion: c.clone(),
            frame_confusion: c.clone(),
        };
        assert_eq!(errors_line(&c), "b -> a x1");
        let mut d = ConfusionMatrix::new(&classes);
        assert_eq!(errors_line(&d), "none");
        d.add(0, Some(1));
        d.add(1, Some(0));
        d.add(1, Some(0));
        d.add(0, None);
        assert_eq!(errors_line(&d), "b -> a x2; a -> b x1; a -> none x1");
        let (rows, note, _) = report_baselines(&b).unwrap();
        assert_eq!(
            rows[0][0],
            "baseline: frame 5-NN (standardised), sequence by majority"
        );
        assert!(
            note.ends_with("(mean sequence accuracy 50.0 / 50.0 / 50.0 / 50.0): alpha 0.1."),
            "{note}"
        );
    }

    #[test]
    fn knn_separates_two_clusters_and_ties_go_to_the_nearest() {
        let train = ndarray::array![
            [0.0, 0.0],
            [0.1, 0.0],
            [0.0, 0.1],
            [5.0, 5.0],
            [5.1, 5.0],
            [5.0, 5.1]
        ];
        let labels = [0, 0, 0, 1, 1, 1];
        let test = ndarray::array![[0.05, 0.05], [4.9, 5.0]];
        assert_eq!(
            knn_classify(&train, &labels, &test, 3, 2).unwrap(),
            vec![0, 1]
        );
        // k = 2 with one neighbour of each class: the nearest wins.
        let test = ndarray::array![[2.4, 2.4]];
        let tr = ndarray::array![[2.0, 2.0], [3.0, 3.0]];
        assert_eq!(knn_classify(&tr, &[1, 0], &test, 2, 2).unwrap(), vec![1]);
    }

    #[test]
    fn knn_rows_tied_at_the_kth_distance_share_its_place_whatever_their_order() {
        // One row of class 0 nearest, then 3 rows of class 1 and 6 of class 2 at one distance, k = 5:
        // the 4 places left go to the 9 tied rows in equal shares, so class 2 (6 x 4/9) beats class 1
        // (3 x 4/9) and class 0 (1), in every order of the rows.
        let mut rows: Vec<([f64; 2], u32)> = vec![([0.1, 0.0], 0)];
        rows.extend((0..3).map(|_| ([1.0, 0.0], 1)));
        rows.extend((0..6).map(|_| ([1.0, 0.0], 2)));
        rows.push(([9.0, 9.0], 1));
        let test = ndarray::array![[0.0, 0.0]];
        for order in [
            (0..rows.len()).collect::<Vec<_>>(),
            (0..rows.len()).rev().collect(),
        ] {
            let flat: Vec<f64> = order.iter().flat_map(|&i| rows[i].0).collect();
            let train = Array2::from_shape_vec((rows.len(), 2), flat).unwrap();
            let labels: Vec<u32> = order.iter().map(|&i| rows[i].1).collect();
            assert_eq!(knn_classify(&train, &labels, &test, 5, 3).unwrap(), vec![2]);
        }
        // (Taking the earliest of the tied rows gave class 1 when the class-1 rows came first: 3 of
        // the 4 places.) Without ties at the k-th distance it is the plain majority of the k nearest.
        let train = ndarray::array![[0.0, 0.0], [0.2, 0.0], [0.3, 0.0], [5.0, 0.0]];
        let test = ndarray::array![[0.1, 0.0]];
        assert_eq!(
            knn_classify(&train, &[1, 0, 0, 1], &test, 3, 2).unwrap(),
            vec![0]
        );
    }

    #[test]
    fn knn_ties_in_distance_go_to_the_earlier_row_and_bad_shapes_are_errors() {
        // Rows 1 and 2 are the same point with different labels: k = 1 takes the earlier.
        let train = ndarray::array![[0.0, 0.0], [1.0, 1.0], [1.0, 1.0], [3.0, 0.0]];
        let test = ndarray::array![[1.0, 1.0]];
        assert_eq!(
            knn_classify(&train, &[0, 1, 0, 1], &test, 1, 2).unwrap(),
            vec![1]
        );
        assert_eq!(
            knn_classify(&train, &[0, 0, 1, 1], &test, 1, 2).unwrap(),
            vec![0]
        );
        let wide = ndarray::array![[1.0, 1.0, 1.0]];
        let err = knn_classify(&train, &[0, 1, 0, 1], &wide, 1, 2).unwrap_err();
        assert!(err.to_string().contains("test rows have 3 values"), "{err}");
        let err = knn_classify(&train, &[0, 1], &test, 1, 2).unwrap_err();
        assert!(
            err.to_string().contains("2 labels for 4 training rows"),
            "{err}"
        );
        let err = knn_classify(&train, &[0, 1, 0, 2], &test, 1, 2).unwrap_err();
        assert!(err.to_string().contains("label 2"), "{err}");
    }

    #[test]
    fn sequence_features_are_seven_per_value() {
        let p = ndarray::array![
            [0.0, 1.0],
            [1.0, 1.0],
            [2.0, 1.0],
            [3.0, 1.0],
            [4.0, 1.0],
            [5.0, 1.0]
        ];
        let f = sequence_features(&p);
        assert_eq!(f.len(), 14);
        assert_eq!(&f[..4], &[2.5, (17.5f64 / 6.0).sqrt(), 0.0, 5.0]);
        assert_eq!(&f[4..7], &[0.5, 2.5, 4.5]);
    }
}
