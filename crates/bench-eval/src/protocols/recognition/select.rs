//! Evaluation and parameter choice: windows and votes, candidates, leave-one-training-person-out
//! selection, the variant tokens and the default grid.

use super::*;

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

/// The training and test sequences a candidate sees: mirrored training copies added when it asks
/// ([`Candidate::mirror`]). (Its torso scaling is the architecture's own,
/// [`hierarchy::ArchitectureConfig::torso_scaling`], applied by the hierarchy.)
pub fn candidate_sets(
    candidate: &Candidate,
    train: &[&Prepared],
    test: &[&Prepared],
) -> (Vec<Prepared>, Vec<Prepared>) {
    let mut tr: Vec<Prepared> = train.iter().map(|s| (*s).clone()).collect();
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
    let te: Vec<Prepared> = test.iter().map(|s| (*s).clone()).collect();
    (tr, te)
}

/// [`evaluate`] with the candidate's pose scaling and training augmentation.
pub fn evaluate_candidate(
    candidate: &Candidate,
    classes: &[String],
    train: &[&Prepared],
    test: &[&Prepared],
) -> Result<Evaluation> {
    let readout = (
        candidate.config.readout_neighbours,
        candidate.config.frame_window,
    );
    let mut e = evaluate_candidate_readouts(candidate, classes, train, test, &[readout])?;
    Ok(e.pop().expect("one readout"))
}

/// [`evaluate_readouts`] with the candidate's pose scaling and training augmentation.
pub fn evaluate_candidate_readouts(
    candidate: &Candidate,
    classes: &[String],
    train: &[&Prepared],
    test: &[&Prepared],
    readouts: &[(usize, usize)],
) -> Result<Vec<Evaluation>> {
    if !candidate.mirror {
        return evaluate_readouts(&candidate.config, classes, train, test, readouts);
    }
    let (tr, te) = candidate_sets(candidate, train, test);
    evaluate_readouts(
        &candidate.config,
        classes,
        &tr.iter().collect::<Vec<_>>(),
        &te.iter().collect::<Vec<_>>(),
        readouts,
    )
}

/// Trains `config` on `train` and tests on `test` (with the config's own readout).
pub fn evaluate(
    config: &ArchitectureConfig,
    classes: &[String],
    train: &[&Prepared],
    test: &[&Prepared],
) -> Result<Evaluation> {
    let readout = (config.readout_neighbours, config.frame_window);
    let mut e = evaluate_readouts(config, classes, train, test, &[readout])?;
    Ok(e.pop().expect("one readout"))
}

/// Trains `config` on `train` once and tests on `test` with each readout `(readout_neighbours,
/// frame_window)` ([`Hierarchy::predict_sequence_readouts`]: the layers run once a sequence), one
/// evaluation a readout, in order.
pub fn evaluate_readouts(
    config: &ArchitectureConfig,
    classes: &[String],
    train: &[&Prepared],
    test: &[&Prepared],
    readouts: &[(usize, usize)],
) -> Result<Vec<Evaluation>> {
    let seqs: Vec<TrainingSequence> = train
        .iter()
        .map(|s| TrainingSequence::labelled(s.poses.view(), s.label))
        .collect();
    let started = Instant::now();
    let (model, report) = Hierarchy::train(config, classes, &seqs, &mut |_| {})?;
    let train_seconds = started.elapsed().as_secs_f64();
    let nodes: Vec<(String, usize)> = report
        .layers
        .iter()
        .map(|l| (l.name.clone(), l.nodes))
        .collect();
    let mut out: Vec<Evaluation> = readouts
        .iter()
        .map(|_| Evaluation {
            confusion: ConfusionMatrix::new(classes),
            window_confusion: ConfusionMatrix::new(classes),
            sequence_confusion: ConfusionMatrix::new(classes),
            train_seconds,
            train_frames: report.frames,
            nodes: nodes.clone(),
        })
        .collect();
    let w = (WINDOW_FRAMES / config.decision_interval.max(1)).max(1);
    for s in test {
        let predictions = model.predict_sequence_readouts(s.poses.view(), readouts)?;
        for (e, p) in out.iter_mut().zip(predictions) {
            let labels: Vec<Option<u32>> = p.decisions.iter().map(|d| d.label).collect();
            for &l in &labels {
                e.confusion.add(s.label, l);
            }
            for l in sliding_majority(&labels, w, classes.len()) {
                e.window_confusion.add(s.label, l);
            }
            e.sequence_confusion.add(s.label, p.label);
        }
    }
    Ok(out)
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
    /// The readouts `(readout_neighbours, frame_window)` scored with it ([`readout_grid`]; the chapter's
    /// (1, 1) first). They need no retraining: one training a fold scores them all.
    pub readouts: Vec<(usize, usize)>,
}

impl Candidate {
    /// The candidate with readout `(k, w)` in its architecture (and its name).
    pub fn with_readout(&self, (k, w): (usize, usize)) -> Candidate {
        let mut c = self.clone();
        c.config.readout_neighbours = k;
        c.config.frame_window = w;
        c.readouts = vec![(k, w)];
        c
    }
}

/// The nearest top nodes k of the readout grid ([`hierarchy::ArchitectureConfig::readout_neighbours`]).
pub const READOUT_NEIGHBOURS: [usize; 4] = [1, 3, 5, 9];

/// The frame windows w of the readout grid ([`hierarchy::ArchitectureConfig::frame_window`]): 1 frame,
/// and about 1/3, 1, 2, 4 and 8 s at CAD-60's 15 fps. A longer window steadies the label over a long
/// activity and makes it slower to follow a change of activity (the new label wins after about w/2
/// frames); the model selection weighs the two on the training persons.
pub const FRAME_WINDOWS: [usize; 6] = [1, 5, 15, 31, 61, 121];

/// The readouts scored for `config`: [`READOUT_NEIGHBOURS`] x [`FRAME_WINDOWS`] (quick: {1, 3} x {1, 5}),
/// (1, 1) first, w varying fastest; k > 1 only over a top network without temporal context (the config's
/// own rule: a Gamma-GWR top keeps k = 1).
pub fn readout_grid(config: &ArchitectureConfig, quick: bool) -> Vec<(usize, usize)> {
    let (ks, ws): (&[usize], &[usize]) = if quick {
        (&[1, 3], &[1, 5])
    } else {
        (&READOUT_NEIGHBOURS, &FRAME_WINDOWS)
    };
    let mut out = Vec::new();
    for &k in ks {
        for &w in ws {
            let mut c = config.clone();
            c.readout_neighbours = k;
            c.frame_window = w;
            if c.validate().is_ok() {
                out.push((k, w));
            }
        }
    }
    out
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

/// What [`select`] chose and measured.
#[derive(Debug, Clone)]
pub struct Selection {
    /// The chosen candidate's index in the grid.
    pub candidate: usize,
    /// The chosen readout `(readout_neighbours, frame_window)`.
    pub readout: (usize, usize),
    /// Per candidate, per readout of its [`Candidate::readouts`] (in order), the validation scores.
    pub scores: Vec<Vec<Validation>>,
}

impl Selection {
    /// The chosen candidate with the chosen readout in its architecture.
    pub fn chosen(&self, grid: &[Candidate]) -> Candidate {
        grid[self.candidate].with_readout(self.readout)
    }

    /// The scores as JSON: per candidate its name and, per readout, k, w and the scores.
    pub fn to_json(&self, grid: &[Candidate]) -> serde_json::Value {
        serde_json::Value::Array(
            grid.iter()
                .zip(&self.scores)
                .map(|(c, sc)| {
                    json!({"candidate": c.name, "readouts": c.readouts.iter().zip(sc).map(|(&(k, w), v)| {
                        json!({"readout_neighbours": k, "frame_window": w, "f_frame": v.f_frame,
                            "f_window": v.f_window, "sequence_accuracy": v.sequence_accuracy})
                    }).collect::<Vec<_>>()})
                })
                .collect(),
        )
    }
}

/// Scores each candidate with each of its readouts by leave-one-person-out over the training sequences
/// (mean macro F per decision; one training a candidate and fold scores all its readouts); the choice is
/// the best (candidate, readout) pair, ties to the first candidate, then the first readout (the chapter's
/// (1, 1)).
pub fn select(
    ctx: &Context,
    grid: &[Candidate],
    classes: &[String],
    train: &[&Prepared],
) -> Result<Selection> {
    let persons = subjects(train);
    let jobs: Vec<(usize, u32)> = (0..grid.len())
        .flat_map(|c| persons.iter().map(move |&p| (c, p)))
        .collect();
    ctx.stage(
        "validation folds (candidates x training persons left out)",
        jobs.len(),
    );
    let folds = try_parallel_map(&jobs, &|&(c, p)| {
        let inner_train: Vec<&Prepared> =
            train.iter().copied().filter(|s| s.subject != p).collect();
        let inner_test: Vec<&Prepared> = train.iter().copied().filter(|s| s.subject == p).collect();
        let e = evaluate_candidate_readouts(
            &grid[c],
            classes,
            &inner_train,
            &inner_test,
            &grid[c].readouts,
        )?;
        let best = e
            .iter()
            .map(|e| e.confusion.metrics().f_score)
            .fold(f64::NEG_INFINITY, f64::max);
        ctx.say(format!(
            "  {} without person {p}: F {:.3} (readout {:?}), best readout F {best:.3}",
            grid[c].name,
            e[0].confusion.metrics().f_score,
            grid[c].readouts[0],
        ));
        ctx.advance();
        Ok(e)
    })?;
    let n = persons.len().max(1) as f64;
    let mut scores = Vec::new();
    let mut best: Option<(usize, usize, f64)> = None;
    for (c, Candidate { name, readouts, .. }) in grid.iter().enumerate() {
        let mut per_readout = Vec::with_capacity(readouts.len());
        for (r, &(k, w)) in readouts.iter().enumerate() {
            let mut v = Validation {
                f_frame: 0.0,
                f_window: 0.0,
                sequence_accuracy: 0.0,
            };
            for (_, e) in jobs.iter().zip(&folds).filter(|((jc, _), _)| *jc == c) {
                let e = &e[r];
                v.f_frame += e.confusion.metrics().f_score / n;
                v.f_window += e.window_confusion.metrics().f_score / n;
                v.sequence_accuracy += e.sequence_confusion.metrics().accuracy / n;
            }
            ctx.say(format!(
                "validation {name}, readout k {k} w {w}: mean F per frame {:.3}, per window {:.3}, \
                 sequence accuracy {:.3}",
                v.f_frame, v.f_window, v.sequence_accuracy
            ));
            if best.is_none_or(|(_, _, f)| v.f_frame > f) {
                best = Some((c, r, v.f_frame));
            }
            per_readout.push(v);
        }
        scores.push(per_readout);
    }
    let (candidate, r, _) = best.context("an empty grid or a candidate without readouts")?;
    Ok(Selection {
        candidate,
        readout: grid[candidate].readouts[r],
        scores,
    })
}

pub(super) fn scale_thresholds(config: &ArchitectureConfig, scale: f64) -> ArchitectureConfig {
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

pub(super) fn activity_threshold_mut(p: &mut NetworkParams) -> Option<&mut f64> {
    match p {
        NetworkParams::Gwr(g) => Some(&mut g.activity_threshold),
        NetworkParams::GammaGwr(g) => Some(&mut g.gwr.activity_threshold),
        NetworkParams::Gng(_) => None,
    }
}

pub(super) fn with_subsample(
    config: &ArchitectureConfig,
    first: usize,
    rest: usize,
) -> ArchitectureConfig {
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
///   training copies ([`Candidate::mirror`]); `torso`: every frame divided by its torso length, by the
///   hierarchy itself ([`hierarchy::ArchitectureConfig::torso_scaling`]).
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
            "preset" | "mirror" => {}
            "torso" => c.torso_scaling = true,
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
/// `docs/notes/cad60-new-person-exploration.md`) found torso scaling, mirrored training copies, online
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
            let mirror = has("mirror");
            let config = variant(&base, &spec)?;
            Ok(Candidate {
                readouts: readout_grid(&config, quick),
                config,
                name: spec,
                mirror,
            })
        })
        .collect()
}

pub(super) fn quick_config(mut c: ArchitectureConfig) -> ArchitectureConfig {
    for l in &mut c.layers {
        l.epochs = 1;
    }
    c
}
