//! Exploration (issue 10): the feet and the hip centre's own motion together, appended to what the
//! chosen candidates read (torso-scaled 39 values, both hands relative to the head, each joint's speed
//! over 5 frames). Frame 5-NN (the baselines' k-NN, standardised) on training subjects only: CAD-60
//! leave one of persons 1-3 out (person 4 never used); UI-PRMD subjects 2, 3, 5, 6 train and 1, 4, 7
//! validate. The feet (ankle where the layout has one, else foot) are taken relative to the hip centre,
//! the hip centre's displacement over the last 15 frames is causal; both are divided by the frame's
//! torso length.
//!
//! `SOM_DATASETS=... cargo run --release -p bench-eval --example feet_hip`

use datasets::Sequence;
use features::layout::common;
use hierarchy::select::LabelledSequence;
use ndarray::Array2;

mod shared;

/// Per frame: the hip centre, the left foot and the right foot (`features::Layout::feet`: the ankles
/// where the layout has them), absolute (9 values; a missing value keeps the frame before's, 0 at the
/// start).
fn hip_and_feet(s: &Sequence) -> anyhow::Result<Array2<f64>> {
    let sk = s.skeleton()?;
    let l = sk.layout();
    let map = l.to_common13();
    let (lh, rh) = (map[common::LEFT_HIP], map[common::RIGHT_HIP]);
    let [lf, rf] = l
        .feet()
        .ok_or_else(|| anyhow::anyhow!("layout {} has no feet", l.name()))?;
    let p = sk.positions();
    let n = p.shape()[0];
    let mut out = Array2::zeros((n, 9));
    let mut last = [0.0; 9];
    for t in 0..n {
        for c in 0..3 {
            let v = [
                0.5 * (p[[t, lh, c]] + p[[t, rh, c]]),
                p[[t, lf, c]],
                p[[t, rf, c]],
            ];
            for (k, x) in v.into_iter().enumerate() {
                if x.is_finite() {
                    last[3 * k + c] = x;
                }
                out[[t, 3 * k + c]] = last[3 * k + c];
            }
        }
    }
    Ok(out)
}

fn encode(p: &Array2<f64>, e: &Array2<f64>, feet: bool, hip_lag: usize) -> Array2<f64> {
    let b = shared::candidate_frame(p);
    let n = b.nrows().min(e.nrows());
    let d = b.ncols();
    let extra = if feet { 6 } else { 0 } + if hip_lag > 0 { 3 } else { 0 };
    let mut out = Array2::zeros((n, d + extra));
    for i in 0..n {
        for j in 0..d {
            out[[i, j]] = b[[i, j]];
        }
        let torso = (p[[i, 3]].powi(2) + p[[i, 4]].powi(2) + p[[i, 5]].powi(2))
            .sqrt()
            .max(1e-9);
        let mut k = d;
        if feet {
            for f in 1..3 {
                for c in 0..3 {
                    out[[i, k]] = (e[[i, 3 * f + c]] - e[[i, c]]) / torso;
                    k += 1;
                }
            }
        }
        if hip_lag > 0 {
            for c in 0..3 {
                out[[i, k]] = (e[[i, c]] - e[[i.saturating_sub(hip_lag), c]]) / torso;
                k += 1;
            }
        }
    }
    out
}

fn run(
    name: &str,
    classes: &[String],
    seqs: &[(LabelledSequence, Array2<f64>)],
    folds: &[Vec<u32>],
) -> anyhow::Result<()> {
    shared::print_encoding_table_head(name);
    for (enc, feet, lag) in [
        ("base (what the hierarchy reads)", false, 0),
        ("+ feet", true, 0),
        ("+ hip displacement over 15 frames", false, 15),
        ("+ feet + hip displacement over 15 frames", true, 15),
    ] {
        let (f, acc) =
            shared::knn_beside(classes, seqs, folds, &|s, e| encode(&s.poses, e, feet, lag))?;
        println!("| {enc} | {f:.1} | {acc:.1} |");
    }
    Ok(())
}

fn main() -> anyhow::Result<()> {
    shared::on_both_beside(&hip_and_feet, &run)
}
