//! Exploration (issue 10): which UI-PRMD test sequences the hierarchy gets wrong and whether the
//! sequence-level logistic regression gets the same ones wrong. Trains one candidate (`SPEC`, default
//! the grid's last) on subjects 1-7 and tests on 8-10; prints the sequence confusions.
//!
//! `SOM_DATASETS=... cargo run --release -p bench-eval --example seq_errors`

use bench_eval::protocols::recognition::{prepare, Encoding};
use bench_eval::protocols::recognition_probes::sequence_linear;
use bench_eval::protocols::Context;
use hierarchy::metrics::ConfusionMatrix;
use hierarchy::select::{candidates, evaluate_candidate, LabelledSequence, DEFAULT_GRID};

fn show(name: &str, c: &ConfusionMatrix) {
    let m = c.metrics();
    println!("{name}: accuracy {:.3}", m.accuracy);
    for (t, row) in c.counts.iter().enumerate() {
        let errs: Vec<String> = row
            .iter()
            .enumerate()
            .filter(|&(p, &n)| p != t && n > 0)
            .map(|(p, &n)| format!("{} x{n}", c.classes[p]))
            .collect();
        if !errs.is_empty() {
            println!("  {} -> {}", c.classes[t], errs.join(", "));
        }
    }
}

fn main() -> anyhow::Result<()> {
    let ctx = Context::exploration();
    let dir = ctx
        .dataset_dir(datasets::DatasetId::UiPrmd)
        .ok_or_else(|| anyhow::anyhow!("needs UI-PRMD (SOM_DATASETS)"))?;
    let ds = datasets::ui_prmd::load(&dir)?;
    let (classes, seqs) = prepare(&ds.sequences, Encoding::Joints, &|_| true)?;
    let train: Vec<&LabelledSequence> = seqs.iter().filter(|s| s.subject < 8).collect();
    let test: Vec<&LabelledSequence> = seqs.iter().filter(|s| s.subject >= 8).collect();
    let (lin, _, _) = sequence_linear(&classes, &train, &test)?;
    show("logistic", &lin);
    let spec = std::env::var("SPEC").unwrap_or_else(|_| DEFAULT_GRID[0].to_string());
    let mut cand = candidates(
        &hierarchy::ArchitectureConfig::architecture_a(),
        &[spec],
        false,
        7,
    )?
    .remove(0);
    cand.config.readout_neighbours = 5;
    cand.config.frame_window = 121;
    let e = evaluate_candidate(&cand, &classes, &train, &test)?;
    println!("per frame F {:.3}", e.confusion.metrics().f_score);
    show("hierarchy, histograms", &e.sequence_confusion_histograms);
    show("hierarchy, majority", &e.sequence_confusion_majority);
    Ok(())
}
