//! Exploration (issue 10): a sequence-level readout from the hierarchy's own quantisation. Each
//! sequence becomes, per layer, the normalised histogram of its frames' BMUs (optionally one per
//! temporal third, for phase order); a validation sequence takes the label of its nearest training
//! sequence(s) by L1 distance between those bags. Training subjects only (UI-PRMD: subjects 2, 3, 5,
//! 6 train, 1, 4, 7 validate; CAD-60: persons 1, 2 train, 3 validates, or `VAL=1` etc.).
//!
//! `SOM_DATASETS=... DATA=ui-prmd|cad60 cargo run --release -p bench-eval --example bag_of_nodes`

use bench_eval::protocols::recognition::{cad60, prepare, Encoding};
use bench_eval::protocols::Context;
use hierarchy::select::{candidate_sets, candidates, LabelledSequence, DEFAULT_GRID};
use hierarchy::TrainingSequence;
use som_core::network::GrowingNetwork;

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
    let ctx = Context::exploration();
    let which = std::env::var("DATA").unwrap_or_else(|_| "ui-prmd".into());
    let (classes, seqs, val): (Vec<String>, Vec<LabelledSequence>, Vec<u32>) = if which == "cad60" {
        let d = cad60(&ctx, Encoding::Joints)?;
        let s: Vec<LabelledSequence> = d.sequences.into_iter().filter(|s| s.subject != 4).collect();
        let v = std::env::var("VAL")
            .map(|v| v.parse().unwrap())
            .unwrap_or(3);
        (d.classes, s, vec![v])
    } else {
        let dir = ctx
            .dataset_dir(datasets::DatasetId::UiPrmd)
            .expect("UI-PRMD");
        let ds = datasets::ui_prmd::load(&dir)?;
        let (c, s) = prepare(&ds.sequences, Encoding::Joints, &|_| true)?;
        let s: Vec<LabelledSequence> = s.into_iter().filter(|s| s.subject < 8).collect();
        (c, s, vec![1, 4, 7])
    };
    let train: Vec<&LabelledSequence> = seqs.iter().filter(|s| !val.contains(&s.subject)).collect();
    let test: Vec<&LabelledSequence> = seqs.iter().filter(|s| val.contains(&s.subject)).collect();
    let spec = std::env::var("SPEC").unwrap_or_else(|_| DEFAULT_GRID[0].to_string());
    let cand = candidates(
        &hierarchy::ArchitectureConfig::architecture_a(),
        &[spec],
        false,
        7,
    )?
    .remove(0);
    let (tr, te) = candidate_sets(&cand, &train, &test);
    let ts: Vec<TrainingSequence> = tr
        .iter()
        .map(|s| TrainingSequence::labelled(s.poses.view(), s.label))
        .collect();
    let (model, _) = hierarchy::Hierarchy::train(&cand.config, &classes, &ts, &mut |_| {})?;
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
