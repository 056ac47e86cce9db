//! Exploration (issue 10): is the hierarchy's error partly the variance of one training? The same
//! candidate trained with several seeds (the shuffles and the initial nodes differ), each read alone and
//! all of them together (a frame's label histogram summed over the models), on validation splits of the
//! training subjects only. CAD-60: leave one of persons 1-3 out (person 4 never used); UI-PRMD: subjects
//! 2, 3, 5, 6 train, 1, 4, 7 validate. Readout: the top BMU's normalised label histogram (k 1), summed
//! over the last `W` frames (causal) for the frame's label, over every frame for the sequence's.
//!
//! `SOM_DATASETS=... DATA=cad60|ui-prmd [SPEC=...] [SEEDS=7,8,9] [W=61] cargo run --release -p bench-eval --example seed_ensemble`
//!
//! With `SPECS=a;b;c` the members are those candidates instead (each with the first of `SEEDS`): models of
//! other temporal scales, say, read together the same way. With `MIRRORED=1` every member also reads
//! each test sequence's mirror image (`features::encode::mirrored`, the copies mirrored training adds)
//! as one more member: the same model, a second view of each frame. With `WARP=0.8,1.25` every training
//! sequence is also trained on resampled to those speeds (linear interpolation between frames; 0.8
//! plays it at 0.8 times the speed, so it lasts 1.25 times as long): people execute the same movement
//! at different speeds.

use bench_eval::protocols::Context;
use hierarchy::metrics::ConfusionMatrix;
use hierarchy::select::{candidates, padded_for_warm_up, train_candidate, LabelledSequence};

mod shared;

fn argmax(v: &[f64]) -> Option<u32> {
    let mut best: Option<usize> = None;
    for (i, &x) in v.iter().enumerate() {
        if x > 0.0 && best.is_none_or(|b| x > v[b]) {
            best = Some(i);
        }
    }
    best.map(|b| b as u32)
}

/// `poses` played at `speed` times its speed: frame i of the result is the pose at time i x speed of
/// the original, linearly interpolated between its two neighbouring frames (at least one frame).
fn resampled(poses: &ndarray::Array2<f64>, speed: f64) -> ndarray::Array2<f64> {
    let (n, d) = poses.dim();
    if n < 2 {
        return poses.clone();
    }
    let m = (((n - 1) as f64 / speed).floor() as usize + 1).max(1);
    let mut out = ndarray::Array2::zeros((m, d));
    for i in 0..m {
        let t = (i as f64 * speed).min((n - 1) as f64);
        let a = t.floor() as usize;
        let b = (a + 1).min(n - 1);
        let w = t - a as f64;
        for j in 0..d {
            out[[i, j]] = (1.0 - w) * poses[[a, j]] + w * poses[[b, j]];
        }
    }
    out
}

// The frames are indexed across the models (model m, sequence si, frame t).
#[allow(clippy::needless_range_loop)]
fn main() -> anyhow::Result<()> {
    let ctx = Context::exploration();
    let which = std::env::var("DATA").unwrap_or_else(|_| "cad60".into());
    let spec = std::env::var("SPEC").unwrap_or_else(|_| {
        "torso+online+mirror+cap2+d0.8+robust+lag5+hist+speed+hands+ststride60".into()
    });
    let seeds: Vec<u64> = std::env::var("SEEDS")
        .unwrap_or_else(|_| "7,8,9".into())
        .split(',')
        .map(|s| s.trim().parse())
        .collect::<Result<_, _>>()?;
    let w: usize = std::env::var("W").unwrap_or_else(|_| "61".into()).parse()?;
    let (classes, seqs) = shared::training_sequences(&ctx, &which)?;
    let folds = shared::folds_of(&which, &[&[1, 4, 7]]);
    let warps: Vec<f64> = match std::env::var("WARP") {
        Ok(v) if !v.trim().is_empty() => v
            .split(',')
            .map(|s| s.trim().parse())
            .collect::<Result<_, _>>()?,
        _ => Vec::new(),
    };
    let c = classes.len();
    // The members: (spec, seed), the seeds of one spec or, with SPECS, several specs with one seed.
    let members: Vec<(String, u64)> = match std::env::var("SPECS") {
        Ok(v) if !v.trim().is_empty() => v
            .split(';')
            .map(|s| (s.trim().to_string(), seeds[0]))
            .collect(),
        _ => seeds.iter().map(|&s| (spec.clone(), s)).collect(),
    };
    // (spec, seed, whether the member reads the mirrored test sequences).
    let mirrored_too = std::env::var("MIRRORED").is_ok_and(|v| v == "1");
    let members: Vec<(String, u64, bool)> = members
        .into_iter()
        .flat_map(|(spec, seed)| {
            let both = if mirrored_too {
                vec![false, true]
            } else {
                vec![false]
            };
            both.into_iter().map(move |m| (spec.clone(), seed, m))
        })
        .collect();
    // The memo trains a member's model once for both of its readings.
    hierarchy::memo::set_capacity(members.len());
    let n = members.len();
    // [model or ensemble] -> confusion, merged over the folds.
    let mut frame: Vec<ConfusionMatrix> = (0..=n).map(|_| ConfusionMatrix::new(&classes)).collect();
    let mut seq: Vec<ConfusionMatrix> = (0..=n).map(|_| ConfusionMatrix::new(&classes)).collect();
    for f in &folds {
        let plain: Vec<&LabelledSequence> =
            seqs.iter().filter(|s| !f.contains(&s.subject)).collect();
        let warped: Vec<LabelledSequence> = warps
            .iter()
            .flat_map(|&speed| {
                plain.iter().map(move |s| LabelledSequence {
                    id: format!("{}-x{speed}", s.id),
                    poses: resampled(&s.poses, speed),
                    ..(*s).clone()
                })
            })
            .collect();
        let train: Vec<&LabelledSequence> = plain.iter().copied().chain(warped.iter()).collect();
        let test: Vec<&LabelledSequence> = seqs.iter().filter(|s| f.contains(&s.subject)).collect();
        // Per model, per test sequence, per frame: the windowed histogram; and the sequence's sum.
        let mut windowed: Vec<Vec<Vec<Vec<f64>>>> = Vec::new();
        let mut summed: Vec<Vec<Vec<f64>>> = Vec::new();
        for (spec, seed, mirror) in &members {
            let cand = candidates(
                &hierarchy::ArchitectureConfig::architecture_a(),
                std::slice::from_ref(spec),
                false,
                *seed,
            )?
            .remove(0);
            let (model, _, secs) = train_candidate(&cand, &classes, &train)?;
            eprintln!("fold {f:?} {spec} seed {seed}: trained in {secs:.1} s");
            let labels = model.labels();
            let mut per_seq_w = Vec::new();
            let mut per_seq_s = Vec::new();
            for s in &test {
                let flipped;
                let s_poses = if *mirror {
                    flipped = features::encode::mirrored(&s.poses);
                    &flipped
                } else {
                    &s.poses
                };
                let padded = padded_for_warm_up(&model, s_poses.view());
                let poses = padded.as_ref().map_or(s_poses.view(), |p| p.view());
                let skip = poses.nrows() - s_poses.nrows();
                let p = model.predict_sequence(poses)?;
                let hs: Vec<Vec<f64>> = p.frames[skip..]
                    .iter()
                    .map(|fr| match fr.node {
                        Some(node) => shared::normalised_histogram(labels, node),
                        None => vec![0.0; c],
                    })
                    .collect();
                let mut sum = vec![0.0; c];
                let mut wins = Vec::with_capacity(hs.len());
                for t in 0..hs.len() {
                    let mut acc = vec![0.0; c];
                    for h in &hs[t.saturating_sub(w - 1)..=t] {
                        for k in 0..c {
                            acc[k] += h[k];
                        }
                    }
                    for k in 0..c {
                        sum[k] += hs[t][k];
                    }
                    wins.push(acc);
                }
                per_seq_w.push(wins);
                per_seq_s.push(sum);
            }
            windowed.push(per_seq_w);
            summed.push(per_seq_s);
        }
        for (si, s) in test.iter().enumerate() {
            let frames = windowed[0][si].len();
            for t in 0..frames {
                let mut ens = vec![0.0; c];
                for m in 0..n {
                    frame[m].add(s.label, argmax(&windowed[m][si][t]));
                    for k in 0..c {
                        ens[k] += windowed[m][si][t][k];
                    }
                }
                frame[n].add(s.label, argmax(&ens));
            }
            let mut ens = vec![0.0; c];
            for m in 0..n {
                seq[m].add(s.label, argmax(&summed[m][si]));
                for k in 0..c {
                    ens[k] += summed[m][si][k];
                }
            }
            seq[n].add(s.label, argmax(&ens));
        }
    }
    println!("| model | F per frame (w {w}) | sequence accuracy |");
    println!("| --- | --- | --- |");
    for m in 0..=n {
        let name = if m < n {
            format!(
                "`{}` seed {}{}",
                members[m].0,
                members[m].1,
                if members[m].2 { ", mirrored input" } else { "" }
            )
        } else {
            format!("ensemble of {n}")
        };
        println!(
            "| {name} | {:.1} | {:.1} |",
            100.0 * frame[m].metrics().f_score,
            100.0 * seq[m].metrics().accuracy
        );
    }
    Ok(())
}
