//! Exploration (issue 10): CAD-60 per location on the chooser persons 1-3 only (leave one of them
//! out; person 4 never takes part): a model per location (the protocol as it is) against one model
//! of all 13 classes whose readout is restricted to the location's activities.
//! Readout k 1 (BMU histograms), causal window of 121 frames; sequence by summed histograms.
//!
//! `SOM_DATASETS=... cargo run --release -p bench-eval --example locations_restricted`

use bench_eval::protocols::recognition::{cad60, location_tasks, Encoding, CAD60_LOCATIONS};
use bench_eval::protocols::Context;
use hierarchy::metrics::ConfusionMatrix;
use hierarchy::select::{candidate_sets, candidates, LabelledSequence, DEFAULT_GRID};
use hierarchy::{Hierarchy, TrainingSequence};
use rayon::prelude::*;

/// (fold, None = the 13-class model, Some(l) = location l's model).
type Job = (u32, Option<usize>);
/// (location, per-frame confusion, per-recording confusion).
type Scores = (usize, ConfusionMatrix, ConfusionMatrix);

fn argmax(v: &[f64]) -> usize {
    let mut b = 0;
    for (i, &x) in v.iter().enumerate() {
        if x > v[b] {
            b = i;
        }
    }
    b
}

fn train(spec: &str, classes: &[String], train: &[&LabelledSequence]) -> anyhow::Result<Hierarchy> {
    let cand = candidates(
        &hierarchy::ArchitectureConfig::architecture_a(),
        &[spec.to_string()],
        false,
        7,
    )?
    .remove(0);
    let (tr, _) = candidate_sets(&cand, train, &[]);
    let ts: Vec<TrainingSequence> = tr
        .iter()
        .map(|s| TrainingSequence::labelled(s.poses.view(), s.label))
        .collect();
    Ok(Hierarchy::train(&cand.config, classes, &ts, &mut |_| {})?.0)
}

/// Frame labels (causal window w over masked, normalised BMU histograms) and the sequence label.
fn labels_of(
    model: &Hierarchy,
    s: &LabelledSequence,
    allowed: &[usize],
    w: usize,
) -> anyhow::Result<(Vec<usize>, usize)> {
    let p = model.predict_sequence(s.poses.view())?;
    let hs: Vec<Vec<f64>> = p
        .frames
        .iter()
        .filter_map(|f| f.node)
        .map(|n| {
            let h = model.labels().histogram(n);
            let m: Vec<f64> = allowed.iter().map(|&c| h[c]).collect();
            let t: f64 = m.iter().sum();
            m.iter()
                .map(|v| if t > 0.0 { v / t } else { 0.0 })
                .collect()
        })
        .collect();
    let k = allowed.len();
    let mut out = Vec::new();
    let mut total = vec![0.0; k];
    for t in 0..hs.len() {
        let mut sum = vec![0.0; k];
        for h in &hs[t.saturating_sub(w - 1)..=t] {
            for i in 0..k {
                sum[i] += h[i];
            }
        }
        for i in 0..k {
            total[i] += hs[t][i];
        }
        out.push(argmax(&sum));
    }
    Ok((out, argmax(&total)))
}

fn main() -> anyhow::Result<()> {
    let ctx = Context::exploration();
    let data = cad60(&ctx, Encoding::Joints)?;
    let spec = std::env::var("SPEC").unwrap_or_else(|_| DEFAULT_GRID[0].to_string());
    let w: usize = std::env::var("W")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(121);
    let chooser: Vec<LabelledSequence> = data
        .sequences
        .iter()
        .filter(|s| s.subject != 4)
        .cloned()
        .collect();
    let tasks = location_tasks(
        &bench_eval::protocols::recognition::Data {
            sequences: chooser.clone(),
            ..data.clone()
        },
        &CAD60_LOCATIONS,
    )?;
    let persons = [1u32, 2, 3];
    // Jobs: (fold, None = 13-class model, Some(l) = location l's model).
    let jobs: Vec<(u32, Option<usize>)> = persons
        .iter()
        .flat_map(|&p| {
            std::iter::once((p, None)).chain((0..tasks.len()).map(move |l| (p, Some(l))))
        })
        .collect();
    let results: Vec<(Job, Vec<Scores>)> = jobs
        .par_iter()
        .map(|&(p, job)| {
            // One location's recordings of person p through `model`, its labels among `allowed`.
            let score = |model: &Hierarchy, l: usize, allowed: &[usize]| -> Scores {
                let t = &tasks[l];
                let mut fc = ConfusionMatrix::new(&t.classes);
                let mut sc = ConfusionMatrix::new(&t.classes);
                for s in t.sequences.iter().filter(|s| s.subject == p) {
                    let (fl, sl) = labels_of(model, s, allowed, w).unwrap();
                    for x in fl {
                        fc.add(s.label, Some(x as u32));
                    }
                    sc.add(s.label, Some(sl as u32));
                }
                (l, fc, sc)
            };
            let out: Vec<Scores> = match job {
                None => {
                    let tr: Vec<&LabelledSequence> =
                        chooser.iter().filter(|s| s.subject != p).collect();
                    let model = train(&spec, &data.classes, &tr).unwrap();
                    (0..tasks.len())
                        .map(|l| {
                            let allowed: Vec<usize> = tasks[l]
                                .classes
                                .iter()
                                .map(|c| data.classes.iter().position(|d| d == c).unwrap())
                                .collect();
                            score(&model, l, &allowed)
                        })
                        .collect()
                }
                Some(l) => {
                    let t = &tasks[l];
                    let tr: Vec<&LabelledSequence> =
                        t.sequences.iter().filter(|s| s.subject != p).collect();
                    let model = train(&spec, &t.classes, &tr).unwrap();
                    let allowed: Vec<usize> = (0..t.classes.len()).collect();
                    vec![score(&model, l, &allowed)]
                }
            };
            eprintln!("done {p} {job:?}");
            ((p, job), out)
        })
        .collect();
    for (name, restricted) in [
        ("per-location models", false),
        ("13-class model restricted", true),
    ] {
        println!("{name}:");
        let (mut ap, mut ar, mut aa) = (0.0, 0.0, 0.0);
        for (l, t) in tasks.iter().enumerate() {
            let (mut p, mut r, mut a, mut n) = (0.0, 0.0, 0.0, 0.0);
            for ((_, job), out) in &results {
                if job.is_none() != restricted {
                    continue;
                }
                for (ll, fc, sc) in out {
                    if *ll != l {
                        continue;
                    }
                    if sc.counts.iter().flatten().sum::<u64>() == 0 {
                        continue;
                    }
                    let m = fc.metrics();
                    p += m.precision_macro;
                    r += m.recall_macro;
                    a += sc.metrics().accuracy;
                    n += 1.0;
                }
            }
            let (p, r, a) = (p / n, r / n, a / n);
            println!(
                "  {}: P {:.1} R {:.1} F {:.1} seq {:.1}",
                t.name,
                100.0 * p,
                100.0 * r,
                200.0 * p * r / (p + r),
                100.0 * a
            );
            ap += p / 5.0;
            ar += r / 5.0;
            aa += a / 5.0;
        }
        println!(
            "  average: P {:.1} R {:.1} F {:.1} seq {:.1}",
            100.0 * ap,
            100.0 * ar,
            200.0 * ap * ar / (ap + ar),
            100.0 * aa
        );
    }
    Ok(())
}
