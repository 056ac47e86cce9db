//! Exploration (issue 10): the 39 hip-relative values drop where the body is, so a frame cannot tell
//! standing from walking or sitting down from bending, except through the limbs. Does the hip centre's
//! own motion help? Frame 5-NN (the baselines' k-NN, standardised) on training subjects only: CAD-60
//! leave one of persons 1-3 out (person 4 never used); UI-PRMD subjects 2, 3, 5, 6 train and 1, 4, 7
//! validate. The base frame is what the chosen candidates read (torso-scaled 39 values, both hands
//! relative to the head, each joint's speed over 5 frames); the hip centre's displacement over the last
//! 5 frames, or from its mean over the last 61 frames, is appended (divided by the frame's torso length,
//! causal, so a live stream could compute it).
//!
//! `SOM_DATASETS=... cargo run --release -p bench-eval --example hip_motion`

use datasets::Sequence;
use hierarchy::select::LabelledSequence;
use ndarray::Array2;

mod shared;

/// The hip centre (the mean of the two hips) of every frame, absolute (a missing value keeps the frame
/// before's, 0 at the start).
fn hip_centre(s: &Sequence) -> anyhow::Result<Array2<f64>> {
    let sk = s.skeleton()?;
    let l = sk.layout();
    let lh = shared::joint(l, &["left_hip", "hip_left", "left_upper_leg"])?;
    let rh = shared::joint(l, &["right_hip", "hip_right", "right_upper_leg"])?;
    let p = sk.positions();
    let n = p.shape()[0];
    let mut out = Array2::zeros((n, 3));
    let mut last = [0.0; 3];
    for t in 0..n {
        for c in 0..3 {
            let v = 0.5 * (p[[t, lh, c]] + p[[t, rh, c]]);
            if v.is_finite() {
                last[c] = v;
            }
            out[[t, c]] = last[c];
        }
    }
    Ok(out)
}

/// The base frame with the hip centre's motion appended: its displacement over `lag` frames (`lag` > 0)
/// or from its mean over the last `w` frames, divided by the frame's torso length.
fn with_hip(p: &Array2<f64>, hip: &Array2<f64>, lag: usize, w: usize) -> Array2<f64> {
    let b = shared::candidate_frame(p);
    let n = b.nrows().min(hip.nrows());
    let d = b.ncols();
    let mut out = Array2::zeros((n, d + 3));
    for i in 0..n {
        for j in 0..d {
            out[[i, j]] = b[[i, j]];
        }
        let torso = (p[[i, 3]].powi(2) + p[[i, 4]].powi(2) + p[[i, 5]].powi(2))
            .sqrt()
            .max(1e-9);
        for c in 0..3 {
            let v = if lag > 0 {
                hip[[i, c]] - hip[[i.saturating_sub(lag), c]]
            } else {
                let a = (i + 1).saturating_sub(w);
                hip[[i, c]] - (a..=i).map(|f| hip[[f, c]]).sum::<f64>() / (i + 1 - a) as f64
            };
            out[[i, d + c]] = v / torso;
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
    for (enc, lag, w) in [
        ("base (what the hierarchy reads)", usize::MAX, 0),
        ("+ hip displacement over 5 frames", 5, 0),
        ("+ hip displacement over 15 frames", 15, 0),
        ("+ hip offset from its 61-frame mean", 0, 61),
    ] {
        let (f, acc) = shared::knn_beside(classes, seqs, folds, &|s, hip| {
            if lag == usize::MAX {
                shared::candidate_frame(&s.poses)
            } else {
                with_hip(&s.poses, hip, lag, w)
            }
        })?;
        println!("| {enc} | {f:.1} | {acc:.1} |");
    }
    Ok(())
}

fn main() -> anyhow::Result<()> {
    shared::on_both_beside(&hip_centre, &run)
}
