//! Action recognition with the pose-motion hierarchies (the chapter's Sections 3.1 and 3.2): CAD-60 new
//! person and leave-one-person-out, GWR against GNG, UI-PRMD movements, MSR Action3D and UTKinect, with
//! architecture A and architecture B.
//!
//! # Common method
//! - Features: the 13 common joints without the feet, relative to the hip centre (39 values; the
//!   chapter), or the body model of three centroids and two slopes (11 values; the chapter's KT data).
//!   Joints with confidence 0 are held at their last good position (causal, as a live stream would).
//!   Motion is computed inside the hierarchy. Inputs are min-max normalised on the training data.
//! - Metrics (`crate::metrics`), at three levels, each labelled in the results files:
//!   - per frame (per decision: every frame for A, every 10 frames for B, after each sequence's
//!     warm-up): precision, recall and F1 per class and macro; the headline F is the harmonic mean of
//!     macro precision and recall (the chapter's definition);
//!   - per window: at every decision, the majority of the last [`WINDOW_FRAMES`] frames' decisions (3 s,
//!     what a live stream reports), scored like the per-frame labels;
//!   - per sequence: the majority of all of a sequence's decisions, one label per recording (CAD-60's
//!     "new person" literature, after Sung et al., scores activities; with 15-16 test recordings one
//!     recording is 6 points of accuracy).
//!
//!   The chapter does not say which level its 91.9 / 90.2 / 91 is on; the results files put it beside
//!   all three.
//! - Parameters: a grid of architecture variants ([`variant`]; `SOM_RECOG_GRID` replaces the default
//!   grid and `SOM_RECOG_VALIDATE_ONLY` stops after the validation, for exploration) is scored by
//!   leave-one-training-person-out inside the training persons only (mean macro F per frame); the best is
//!   retrained on all training persons and tested once on the test person(s), who are never used for the
//!   choice. The grid, the scores and the chosen config (as a full architecture file) are in the results
//!   file. A candidate may add left-right mirrored copies of the training sequences ([`mirrored`]).
//! - Folds and candidates train in parallel on rayon's pool (`RAYON_NUM_THREADS`, default one thread a
//!   core); training is deterministic, so this changes only the wall time.
//! - Training cost: layers see every `subsample`-th frame of their input (CAD-60 is 80,770 frames at
//!   15 fps; consecutive frames are nearly identical, so this loses little and keeps training in minutes);
//!   inference and label counting use every frame.
//! - Baselines (issue 10): every recognition results file has, on the same 39 values and the same split,
//!   a frame 5-NN with a per-sequence majority and a sequence-level logistic regression
//!   ([`super::recognition_probes`], linfa-nn and linfa-logistic) beside the hierarchy's rows;
//!   `cad60-new-person` also writes the per-layer probes (the same k-NN on each layer's representation,
//!   leave-one-training-person-out; `SOM_RECOG_PROBES` runs them in a validation-only run).
//! - Without the real dataset a protocol runs on `features::synth` sequences and says so in every row.

use std::fmt::Write as _;
use std::time::Instant;

use anyhow::{Context as _, Result};
use features::body_model::skeleton_body_model;
use features::encode::{hip_relative, PoseScaling};
use features::missing::{fill_missing, MissingJointPolicy, MissingJoints, UnseenJoint};
use features::synth::{generate, Action, SynthConfig};
use features::{Layout, SkeletonSequence};
use hierarchy::{ArchitectureConfig, Hierarchy, TrainingSequence};
use ndarray::Array2;
use serde_json::json;
use som_core::NetworkParams;

use super::{markdown_table, try_parallel_map, Context, Outcome, SummaryRow};
use crate::metrics::{ConfusionMatrix, Metrics};
use datasets::{self, Sequence};

/// Title of `cad60-new-person`.
pub const CAD60_TITLE: &str = "CAD-60 new person, architecture A (Section 3.1)";
/// Title of `cad60-new-person-b`.
pub const CAD60_B_TITLE: &str = "CAD-60 new person, architecture B (Section 3.2)";
/// Title of `cad60-gwr-vs-gng`.
pub const GWR_GNG_TITLE: &str =
    "CAD-60, GWR against GNG layers, joints and body model (Section 3.1)";
/// Title of `ui-prmd-recognition`.
pub const UI_PRMD_TITLE: &str = "UI-PRMD 10 movements, cross-subject, architectures A and B";
/// Title of `msr-action3d`.
pub const MSR_TITLE: &str = "MSR Action3D AS1-AS3, cross-subject, architecture A";
/// Title of `utkinect`.
pub const UTK_TITLE: &str = "UTKinect-Action3D, leave one subject out, architecture A";

/// The pose encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// 13 hip-relative joints, 39 values.
    Joints,
    /// Three centroids and two slopes, 11 values.
    BodyModel,
}

impl Encoding {
    fn name(self) -> &'static str {
        match self {
            Encoding::Joints => "39-value hip-relative joints",
            Encoding::BodyModel => "body model (3 centroids + 2 slopes, 11 values)",
        }
    }
}

/// One prepared sequence.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// Sequence id.
    pub id: String,
    /// Person.
    pub subject: u32,
    /// Class id.
    pub label: u32,
    /// Raw poses, one frame a row.
    pub poses: Array2<f64>,
}

/// A prepared data set.
#[derive(Debug, Clone)]
pub struct Data {
    /// Class names.
    pub classes: Vec<String>,
    /// Sequences.
    pub sequences: Vec<Prepared>,
    /// "CAD-60 (real)" or "synthetic ...".
    pub source: String,
    /// True for real data.
    pub real: bool,
    /// Notes on what was left out and why.
    pub notes: Vec<String>,
}

fn encode(skeleton: &SkeletonSequence, encoding: Encoding) -> Result<Array2<f64>> {
    let filled = fill_missing(
        skeleton,
        &MissingJoints {
            policy: MissingJointPolicy::HoldLast,
            confidence_threshold: 0.5,
            unseen: UnseenJoint::Keep,
        },
    )?;
    Ok(match encoding {
        Encoding::Joints => hip_relative(&filled, PoseScaling::None)?,
        Encoding::BodyModel => skeleton_body_model(&filled)?,
    })
}

fn prepare(
    sequences: &[Sequence],
    encoding: Encoding,
    keep: &dyn Fn(&str) -> bool,
) -> Result<(Vec<String>, Vec<Prepared>)> {
    let mut classes: Vec<String> = sequences
        .iter()
        .filter_map(|s| s.label.clone())
        .filter(|l| keep(l))
        .collect();
    classes.sort();
    classes.dedup();
    let mut out = Vec::new();
    for s in sequences {
        let Some(label) = s.label.as_ref().filter(|l| keep(l)) else {
            continue;
        };
        let skeleton = s.skeleton().with_context(|| format!("sequence {}", s.id))?;
        let poses = encode(&skeleton, encoding).with_context(|| format!("sequence {}", s.id))?;
        out.push(Prepared {
            id: s.id.clone(),
            subject: s.subject,
            label: classes.iter().position(|c| c == label).expect("class") as u32,
            poses,
        });
    }
    Ok((classes, out))
}

/// Synthetic stand-in: 4 subjects x 8 actions x 3 repetitions in the given layout.
fn synthetic(ctx: &Context, layout: Layout, frame_rate: f64, encoding: Encoding) -> Result<Data> {
    let config = SynthConfig {
        subjects: 4,
        repetitions: if ctx.quick { 2 } else { 3 },
        actions: Action::ALL.to_vec(),
        include_mistakes: false,
        layout,
        frame_rate,
        seed: ctx.seed,
        noise_std: 0.01,
        dropout: 0.02,
    };
    let classes: Vec<String> = Action::ALL.iter().map(|a| a.name().to_string()).collect();
    let mut sequences = Vec::new();
    for (i, s) in generate(&config)?.into_iter().enumerate() {
        let label = classes.iter().position(|c| *c == s.action).expect("class") as u32;
        sequences.push(Prepared {
            id: format!("synthetic-{i}"),
            subject: s.subject as u32 + 1,
            label,
            poses: encode(&s.skeleton, encoding)?,
        });
    }
    Ok(Data {
        classes,
        sequences,
        source: format!(
            "synthetic (features::synth, seed {}, 4 subjects, 8 actions; the real data set was not found)",
            ctx.seed
        ),
        real: false,
        notes: vec![],
    })
}

/// CAD-60: 12 activities plus random; "still" and unlabelled recordings left out.
pub fn cad60(ctx: &Context, encoding: Encoding) -> Result<Data> {
    let Some(dir) = ctx.dataset_dir(datasets::DatasetId::Cad60) else {
        return synthetic(ctx, Layout::Cad60, 15.0, encoding);
    };
    let ds = datasets::cad60::load(&dir).with_context(|| format!("loading {}", dir.display()))?;
    let keep = |l: &str| l != "still" && !l.eq_ignore_ascii_case("unlabeled");
    let (classes, sequences) = prepare(&ds.sequences, encoding, &keep)?;
    let frames: usize = sequences.iter().map(|s| s.poses.nrows()).sum();
    let mut notes = vec![
        format!(
            "{} sequences, {frames} frames, {} classes (12 activities + random).",
            sequences.len(),
            classes.len()
        ),
        "\"still\" is left out: the chapter (after Sung et al. 2011) evaluates the 12 activities plus \
         random; still is a neutral pose with no activity in it."
            .to_string(),
        "Person 3's brushing-teeth take (0511130138) is missing from this copy: brushing teeth is trained \
         from persons 1 and 2 only, and in the leave-one-person-out fold that tests person 3 the class has \
         no test sample and is left out of that fold's macro means (not counted as 0)."
            .to_string(),
    ];
    for s in &ds.skipped {
        notes.push(format!("skipped {}: {}", s.file, s.reason));
    }
    Ok(Data {
        classes,
        sequences,
        source: "CAD-60 (real)".into(),
        real: true,
        notes,
    })
}

/// Frames of the sliding-window majority reported beside the per-frame and per-sequence measures: 45
/// frames, 3 s of CAD-60 at 15 fps (fixed in advance, not tuned). For a decision interval of n frames the
/// window holds `WINDOW_FRAMES / n` decisions.
pub const WINDOW_FRAMES: usize = 45;

/// The result of training on some sequences and testing on others.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Per decision (architecture A: per frame).
    pub confusion: ConfusionMatrix,
    /// Per decision, the majority of the last [`WINDOW_FRAMES`] frames' decisions (a live stream's
    /// smoothed label; fewer at the start of a sequence).
    pub window_confusion: ConfusionMatrix,
    /// Per sequence (majority of decisions).
    pub sequence_confusion: ConfusionMatrix,
    /// Seconds training.
    pub train_seconds: f64,
    /// Frames trained on.
    pub train_frames: usize,
    /// Node counts per layer.
    pub nodes: Vec<(String, usize)>,
}

/// At every decision, the majority of the last `w` decisions (ties to the lowest id; None entries do not
/// vote).
pub fn sliding_majority(labels: &[Option<u32>], w: usize, classes: usize) -> Vec<Option<u32>> {
    let w = w.max(1);
    let mut votes = vec![0usize; classes];
    let mut out = Vec::with_capacity(labels.len());
    for (t, l) in labels.iter().enumerate() {
        if let Some(v) = l.and_then(|l| votes.get_mut(l as usize)) {
            *v += 1;
        }
        if t >= w {
            if let Some(v) = labels[t - w].and_then(|l| votes.get_mut(l as usize)) {
                *v -= 1;
            }
        }
        let mut best: Option<(usize, usize)> = None;
        for (c, &v) in votes.iter().enumerate() {
            if v > 0 && best.is_none_or(|(_, b)| v > b) {
                best = Some((c, v));
            }
        }
        out.push(best.map(|(c, _)| c as u32));
    }
    out
}

/// The left-right mirror image of a 39-value hip-relative joint sequence: x negated (a reflection of the
/// scene in the camera's y-z plane) and the left and right joints swapped, so a right-handed performance
/// becomes a left-handed one (CAD-60 has one left-handed person). Other widths are returned unchanged.
pub fn mirrored(poses: &Array2<f64>) -> Array2<f64> {
    if poses.ncols() != 39 {
        return poses.clone();
    }
    // COMMON13: head, neck, torso, l-shoulder, l-elbow, l-hand, r-shoulder, r-elbow, r-hand, l-hip, l-knee,
    // r-hip, r-knee.
    const SWAP: [usize; 13] = [0, 1, 2, 6, 7, 8, 3, 4, 5, 11, 12, 9, 10];
    let mut out = Array2::zeros(poses.raw_dim());
    for (t, row) in poses.outer_iter().enumerate() {
        for (j, &src) in SWAP.iter().enumerate() {
            out[[t, 3 * j]] = -row[3 * src];
            out[[t, 3 * j + 1]] = row[3 * src + 1];
            out[[t, 3 * j + 2]] = row[3 * src + 2];
        }
    }
    out
}

/// A 39-value hip-relative joint sequence divided, frame by frame, by its torso length (the neck's
/// distance from the hip centre, which is the origin): `features::encode::PoseScaling::TorsoLength`
/// applied after the fact. Frames with a torso shorter than 1e-9 and other widths are left unchanged.
pub fn torso_scaled(poses: &Array2<f64>) -> Array2<f64> {
    let mut out = poses.clone();
    if poses.ncols() != 39 {
        return out;
    }
    for mut row in out.outer_iter_mut() {
        let torso = (row[3] * row[3] + row[4] * row[4] + row[5] * row[5]).sqrt();
        if torso > 1e-9 {
            row.mapv_inplace(|v| v / torso);
        }
    }
    out
}

/// The training and test sequences a candidate sees: poses divided by the torso length when it asks
/// ([`Candidate::torso`]), and mirrored training copies added when it asks ([`Candidate::mirror`]).
pub fn candidate_sets(
    candidate: &Candidate,
    train: &[&Prepared],
    test: &[&Prepared],
) -> (Vec<Prepared>, Vec<Prepared>) {
    let scale = |s: &Prepared| Prepared {
        id: s.id.clone(),
        subject: s.subject,
        label: s.label,
        poses: if candidate.torso {
            torso_scaled(&s.poses)
        } else {
            s.poses.clone()
        },
    };
    let mut tr: Vec<Prepared> = train.iter().map(|s| scale(s)).collect();
    if candidate.mirror {
        let copies: Vec<Prepared> = tr
            .iter()
            .map(|s| Prepared {
                id: format!("{}-mirrored", s.id),
                subject: s.subject,
                label: s.label,
                poses: mirrored(&s.poses),
            })
            .collect();
        tr.extend(copies);
    }
    let te: Vec<Prepared> = test.iter().map(|s| scale(s)).collect();
    (tr, te)
}

/// [`evaluate`] with the candidate's pose scaling and training augmentation.
pub fn evaluate_candidate(
    candidate: &Candidate,
    classes: &[String],
    train: &[&Prepared],
    test: &[&Prepared],
) -> Result<Evaluation> {
    if !candidate.mirror && !candidate.torso {
        return evaluate(&candidate.config, classes, train, test);
    }
    let (tr, te) = candidate_sets(candidate, train, test);
    evaluate(
        &candidate.config,
        classes,
        &tr.iter().collect::<Vec<_>>(),
        &te.iter().collect::<Vec<_>>(),
    )
}

/// Trains `config` on `train` and tests on `test`.
pub fn evaluate(
    config: &ArchitectureConfig,
    classes: &[String],
    train: &[&Prepared],
    test: &[&Prepared],
) -> Result<Evaluation> {
    let seqs: Vec<TrainingSequence> = train
        .iter()
        .map(|s| TrainingSequence::labelled(s.poses.view(), s.label))
        .collect();
    let started = Instant::now();
    let (model, report) = Hierarchy::train(config, classes, &seqs, &mut |_| {})?;
    let train_seconds = started.elapsed().as_secs_f64();
    let mut confusion = ConfusionMatrix::new(classes);
    let mut window_confusion = ConfusionMatrix::new(classes);
    let mut sequence_confusion = ConfusionMatrix::new(classes);
    let w = (WINDOW_FRAMES / config.decision_interval.max(1)).max(1);
    for s in test {
        let p = model.predict_sequence(s.poses.view())?;
        let labels: Vec<Option<u32>> = p.decisions.iter().map(|d| d.label).collect();
        for &l in &labels {
            confusion.add(s.label, l);
        }
        for l in sliding_majority(&labels, w, classes.len()) {
            window_confusion.add(s.label, l);
        }
        sequence_confusion.add(s.label, p.label);
    }
    Ok(Evaluation {
        confusion,
        window_confusion,
        sequence_confusion,
        train_seconds,
        train_frames: report.frames,
        nodes: report
            .layers
            .iter()
            .map(|l| (l.name.clone(), l.nodes))
            .collect(),
    })
}

pub(crate) fn subjects(seqs: &[&Prepared]) -> Vec<u32> {
    let mut s: Vec<u32> = seqs.iter().map(|p| p.subject).collect();
    s.sort();
    s.dedup();
    s
}

/// A named architecture variant of a grid.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// The spec it was built from (see [`variant`]).
    pub name: String,
    /// The architecture.
    pub config: ArchitectureConfig,
    /// Train also on left-right mirrored copies of the training sequences (see [`mirrored`]).
    pub mirror: bool,
    /// Divide every frame (training and test) by its torso length (see [`torso_scaled`]).
    pub torso: bool,
}

/// Validation scores of one candidate: means over the leave-one-training-person-out folds.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Validation {
    /// Macro F per decision (the selection criterion).
    pub f_frame: f64,
    /// Macro F of the sliding-window majority.
    pub f_window: f64,
    /// Sequence accuracy (majority of a sequence's decisions).
    pub sequence_accuracy: f64,
}

/// Scores each candidate by leave-one-person-out over the training sequences (mean macro F per decision);
/// returns the index of the best (ties to the first) and the scores.
pub fn select(
    ctx: &Context,
    grid: &[Candidate],
    classes: &[String],
    train: &[&Prepared],
) -> Result<(usize, Vec<Validation>)> {
    let persons = subjects(train);
    let jobs: Vec<(usize, u32)> = (0..grid.len())
        .flat_map(|c| persons.iter().map(move |&p| (c, p)))
        .collect();
    let folds = try_parallel_map(&jobs, &|&(c, p)| {
        let inner_train: Vec<&Prepared> =
            train.iter().copied().filter(|s| s.subject != p).collect();
        let inner_test: Vec<&Prepared> = train.iter().copied().filter(|s| s.subject == p).collect();
        let e = evaluate_candidate(&grid[c], classes, &inner_train, &inner_test)?;
        ctx.say(format!(
            "  {} without person {p}: F {:.3}",
            grid[c].name,
            e.confusion.metrics().f_score
        ));
        Ok(e)
    })?;
    let n = persons.len().max(1) as f64;
    let mut scores = Vec::new();
    for (c, Candidate { name, .. }) in grid.iter().enumerate() {
        let mut v = Validation {
            f_frame: 0.0,
            f_window: 0.0,
            sequence_accuracy: 0.0,
        };
        for (_, e) in jobs.iter().zip(&folds).filter(|((jc, _), _)| *jc == c) {
            v.f_frame += e.confusion.metrics().f_score / n;
            v.f_window += e.window_confusion.metrics().f_score / n;
            v.sequence_accuracy += e.sequence_confusion.metrics().accuracy / n;
        }
        ctx.say(format!(
            "validation {name}: mean F per frame {:.3}, per window {:.3}, sequence accuracy {:.3}",
            v.f_frame, v.f_window, v.sequence_accuracy
        ));
        scores.push(v);
    }
    let best = scores.iter().enumerate().fold(
        0,
        |b, (i, s)| {
            if s.f_frame > scores[b].f_frame {
                i
            } else {
                b
            }
        },
    );
    Ok((best, scores))
}

fn scale_thresholds(config: &ArchitectureConfig, scale: f64) -> ArchitectureConfig {
    // Moves every GWR-type activity threshold towards 1 (scale > 1: more nodes) or towards 0 in the
    // distance domain: a_T = exp(-d_T) with d_T divided by `scale`.
    let mut c = config.clone();
    for l in &mut c.layers {
        if let Some(a) = activity_threshold_mut(&mut l.network) {
            let d = -a.ln();
            *a = (-d / scale).exp().clamp(1e-6, 1.0);
        }
    }
    c
}

fn activity_threshold_mut(p: &mut NetworkParams) -> Option<&mut f64> {
    match p {
        NetworkParams::Gwr(g) => Some(&mut g.activity_threshold),
        NetworkParams::GammaGwr(g) => Some(&mut g.gwr.activity_threshold),
        NetworkParams::Gng(_) => None,
    }
}

fn with_subsample(config: &ArchitectureConfig, first: usize, rest: usize) -> ArchitectureConfig {
    let mut c = config.clone();
    for l in &mut c.layers {
        if l.network.kind() == som_core::NetworkKind::GammaGwr {
            continue;
        }
        let layer1 = l.inputs.iter().all(|i| i == "pose" || i == "motion");
        l.subsample = if layer1 { first } else { rest };
    }
    c
}

/// Applies a candidate spec to `base`: `+`-separated tokens, applied in order.
/// - `preset`: no change; `dX`: every GWR distance threshold (-ln a_T) times X;
/// - `at:LAYER=A`: that layer's a_T; `ep12=E`: epochs of layers 1-2; `epsts=E`: epochs of the top layer;
/// - `sts1`/`sts3`: the top layer's window q; `zscore`/`minmax`: normalisation; `online`/`frozen`:
///   labelling; `hist`: sequences labelled by summed label histograms; `robust`: 1st-99th percentile
///   min-max; `lagX`: motion over X frames; `mw=X`: the top
///   layer's weight on its motion inputs; `lrX`/`nlrX`: GWR BMU / neighbour learning rate; `hX`: GWR firing threshold h_T;
///   `capX`: node caps times X; `gng`: GNG layers (one insertion every 100 inputs); `subA/B`: layer-1 /
///   higher-layer subsampling; `mirror`: no change to the architecture, the protocol adds mirrored
///   training copies ([`Candidate::mirror`]); `torso`: likewise, poses divided by the torso length
///   ([`Candidate::torso`]).
pub fn variant(base: &ArchitectureConfig, spec: &str) -> Result<ArchitectureConfig> {
    let mut c = base.clone();
    let num = |t: &str, p: &str| -> Result<f64> {
        t[p.len()..]
            .parse::<f64>()
            .with_context(|| format!("bad number in variant token {t}"))
    };
    for t in spec.split('+').map(str::trim).filter(|t| !t.is_empty()) {
        let top = c
            .layers
            .iter()
            .position(|l| l.inputs.len() > 1)
            .unwrap_or(c.layers.len() - 1);
        match t {
            "preset" | "mirror" | "torso" => {}
            "zscore" => c.normalization = hierarchy::config::Normalization::ZScore,
            "minmax" => c.normalization = hierarchy::config::Normalization::MinMax,
            "online" => c.labelling = hierarchy::config::Labelling::Online,
            "frozen" => c.labelling = hierarchy::config::Labelling::Frozen,
            "gng" => c = c.with_gng_layers(100),
            "hist" => c.sequence_vote = hierarchy::SequenceVote::Histograms,
            "robust" => c.normalization = hierarchy::config::Normalization::RobustMinMax,
            _ if t.starts_with("lag") => c.motion_lag = num(t, "lag")? as usize,
            _ if t.starts_with("mw=") => {
                // The top layer's factor on its motion-side inputs (inputs whose name has "motion").
                let w = num(t, "mw=")?;
                let l = &mut c.layers[top];
                l.input_weights = l
                    .inputs
                    .iter()
                    .map(|i| if i.contains("motion") { w } else { 1.0 })
                    .collect();
            }
            "sts1" | "sts3" => c.layers[top].window = if t == "sts1" { 1 } else { 3 },
            _ if t.starts_with("at:") => {
                let (layer, v) = t[3..]
                    .split_once('=')
                    .with_context(|| format!("bad token {t}"))?;
                let v: f64 = v.parse().with_context(|| format!("bad token {t}"))?;
                let l = c
                    .layer_mut(layer)
                    .with_context(|| format!("no layer {layer}"))?;
                if let Some(a) = activity_threshold_mut(&mut l.network) {
                    *a = v;
                }
            }
            _ if t.starts_with("ep12=") => {
                let e = num(t, "ep12=")? as usize;
                for (i, l) in c.layers.iter_mut().enumerate() {
                    if i != top {
                        l.epochs = e;
                    }
                }
            }
            _ if t.starts_with("epsts=") => c.layers[top].epochs = num(t, "epsts=")? as usize,
            _ if t.starts_with("sub") => {
                let (x, y) = t[3..]
                    .split_once('/')
                    .with_context(|| format!("bad token {t}"))?;
                c = with_subsample(&c, x.parse()?, y.parse()?);
            }
            _ if t.starts_with("cap") => {
                let x = num(t, "cap")?;
                for l in &mut c.layers {
                    let n = ((l.network.max_nodes() as f64) * x).round().max(2.0) as usize;
                    match &mut l.network {
                        NetworkParams::Gwr(g) => g.max_nodes = n,
                        NetworkParams::GammaGwr(g) => g.gwr.max_nodes = n,
                        NetworkParams::Gng(g) => g.max_nodes = n,
                    }
                }
            }
            _ if t.starts_with("nlr")
                || t.starts_with("lr")
                || t.starts_with('h')
                || t.starts_with('d') =>
            {
                let (p, x) = if let Some(r) = t.strip_prefix("nlr") {
                    ("nlr", r)
                } else if let Some(r) = t.strip_prefix("lr") {
                    ("lr", r)
                } else {
                    t.split_at(1)
                };
                let x: f64 = x.parse().with_context(|| format!("bad token {t}"))?;
                if p == "d" {
                    c = scale_thresholds(&c, 1.0 / x);
                    continue;
                }
                for l in &mut c.layers {
                    let g = match &mut l.network {
                        NetworkParams::Gwr(g) => g,
                        NetworkParams::GammaGwr(g) => &mut g.gwr,
                        NetworkParams::Gng(_) => continue,
                    };
                    match p {
                        "nlr" => g.neighbor_learning_rate = x,
                        "lr" => g.bmu_learning_rate = x,
                        _ => g.firing_threshold = x,
                    }
                }
            }
            _ => anyhow::bail!("unknown variant token {t}"),
        }
    }
    c.validate()
        .map_err(|e| anyhow::anyhow!("variant {spec}: {e}"))?;
    Ok(c)
}

/// The default candidates of the new-person grid (`SOM_RECOG_GRID`, `;`-separated specs, replaces them
/// for exploration).
///
/// Exploration (all by leave-one-training-person-out, mean macro F per frame, seed 7; the history is in
/// `docs/results/cad60-new-person-exploration.md`) found torso scaling, mirrored training copies, online
/// labelling, higher node caps and lower distance thresholds (more nodes) to help together (rounds 1-5);
/// the per-layer probes then showed the motion stream carrying almost nothing (min-max scaling let
/// tracking glitches set its range; one-frame differences are mostly jitter), so rounds 6-7 added
/// percentile scaling (`robust`), motion over 5 frames (`lag5`), summed histograms for the sequence label
/// (`hist`) and a lower STS weight on the motion inputs (`mw=0.5`). The default grid keeps the round-5
/// choice and the two best of rounds 6-7, so the protocol chooses among them itself.
pub const DEFAULT_GRID: &[&str] = &[
    "torso+online+mirror+cap2+d0.8",
    "torso+online+mirror+cap2+d0.8+robust+lag5+hist",
    "torso+online+mirror+cap2+d0.8+robust+lag5+hist+mw=0.5",
];

/// The tuning grid for architecture A (or B): the preset (layer 1 trained on every 4th frame, higher
/// layers on every 2nd) with each candidate's changes.
pub fn grid(base: &ArchitectureConfig, quick: bool, seed: u64) -> Result<Vec<Candidate>> {
    let mut base = with_subsample(base, 4, 2);
    base.seed = seed;
    let specs: Vec<String> = match std::env::var("SOM_RECOG_GRID") {
        Ok(v) if !v.trim().is_empty() => v.split(';').map(|s| s.trim().to_string()).collect(),
        _ if quick => vec!["preset".into()],
        _ => DEFAULT_GRID.iter().map(|s| s.to_string()).collect(),
    };
    specs
        .into_iter()
        .map(|spec| {
            let has = |token: &str| spec.split('+').any(|t| t.trim() == token);
            let (mirror, torso) = (has("mirror"), has("torso"));
            Ok(Candidate {
                config: variant(&base, &spec)?,
                name: spec,
                mirror,
                torso,
            })
        })
        .collect()
}

fn quick_config(mut c: ArchitectureConfig) -> ArchitectureConfig {
    for l in &mut c.layers {
        l.epochs = 1;
    }
    c
}

fn pct(v: f64) -> String {
    format!("{:.1}", 100.0 * v)
}

fn metrics_table(m: &Metrics) -> String {
    let rows: Vec<Vec<String>> = m
        .per_class
        .iter()
        .map(|c| {
            vec![
                c.class.clone(),
                c.support.to_string(),
                pct(c.precision),
                pct(c.recall),
                pct(c.f1),
            ]
        })
        .collect();
    markdown_table(&["class", "decisions", "precision", "recall", "F1"], &rows)
}

fn metrics_json(m: &Metrics) -> serde_json::Value {
    serde_json::to_value(m).unwrap_or(serde_json::Value::Null)
}

/// What one split protocol measured.
struct SplitResult {
    chosen: usize,
    scores: Vec<Option<Validation>>,
    test: Evaluation,
    lopo: Option<Lopo>,
}

/// Leave-one-person-out over all persons with the chosen config.
struct Lopo {
    precision: f64,
    recall: f64,
    f: f64,
    f_window: f64,
    sequence_accuracy: f64,
    folds: Vec<(u32, f64, f64, f64)>,
}

/// Tunes on the training persons, tests on the test persons, and optionally runs leave-one-person-out
/// over all persons with the chosen config (the test and the folds run in parallel).
fn split_protocol(
    ctx: &Context,
    data: &Data,
    grid: &[Candidate],
    test_subjects: &[u32],
    lopo: bool,
) -> Result<SplitResult> {
    let train: Vec<&Prepared> = data
        .sequences
        .iter()
        .filter(|s| !test_subjects.contains(&s.subject))
        .collect();
    let (chosen, scores) = if grid.len() > 1 {
        let (c, v) = select(ctx, grid, &data.classes, &train)?;
        (c, v.into_iter().map(Some).collect())
    } else {
        (0, vec![None])
    };
    let candidate = &grid[chosen];
    let all: Vec<&Prepared> = data.sequences.iter().collect();
    // Job 0: the test split; then one job per person for leave-one-person-out.
    let mut jobs: Vec<Vec<u32>> = vec![test_subjects.to_vec()];
    if lopo {
        jobs.extend(subjects(&all).into_iter().map(|s| vec![s]));
    }
    let mut evals = try_parallel_map(&jobs, &|held: &Vec<u32>| {
        let tr: Vec<&Prepared> = all
            .iter()
            .copied()
            .filter(|x| !held.contains(&x.subject))
            .collect();
        let te: Vec<&Prepared> = all
            .iter()
            .copied()
            .filter(|x| held.contains(&x.subject))
            .collect();
        evaluate_candidate(candidate, &data.classes, &tr, &te)
    })?;
    let test_eval = evals.remove(0);
    ctx.say(format!(
        "test: F {:.3}, trained {} frames in {:.1} s",
        test_eval.confusion.metrics().f_score,
        test_eval.train_frames,
        test_eval.train_seconds
    ));
    let lopo = if lopo {
        let mut out = Lopo {
            precision: 0.0,
            recall: 0.0,
            f: 0.0,
            f_window: 0.0,
            sequence_accuracy: 0.0,
            folds: Vec::new(),
        };
        let n = evals.len().max(1) as f64;
        for (held, e) in jobs[1..].iter().zip(&evals) {
            let m = e.confusion.metrics();
            let wm = e.window_confusion.metrics();
            let sa = e.sequence_confusion.metrics().accuracy;
            ctx.say(format!("leave out person {}: F {:.3}", held[0], m.f_score));
            out.precision += m.precision_macro / n;
            out.recall += m.recall_macro / n;
            out.f += m.f_score / n;
            out.f_window += wm.f_score / n;
            out.sequence_accuracy += sa / n;
            out.folds.push((held[0], m.f_score, wm.f_score, sa));
        }
        Some(out)
    } else {
        None
    };
    Ok(SplitResult {
        chosen,
        scores,
        test: test_eval,
        lopo,
    })
}

fn header(ctx: &Context, id: &str, title: &str, data: &Data, encoding: Encoding) -> String {
    let mut s = format!("# {title}\n\n");
    let _ = writeln!(s, "- Command: `{}`", ctx.command(id));
    let _ = writeln!(s, "- Seed: {}", ctx.seed);
    let _ = writeln!(s, "- Data: {}", data.source);
    let _ = writeln!(s, "- Encoding: {}", encoding.name());
    for n in &data.notes {
        let _ = writeln!(s, "- {n}");
    }
    if !data.real {
        s.push_str(
            "\n**These numbers come from synthetic data, not from the real data set; they are not \
             comparable with the chapter's.**\n",
        );
    }
    s.push('\n');
    s
}

fn grid_section(
    grid: &[Candidate],
    chosen: usize,
    scores: &[Option<Validation>],
    persons: &[u32],
) -> String {
    let mut s = String::from("## Parameter choice (training persons only)\n\n");
    let _ = writeln!(
        s,
        "Leave-one-training-person-out over persons {persons:?}: each candidate is trained on two of them \
         and tested on the third, three times; the table gives the means over the three folds. The choice \
         is the best mean macro F per frame (per decision); the test person never took part. Candidates \
         are the preset with the changes named (see `variant` in `recognition.rs`).\n"
    );
    let rows: Vec<Vec<String>> = grid
        .iter()
        .zip(scores)
        .enumerate()
        .map(|(i, (Candidate { name, .. }, sc))| {
            let (f, w, a) = match sc {
                Some(v) => (pct(v.f_frame), pct(v.f_window), pct(v.sequence_accuracy)),
                None => ("not tuned".into(), String::new(), String::new()),
            };
            vec![
                name.clone(),
                f,
                w,
                a,
                if i == chosen {
                    "chosen".into()
                } else {
                    String::new()
                },
            ]
        })
        .collect();
    s.push_str(&markdown_table(
        &[
            "candidate",
            "validation F per frame",
            "F per 3 s window",
            "sequence accuracy",
            "",
        ],
        &rows,
    ));
    let _ = write!(
        s,
        "\nThe chosen architecture file:\n\n```toml\n{}```\n\n",
        grid[chosen].config.to_toml_string()
    );
    s
}

fn base_a(ctx: &Context) -> ArchitectureConfig {
    let c = ArchitectureConfig::architecture_a();
    if ctx.quick {
        quick_config(c)
    } else {
        c
    }
}

fn base_b(ctx: &Context) -> ArchitectureConfig {
    let c = ArchitectureConfig::architecture_b();
    if ctx.quick {
        quick_config(c)
    } else {
        c
    }
}

fn write(ctx: &Context, name: &str, text: &str) -> Result<String> {
    let path = ctx.out_dir.join(name);
    crate::output::write_file(&path, text)?;
    Ok(name.to_string())
}

fn new_person(
    ctx: &Context,
    id: &str,
    title: &str,
    base: ArchitectureConfig,
    chapter: (&str, &str, &str),
) -> Result<Outcome> {
    let encoding = Encoding::Joints;
    let data = cad60(ctx, encoding)?;
    let test_subject = *subjects(&data.sequences.iter().collect::<Vec<_>>())
        .last()
        .unwrap_or(&4);
    let grid = grid(&base, ctx.quick, ctx.seed)?;
    let started = Instant::now();
    if std::env::var_os("SOM_RECOG_VALIDATE_ONLY").is_some() {
        // Exploration: the validation scores only, no test person.
        let train: Vec<&Prepared> = data
            .sequences
            .iter()
            .filter(|s| s.subject != test_subject)
            .collect();
        let (chosen, scores) = if grid.len() > 1 || std::env::var_os("SOM_RECOG_PROBES").is_none() {
            select(ctx, &grid, &data.classes, &train)?
        } else {
            (0, vec![])
        };
        let persons = subjects(&train);
        let scores: Vec<Option<Validation>> = scores.into_iter().map(Some).collect();
        let mut text = format!("# {title} (validation only)\n\n");
        if !scores.is_empty() {
            text.push_str(&grid_section(&grid, chosen, &scores, &persons));
        }
        if std::env::var_os("SOM_RECOG_PROBES").is_some() {
            let started = Instant::now();
            let (md, _) = super::recognition_probes::probes(&grid[chosen], &data.classes, &train)?;
            text.push_str(&md);
            ctx.say(format!(
                "probes took {:.0} s",
                started.elapsed().as_secs_f64()
            ));
        }
        let md = write(ctx, &format!("{id}.validation.md"), &text)?;
        return Ok(Outcome {
            rows: vec![],
            files: vec![md],
            metrics: json!({"validation": scores}),
        });
    }
    let r = split_protocol(ctx, &data, &grid, &[test_subject], !ctx.quick)?;
    let total_seconds = started.elapsed().as_secs_f64();
    let m = r.test.confusion.metrics();
    let wm = r.test.window_confusion.metrics();
    let sm = r.test.sequence_confusion.metrics();
    let png = format!("{id}-confusion.png");
    r.test.confusion.to_png(
        &ctx.out_dir.join(&png),
        &format!("{title}: person {test_subject} (per decision)"),
    )?;
    let mut text = header(ctx, id, title, &data, encoding);
    let train_persons: Vec<u32> = subjects(&data.sequences.iter().collect::<Vec<_>>())
        .into_iter()
        .filter(|&s| s != test_subject)
        .collect();
    text.push_str(&grid_section(&grid, r.chosen, &r.scores, &train_persons));
    let _ = writeln!(
        text,
        "## New person (train persons {train_persons:?}, test person {test_subject})\n"
    );
    let rows = vec![
        vec![
            "chapter".into(),
            chapter.0.into(),
            chapter.1.into(),
            chapter.2.into(),
            String::new(),
        ],
        vec![
            "best peer quoted (Zhu et al.)".into(),
            "93.8".into(),
            "94.5".into(),
            "94.1".into(),
            String::new(),
        ],
        vec![
            "ours, per frame (per decision)".into(),
            pct(m.precision_macro),
            pct(m.recall_macro),
            pct(m.f_score),
            pct(m.accuracy),
        ],
        vec![
            format!("ours, per frame, majority of the last {WINDOW_FRAMES} frames"),
            pct(wm.precision_macro),
            pct(wm.recall_macro),
            pct(wm.f_score),
            pct(wm.accuracy),
        ],
        vec![
            "ours, per sequence (majority of the whole sequence)".into(),
            pct(sm.precision_macro),
            pct(sm.recall_macro),
            pct(sm.f_score),
            pct(sm.accuracy),
        ],
    ];
    let mut rows = rows;
    let split_train: Vec<&Prepared> = data
        .sequences
        .iter()
        .filter(|s| s.subject != test_subject)
        .collect();
    let split_test: Vec<&Prepared> = data
        .sequences
        .iter()
        .filter(|s| s.subject == test_subject)
        .collect();
    let baseline_started = Instant::now();
    let (baselines, baseline_note, baseline_json) =
        super::recognition_probes::baseline_rows(&data.classes, &split_train, &split_test)?;
    let baseline_seconds = baseline_started.elapsed().as_secs_f64();
    for b in &baselines {
        // (name, P, R, F, sequence accuracy): the accuracy column here is per frame for our rows.
        rows.push(vec![
            b[0].clone(),
            b[1].clone(),
            b[2].clone(),
            b[3].clone(),
            format!("per sequence {}", b[4]),
        ]);
    }
    text.push_str(&markdown_table(
        &["", "precision", "recall", "F", "accuracy"],
        &rows,
    ));
    let _ = writeln!(
        text,
        "\nThe baselines use the same 39 values (no torso scaling, no mirrored copies) and the same split; \
         the k-NN trains on every training frame. {baseline_note} Baselines took {baseline_seconds:.0} s."
    );
    let _ = writeln!(
        text,
        "\nMean per-class F1 (per decision): {}. Training on {} frames took {:.1} s (release build, \
         one thread); the whole protocol {:.0} s. Nodes per layer: {}.\n",
        pct(m.f1_macro),
        r.test.train_frames,
        r.test.train_seconds,
        total_seconds,
        r.test
            .nodes
            .iter()
            .map(|(n, c)| format!("{n} {c}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    text.push_str(&metrics_table(&m));
    let _ = writeln!(text, "\n![confusion matrix]({png})\n");
    let prf = |m: &Metrics| {
        format!(
            "{} / {} / {}",
            pct(m.precision_macro),
            pct(m.recall_macro),
            pct(m.f_score)
        )
    };
    let chapter_prf = format!("{} / {} / {}", chapter.0, chapter.1, chapter.2);
    let mut rows_out = vec![
        SummaryRow {
            protocol: id.into(),
            measure: "P / R / F, new person, per frame".into(),
            chapter: chapter_prf.clone(),
            ours: prf(&m),
            data: data.source.clone(),
        },
        SummaryRow {
            protocol: id.into(),
            measure: format!("P / R / F, new person, {WINDOW_FRAMES}-frame majority"),
            chapter: chapter_prf.clone(),
            ours: prf(&wm),
            data: data.source.clone(),
        },
        SummaryRow {
            protocol: id.into(),
            measure: "P / R / F, new person, per sequence".into(),
            chapter: chapter_prf,
            ours: prf(&sm),
            data: data.source.clone(),
        },
    ];
    let mut lopo_json = serde_json::Value::Null;
    if let Some(l) = &r.lopo {
        let _ = writeln!(
            text,
            "## Leave one person out (the chosen config, all persons)\n\nMean over folds: precision {}, \
             recall {}, F {} per frame; F {} with the {WINDOW_FRAMES}-frame majority; sequence accuracy {}.\n",
            pct(l.precision),
            pct(l.recall),
            pct(l.f),
            pct(l.f_window),
            pct(l.sequence_accuracy)
        );
        let rows: Vec<Vec<String>> = l
            .folds
            .iter()
            .map(|(s, f, w, a)| vec![s.to_string(), pct(*f), pct(*w), pct(*a)])
            .collect();
        text.push_str(&markdown_table(
            &[
                "test person",
                "F per frame",
                "F per window",
                "sequence accuracy",
            ],
            &rows,
        ));
        text.push_str(
            "\n(The parameters were chosen with person 4 held out; in the folds that test persons 1-3 the \
             choice has seen them, so these folds are slightly optimistic.)\n",
        );
        rows_out.push(SummaryRow {
            protocol: id.into(),
            measure: "F, leave one person out (mean)".into(),
            chapter: "not reported".into(),
            ours: pct(l.f),
            data: data.source.clone(),
        });
        lopo_json = json!({"precision_macro": l.precision, "recall_macro": l.recall, "f_score": l.f,
            "f_score_window": l.f_window, "sequence_accuracy": l.sequence_accuracy,
            "folds": l.folds.iter().map(|(s, f, w, a)| json!({"test_person": s, "f_score": f,
                "f_score_window": w, "sequence_accuracy": a})).collect::<Vec<_>>()});
    }
    let mut probe_json = serde_json::Value::Null;
    if !ctx.quick {
        let probe_started = Instant::now();
        let (md, j) =
            super::recognition_probes::probes(&grid[r.chosen], &data.classes, &split_train)?;
        let _ = writeln!(
            text,
            "{md}\nThe probes took {:.0} s.\n",
            probe_started.elapsed().as_secs_f64()
        );
        probe_json = j;
    }
    let md = write(ctx, &format!("{id}.md"), &text)?;
    Ok(Outcome {
        rows: rows_out,
        files: vec![md, png],
        metrics: json!({
            "protocol": id,
            "data": data.source,
            "real_data": data.real,
            "seed": ctx.seed,
            "chosen": grid[r.chosen].name,
            "mirror_augmentation": grid[r.chosen].mirror,
            "validation": r.scores,
            "config_toml": grid[r.chosen].config.to_toml_string(),
            "new_person_per_decision": metrics_json(&m),
            "new_person_per_window": metrics_json(&wm),
            "window_frames": WINDOW_FRAMES,
            "new_person_per_sequence": metrics_json(&sm),
            "train_seconds": r.test.train_seconds,
            "train_frames": r.test.train_frames,
            "total_seconds": total_seconds,
            "leave_one_person_out": lopo_json,
            "baselines": baseline_json,
            "probes": probe_json,
        }),
    })
}

/// `cad60-new-person`: architecture A, persons 1-3 train, person 4 tests; also leave-one-person-out.
pub fn run_cad60(ctx: &Context) -> Result<Outcome> {
    new_person(
        ctx,
        "cad60-new-person",
        CAD60_TITLE,
        base_a(ctx),
        ("91.9", "90.2", "91"),
    )
}

/// `cad60-new-person-b`: architecture B on the same split.
pub fn run_cad60_b(ctx: &Context) -> Result<Outcome> {
    new_person(
        ctx,
        "cad60-new-person-b",
        CAD60_B_TITLE,
        base_b(ctx),
        ("BEE (private): 66.3", "68", "66.8"),
    )
}

/// `cad60-gwr-vs-gng`: architecture A with GWR and with GNG layers, on joints and on the body model; the
/// new-person split, each with the preset parameters (GWR) or Fritzke's defaults (GNG), no tuning.
pub fn run_gwr_vs_gng(ctx: &Context) -> Result<Outcome> {
    let id = "cad60-gwr-vs-gng";
    let mut text = String::new();
    let mut rows = Vec::new();
    let mut table = Vec::new();
    let mut json_rows = Vec::new();
    let mut baseline_notes = Vec::new();
    let mut source = String::new();
    let mut real = false;
    for encoding in [Encoding::Joints, Encoding::BodyModel] {
        let data = cad60(ctx, encoding)?;
        if text.is_empty() {
            text = header(ctx, id, GWR_GNG_TITLE, &data, encoding);
            text = text.replace(
                &format!("- Encoding: {}\n", encoding.name()),
                "- Encodings: 39-value joints and the body model\n",
            );
            source = data.source.clone();
            real = data.real;
        }
        let all: Vec<&Prepared> = data.sequences.iter().collect();
        let test_subject = *subjects(&all).last().unwrap_or(&4);
        let train: Vec<&Prepared> = all
            .iter()
            .copied()
            .filter(|s| s.subject != test_subject)
            .collect();
        let test: Vec<&Prepared> = all
            .iter()
            .copied()
            .filter(|s| s.subject == test_subject)
            .collect();
        let mut gwr = with_subsample(&base_a(ctx), 4, 2);
        gwr.seed = ctx.seed;
        // GNG inserts a node every lambda inputs; with lambda 100 a layer grows ~ rows / 100 nodes.
        let gng = gwr.with_gng_layers(100);
        let mut f = Vec::new();
        for (name, config) in [("GWR", &gwr), ("GNG", &gng)] {
            let e = evaluate(config, &data.classes, &train, &test)?;
            let m = e.confusion.metrics();
            let sm = e.sequence_confusion.metrics();
            ctx.say(format!("{} {name}: F {:.3}", encoding.name(), m.f_score));
            table.push(vec![
                encoding.name().to_string(),
                name.to_string(),
                pct(m.precision_macro),
                pct(m.recall_macro),
                pct(m.f_score),
                pct(m.accuracy),
                pct(sm.accuracy),
                e.nodes
                    .iter()
                    .map(|(n, c)| format!("{n} {c}"))
                    .collect::<Vec<_>>()
                    .join(", "),
            ]);
            json_rows.push(json!({"encoding": encoding.name(), "network": name,
                "per_decision": metrics_json(&m), "sequence_accuracy": sm.accuracy}));
            f.push(m.accuracy);
        }
        // The baselines on the same encoding and split (issue 10, section 2).
        let (baselines, note, bj) =
            super::recognition_probes::baseline_rows(&data.classes, &train, &test)?;
        for b in baselines {
            table.push(vec![
                encoding.name().to_string(),
                b[0].clone(),
                b[1].clone(),
                b[2].clone(),
                b[3].clone(),
                String::new(),
                b[4].clone(),
                String::new(),
            ]);
        }
        baseline_notes.push(format!("{}: {note}", encoding.name()));
        json_rows.push(json!({"encoding": encoding.name(), "baselines": bj}));
        rows.push(SummaryRow {
            protocol: id.into(),
            measure: format!("accuracy GWR / GNG, {}", encoding.name()),
            chapter: "94 / 89 (KT data, private)".into(),
            ours: format!("{} / {}", pct(f[0]), pct(f[1])),
            data: data.source.clone(),
        });
    }
    let _ = writeln!(
        text,
        "New-person split (last person tests). Architecture A with the preset parameters, training \
         subsampled (layer 1 every 4th frame, higher layers every 2nd); GNG layers take the same node caps \
         with Fritzke's defaults and one insertion every 100 inputs. The chapter's 94% against 89% was \
         measured on its private KT data.\n"
    );
    text.push_str(&markdown_table(
        &[
            "encoding",
            "layers",
            "precision",
            "recall",
            "F",
            "accuracy",
            "sequence accuracy",
            "nodes",
        ],
        &table,
    ));
    for n in &baseline_notes {
        let _ = writeln!(text, "\n{n}");
    }
    let md = write(ctx, &format!("{id}.md"), &text)?;
    Ok(Outcome {
        rows,
        files: vec![md],
        metrics: json!({"protocol": id, "data": source, "real_data": real, "seed": ctx.seed,
            "results": json_rows}),
    })
}

/// A cross-subject protocol on a loaded skeleton data set (UI-PRMD, MSR, UTKinect), architectures A and B.
fn cross_subject(
    ctx: &Context,
    id: &str,
    title: &str,
    data: Data,
    test_subjects: &dyn Fn(u32) -> bool,
    extra: &str,
) -> Result<Outcome> {
    let encoding = Encoding::Joints;
    let mut text = header(ctx, id, title, &data, encoding);
    text.push_str(extra);
    let all: Vec<&Prepared> = data.sequences.iter().collect();
    let train: Vec<&Prepared> = all
        .iter()
        .copied()
        .filter(|s| !test_subjects(s.subject))
        .collect();
    let test: Vec<&Prepared> = all
        .iter()
        .copied()
        .filter(|s| test_subjects(s.subject))
        .collect();
    let mut rows = Vec::new();
    let mut metrics = Vec::new();
    let mut table = Vec::new();
    for (arch, base) in [("A", base_a(ctx)), ("B", base_b(ctx))] {
        let mut config = with_subsample(&base, 2, 1);
        config.seed = ctx.seed;
        let e = evaluate(&config, &data.classes, &train, &test)?;
        let m = e.confusion.metrics();
        let sm = e.sequence_confusion.metrics();
        ctx.say(format!("{id} {arch}: F {:.3}", m.f_score));
        table.push(vec![
            arch.to_string(),
            pct(m.precision_macro),
            pct(m.recall_macro),
            pct(m.f_score),
            pct(sm.accuracy),
            format!("{:.1}", e.train_seconds),
        ]);
        rows.push(SummaryRow {
            protocol: id.into(),
            measure: format!("F per decision / sequence accuracy, architecture {arch}"),
            chapter: "not reported".into(),
            ours: format!("{} / {}", pct(m.f_score), pct(sm.accuracy)),
            data: data.source.clone(),
        });
        metrics.push(
            json!({"architecture": arch, "per_decision": metrics_json(&m),
            "per_sequence": metrics_json(&sm), "config_toml": config.to_toml_string()}),
        );
    }
    let (baselines, note, baseline_json) =
        super::recognition_probes::baseline_rows(&data.classes, &train, &test)?;
    for b in baselines {
        let mut row = b;
        row.push(String::new());
        table.push(row);
    }
    text.push_str(
        "Preset parameters (no tuning), training on every 2nd frame at layer 1. The chapter reports no \
         number on this data. The baselines (same features, same split) are described in \
         `recognition_probes.rs`.\n\n",
    );
    text.push_str(&markdown_table(
        &[
            "architecture",
            "precision",
            "recall",
            "F",
            "sequence accuracy",
            "train s",
        ],
        &table,
    ));
    let _ = writeln!(text, "\n{note}");
    metrics.push(json!({"baselines": baseline_json}));
    let md = write(ctx, &format!("{id}.md"), &text)?;
    Ok(Outcome {
        rows,
        files: vec![md],
        metrics: json!({"protocol": id, "data": data.source, "real_data": data.real,
            "seed": ctx.seed, "results": metrics}),
    })
}

/// `ui-prmd-recognition`: the 10 movements (correct and incorrect repetitions), subjects 1-7 train,
/// 8-10 test.
pub fn run_ui_prmd(ctx: &Context) -> Result<Outcome> {
    let data = match ctx.dataset_dir(datasets::DatasetId::UiPrmd) {
        Some(dir) => {
            let ds = datasets::ui_prmd::load(&dir)
                .with_context(|| format!("loading {}", dir.display()))?;
            let (classes, sequences) = prepare(&ds.sequences, Encoding::Joints, &|_| true)?;
            Data {
                notes: vec![format!(
                    "{} repetitions (correct and incorrect), {} movements.",
                    sequences.len(),
                    classes.len()
                )],
                classes,
                sequences,
                source: "UI-PRMD Kinect (real)".into(),
                real: true,
            }
        }
        None => synthetic(ctx, Layout::UiPrmd, 30.0, Encoding::Joints)?,
    };
    // The synthetic stand-in has fewer subjects than UI-PRMD's ten: its last subject tests.
    let last_subject = data.sequences.iter().map(|s| s.subject).max().unwrap_or(0);
    let (first_test, split) = if data.real {
        (
            8,
            "- Split: subjects 1-7 train, 8-10 test (cross-subject).\n\n".to_string(),
        )
    } else {
        (last_subject, format!("- Split: synthetic subjects below {last_subject} train, subject {last_subject} tests (cross-subject).\n\n"))
    };
    cross_subject(
        ctx,
        "ui-prmd-recognition",
        UI_PRMD_TITLE,
        data,
        &|s| s >= first_test,
        &split,
    )
}

fn skipped(ctx: &Context, id: &str, title: &str, folder: &str) -> Result<Outcome> {
    // The root goes to the console only: a results file must not carry a path of one machine.
    ctx.say(format!(
        "{id}: no {folder}/ folder under {}",
        ctx.datasets
            .as_ref()
            .map_or("SOM_DATASETS (not set)".to_string(), |p| p
                .display()
                .to_string())
    ));
    let text =
        format!(
        "# {title}\n\n- Command: `{}`\n\nSkipped: no `{folder}/` folder under SOM_DATASETS{}.\n",
        ctx.command(id),
        if ctx.datasets.is_some() { "" } else { " (not set)" }
    );
    let md = write(ctx, &format!("{id}.md"), &text)?;
    Ok(Outcome {
        rows: vec![SummaryRow {
            protocol: id.into(),
            measure: title.into(),
            chapter: "not reported".into(),
            ours: "skipped".into(),
            data: format!("no {folder}/ folder"),
        }],
        files: vec![md],
        metrics: json!({"protocol": id, "skipped": true}),
    })
}

/// `msr-action3d`: AS1, AS2, AS3, odd subjects train, even test (runs only when the folder exists).
pub fn run_msr(ctx: &Context) -> Result<Outcome> {
    let id = "msr-action3d";
    let Some(dir) = ctx.dataset_dir(datasets::DatasetId::MsrAction3d) else {
        return skipped(ctx, id, MSR_TITLE, "msr-action3d");
    };
    let ds =
        datasets::msr_action3d::load(&dir).with_context(|| format!("loading {}", dir.display()))?;
    let sets: [(&str, [u32; 8]); 3] = [
        ("AS1", [2, 3, 5, 6, 10, 13, 18, 20]),
        ("AS2", [1, 4, 7, 8, 9, 11, 12, 14]),
        ("AS3", [6, 14, 15, 16, 17, 18, 19, 20]),
    ];
    let mut rows = Vec::new();
    let mut files = Vec::new();
    let mut metrics = Vec::new();
    for (name, actions) in sets {
        let keep_ids: Vec<String> = ds
            .sequences
            .iter()
            .filter(|s| {
                s.id.get(1..3)
                    .and_then(|a| a.parse::<u32>().ok())
                    .is_some_and(|a| actions.contains(&a))
            })
            .map(|s| s.id.clone())
            .collect();
        let subset: Vec<Sequence> = ds
            .sequences
            .iter()
            .filter(|s| keep_ids.contains(&s.id))
            .cloned()
            .collect();
        let (classes, sequences) = prepare(&subset, Encoding::Joints, &|_| true)?;
        let data = Data {
            classes,
            sequences,
            source: "MSR Action3D (real)".into(),
            real: true,
            notes: vec![format!("action set {name}")],
        };
        let sub_id = format!("{id}-{}", name.to_lowercase());
        let o = cross_subject(
            ctx,
            &sub_id,
            MSR_TITLE,
            data,
            &|s| s % 2 == 0,
            "- Split: odd subjects train, even subjects test.\n\n",
        )?;
        rows.extend(o.rows.into_iter().map(|mut r| {
            r.protocol = id.into();
            r.measure = format!("{name}: {}", r.measure);
            r
        }));
        files.extend(o.files);
        metrics.push(o.metrics);
    }
    Ok(Outcome {
        rows,
        files,
        metrics: json!({"protocol": id, "sets": metrics}),
    })
}

/// `utkinect`: leave one subject out (runs only when the folder exists).
pub fn run_utkinect(ctx: &Context) -> Result<Outcome> {
    let id = "utkinect";
    let Some(dir) = ctx.dataset_dir(datasets::DatasetId::Utkinect) else {
        return skipped(ctx, id, UTK_TITLE, "utkinect");
    };
    let ds =
        datasets::utkinect::load(&dir).with_context(|| format!("loading {}", dir.display()))?;
    let (classes, sequences) = prepare(&ds.sequences, Encoding::Joints, &|_| true)?;
    let data = Data {
        classes,
        sequences,
        source: "UTKinect-Action3D (real)".into(),
        real: true,
        notes: vec![],
    };
    // The common cross-subject split (subjects 1-5 train) keeps the run short; see the module docs.
    cross_subject(
        ctx,
        id,
        UTK_TITLE,
        data,
        &|s| s > 5,
        "- Split: subjects 1-5 train, 6-10 test (the common cross-subject split).\n\n",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sliding_majority_follows_the_last_w_decisions() {
        let l = [Some(0), Some(1), Some(1), None, Some(0), Some(0), Some(0)];
        let m = sliding_majority(&l, 3, 2);
        assert_eq!(
            m,
            vec![
                Some(0),
                Some(0),
                Some(1),
                Some(1),
                Some(0),
                Some(0),
                Some(0)
            ]
        );
        assert_eq!(sliding_majority(&[None, None], 5, 2), vec![None, None]);
    }

    fn synthetic_poses() -> (SkeletonSequence, Array2<f64>) {
        let config = SynthConfig {
            subjects: 1,
            repetitions: 1,
            actions: vec![Action::ALL[0]],
            include_mistakes: false,
            layout: Layout::Cad60,
            frame_rate: 15.0,
            seed: 3,
            noise_std: 0.01,
            dropout: 0.0,
        };
        let s = generate(&config).unwrap().remove(0).skeleton;
        let poses = hip_relative(&s, PoseScaling::None).unwrap();
        (s, poses)
    }

    #[test]
    fn torso_scaling_after_the_fact_matches_the_encoder() {
        let (s, poses) = synthetic_poses();
        let want = hip_relative(&s, PoseScaling::TorsoLength).unwrap();
        let got = torso_scaled(&poses);
        assert_eq!(got.dim(), want.dim());
        for (a, b) in got.iter().zip(want.iter()) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
    }

    #[test]
    fn mirroring_swaps_sides_negates_x_and_is_an_involution() {
        let (_, poses) = synthetic_poses();
        let m = mirrored(&poses);
        // Left hand (5) of the mirror is the right hand (8) of the original, x negated.
        assert_eq!(m[[0, 15]], -poses[[0, 24]]);
        assert_eq!(m[[0, 16]], poses[[0, 25]]);
        assert_eq!(m[[0, 17]], poses[[0, 26]]);
        assert_eq!(m[[0, 0]], -poses[[0, 0]]);
        assert_ne!(m, poses);
        assert_eq!(mirrored(&m), poses);
    }

    #[test]
    fn variants_apply_their_tokens() {
        let base = ArchitectureConfig::architecture_a();
        let v = variant(&base, "online+sts1+cap2+at:pose1=0.5").unwrap();
        assert_eq!(v.labelling, hierarchy::config::Labelling::Online);
        assert_eq!(v.layer("sts").unwrap().window, 1);
        assert_eq!(
            v.layer("pose1").unwrap().network.max_nodes(),
            2 * base.layer("pose1").unwrap().network.max_nodes()
        );
        match &v.layer("pose1").unwrap().network {
            NetworkParams::Gwr(g) => assert_eq!(g.activity_threshold, 0.5),
            other => panic!("not GWR: {other:?}"),
        }
        assert!(variant(&base, "nonsense").is_err());
    }
}
