//! Exploration (issue 10, section 5): GWR against GNG at the architecture the CAD-60 protocol chooses
//! (not the chapter's preset, which `cad60-gwr-vs-gng` compares), on a validation split of the training
//! persons only (CAD-60: persons 1-3, `VAL` of them validates, 3 by default; person 4 never used). The
//! candidate `SPEC` trained with its GWR layers, then with every layer a GNG capped at the count its GWR
//! layer reached and inserting often enough to reach it in about half of its training
//! (`bench_eval::protocols::recognition::gng_at_counts`, what the protocol's "GNG at the GWR's node
//! counts" row does): only the learning rule differs. Prints each one's nodes, training time, F per frame
//! and sequence accuracy with readout k 1 and the window `W` (121 by default).
//!
//! `SOM_DATASETS=... DATA=cad60 [VAL=3] [SPEC=...] [W=121] cargo run --release -p bench-eval --example gng_matched`

use bench_eval::protocols::recognition::gng_at_counts;
use bench_eval::protocols::Context;
use hierarchy::select::{evaluate_candidate, Candidate, LabelledSequence};

mod shared;

fn main() -> anyhow::Result<()> {
    let ctx = Context::exploration();
    let which = std::env::var("DATA").unwrap_or_else(|_| "cad60".into());
    let val: u32 = std::env::var("VAL")
        .unwrap_or_else(|_| "3".into())
        .parse()?;
    let w: usize = std::env::var("W")
        .unwrap_or_else(|_| "121".into())
        .parse()?;
    let (classes, seqs) = shared::training_sequences(&ctx, &which)?;
    let (test, train): (Vec<&LabelledSequence>, Vec<&LabelledSequence>) =
        seqs.iter().partition(|s| s.subject == val);
    let gwr = shared::spec_candidate()?.with_readout((1, w));
    let e = evaluate_candidate(&gwr, &classes, &train, &test)?;
    let gng = Candidate {
        name: format!("{} (GNG at the GWR's counts)", gwr.name),
        config: gng_at_counts(&gwr.config, &e.nodes, e.train_frames),
        ..gwr.clone()
    };
    let g = evaluate_candidate(&gng, &classes, &train, &test)?;
    println!("| layers | nodes | training s | F per frame (k 1, w {w}) | sequence accuracy |");
    println!("| --- | --- | --- | --- | --- |");
    for (name, r) in [("GWR", &e), ("GNG at the GWR's node counts", &g)] {
        let nodes: Vec<String> = r.nodes.iter().map(|(l, n)| format!("{l} {n}")).collect();
        println!(
            "| {name} | {} | {:.1} | {:.1} | {:.1} |",
            nodes.join(", "),
            r.train_seconds,
            100.0 * r.confusion.metrics().f_score,
            100.0 * r.sequence_confusion.metrics().accuracy
        );
    }
    Ok(())
}
