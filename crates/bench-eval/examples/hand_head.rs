//! Exploration (issue 10): where the hands are relative to the head in CAD-60's hand-near-head
//! activities, per recording: the mean and the spread of each hand's offset from the head (metres as
//! the loader gives them, hip-relative values).
//!
//! `SOM_DATASETS=... cargo run --release -p bench-eval --example hand_head`

use bench_eval::protocols::recognition::{prepare, Encoding};
use features::layout::common;

fn main() -> anyhow::Result<()> {
    let root = datasets::dataset_root().ok_or_else(|| anyhow::anyhow!("SOM_DATASETS"))?;
    let cad = datasets::cad60::load(&root.join("cad60"))?;
    let (c, s) = prepare(&cad.sequences, Encoding::Joints, &|l| {
        l.contains("phone")
            || l.contains("drinking")
            || l.contains("brushing")
            || l.contains("rinsing")
    })?;
    for q in &s {
        let p = &q.poses;
        let n = p.nrows() as f64;
        let mut line = format!(
            "{:<26} person {} {:>5} frames",
            c[q.label as usize],
            q.subject,
            p.nrows()
        );
        for (name, h) in [("left", common::LEFT_HAND), ("right", common::RIGHT_HAND)] {
            let mut m = [0.0; 3];
            let mut sd = [0.0; 3];
            for t in 0..p.nrows() {
                for k in 0..3 {
                    let v = p[[t, 3 * h + k]] - p[[t, 3 * common::HEAD + k]];
                    m[k] += v / n;
                    sd[k] += v * v / n;
                }
            }
            let sp: f64 = (0..3)
                .map(|k| sd[k] - m[k] * m[k])
                .sum::<f64>()
                .max(0.0)
                .sqrt();
            let dist = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
            line += &format!(
                " | {name} {:+.2} {:+.2} {:+.2} |d| {:.2} sd {:.2}",
                m[0], m[1], m[2], dist, sp
            );
        }
        println!("{line}");
    }
    Ok(())
}
