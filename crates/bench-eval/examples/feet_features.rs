//! Exploration (issue 10): does the frame carry more with the feet? The common 13-joint body drops them;
//! every layout the loaders read has them (ankles or feet). Frame 5-NN (the baselines' k-NN, standardised)
//! on training subjects only: CAD-60 leave one of persons 1-3 out (person 4 never used); UI-PRMD subjects
//! 2, 3, 5, 6 train and 1, 4, 7 validate (8-10, the test subjects, never used). Per-frame F and sequence
//! accuracy (majority) for the 39 hip-relative values and for them plus the two feet (ankle where the
//! layout has one, else foot) relative to the hip centre, 45 values; raw and torso-scaled.
//!
//! `SOM_DATASETS=... cargo run --release -p bench-eval --example feet_features`

use datasets::Sequence;
use hierarchy::select::LabelledSequence;
use ndarray::Array2;

mod shared;

/// The 45 values with both feet: the 39, then the feet relative to the hip centre (a missing foot value
/// keeps the frame before's, 0 at the start).
fn feet(s: &Sequence) -> anyhow::Result<Array2<f64>> {
    let sk = s.skeleton()?;
    let base = features::encode::recognition_joints(&sk)?;
    let l = sk.layout();
    let lf = shared::joint(l, &["left_ankle", "ankle_left", "left_foot", "foot_left"])?;
    let rf = shared::joint(
        l,
        &["right_ankle", "ankle_right", "right_foot", "foot_right"],
    )?;
    let lh = shared::joint(l, &["left_hip", "hip_left", "left_upper_leg"])?;
    let rh = shared::joint(l, &["right_hip", "hip_right", "right_upper_leg"])?;
    let p = sk.positions();
    let n = base.nrows();
    let mut out = Array2::zeros((n, 45));
    let mut last = [0.0; 6];
    for t in 0..n {
        out.row_mut(t)
            .slice_mut(ndarray::s![..39])
            .assign(&base.row(t));
        for (k, f) in [lf, rf].iter().enumerate() {
            for c in 0..3 {
                let hip = 0.5 * (p[[t, lh, c]] + p[[t, rh, c]]);
                let v = p[[t, *f, c]] - hip;
                if v.is_finite() {
                    last[3 * k + c] = v;
                }
                out[[t, 39 + 3 * k + c]] = last[3 * k + c];
            }
        }
    }
    Ok(out)
}

/// Every value of a frame divided by the neck's distance from the hip centre (what
/// `hierarchy::scaling::torso_scale_frame` does to the 39 values), the feet too.
fn torso(p: &Array2<f64>) -> Array2<f64> {
    let mut out = p.clone();
    for mut r in out.rows_mut() {
        let torso = (r[3] * r[3] + r[4] * r[4] + r[5] * r[5]).sqrt();
        if torso > 1e-9 {
            r.iter_mut().for_each(|v| *v /= torso);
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
    for (enc, use_feet, scale) in [
        ("39 values", false, false),
        ("39 + feet", true, false),
        ("torso 39", false, true),
        ("torso 39 + feet", true, true),
    ] {
        let (f, acc) = shared::knn_beside(classes, seqs, folds, &|s, feet| {
            let p = if use_feet {
                feet.clone()
            } else {
                s.poses.clone()
            };
            if scale {
                torso(&p)
            } else {
                p
            }
        })?;
        println!("{name}, {enc}: F per frame {f:.1}, sequence accuracy {acc:.1}");
    }
    Ok(())
}

fn main() -> anyhow::Result<()> {
    shared::on_both_beside(&feet, &run)
}
