//! The per-layer probes (see the parent module): measured by [`measure_probes`], written by
//! [`report_probes`] with the words of `prose/recognition-probes.toml`.

use anyhow::{Context as _, Result};
use hierarchy::TrainingSequence;
use ndarray::Array2;
use som_core::GrowingNetwork;

use super::{knn_classify, pct, prose, K};
use crate::metrics::ConfusionMatrix;
use crate::protocols::recognition::{candidate_sets, subjects, Candidate, LabelledSequence};
use crate::protocols::{markdown_table, try_parallel_map};

/// One representation's features of the probed frames: train rows and test rows.
struct Rep {
    name: String,
    train: Vec<f64>,
    test: Vec<f64>,
    dim: usize,
    /// Node-histogram labels of the test frames (a layer's BMUs labelled by the training frames).
    node_labels: Option<Vec<Option<u32>>>,
    nodes: Option<usize>,
}

/// Sums per representation over the folds.
#[derive(Debug, Default, Clone)]
pub struct Acc {
    /// The representation.
    pub name: String,
    /// Its dimension.
    pub dim: usize,
    /// Nodes of the layer (0 for the input).
    pub nodes: f64,
    /// k-NN F per frame.
    pub knn_f: f64,
    /// k-NN sequence accuracy.
    pub knn_seq: f64,
    /// Node labels' F per frame (layers only).
    pub node_f: Option<f64>,
    /// Node labels' sequence accuracy (layers only).
    pub node_seq: Option<f64>,
}

/// What the probes measured: sums over the folds (the report divides by `folds`).
#[derive(Debug, Clone)]
pub struct ProbeResult {
    /// The candidate's name.
    pub candidate: String,
    /// The candidate's readout (`readout_neighbours`, `frame_window`), the decision row's.
    pub readout: (usize, usize),
    /// The training persons, each left out in turn.
    pub persons: Vec<u32>,
    /// Per representation.
    pub accs: Vec<Acc>,
    /// The hierarchy's decision: F per frame, sequence accuracy by majority and by summed histograms,
    /// accuracy per frame.
    pub decision: [f64; 4],
    /// Mean label purity of the top layer's nodes (summed).
    pub purity: f64,
    /// Folds run.
    pub folds: f64,
}

/// Frame steps of the probes: every `TRAIN_STEP`-th training frame and `TEST_STEP`-th test frame.
pub const PROBE_TRAIN_STEP: usize = 8;
/// See [`PROBE_TRAIN_STEP`].
pub const PROBE_TEST_STEP: usize = 4;

/// The per-layer probes by leave-one-training-person-out inside `train` with `candidate`; a markdown
/// section and its JSON: [`measure_probes`], then [`report_probes`].
pub fn probes(
    candidate: &Candidate,
    classes: &[String],
    train: &[&LabelledSequence],
) -> Result<(String, serde_json::Value)> {
    report_probes(&measure_probes(candidate, classes, train)?)
}

/// One fold's probe scores (the sums of [`ProbeResult`] over one fold).
struct FoldProbe {
    accs: Vec<Acc>,
    decision: [f64; 4],
    purity: f64,
}

/// Runs the per-layer probes by leave-one-training-person-out inside `train` with `candidate`.
pub fn measure_probes(
    candidate: &Candidate,
    classes: &[String],
    train: &[&LabelledSequence],
) -> Result<ProbeResult> {
    let persons = subjects(train);
    let nc = classes.len();
    // The folds run in parallel; each returns its own scores and they are summed in person order (the
    // same additions in the same order as one fold after the other).
    let per_fold = try_parallel_map(&persons, &|&p: &u32| -> Result<FoldProbe> {
        let mut accs: Vec<Acc> = Vec::new();
        let mut decision = [0.0f64; 4];
        let mut purity = 0.0;
        let inner_train: Vec<&LabelledSequence> =
            train.iter().copied().filter(|s| s.subject != p).collect();
        let inner_test: Vec<&LabelledSequence> =
            train.iter().copied().filter(|s| s.subject == p).collect();
        let (tr, te) = candidate_sets(candidate, &inner_train, &inner_test);
        let seqs: Vec<TrainingSequence> = tr
            .iter()
            .map(|s| TrainingSequence::labelled(s.poses.view(), s.label))
            .collect();
        // The model selection trained the same folds: through the memo, they are not trained again.
        let (model, _, _) = hierarchy::memo::train_memoised(&candidate.config, classes, &seqs)
            .with_context(|| format!("probe fold without person {p}"))?;
        let layers = model.layers();
        let start = model.warm_up().max(1);
        let names: Vec<String> = layers.iter().map(|l| l.name().to_string()).collect();
        let find = |n: &str| names.iter().position(|x| x == n);
        // Representations: input pose, input motion, both; each layer's BMU weights; pairs of layers.
        let mut reps: Vec<Rep> = Vec::new();
        let mut add = |name: String, dim: usize, nodes: Option<usize>| {
            reps.push(Rep {
                name,
                train: Vec::new(),
                test: Vec::new(),
                dim,
                node_labels: nodes.map(|_| Vec::new()),
                nodes,
            });
        };
        let d = model.feature_dim();
        let md = model.motion_dim();
        let speed = model.config().motion == hierarchy::MotionEncoding::Speed;
        add("input: pose".into(), d, None);
        add(
            format!(
                "input: motion (lag {}{})",
                model.config().motion_lag,
                if speed { ", joint speeds" } else { "" }
            ),
            md,
            None,
        );
        add("input: pose + motion".into(), d + md, None);
        for l in layers {
            add(
                format!("{} BMU weight", l.name()),
                l.network().dim(),
                Some(l.network().node_count()),
            );
        }
        let pairs: Vec<(usize, usize)> = [("pose1", "motion1"), ("pose2", "motion2")]
            .iter()
            .filter_map(|(a, b)| Some((find(a)?, find(b)?)))
            .collect();
        for &(a, b) in &pairs {
            add(
                format!("{} + {} BMU weights", names[a], names[b]),
                layers[a].network().dim() + layers[b].network().dim(),
                None,
            );
        }
        let nl = layers.len();
        // Per-layer node histograms from every training frame from `start` on.
        let mut hist: Vec<Vec<Vec<f64>>> = layers
            .iter()
            .map(|l| vec![vec![0.0; nc]; l.network().node_count()])
            .collect();
        let mut ytr = Vec::new();
        let mut test_frames: Vec<(usize, u32)> = Vec::new(); // (sequence, label) per probed test frame
        let mut hier_frame = ConfusionMatrix::new(classes);
        let mut hier_seq = [ConfusionMatrix::new(classes), ConfusionMatrix::new(classes)];
        let mut fill =
            |s: &LabelledSequence, is_train: bool, si: usize, reps: &mut Vec<Rep>| -> Result<()> {
                // A training sequence gives only its layers' BMUs: the chapter's readout (the BMU's
                // own label) spares the k-nearest scan of every frame, and the BMUs are the same.
                let pred = if is_train {
                    model
                        .predict_sequence_readouts(s.poses.view(), &[(1, 1)])?
                        .pop()
                        .expect("one readout")
                } else {
                    model.predict_sequence(s.poses.view())?
                };
                let n = s.poses.nrows();
                if is_train {
                    for t in start..n {
                        for (i, l) in layers.iter().enumerate() {
                            let b = pred.layers[i][t - l.start()].node;
                            hist[i][b][s.label as usize] += 1.0;
                        }
                    }
                } else {
                    let mut sum = vec![0.0; nc];
                    for t in start..n {
                        let node = pred.layers[nl - 1][t - layers[nl - 1].start()].node;
                        let h = model.labels().histogram(node);
                        let tot: f64 = h.iter().sum();
                        if tot > 0.0 {
                            sum.iter_mut().zip(h).for_each(|(a, b)| *a += b / tot);
                        }
                    }
                    let hard = hierarchy::majority(pred.frames.iter().map(|f| f.label), nc);
                    hier_seq[0].add(s.label, hard);
                    hier_seq[1].add(s.label, argmax(&sum));
                }
                let step = if is_train {
                    PROBE_TRAIN_STEP
                } else {
                    PROBE_TEST_STEP
                };
                // The input as the hierarchy sees it (its torso scaling and head-relative hands applied).
                let input = hierarchy::scaling::prepared(model.config(), s.poses.view())
                    .unwrap_or_else(|| s.poses.clone());
                for t in (start..n).step_by(step) {
                    let pose = input.row(t);
                    let prev = input.row(t.saturating_sub(model.config().motion_lag.max(1)));
                    let mut motion = vec![0.0; md];
                    // `input` is an owned standard-layout array: its rows are contiguous.
                    model.config().motion.encode(
                        pose.to_slice().expect("standard layout"),
                        prev.to_slice().expect("standard layout"),
                        &mut motion,
                    );
                    let w = |i: usize| {
                        let l = &layers[i];
                        l.network().weight(pred.layers[i][t - l.start()].node)
                    };
                    let mut k = 0;
                    let push = |reps: &mut Vec<Rep>, k: &mut usize, parts: &[&[f64]]| {
                        let r = &mut reps[*k];
                        let dst = if is_train { &mut r.train } else { &mut r.test };
                        for p in parts {
                            dst.extend_from_slice(p);
                        }
                        *k += 1;
                    };
                    let pose_v: Vec<f64> = pose.to_vec();
                    push(reps, &mut k, &[&pose_v]);
                    push(reps, &mut k, &[&motion]);
                    push(reps, &mut k, &[&pose_v, &motion]);
                    for i in 0..nl {
                        push(reps, &mut k, &[w(i)]);
                    }
                    for &(a, b) in &pairs {
                        push(reps, &mut k, &[w(a), w(b)]);
                    }
                    if is_train {
                        ytr.push(s.label);
                    } else {
                        test_frames.push((si, s.label));
                        hier_frame.add(s.label, pred.frames[t].label);
                        for (i, l) in layers.iter().enumerate() {
                            let b = pred.layers[i][t - l.start()].node;
                            if let Some(nlb) = reps[3 + i].node_labels.as_mut() {
                                // Filled after training counts are complete: store the node id for now.
                                nlb.push(Some(b as u32));
                            }
                        }
                    }
                }
                Ok(())
            };
        for (si, s) in tr.iter().enumerate() {
            fill(s, true, si, &mut reps)?;
        }
        for (si, s) in te.iter().enumerate() {
            fill(s, false, si, &mut reps)?;
        }
        // Node ids -> the majority label of the training frames each node won.
        for (i, h) in hist.iter().enumerate() {
            if let Some(nlb) = reps[3 + i].node_labels.as_mut() {
                for v in nlb.iter_mut() {
                    *v = v.and_then(|node| argmax(&h[node as usize]));
                }
            }
        }
        // STS label purity (the hierarchy's own histograms).
        let table = model.labels();
        let (mut top, mut all) = (0.0, 0.0);
        for n in 0..table.nodes() {
            let h = table.histogram(n);
            top += h.iter().copied().fold(0.0, f64::max);
            all += h.iter().sum::<f64>();
        }
        purity += if all > 0.0 { top / all } else { 0.0 };
        let score = |labels: &[Option<u32>]| -> (f64, f64) {
            let mut f = ConfusionMatrix::new(classes);
            let mut votes: Vec<Vec<Option<u32>>> = vec![Vec::new(); te.len()];
            for (&(si, truth), &l) in test_frames.iter().zip(labels) {
                f.add(truth, l);
                votes[si].push(l);
            }
            let mut sq = ConfusionMatrix::new(classes);
            for (s, v) in te.iter().zip(votes) {
                sq.add(s.label, hierarchy::majority(v, nc));
            }
            (f.metrics().f_score, sq.metrics().accuracy)
        };
        if accs.is_empty() {
            accs = reps
                .iter()
                .map(|r| Acc {
                    name: r.name.clone(),
                    dim: r.dim,
                    ..Acc::default()
                })
                .collect();
        }
        for (a, r) in accs.iter_mut().zip(&reps) {
            let xtr = Array2::from_shape_vec((ytr.len(), r.dim), r.train.clone())?;
            let xte = Array2::from_shape_vec((test_frames.len(), r.dim), r.test.clone())?;
            let pred = knn_classify(&xtr, &ytr, &xte, K, nc)?;
            let (f, sq) = score(&pred.iter().map(|&l| Some(l)).collect::<Vec<_>>());
            a.knn_f += f;
            a.knn_seq += sq;
            a.nodes += r.nodes.unwrap_or(0) as f64;
            if let Some(nlb) = &r.node_labels {
                let (f, sq) = score(nlb);
                *a.node_f.get_or_insert(0.0) += f;
                *a.node_seq.get_or_insert(0.0) += sq;
            }
        }
        let hm = hier_frame.metrics();
        decision[0] += hm.f_score;
        decision[1] += hier_seq[0].metrics().accuracy;
        decision[2] += hier_seq[1].metrics().accuracy;
        decision[3] += hm.accuracy;
        Ok(FoldProbe {
            accs,
            decision,
            purity,
        })
    })?;
    let mut accs: Vec<Acc> = Vec::new();
    let mut decision = [0.0f64; 4];
    let mut purity = 0.0;
    let mut folds: f64 = 0.0;
    for fold in per_fold {
        if accs.is_empty() {
            accs = fold
                .accs
                .iter()
                .map(|a| Acc {
                    name: a.name.clone(),
                    dim: a.dim,
                    ..Acc::default()
                })
                .collect();
        }
        for (a, f) in accs.iter_mut().zip(&fold.accs) {
            a.knn_f += f.knn_f;
            a.knn_seq += f.knn_seq;
            a.nodes += f.nodes;
            if let Some(v) = f.node_f {
                *a.node_f.get_or_insert(0.0) += v;
            }
            if let Some(v) = f.node_seq {
                *a.node_seq.get_or_insert(0.0) += v;
            }
        }
        for (d, v) in decision.iter_mut().zip(fold.decision) {
            *d += v;
        }
        purity += fold.purity;
        folds += 1.0;
    }
    Ok(ProbeResult {
        candidate: candidate.name.clone(),
        readout: (
            candidate.config.readout_neighbours,
            candidate.config.frame_window,
        ),
        persons,
        accs,
        decision,
        purity,
        folds,
    })
}

/// The probes' markdown section and JSON.
pub fn report_probes(r: &ProbeResult) -> Result<(String, serde_json::Value)> {
    let prose = prose()?;
    let (accs, decision, purity) = (&r.accs, &r.decision, r.purity);
    let n = r.folds.max(1.0);
    let mut rows: Vec<Vec<String>> = accs
        .iter()
        .map(|a| {
            vec![
                a.name.clone(),
                a.dim.to_string(),
                if a.nodes > 0.0 {
                    format!("{:.0}", a.nodes / n)
                } else {
                    String::new()
                },
                pct(a.knn_f / n),
                pct(a.knn_seq / n),
                a.node_f.map_or(String::new(), |v| pct(v / n)),
                a.node_seq.map_or(String::new(), |v| pct(v / n)),
            ]
        })
        .collect();
    rows.push(vec![
        prose.text(
            "decision",
            &[
                ("k", r.readout.0.to_string()),
                ("w", r.readout.1.to_string()),
            ],
        )?,
        String::new(),
        String::new(),
        String::new(),
        String::new(),
        pct(decision[0] / n),
        prose.text(
            "decision_sequence",
            &[
                ("majority", pct(decision[1] / n)),
                ("histograms", pct(decision[2] / n)),
            ],
        )?,
    ]);
    let table = markdown_table(
        &[
            "representation",
            "dim",
            "nodes",
            "k-NN F per frame",
            "k-NN sequence acc.",
            "node labels F per frame",
            "node labels sequence acc.",
        ],
        &rows,
    );
    let s = prose.report(&[
        ("persons", format!("{:?}", r.persons)),
        ("candidate", r.candidate.clone()),
        ("train_step", PROBE_TRAIN_STEP.to_string()),
        ("test_step", PROBE_TEST_STEP.to_string()),
        ("k", K.to_string()),
        ("purity", pct(purity / n)),
        ("table", table),
    ])?;
    let json = serde_json::json!({
        "candidate": r.candidate,
        "rows": accs.iter().map(|a| serde_json::json!({
            "representation": a.name, "dim": a.dim, "nodes": a.nodes / n,
            "knn_f": a.knn_f / n, "knn_sequence_accuracy": a.knn_seq / n,
            "node_label_f": a.node_f.map(|v| v / n), "node_label_sequence_accuracy": a.node_seq.map(|v| v / n),
        })).collect::<Vec<_>>(),
        "hierarchy_f": decision[0] / n,
        "hierarchy_sequence_majority": decision[1] / n,
        "hierarchy_sequence_histograms": decision[2] / n,
        "top_purity": purity / n,
    });
    Ok((s, json))
}

fn argmax(v: &[f64]) -> Option<u32> {
    let mut best: Option<(usize, f64)> = None;
    for (i, &x) in v.iter().enumerate() {
        if x > 0.0 && best.is_none_or(|(_, b)| x > b) {
            best = Some((i, x));
        }
    }
    best.map(|(i, _)| i as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every placeholder of the probes' section (prose/recognition-probes.toml) is given a value and
    /// every value is used.
    #[test]
    fn the_probe_report_fills_its_text() {
        let r = ProbeResult {
            candidate: "c".into(),
            readout: (3, 61),
            persons: vec![1, 2, 3],
            accs: vec![Acc {
                name: "input: pose".into(),
                dim: 3,
                knn_f: 1.5,
                knn_seq: 3.0,
                ..Acc::default()
            }],
            decision: [1.5, 3.0, 1.5, 3.0],
            purity: 1.5,
            folds: 3.0,
        };
        let (md, _) = report_probes(&r).unwrap();
        assert!(md.starts_with("## Where the information goes"), "{md}");
        assert!(
            md.contains("persons [1, 2, 3] with the chosen candidate (`c`)"),
            "{md}"
        );
        assert!(
            md.contains("weighted by counts): 50.0.\n\n| representation |"),
            "{md}"
        );
        assert!(
            md.contains("| 100.0 (majority) / 50.0 (summed histograms) |"),
            "{md}"
        );
        assert!(md.contains("its chosen readout, k 3 and w 61;"), "{md}");
    }
}
