//! Exploration (issue 10): a sequence-level readout from the hierarchy's own quantisation. Each
//! sequence becomes, per layer, the normalised histogram of its frames' BMUs (optionally one per
//! temporal third, for phase order); a validation sequence takes the label of its nearest training
//! sequence(s) by L1 distance between those bags. Training subjects only (UI-PRMD: subjects 2, 3, 5,
//! 6 train, 1, 4, 7 validate; CAD-60: persons 1, 2 train, 3 validates, or `VAL=1` etc.).
//!
//! `SOM_DATASETS=... DATA=ui-prmd|cad60 cargo run --release -p bench-eval --example bag_of_nodes`

use hierarchy::select::LabelledSequence;
use som_core::network::GrowingNetwork;

mod shared;

/// Per layer, `segments` normalised BMU histograms, concatenated.
fn bags(p: &hierarchy::SequencePrediction, sizes: &[usize], segments: usize) -> Vec<Vec<f64>> {
    p.layers
        .iter()
        .zip(sizes)
        .map(|(bmus, &n)| {
            let mut v = vec![0.0; n * segments];
            let len = bmus.len().max(1);
            for (t, b) in bmus.iter().enumerate() {
                let s = (t * segments / len).min(segments - 1);
                v[s * n + b.node] += 1.0;
            }
            for s in 0..segments {
                let tot: f64 = v[s * n..(s + 1) * n].iter().sum();
                if tot > 0.0 {
                    v[s * n..(s + 1) * n].iter_mut().for_each(|x| *x /= tot);
                }
            }
            v
        })
        .collect()
}

fn l1(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum()
}

fn main() -> anyhow::Result<()> {
    let shared::Trained {
        classes,
        train: tr,
        test: te,
        model,
    } = shared::trained_on_validation_split()?;
    let sizes: Vec<usize> = model
        .layers()
        .iter()
        .map(|l| l.network().node_count())
        .collect();
    let names: Vec<String> = model
        .layers()
        .iter()
        .map(|l| l.name().to_string())
        .collect();
    println!("layers {names:?} nodes {sizes:?}");
    let segs = [1usize, 3];
    let predict = |s: &LabelledSequence| model.predict_sequence(s.poses.view());
    let gallery: Vec<(u32, Vec<Vec<Vec<f64>>>)> = tr
        .iter()
        .map(|s| {
            let p = predict(s).unwrap();
            (s.label, segs.iter().map(|&g| bags(&p, &sizes, g)).collect())
        })
        .collect();
    let nl = sizes.len();
    // Variants: (segments index, which layers).
    let mut variants: Vec<(String, usize, Vec<usize>)> = Vec::new();
    for (si, g) in segs.iter().enumerate() {
        for (l, name) in names.iter().enumerate() {
            variants.push((format!("seg{g} {name}"), si, vec![l]));
        }
        variants.push((format!("seg{g} all"), si, (0..nl).collect()));
    }
    let ks = [1usize, 3, 5];
    let mut correct = vec![vec![0usize; ks.len()]; variants.len()];
    let (mut hist_ok, mut maj_ok) = (0, 0);
    for s in &te {
        let p = predict(s)?;
        if p.votes.histograms == Some(s.label) {
            hist_ok += 1;
        }
        if p.votes.majority == Some(s.label) {
            maj_ok += 1;
        }
        let mine: Vec<Vec<Vec<f64>>> = segs.iter().map(|&g| bags(&p, &sizes, g)).collect();
        for (vi, (_, si, ls)) in variants.iter().enumerate() {
            let mut d: Vec<(f64, u32)> = gallery
                .iter()
                .map(|(lab, b)| {
                    (
                        ls.iter().map(|&l| l1(&mine[*si][l], &b[*si][l])).sum(),
                        *lab,
                    )
                })
                .collect();
            d.sort_by(|a, b| a.0.total_cmp(&b.0));
            for (ki, &k) in ks.iter().enumerate() {
                let mut votes = vec![0.0; classes.len()];
                for (dist, lab) in d.iter().take(k) {
                    votes[*lab as usize] += 1.0 / (1e-9 + dist);
                }
                let best = (0..votes.len()).fold(0, |b, i| if votes[i] > votes[b] { i } else { b });
                if best as u32 == s.label {
                    correct[vi][ki] += 1;
                }
            }
        }
    }
    let n = te.len() as f64;
    println!(
        "hierarchy votes: histograms {:.1}, majority {:.1} ({} sequences)",
        100.0 * hist_ok as f64 / n,
        100.0 * maj_ok as f64 / n,
        te.len()
    );
    for (vi, (name, _, _)) in variants.iter().enumerate() {
        let row: Vec<String> = ks
            .iter()
            .zip(&correct[vi])
            .map(|(k, c)| format!("k{k} {:.1}", 100.0 * *c as f64 / n))
            .collect();
        println!("{name}: {}", row.join("  "));
    }
    Ok(())
}
