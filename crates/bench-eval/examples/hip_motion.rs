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

use bench_eval::protocols::recognition::{prepare as prepare_joints, Encoding};
use datasets::Sequence;
use hierarchy::select::LabelledSequence;
use ndarray::Array2;

mod shared;

/// The first of `names` the layout has.
fn joint(layout: features::Layout, names: &[&str]) -> anyhow::Result<usize> {
    names
        .iter()
        .find_map(|n| layout.joint_index(n))
        .ok_or_else(|| anyhow::anyhow!("layout {} has none of {names:?}", layout.name()))
}

/// The hip centre (the mean of the two hips) of every frame, absolute (a missing value keeps the frame
/// before's, 0 at the start).
fn hip_centre(s: &Sequence) -> anyhow::Result<Array2<f64>> {
    let sk = s.skeleton()?;
    let l = sk.layout();
    let lh = joint(l, &["left_hip", "hip_left", "left_upper_leg"])?;
    let rh = joint(l, &["right_hip", "hip_right", "right_upper_leg"])?;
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

/// Torso-scaled 39 values, the hands minus the head (6) and 13 joint speeds over 5 frames.
fn base(p: &Array2<f64>) -> Array2<f64> {
    let t = hierarchy::scaling::torso_scaled(p.view());
    let n = t.nrows();
    let mut out = Array2::zeros((n, 39 + 6 + 13));
    for i in 0..n {
        for j in 0..39 {
            out[[i, j]] = t[[i, j]];
        }
        for (k, hand) in [5usize, 8].into_iter().enumerate() {
            for c in 0..3 {
                out[[i, 39 + 3 * k + c]] = t[[i, 3 * hand + c]] - t[[i, c]];
            }
        }
        let f = i.saturating_sub(5);
        for j in 0..13 {
            let d: f64 = (0..3)
                .map(|c| (t[[i, 3 * j + c]] - t[[f, 3 * j + c]]).powi(2))
                .sum();
            out[[i, 45 + j]] = d.sqrt();
        }
    }
    out
}

/// The base frame with the hip centre's motion appended: its displacement over `lag` frames (`lag` > 0)
/// or from its mean over the last `w` frames, divided by the frame's torso length.
fn with_hip(p: &Array2<f64>, hip: &Array2<f64>, lag: usize, w: usize) -> Array2<f64> {
    let b = base(p);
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
    println!("| {name}: frame encoding | F per frame | sequence accuracy (majority) |");
    println!("| --- | --- | --- |");
    for (enc, lag, w) in [
        ("base (what the hierarchy reads)", usize::MAX, 0),
        ("+ hip displacement over 5 frames", 5, 0),
        ("+ hip displacement over 15 frames", 15, 0),
        ("+ hip offset from its 61-frame mean", 0, 61),
    ] {
        let prepared: Vec<LabelledSequence> = seqs
            .iter()
            .map(|(s, hip)| LabelledSequence {
                poses: if lag == usize::MAX {
                    base(&s.poses)
                } else {
                    with_hip(&s.poses, hip, lag, w)
                },
                ..s.clone()
            })
            .collect();
        let (f, acc) = shared::frame_knn_over_folds(classes, &prepared, folds)?;
        println!("| {enc} | {f:.1} | {acc:.1} |");
    }
    Ok(())
}

/// The class names and, per sequence, its 39-value encoding and its hip centre.
type Prepared = (Vec<String>, Vec<(LabelledSequence, Array2<f64>)>);

fn prepare(
    sequences: &[Sequence],
    keep: &dyn Fn(&str) -> bool,
    subject_ok: &dyn Fn(u32) -> bool,
) -> anyhow::Result<Prepared> {
    let (classes, base) = prepare_joints(sequences, Encoding::Joints, keep)?;
    let mut out = Vec::new();
    for b in base.into_iter().filter(|b| subject_ok(b.subject)) {
        let s = sequences
            .iter()
            .find(|s| s.id == b.id)
            .expect("prepare keeps the ids");
        let hip = hip_centre(s)?;
        out.push((b, hip));
    }
    Ok((classes, out))
}

fn main() -> anyhow::Result<()> {
    let root = datasets::dataset_root().ok_or_else(|| anyhow::anyhow!("SOM_DATASETS"))?;
    let ui = datasets::ui_prmd::load(&root.join("ui-prmd"))?;
    let (c, s) = prepare(&ui.sequences, &|_| true, &|p| p < 8)?;
    run("UI-PRMD subjects 1-7", &c, &s, &[vec![1, 4, 7]])?;
    let cad = datasets::cad60::load(&root.join("cad60"))?;
    let (c, s) = prepare(
        &cad.sequences,
        &|l| l != "still" && !l.eq_ignore_ascii_case("unlabeled"),
        &|p| p != 4,
    )?;
    run("CAD-60 persons 1-3", &c, &s, &[vec![1], vec![2], vec![3]])?;
    Ok(())
}
