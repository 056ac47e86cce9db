//! Exploration of frame encodings on CAD-60's training persons (issue 10): frame 5-NN, leave one of
//! persons 1-3 out (person 4, the test person, never takes part), for several transforms of the
//! 39-value hip-relative joints. Prints per-frame F and sequence accuracy (majority) per transform.
//!
//! `SOM_DATASETS=... cargo run --release -p bench-eval --example frame_features`

use bench_eval::protocols::recognition::{cad60, Encoding};
use bench_eval::protocols::recognition_probes::frame_knn;
use bench_eval::protocols::Context;
use hierarchy::metrics::ConfusionMatrix;
use hierarchy::select::LabelledSequence;
use ndarray::Array2;

type Transform = fn(&Array2<f64>) -> Array2<f64>;

fn torso(p: &Array2<f64>) -> Array2<f64> {
    hierarchy::scaling::torso_scaled(p.view())
}

/// Rotation about the y axis taking the (x, z) direction of joints a -> b onto +x.
fn yaw_by(p: &Array2<f64>, a: usize, b: usize, per_sequence: bool) -> Array2<f64> {
    let mut out = torso(p);
    let angle = |r: ndarray::ArrayView1<f64>| {
        let (dx, dz) = (r[3 * b] - r[3 * a], r[3 * b + 2] - r[3 * a + 2]);
        (dx, dz)
    };
    let (mut sx, mut sz) = (0.0, 0.0);
    for r in out.rows() {
        let (dx, dz) = angle(r);
        let n = (dx * dx + dz * dz).sqrt().max(1e-12);
        sx += dx / n;
        sz += dz / n;
    }
    for mut r in out.rows_mut() {
        let (dx, dz) = if per_sequence {
            (sx, sz)
        } else {
            angle(r.view())
        };
        let n = (dx * dx + dz * dz).sqrt();
        if n < 1e-9 {
            continue;
        }
        let (c, s) = (dx / n, dz / n);
        for j in 0..13 {
            let (x, z) = (r[3 * j], r[3 * j + 2]);
            r[3 * j] = x * c + z * s;
            r[3 * j + 2] = -x * s + z * c;
        }
    }
    out
}

// COMMON13: 0 head, 1 neck, 2 torso, 3 l-shoulder, 4 l-elbow, 5 l-hand, 6 r-shoulder, 7 r-elbow,
// 8 r-hand, 9 l-hip, 10 l-knee, 11 r-hip, 12 r-knee.
fn yaw_hips_frame(p: &Array2<f64>) -> Array2<f64> {
    yaw_by(p, 11, 9, false)
}
fn yaw_hips_seq(p: &Array2<f64>) -> Array2<f64> {
    yaw_by(p, 11, 9, true)
}
fn yaw_shoulders_frame(p: &Array2<f64>) -> Array2<f64> {
    yaw_by(p, 6, 3, false)
}
fn yaw_shoulders_seq(p: &Array2<f64>) -> Array2<f64> {
    yaw_by(p, 6, 3, true)
}

/// Torso-scaled joints plus both hands and elbows relative to the head (12 values).
fn head_relative(p: &Array2<f64>) -> Array2<f64> {
    let t = torso(p);
    let mut out = Array2::zeros((t.nrows(), 39 + 12));
    for (i, r) in t.rows().into_iter().enumerate() {
        for j in 0..39 {
            out[[i, j]] = r[j];
        }
        for (k, &joint) in [4usize, 5, 7, 8].iter().enumerate() {
            for c in 0..3 {
                out[[i, 39 + 3 * k + c]] = r[3 * joint + c] - r[c];
            }
        }
    }
    out
}

/// Torso-scaled joints plus each joint's speed |P_t - P_{t-lag}| (13 values, scaled by `w`
/// after standardisation would undo it, so repeated or not: `w` < 1 drops the speeds of the legs).
fn speeds(p: &Array2<f64>, lag: usize, w: f64) -> Array2<f64> {
    let t = torso(p);
    let n = t.nrows();
    let joints: Vec<usize> = if w < 1.0 {
        vec![4, 5, 7, 8]
    } else {
        (0..13).collect()
    };
    let mut out = Array2::zeros((n, 39 + joints.len()));
    for i in 0..n {
        let f = i.saturating_sub(lag);
        for j in 0..39 {
            out[[i, j]] = t[[i, j]];
        }
        for (k, &j) in joints.iter().enumerate() {
            let d: f64 = (0..3)
                .map(|c| (t[[i, 3 * j + c]] - t[[f, 3 * j + c]]).powi(2))
                .sum();
            out[[i, 39 + k]] = d.sqrt();
        }
    }
    out
}

/// Torso-scaled joints plus the standard deviation of each hand coordinate over the last `w` frames.
fn spread(p: &Array2<f64>, w: usize) -> Array2<f64> {
    let t = torso(p);
    let n = t.nrows();
    let cols = [15usize, 16, 17, 24, 25, 26];
    let mut out = Array2::zeros((n, 39 + cols.len()));
    for i in 0..n {
        let a = (i + 1).saturating_sub(w);
        for j in 0..39 {
            out[[i, j]] = t[[i, j]];
        }
        for (k, &c) in cols.iter().enumerate() {
            let m = (a..=i).map(|f| t[[f, c]]).sum::<f64>() / (i + 1 - a) as f64;
            let v = (a..=i).map(|f| (t[[f, c]] - m).powi(2)).sum::<f64>() / (i + 1 - a) as f64;
            out[[i, 39 + k]] = v.sqrt();
        }
    }
    out
}

/// What the hierarchy's chosen candidate reads: torso-scaled joints, each joint's speed over 5 frames
/// and both hands relative to the head.
fn speeds_hands(p: &Array2<f64>) -> Array2<f64> {
    join(&speeds(p, 5, 1.0), &head_hands(p), 39)
}

/// Torso-scaled joints plus each joint's speed over `lag` frames averaged over the last `w` frames
/// (13 values: how much each joint has been moving lately).
fn mean_speed(p: &Array2<f64>, lag: usize, w: usize) -> Array2<f64> {
    let s = speeds(p, lag, 1.0);
    let n = s.nrows();
    let mut out = Array2::zeros((n, 39 + 13));
    for i in 0..n {
        let a = (i + 1).saturating_sub(w);
        for j in 0..39 {
            out[[i, j]] = s[[i, j]];
        }
        for j in 0..13 {
            out[[i, 39 + j]] = (a..=i).map(|f| s[[f, 39 + j]]).sum::<f64>() / (i + 1 - a) as f64;
        }
    }
    out
}

/// Torso-scaled frames t, t - s and t - 2s side by side (clamped at the first frame).
fn window(p: &Array2<f64>, stride: usize) -> Array2<f64> {
    let t = torso(p);
    let n = t.nrows();
    let mut out = Array2::zeros((n, 3 * 39));
    for i in 0..n {
        for k in 0..3 {
            let f = i.saturating_sub(k * stride);
            for j in 0..39 {
                out[[i, 39 * k + j]] = t[[f, j]];
            }
        }
    }
    out
}

/// `a` with the columns of `b` from `from` on appended.
fn join(a: &Array2<f64>, b: &Array2<f64>, from: usize) -> Array2<f64> {
    ndarray::concatenate(
        ndarray::Axis(1),
        &[a.view(), b.slice(ndarray::s![.., from..])],
    )
    .unwrap()
}

/// Torso-scaled joints plus both hands relative to the head (6 values).
fn head_hands(p: &Array2<f64>) -> Array2<f64> {
    let h = head_relative(p);
    let mut out = h.slice(ndarray::s![.., 0..45]).to_owned();
    for i in 0..out.nrows() {
        for c in 0..3 {
            out[[i, 39 + c]] = h[[i, 42 + c]];
            out[[i, 42 + c]] = h[[i, 48 + c]];
        }
    }
    out
}

/// Torso-scaled joints with the arm joints' values repeated (twice their weight in a distance).
fn arms_twice(p: &Array2<f64>) -> Array2<f64> {
    let t = torso(p);
    let arms = [4usize, 5, 7, 8];
    let mut out = Array2::zeros((t.nrows(), 39 + 12));
    for (i, r) in t.rows().into_iter().enumerate() {
        for j in 0..39 {
            out[[i, j]] = r[j];
        }
        for (k, &joint) in arms.iter().enumerate() {
            for c in 0..3 {
                out[[i, 39 + 3 * k + c]] = r[3 * joint + c];
            }
        }
    }
    out
}

/// Torso-scaled joints plus hand-to-hand and both hands relative to the head (9 values).
fn hand_pairs(p: &Array2<f64>) -> Array2<f64> {
    let h = head_hands(p);
    let t = torso(p);
    let mut out = Array2::zeros((t.nrows(), 48));
    for i in 0..t.nrows() {
        for j in 0..45 {
            out[[i, j]] = h[[i, j]];
        }
        for c in 0..3 {
            out[[i, 45 + c]] = t[[i, 15 + c]] - t[[i, 24 + c]];
        }
    }
    out
}

/// Torso-scaled joints with upper-body joints only (head, neck, torso, arms).
fn upper(p: &Array2<f64>) -> Array2<f64> {
    let t = torso(p);
    t.slice(ndarray::s![.., 0..27]).to_owned()
}

fn dist3(r: ndarray::ArrayView1<f64>, a: usize, b: usize) -> f64 {
    (0..3)
        .map(|c| (r[3 * a + c] - r[3 * b + c]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Torso-scaled joints plus distances between the hands, each hand and the head, each hand and the
/// torso, each hand and its hip (7 values: invariant to where the body faces).
fn hand_distances(p: &Array2<f64>) -> Array2<f64> {
    let t = torso(p);
    let pairs = [
        (5usize, 8usize),
        (5, 0),
        (8, 0),
        (5, 2),
        (8, 2),
        (5, 9),
        (8, 11),
    ];
    let mut out = Array2::zeros((t.nrows(), 39 + pairs.len()));
    for (i, r) in t.rows().into_iter().enumerate() {
        for j in 0..39 {
            out[[i, j]] = r[j];
        }
        for (k, &(a, b)) in pairs.iter().enumerate() {
            out[[i, 39 + k]] = dist3(r, a, b);
        }
    }
    out
}

/// Torso-scaled joints plus the cosine of each elbow's and each shoulder's angle (4 values).
fn arm_angles(p: &Array2<f64>) -> Array2<f64> {
    let t = torso(p);
    // (vertex, one end, other end)
    let triples = [(4usize, 3usize, 5usize), (7, 6, 8), (3, 2, 4), (6, 2, 7)];
    let mut out = Array2::zeros((t.nrows(), 39 + triples.len()));
    for (i, r) in t.rows().into_iter().enumerate() {
        for j in 0..39 {
            out[[i, j]] = r[j];
        }
        for (k, &(v, a, b)) in triples.iter().enumerate() {
            let u: Vec<f64> = (0..3).map(|c| r[3 * a + c] - r[3 * v + c]).collect();
            let w: Vec<f64> = (0..3).map(|c| r[3 * b + c] - r[3 * v + c]).collect();
            let nu = u.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-9);
            let nw = w.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-9);
            out[[i, 39 + k]] = (0..3).map(|c| u[c] * w[c]).sum::<f64>() / (nu * nw);
        }
    }
    out
}

fn main() -> anyhow::Result<()> {
    let ctx = Context::exploration();
    let data = cad60(&ctx, Encoding::Joints)?;
    anyhow::ensure!(data.real, "needs the real CAD-60 (SOM_DATASETS)");
    let transforms: Vec<(&str, Transform, bool)> = vec![
        ("raw", |p| p.clone(), false),
        ("torso", torso, false),
        ("torso+mirror", torso, true),
        ("yaw hips / frame", yaw_hips_frame, false),
        ("yaw hips / sequence", yaw_hips_seq, false),
        ("yaw shoulders / frame", yaw_shoulders_frame, false),
        ("yaw shoulders / sequence", yaw_shoulders_seq, false),
        ("yaw hips / frame + mirror", yaw_hips_frame, true),
        ("yaw shoulders / sequence + mirror", yaw_shoulders_seq, true),
        ("torso + head-relative arms", head_relative, false),
        ("torso upper body", upper, false),
        ("torso + head-relative arms + mirror", head_relative, true),
        (
            "torso + joint speeds lag 5 + mirror",
            |p| speeds(p, 5, 1.0),
            true,
        ),
        (
            "torso + joint speeds lag 5 x0.5 + mirror",
            |p| speeds(p, 5, 0.5),
            true,
        ),
        (
            "torso + joint speeds lag 10 + mirror",
            |p| speeds(p, 10, 1.0),
            true,
        ),
        ("torso + hand spread 15 + mirror", |p| spread(p, 15), true),
        (
            "combo: speeds lag 5 + head-relative hands + mirror",
            speeds_hands,
            true,
        ),
        (
            "combo: speeds lag 5 + hand spread 15 + mirror",
            |p| join(&speeds(p, 5, 1.0), &spread(p, 15), 39),
            true,
        ),
        (
            "combo: speeds lag 5 + head-relative hands + hand spread 15 + mirror",
            |p| join(&speeds_hands(p), &spread(p, 15), 39),
            true,
        ),
        (
            "combo: speeds lag 5 + head-relative hands + hand spread 31 + mirror",
            |p| join(&speeds_hands(p), &spread(p, 31), 39),
            true,
        ),
        (
            "combo: speeds lag 5 + head-relative hands + mean speed 31 + mirror",
            |p| join(&speeds_hands(p), &mean_speed(p, 5, 31), 39),
            true,
        ),
        ("torso + hand spread 31 + mirror", |p| spread(p, 31), true),
        ("torso window 3 stride 1 + mirror", |p| window(p, 1), true),
        ("torso window 3 stride 4 + mirror", |p| window(p, 4), true),
        ("torso window 3 stride 8 + mirror", |p| window(p, 8), true),
        ("torso window 3 stride 15 + mirror", |p| window(p, 15), true),
        ("torso + head-relative hands + mirror", head_hands, true),
        ("torso, arms x2 + mirror", arms_twice, true),
        ("torso + hand-hand + head-hands + mirror", hand_pairs, true),
        (
            "combo: speeds lag 5 + head-relative hands + hand distances + mirror",
            |p| join(&speeds_hands(p), &hand_distances(p), 39),
            true,
        ),
        (
            "combo: speeds lag 5 + head-relative hands + arm angles + mirror",
            |p| join(&speeds_hands(p), &arm_angles(p), 39),
            true,
        ),
    ];
    let only: Option<String> = std::env::var("ONLY").ok();
    for (name, f, mirror) in transforms {
        if only.as_ref().is_some_and(|o| !name.contains(o.as_str())) {
            continue;
        }
        let seqs: Vec<LabelledSequence> = data
            .sequences
            .iter()
            .filter(|s| s.subject != 4)
            .cloned()
            .collect();
        let mut frame = ConfusionMatrix::new(&data.classes);
        let mut seq = ConfusionMatrix::new(&data.classes);
        let mut per = Vec::new();
        for held in 1..=3u32 {
            let mut train: Vec<LabelledSequence> =
                seqs.iter().filter(|s| s.subject != held).cloned().collect();
            if mirror {
                let m: Vec<LabelledSequence> = train
                    .iter()
                    .map(|s| LabelledSequence {
                        poses: features::encode::mirrored(&s.poses),
                        ..s.clone()
                    })
                    .collect();
                train.extend(m);
            }
            let apply = |s: &LabelledSequence| LabelledSequence {
                poses: f(&s.poses),
                ..s.clone()
            };
            let train: Vec<LabelledSequence> = train.iter().map(apply).collect();
            let test: Vec<LabelledSequence> = seqs
                .iter()
                .filter(|s| s.subject == held)
                .map(apply)
                .collect();
            let test: Vec<&LabelledSequence> = test.iter().collect();
            let tr: Vec<&LabelledSequence> = train.iter().collect();
            let (f1, s1) = frame_knn(&data.classes, &tr, &test, 2)?;
            per.push(f1.metrics().f_score * 100.0);
            frame.merge(&f1);
            seq.merge(&s1);
        }
        println!(
            "{name:40} pooled F {:5.1}  per-fold F {:5.1} {:5.1} {:5.1}  seq acc {:5.1}",
            frame.metrics().f_score * 100.0,
            per[0],
            per[1],
            per[2],
            seq.metrics().accuracy * 100.0
        );
        if std::env::var("CLASSES").is_ok() {
            let m = frame.metrics();
            let line: Vec<String> = m
                .per_class
                .iter()
                .map(|c| format!("{} {:.0}", &c.class[..c.class.len().min(12)], c.f1 * 100.0))
                .collect();
            println!("    {}", line.join(" | "));
        }
    }
    Ok(())
}
