//! Exploration (issue 10): how far do subjects turn away from the sensor, and does turning every
//! sequence back (a rotation about the vertical axis that puts the mean hip-and-shoulder line
//! parallel to x) help the frame 5-NN? Training subjects only: CAD-60 leave one of persons 1-3 out;
//! UI-PRMD subjects 2, 3, 5, 6 train and 1, 4, 7 validate.
//!
//! `SOM_DATASETS=... cargo run --release -p bench-eval --example yaw_align`

use bench_eval::protocols::recognition::{prepare, Encoding};
use features::layout::common;
use hierarchy::select::LabelledSequence;
use ndarray::Array2;

mod shared;

/// The right-to-left vector of the hips plus that of the shoulders, (dx, dz), in frame `t`.
fn line(p: &Array2<f64>, t: usize) -> (f64, f64) {
    let r = p.row(t);
    let v = |a: usize, b: usize, c: usize| r[3 * a + c] - r[3 * b + c];
    (
        v(common::LEFT_HIP, common::RIGHT_HIP, 0)
            + v(common::LEFT_SHOULDER, common::RIGHT_SHOULDER, 0),
        v(common::LEFT_HIP, common::RIGHT_HIP, 2)
            + v(common::LEFT_SHOULDER, common::RIGHT_SHOULDER, 2),
    )
}

/// The angle of (dx, dz) from the nearer of +x and -x, radians in (-pi/2, pi/2].
fn deviation(dx: f64, dz: f64) -> f64 {
    let a = dz.atan2(dx);
    let a0 = if dx >= 0.0 { 0.0 } else { std::f64::consts::PI };
    let mut d = a - a0;
    while d > std::f64::consts::PI {
        d -= 2.0 * std::f64::consts::PI;
    }
    while d <= -std::f64::consts::PI {
        d += 2.0 * std::f64::consts::PI;
    }
    d
}

fn rotate_row(r: &mut [f64], theta: f64) {
    let (s, c) = theta.sin_cos();
    for j in 0..r.len() / 3 {
        let (x, z) = (r[3 * j], r[3 * j + 2]);
        r[3 * j] = x * c + z * s;
        r[3 * j + 2] = -x * s + z * c;
    }
}

fn sequence_yaw(p: &Array2<f64>) -> f64 {
    let (mut sx, mut sz) = (0.0, 0.0);
    for t in 0..p.nrows() {
        let (dx, dz) = line(p, t);
        // Fold to the +x side so that a body line near -x adds up rather than cancels.
        let (dx, dz) = if dx < 0.0 { (-dx, -dz) } else { (dx, dz) };
        sx += dx;
        sz += dz;
    }
    deviation(sx, sz)
}

fn aligned(p: &Array2<f64>, per_frame: bool) -> Array2<f64> {
    let mut out = p.clone();
    let whole = sequence_yaw(p);
    for t in 0..out.nrows() {
        let theta = if per_frame {
            let (dx, dz) = line(p, t);
            deviation(dx, dz)
        } else {
            whole
        };
        rotate_row(out.row_mut(t).as_slice_mut().unwrap(), theta);
    }
    out
}

fn run(
    name: &str,
    classes: &[String],
    seqs: &[LabelledSequence],
    folds: &[Vec<u32>],
) -> anyhow::Result<()> {
    let mut subjects: Vec<u32> = seqs.iter().map(|s| s.subject).collect();
    subjects.sort();
    subjects.dedup();
    for sub in &subjects {
        let y: Vec<f64> = seqs
            .iter()
            .filter(|s| s.subject == *sub)
            .map(|s| sequence_yaw(&s.poses).to_degrees())
            .collect();
        let m = y.iter().sum::<f64>() / y.len() as f64;
        let sd = (y.iter().map(|v| (v - m).powi(2)).sum::<f64>() / y.len() as f64).sqrt();
        let (lo, hi) = y
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        println!("{name} subject {sub}: yaw mean {m:.1} sd {sd:.1} range {lo:.1}..{hi:.1} degrees");
    }
    for (what, f) in [("as is", 0), ("sequence yaw", 1), ("per-frame yaw", 2)] {
        let prepared: Vec<LabelledSequence> = seqs
            .iter()
            .map(|s| LabelledSequence {
                poses: match f {
                    0 => s.poses.clone(),
                    1 => aligned(&s.poses, false),
                    _ => aligned(&s.poses, true),
                },
                ..s.clone()
            })
            .collect();
        let (f, acc) = shared::frame_knn_over_folds(classes, &prepared, folds)?;
        println!("{name}, {what}: F per frame {f:.1}, sequence accuracy {acc:.1}");
    }
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let root = datasets::dataset_root().ok_or_else(|| anyhow::anyhow!("SOM_DATASETS"))?;
    let cad = datasets::cad60::load(&root.join("cad60"))?;
    let (c, s) = prepare(&cad.sequences, Encoding::Joints, &|l| {
        l != "still" && !l.eq_ignore_ascii_case("unlabeled")
    })?;
    let s: Vec<LabelledSequence> = s.into_iter().filter(|s| s.subject != 4).collect();
    run("CAD-60", &c, &s, &[vec![1], vec![2], vec![3]])?;
    let ui = datasets::ui_prmd::load(&root.join("ui-prmd"))?;
    let (c, s) = prepare(&ui.sequences, Encoding::Joints, &|_| true)?;
    let s: Vec<LabelledSequence> = s.into_iter().filter(|s| s.subject < 8).collect();
    run("UI-PRMD", &c, &s, &[vec![1, 4, 7]])?;
    Ok(())
}
