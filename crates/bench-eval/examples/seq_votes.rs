//! Exploration (issue 10): sequence votes from the top BMUs' label histograms, on a validation split
//! of the training subjects only (UI-PRMD: subjects 2, 3, 5, 6 train, 1, 4, 7 validate; CAD-60:
//! persons 1-3, `VAL` of them validates, 3 by default). Prints the sequence accuracy of each vote.
//!
//! `SOM_DATASETS=... DATA=ui-prmd|cad60 [VAL=1|2|3] [SPEC=...] cargo run --release -p bench-eval --example seq_votes`

use som_core::network::GrowingNetwork;

mod shared;

fn argmax(v: &[f64]) -> usize {
    let mut b = 0;
    for (i, &x) in v.iter().enumerate() {
        if x > v[b] {
            b = i;
        }
    }
    b
}

fn main() -> anyhow::Result<()> {
    let shared::Trained {
        classes,
        test: te,
        model,
        ..
    } = shared::trained_on_validation_split()?;
    let labels = model.labels();
    let c = classes.len();
    let mut prior = vec![0.0; c];
    for n in 0..model.top().network().node_count() {
        for (p, &v) in prior.iter_mut().zip(labels.histogram(n)) {
            *p += v;
        }
    }
    let tp: f64 = prior.iter().sum();
    prior.iter_mut().for_each(|p| *p /= tp);
    println!(
        "prior {:?}",
        prior.iter().map(|p| format!("{p:.3}")).collect::<Vec<_>>()
    );
    let names = [
        "sum h",
        "sum h/prior",
        "sum log(h+0.01)",
        "sum log(h/prior+0.01)",
        "sum h*max h",
        "sum h^2",
        "sum (h-prior)+",
        "max 31-window",
        "sum h*speed",
        "sum h*speed^2",
        "sum h*(speed>median)",
        "sum log(h+0.01)*speed",
    ];
    let mut correct = vec![0usize; names.len()];
    for s in &te {
        let p = model.predict_sequence(s.poses.view())?;
        let hs: Vec<Vec<f64>> = p
            .frames
            .iter()
            .filter_map(|f| f.node)
            .map(|n| shared::normalised_histogram(labels, n))
            .collect();
        let mut votes = vec![vec![0.0; c]; names.len()];
        // Per frame the joints' mean displacement over 5 frames (0 for the first 5).
        let start = s.poses.nrows() - hs.len();
        let speed: Vec<f64> = (start..s.poses.nrows())
            .map(|t| {
                if t < 5 {
                    return 0.0;
                }
                let (a, b) = (s.poses.row(t), s.poses.row(t - 5));
                (0..a.len() / 3)
                    .map(|j| {
                        ((a[3 * j] - b[3 * j]).powi(2)
                            + (a[3 * j + 1] - b[3 * j + 1]).powi(2)
                            + (a[3 * j + 2] - b[3 * j + 2]).powi(2))
                        .sqrt()
                    })
                    .sum::<f64>()
            })
            .collect();
        let mut sorted = speed.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
        for (h, &sp) in hs.iter().zip(&speed) {
            for k in 0..c {
                votes[8][k] += h[k] * sp;
                votes[9][k] += h[k] * sp * sp;
                if sp > median {
                    votes[10][k] += h[k];
                }
                votes[11][k] += (h[k] + 0.01).ln() * sp;
            }
        }
        for h in &hs {
            let mx = h.iter().cloned().fold(0.0, f64::max);
            for k in 0..c {
                votes[0][k] += h[k];
                votes[1][k] += h[k] / prior[k];
                votes[2][k] += (h[k] + 0.01).ln();
                votes[3][k] += (h[k] / prior[k] + 0.01).ln();
                votes[4][k] += h[k] * mx;
                votes[5][k] += h[k] * h[k];
                votes[6][k] += (h[k] - prior[k]).max(0.0);
            }
        }
        let w = 31.min(hs.len().max(1));
        for t0 in 0..hs.len().saturating_sub(w) + 1 {
            let mut sum = vec![0.0; c];
            for h in &hs[t0..(t0 + w).min(hs.len())] {
                for k in 0..c {
                    sum[k] += h[k];
                }
            }
            let m = sum.iter().cloned().fold(0.0, f64::max);
            let a = argmax(&sum);
            votes[7][a] = f64::max(votes[7][a], m);
        }
        for (i, v) in votes.iter().enumerate() {
            if argmax(v) == s.label as usize {
                correct[i] += 1;
            }
        }
    }
    for (n, k) in names.iter().zip(&correct) {
        println!(
            "{n}: {:.1} ({k}/{})",
            100.0 * *k as f64 / te.len() as f64,
            te.len()
        );
    }
    Ok(())
}
