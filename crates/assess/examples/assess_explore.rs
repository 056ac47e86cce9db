//! Exploration harness for the assessment protocol (issue 11): single-subject folds with inner folds,
//! many repetition scores computed from the same feedback curves, per movement.
//!
//! `SOM_DATASETS=... cargo run --release -p assess --example assess_explore -- [movements]`
//! Env: SCALING=torso, SEED (default 7).

use assess::{auc, AssessParams, AssessmentModel};
use datasets::exercises::{fold_split, load_ui_prmd, Repetition};
use features::encode::PoseScaling;
use som_core::GrowingNetwork;

/// Dynamic time warping of two sequences of equal-length rows, through the library's one implementation.
fn dtw(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let dim = a.first().or(b.first()).map_or(1, Vec::len);
    assess::trajectory::dtw(&a.concat(), &b.concat(), dim)
}

/// A training repetition's learned trajectories (G^I, baseline) and its curves.
type Ref = (Vec<Vec<f64>>, Vec<Vec<f64>>, Curves);

/// What one model says about one repetition.
#[derive(Clone, Default)]
struct Curves {
    f: Vec<f64>,
    fb: Vec<f64>,
    /// Observed normalised [xp, mw xm] and xp.
    obs: Vec<Vec<f64>>,
    obs_b: Vec<Vec<f64>>,
}

fn observe(model: &AssessmentModel, r: &Repetition) -> Curves {
    let a = model.assess(&r.skeleton).unwrap();
    let poses = features::encode::hip_relative(&r.skeleton, model.params().scaling).unwrap();
    let (p, m) = features::encode::pose_and_motion(poses.view());
    let n = model.normaliser();
    let mw = model.params().motion_weight;
    let mut obs = Vec::new();
    let mut obs_b = Vec::new();
    for t in 0..p.nrows() {
        let mut xp = vec![0.0; 39];
        let mut xm = vec![0.0; 39];
        n.pose.apply(&p.row(t).to_vec(), &mut xp);
        n.motion.apply(&m.row(t).to_vec(), &mut xm);
        let mut v = xp.clone();
        v.extend(xm.iter().map(|x| mw * x));
        obs.push(v);
        obs_b.push(xp);
    }
    Curves {
        f: a.feedback
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .collect(),
        fb: a
            .feedback_baseline
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .collect(),
        obs,
        obs_b,
    }
}

/// The learned trajectory of a training repetition: G^I (and baseline) BMU weights per frame.
fn trajectory(model: &AssessmentModel, c: &Curves) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let pn = model.pose_network();
    let mn = model.motion_network();
    let gi = model.integration_network();
    let gb = model.baseline_network();
    let mw = model.params().motion_weight;
    let mut ps = pn.new_state();
    let mut ms = mn.new_state();
    let mut is = gi.new_state();
    let mut bs = gb.new_state();
    let mut t_i = Vec::new();
    let mut t_b = Vec::new();
    for v in &c.obs {
        let bp = pn.infer(&mut ps, &v[..39]).unwrap().node;
        let xm: Vec<f64> = v[39..].iter().map(|x| x / mw.max(1e-12)).collect();
        let bm = mn.infer(&mut ms, &xm).unwrap().node;
        let mut omega = pn.weight(bp).to_vec();
        omega.extend(mn.weight(bm).iter().map(|x| mw * x));
        let bi = gi.infer(&mut is, &omega).unwrap().node;
        t_i.push(gi.weight(bi).to_vec());
        let bb = gb.infer(&mut bs, pn.weight(bp)).unwrap().node;
        t_b.push(gb.weight(bb).to_vec());
    }
    (t_i, t_b)
}

fn peak(f: &[f64], w: usize) -> f64 {
    assess::peak_windowed(f, w)
}
fn mean(f: &[f64]) -> f64 {
    if f.is_empty() {
        0.0
    } else {
        f.iter().sum::<f64>() / f.len() as f64
    }
}

const SCORES: [&str; 7] = [
    "peak8",
    "peak24",
    "mean",
    "dtw-traj",
    "dtw-tn",
    "dtw-pose",
    "dtw-pose+peak24",
];
/// The scores `scores` computes; the last of [`SCORES`] is fused from two of them afterwards.
const COMPUTED: usize = 6;

/// Appends the fused score: the mean of dtw-pose and peak24, each divided by the largest of its
/// held-out scores (the same held-out repetitions, in the same order), so neither scale dominates.
fn fuse(o: &mut Out) {
    let (d, p) = (5, 1);
    for b in 0..2 {
        let md = o.h[b][d].iter().copied().fold(0.0, f64::max).max(1e-12);
        let mp = o.h[b][p].iter().copied().fold(0.0, f64::max).max(1e-12);
        let held: Vec<f64> = o.h[b][d]
            .iter()
            .zip(&o.h[b][p])
            .map(|(x, y)| 0.5 * (x / md + y / mp))
            .collect();
        let own = 0.5 * (o.s[b][d] / md + o.s[b][p] / mp);
        o.s[b].push(own);
        o.h[b].push(held);
    }
}

/// All scores of one repetition given the model's references (training curves) and frame threshold.
fn scores(c: &Curves, baseline: bool, refs: &[Ref], frame_t: f64) -> Vec<f64> {
    let f = if baseline { &c.fb } else { &c.f };
    let obs = if baseline { &c.obs_b } else { &c.obs };
    let _ = frame_t;
    let dt = refs
        .iter()
        .map(|(ti, tb, _)| dtw(obs, if baseline { tb } else { ti }))
        .fold(f64::INFINITY, f64::min);
    // time-normalised motion: motion times (own length / reference length)
    let dtn = refs
        .iter()
        .map(|(ti, tb, _)| {
            if baseline {
                dtw(obs, tb)
            } else {
                let r = obs.len() as f64 / ti.len().max(1) as f64;
                let o: Vec<Vec<f64>> = obs
                    .iter()
                    .map(|v| {
                        v.iter()
                            .enumerate()
                            .map(|(d, x)| if d >= 39 { x * r } else { *x })
                            .collect()
                    })
                    .collect();
                dtw(&o, ti)
            }
        })
        .fold(f64::INFINITY, f64::min);
    let dp = refs
        .iter()
        .map(|(ti, tb, _)| {
            if baseline {
                dtw(obs, tb)
            } else {
                let o: Vec<Vec<f64>> = obs.iter().map(|v| v[..39].to_vec()).collect();
                let t: Vec<Vec<f64>> = ti.iter().map(|v| v[..39].to_vec()).collect();
                dtw(&o, &t)
            }
        })
        .fold(f64::INFINITY, f64::min);
    vec![peak(f, 8), peak(f, 24), mean(f), dt, dtn, dp]
}

struct Out {
    movement: u32,
    correct: bool,
    /// [baseline][score]
    s: [Vec<f64>; 2],
    /// inner held-out scores [baseline][score] -> values
    h: [Vec<Vec<f64>>; 2],
}

fn run_fold(params: &AssessParams, train: &[&Repetition], test: &[&Repetition]) -> Vec<Out> {
    let seqs: Vec<_> = train.iter().map(|r| r.skeleton.clone()).collect();
    let model = AssessmentModel::fit(params, &seqs, "cm").unwrap();
    // inner folds
    let folds = 3.min(train.len());
    let mut held: [Vec<Vec<f64>>; 2] = [Vec::new(), Vec::new()];
    for q in 0..folds {
        let tr: Vec<_> = seqs
            .iter()
            .enumerate()
            .filter(|(i, _)| i % folds != q)
            .map(|(_, s)| s.clone())
            .collect();
        let inner = AssessmentModel::fit(params, &tr, "cm").unwrap();
        let tr_reps: Vec<&Repetition> = train
            .iter()
            .enumerate()
            .filter(|(i, _)| i % folds != q)
            .map(|(_, r)| *r)
            .collect();
        let refs: Vec<_> = tr_reps
            .iter()
            .map(|r| {
                let c = observe(&inner, r);
                let (a, b) = trajectory(&inner, &c);
                (a, b, c)
            })
            .collect();
        let frame_t: [f64; 2] = [inner_frame_t(&refs, false), inner_frame_t(&refs, true)];
        for (i, r) in train.iter().enumerate() {
            if i % folds == q {
                let c = observe(&inner, r);
                for b in 0..2 {
                    held[b].push(scores(&c, b == 1, &refs, frame_t[b]));
                }
            }
        }
    }
    let refs: Vec<_> = train
        .iter()
        .map(|r| {
            let c = observe(&model, r);
            let (a, b) = trajectory(&model, &c);
            (a, b, c)
        })
        .collect();
    let frame_t = [inner_frame_t(&refs, false), inner_frame_t(&refs, true)];
    let thr: [Vec<Vec<f64>>; 2] = [0, 1].map(|b| {
        (0..COMPUTED)
            .map(|k| held[b].iter().map(|s| s[k]).collect())
            .collect()
    });
    test.iter()
        .map(|r| {
            let c = observe(&model, r);
            Out {
                movement: r.movement,
                correct: r.correct,
                s: [
                    scores(&c, false, &refs, frame_t[0]),
                    scores(&c, true, &refs, frame_t[1]),
                ],
                h: thr.clone(),
            }
        })
        .collect()
}

/// The frame threshold for "fraction above": the 95th percentile of the training repetitions' own f.
fn inner_frame_t(refs: &[Ref], baseline: bool) -> f64 {
    let all: Vec<f64> = refs
        .iter()
        .flat_map(|(_, _, c)| if baseline { c.fb.clone() } else { c.f.clone() })
        .collect();
    assess::percentile(&all, 95.0).unwrap_or(1.0)
}

fn tnr_at_tpr(correct: &[f64], incorrect: &[f64], tpr: f64) -> f64 {
    // threshold = the largest t with TPR >= tpr: flagged = score > t
    let mut inc = incorrect.to_vec();
    inc.sort_by(f64::total_cmp);
    let miss = ((1.0 - tpr) * inc.len() as f64).floor() as usize;
    let t = if miss == 0 {
        inc[0] - 1e-12
    } else {
        inc[miss - 1]
    };
    correct.iter().filter(|s| **s <= t).count() as f64 / correct.len() as f64
}

fn main() {
    let Some(root) = datasets::dataset_root() else {
        eprintln!("assess_explore needs the real UI-PRMD: set SOM_DATASETS to the datasets folder");
        std::process::exit(1);
    };
    let data = load_ui_prmd(&datasets::DatasetId::UiPrmd.dir(&root)).unwrap();
    let seed: u64 = std::env::var("SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(7);
    let mut params = AssessParams::protocol(seed, false);
    params.calibration.inner_folds = 0;
    if std::env::var("SCALING").as_deref() == Ok("torso") {
        params.scaling = PoseScaling::TorsoLength;
    }
    let movements: Vec<u32> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let movements = if movements.is_empty() {
        (1..=10).collect()
    } else {
        movements
    };
    let mut tasks: Vec<(Vec<&Repetition>, Vec<&Repetition>)> = Vec::new();
    for &m in &movements {
        let mut people: Vec<u32> = data
            .repetitions
            .iter()
            .filter(|r| r.movement == m)
            .map(|r| r.subject)
            .collect();
        people.sort_unstable();
        people.dedup();
        for s in people {
            let mut correct: Vec<&Repetition> = data
                .repetitions
                .iter()
                .filter(|r| r.movement == m && r.subject == s && r.correct)
                .collect();
            correct.sort_by_key(|r| r.repetition);
            let mut incorrect: Vec<&Repetition> = data
                .repetitions
                .iter()
                .filter(|r| r.movement == m && r.subject == s && !r.correct)
                .collect();
            incorrect.sort_by_key(|r| r.repetition);
            for fold in 0..3 {
                tasks.push(fold_split(&correct, &incorrect, fold));
            }
        }
    }
    let start = std::time::Instant::now();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut results: Vec<(usize, Vec<Out>)> = std::thread::scope(|scope| {
        let hs: Vec<_> = (0..2)
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some((tr, te)) = tasks.get(i) else { break };
                        done.push((i, run_fold(&params, tr, te)));
                    }
                    done
                })
            })
            .collect();
        hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    results.sort_by_key(|(i, _)| *i);
    let mut outs: Vec<Out> = results.into_iter().flat_map(|(_, o)| o).collect();
    outs.iter_mut().for_each(fuse);
    eprintln!(
        "{} tested in {:.0} s",
        outs.len(),
        start.elapsed().as_secs_f64()
    );
    if let Ok(path) = std::env::var("DUMP") {
        let rows: Vec<serde_json::Value> = outs
            .iter()
            .map(|o| serde_json::json!({"m": o.movement, "c": o.correct, "s": o.s, "h": o.h}))
            .collect();
        std::fs::write(path, serde_json::to_string(&rows).unwrap()).unwrap();
    }
    let mut groups: Vec<(String, Vec<&Out>)> = movements
        .iter()
        .map(|&m| {
            (
                format!("m{m:02}"),
                outs.iter().filter(|o| o.movement == m).collect(),
            )
        })
        .collect();
    groups.push(("all".into(), outs.iter().collect()));
    for rule in ["max", "max1.1", "max1.2", "z2", "z3", "lz2", "lz3", "maxsd"] {
        println!("rule {rule}");
        println!("| mov | f | score | TPR | TNR | AUC | relAUC | TNR@TPR.97 | relTNR@.97 |");
        for (name, items) in &groups {
            for b in 0..2 {
                for (k, sname) in SCORES.iter().enumerate() {
                    let thr_of = |h: &[f64]| -> f64 { threshold_rule(rule, h) };
                    let (mut tp, mut np, mut tn, mut nn) = (0, 0, 0, 0);
                    let (mut sc, mut si, mut rc, mut ri) = (vec![], vec![], vec![], vec![]);
                    for o in items {
                        let s = o.s[b][k];
                        let t = thr_of(&o.h[b][k]);
                        let rel = s / t.max(1e-12);
                        if o.correct {
                            nn += 1;
                            if s <= t {
                                tn += 1;
                            }
                            sc.push(s);
                            rc.push(rel);
                        } else {
                            np += 1;
                            if s > t {
                                tp += 1;
                            }
                            si.push(s);
                            ri.push(rel);
                        }
                    }
                    println!(
                        "| {name} | {} | {sname} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |",
                        if b == 1 { "f_b" } else { "f_Om" },
                        tp as f64 / np as f64,
                        tn as f64 / nn as f64,
                        auc(&sc, &si).unwrap_or(f64::NAN),
                        auc(&rc, &ri).unwrap_or(f64::NAN),
                        tnr_at_tpr(&sc, &si, 0.97),
                        tnr_at_tpr(&rc, &ri, 0.97),
                    );
                }
            }
        }
    }
}

fn threshold_rule(rule: &str, h: &[f64]) -> f64 {
    let n = h.len().max(1) as f64;
    let max = h.iter().copied().fold(0.0, f64::max);
    let mean = h.iter().sum::<f64>() / n;
    let sd = (h.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
    let lm = h.iter().map(|x| x.max(1e-12).ln()).sum::<f64>() / n;
    let lsd = (h
        .iter()
        .map(|x| (x.max(1e-12).ln() - lm).powi(2))
        .sum::<f64>()
        / (n - 1.0).max(1.0))
    .sqrt();
    match rule {
        "max" => max,
        "max1.1" => max * 1.1,
        "max1.2" => max * 1.2,
        "z2" => mean + 2.0 * sd,
        "z3" => mean + 3.0 * sd,
        "lz2" => (lm + 2.0 * lsd).exp(),
        "lz3" => (lm + 3.0 * lsd).exp(),
        "maxsd" => max + sd,
        _ => max,
    }
}
