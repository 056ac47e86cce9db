//! Exploration (issue 10): a sequence readout learned from the hierarchy's held-out outputs. Each
//! training subject's sequences are read by a hierarchy trained without them (the validation folds);
//! a sequence becomes the mean of its frames' top-BMU label histograms, whole and per third (phase
//! order), and a logistic regression on those, trained leave-one-subject-out over the held-out outputs,
//! is compared with the plain vote (argmax of the summed histograms) on the same outputs. Training
//! subjects only (UI-PRMD: subjects 1-7, folds [1, 4, 7], [2, 5], [3, 6]; CAD-60: persons 1-3, one a
//! fold; person 4 and subjects 8-10 never take part).
//!
//! `SOM_DATASETS=... DATA=ui-prmd|cad60 [SPEC=...] cargo run --release -p bench-eval --example stacked_readout`

use bench_eval::protocols::recognition_probes::{logistic_rows, ALPHAS};
use bench_eval::protocols::Context;
use hierarchy::select::{padded_for_warm_up, train_candidate, LabelledSequence};
use ndarray::Array2;
use rayon::prelude::*;

mod shared;

/// What one held-out sequence gave: its subject, label and its frames' normalised top-BMU histograms.
struct Held {
    subject: u32,
    label: u32,
    hists: Vec<Vec<f64>>,
}

fn argmax(v: &[f64]) -> usize {
    let mut b = 0;
    for (i, &x) in v.iter().enumerate() {
        if x > v[b] {
            b = i;
        }
    }
    b
}

/// Mean histogram over all frames and over each of `segments` equal parts; `log` takes ln(x + 0.01).
fn features(h: &Held, c: usize, segments: usize, log: bool) -> Vec<f64> {
    let n = h.hists.len().max(1);
    let mut out = Vec::new();
    let mut part = |a: usize, b: usize| {
        let mut m = vec![0.0; c];
        for f in &h.hists[a..b.max(a)] {
            for k in 0..c {
                m[k] += f[k];
            }
        }
        let len = (b - a).max(1) as f64;
        out.extend(m.iter().map(|v| {
            let v = v / len;
            if log {
                (v + 0.01).ln()
            } else {
                v
            }
        }));
    };
    part(0, h.hists.len());
    if segments > 1 {
        for s in 0..segments {
            let (a, b) = (
                s * n / segments,
                ((s + 1) * n / segments).min(h.hists.len()),
            );
            part(a.min(b), b);
        }
    }
    out
}

fn main() -> anyhow::Result<()> {
    let ctx = Context::exploration();
    let which = std::env::var("DATA").unwrap_or_else(|_| "ui-prmd".into());
    let (classes, seqs) = shared::training_sequences(&ctx, &which)?;
    let folds = shared::folds_of(&which, &[&[1, 4, 7], &[2, 5], &[3, 6]]);
    let cand = shared::spec_candidate()?;
    let c = classes.len();
    let held: Vec<Vec<Held>> = folds
        .par_iter()
        .map(|f| -> anyhow::Result<Vec<Held>> {
            let tr: Vec<&LabelledSequence> =
                seqs.iter().filter(|s| !f.contains(&s.subject)).collect();
            let te: Vec<&LabelledSequence> =
                seqs.iter().filter(|s| f.contains(&s.subject)).collect();
            let (model, _, _) = train_candidate(&cand, &classes, &tr)?;
            let labels = model.labels();
            te.iter()
                .map(|s| {
                    let padded = padded_for_warm_up(&model, s.poses.view());
                    let view = padded.as_ref().map_or(s.poses.view(), |p| p.view());
                    let p = model.predict_sequence(view)?;
                    let hists = p
                        .frames
                        .iter()
                        .filter_map(|f| f.node)
                        .map(|n| shared::normalised_histogram(labels, n))
                        .collect();
                    Ok(Held {
                        subject: s.subject,
                        label: s.label,
                        hists,
                    })
                })
                .collect()
        })
        .collect::<anyhow::Result<_>>()?;
    let held: Vec<Held> = held.into_iter().flatten().collect();
    let n = held.len();
    let plain = held
        .iter()
        .filter(|h| {
            let mut sum = vec![0.0; c];
            for f in &h.hists {
                for k in 0..c {
                    sum[k] += f[k];
                }
            }
            argmax(&sum) == h.label as usize
        })
        .count();
    println!(
        "{which}: {n} held-out sequences; plain vote (argmax of summed histograms): {:.1}",
        100.0 * plain as f64 / n as f64
    );
    let mut subjects: Vec<u32> = held.iter().map(|h| h.subject).collect();
    subjects.sort();
    subjects.dedup();
    for segments in [1usize, 3] {
        for log in [false, true] {
            let mut line = format!("segments {segments}, log {log}:");
            for &alpha in &ALPHAS {
                let mut right = 0;
                for &p in &subjects {
                    let rows =
                        |keep: &dyn Fn(&Held) -> bool| -> anyhow::Result<(Array2<f64>, Vec<u32>)> {
                            let sel: Vec<&Held> = held.iter().filter(|h| keep(h)).collect();
                            let x: Vec<f64> = sel
                                .iter()
                                .flat_map(|h| features(h, c, segments, log))
                                .collect();
                            let d = x.len() / sel.len().max(1);
                            Ok((
                                Array2::from_shape_vec((sel.len(), d), x)?,
                                sel.iter().map(|h| h.label).collect(),
                            ))
                        };
                    let (xtr, ytr) = rows(&|h| h.subject != p)?;
                    let (xte, yte) = rows(&|h| h.subject == p)?;
                    let pred = logistic_rows(&xtr, &ytr, &xte, alpha)?;
                    right += pred.iter().zip(&yte).filter(|(a, b)| a == b).count();
                }
                line += &format!(" alpha {alpha} {:.1}", 100.0 * right as f64 / n as f64);
            }
            println!("{line}");
        }
    }
    Ok(())
}
