//! Exploration (issue 10): does a frame that carries how the whole body has moved lately (each joint
//! coordinate's spread or range over the last W frames, causal) tell short movements apart better than
//! the hands' spread alone? The sequence-level logistic regression wins on UI-PRMD with a repetition's
//! spread and range; this asks whether a causal, streaming-friendly window of the same statistics helps
//! a frame classifier. Frame 5-NN (the baselines' k-NN, standardised) on training subjects only: CAD-60
//! leave one of persons 1-3 out (person 4 never used); UI-PRMD subjects 2, 3, 5, 6 train and 1, 4, 7
//! validate. The base frame is what the hierarchy's chosen candidates read: the torso-scaled 39 values,
//! both hands relative to the head and each joint's speed over 5 frames.
//!
//! `SOM_DATASETS=... DATA=cad60|ui-prmd cargo run --release -p bench-eval --example body_spread`

use bench_eval::protocols::Context;
use hierarchy::select::LabelledSequence;
use ndarray::Array2;

mod shared;

/// The base frame with, for each of the torso-scaled columns `cols`, a statistic of the last `w`
/// frames (the frame itself included): the standard deviation, or the range (max - min).
fn with_window(p: &Array2<f64>, cols: &[usize], w: usize, range: bool) -> Array2<f64> {
    let b = shared::candidate_frame(p);
    let n = b.nrows();
    let d = b.ncols();
    let mut out = Array2::zeros((n, d + cols.len()));
    out.slice_mut(ndarray::s![.., ..d]).assign(&b);
    for i in 0..n {
        let a = (i + 1).saturating_sub(w);
        for (k, &c) in cols.iter().enumerate() {
            let v: Vec<f64> = (a..=i).map(|f| b[[f, c]]).collect();
            out[[i, d + k]] = if range {
                let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
                hi - lo
            } else {
                let m = v.iter().sum::<f64>() / v.len() as f64;
                (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
            };
        }
    }
    out
}

fn main() -> anyhow::Result<()> {
    let ctx = Context::exploration();
    let which = std::env::var("DATA").unwrap_or_else(|_| "ui-prmd".into());
    let (classes, seqs) = shared::training_sequences(&ctx, &which)?;
    let folds = shared::folds_of(&which, &[&[1, 4, 7]]);
    let hands: Vec<usize> = vec![15, 16, 17, 24, 25, 26];
    let body: Vec<usize> = (0..39).collect();
    type Encode = Box<dyn Fn(&Array2<f64>) -> Array2<f64>>;
    let encodings: Vec<(String, Encode)> = vec![
        (
            "base (what the hierarchy reads)".into(),
            Box::new(shared::candidate_frame),
        ),
        ("+ hand spread 15".into(), {
            let h = hands.clone();
            Box::new(move |p| with_window(p, &h, 15, false))
        }),
        ("+ body spread 15".into(), {
            let b = body.clone();
            Box::new(move |p| with_window(p, &b, 15, false))
        }),
        ("+ body spread 31".into(), {
            let b = body.clone();
            Box::new(move |p| with_window(p, &b, 31, false))
        }),
        ("+ body range 31".into(), {
            let b = body.clone();
            Box::new(move |p| with_window(p, &b, 31, true))
        }),
        ("+ body range 61".into(), {
            let b = body.clone();
            Box::new(move |p| with_window(p, &b, 61, true))
        }),
    ];
    println!("| {which}: frame encoding | F per frame | sequence accuracy (majority) |");
    println!("| --- | --- | --- |");
    for (name, f) in &encodings {
        let prepared: Vec<LabelledSequence> = seqs
            .iter()
            .map(|s| LabelledSequence {
                poses: f(&s.poses),
                ..s.clone()
            })
            .collect();
        let (fr, sq) = shared::frame_knn_over_folds(&classes, &prepared, &folds)?;
        println!("| {name} | {fr:.1} | {sq:.1} |");
    }
    Ok(())
}
