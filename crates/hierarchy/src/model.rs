//! The trained hierarchy: layer-by-layer training, label association at the top, batch inference.

use std::time::Instant;

use ndarray::{Array2, ArrayView2};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use som_core::{bmu_batch, Bmu, GrowingNetwork, Network, NetworkKind};

use crate::config::{ArchitectureConfig, Input, Labelling, Pool, SequenceVote};
use crate::error::{DataError, HierarchyError, Result};
use crate::labels::LabelTable;
use crate::normalize::Scaler;
use crate::vote::{majority, Decision, DecisionBlock};

/// Where a layer's input comes from, resolved to indices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Source {
    Pose,
    Motion,
    /// Index into [`Hierarchy::layers`] (training order).
    Layer(usize),
}

/// One trained layer.
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    pub(crate) name: String,
    pub(crate) sources: Vec<Source>,
    /// One factor per source (all 1 when the config gives none).
    pub(crate) weights: Vec<f64>,
    pub(crate) window: usize,
    pub(crate) pool: Pool,
    pub(crate) network: Network,
    /// Sum of the inputs' dimensions (one frame of the window).
    pub(crate) frame_dim: usize,
    /// The network's input dimension.
    pub(crate) input_dim: usize,
    /// The first frame (0-based within a sequence or stream) at which this layer has an output.
    pub(crate) start: usize,
}

impl Layer {
    /// The layer's name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Its network.
    pub fn network(&self) -> &Network {
        &self.network
    }
    /// The window q.
    pub fn window(&self) -> usize {
        self.window
    }
    /// The network's input dimension.
    pub fn input_dim(&self) -> usize {
        self.input_dim
    }
    /// The first frame index at which the layer produces an output (its warm-up).
    pub fn start(&self) -> usize {
        self.start
    }
}

/// One training sequence: poses (rows = frames, columns = the pose encoding, e.g. 39 hip-relative values
/// or 11 body-model values) and their labels.
#[derive(Debug, Clone, Copy)]
pub struct TrainingSequence<'a> {
    /// Raw (unnormalised) poses, one frame a row.
    pub poses: ArrayView2<'a, f64>,
    /// One label for every frame (None: unlabelled).
    pub label: Option<u32>,
    /// Per-frame labels, overriding `label` when given (one per row).
    pub frame_labels: Option<&'a [Option<u32>]>,
}

impl<'a> TrainingSequence<'a> {
    /// A sequence whose frames all carry `label`.
    pub fn labelled(poses: ArrayView2<'a, f64>, label: u32) -> Self {
        TrainingSequence {
            poses,
            label: Some(label),
            frame_labels: None,
        }
    }
    /// An unlabelled sequence (trains the networks, not the labels).
    pub fn unlabelled(poses: ArrayView2<'a, f64>) -> Self {
        TrainingSequence {
            poses,
            label: None,
            frame_labels: None,
        }
    }
    /// A sequence with a label per frame.
    pub fn with_frame_labels(poses: ArrayView2<'a, f64>, labels: &'a [Option<u32>]) -> Self {
        TrainingSequence {
            poses,
            label: None,
            frame_labels: Some(labels),
        }
    }
    fn label_at(&self, t: usize) -> Option<u32> {
        match self.frame_labels {
            Some(l) => l[t],
            None => self.label,
        }
    }
}

/// Progress of training, handed to the callback.
#[derive(Debug, Clone, Copy)]
pub struct TrainProgress<'a> {
    /// The layer being trained.
    pub layer: &'a str,
    /// Its index in training order.
    pub layer_index: usize,
    /// Number of layers.
    pub layers: usize,
    /// 1-based epoch.
    pub epoch: usize,
    /// Rows done in this epoch.
    pub rows: usize,
    /// Rows per epoch.
    pub rows_per_epoch: usize,
    /// Current node count.
    pub nodes: usize,
}

/// What training one layer did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayerReport {
    /// The layer.
    pub name: String,
    /// Its network kind.
    pub network: NetworkKind,
    /// The network's input dimension.
    pub input_dim: usize,
    /// Training rows per epoch (after subsampling).
    pub rows: usize,
    /// Epochs.
    pub epochs: usize,
    /// Nodes at the end.
    pub nodes: usize,
    /// Edges at the end.
    pub edges: usize,
    /// The peak node count.
    pub peak_nodes: usize,
    /// Insertions during training.
    pub insertions: usize,
    /// Mean activity during the last epoch.
    pub mean_activity: f64,
    /// Mean frozen quantization error over all training frames (not subsampled).
    pub quantization_error: f64,
    /// Wall-clock seconds (training and the frozen pass).
    pub seconds: f64,
}

/// What training the whole hierarchy did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingReport {
    /// Per layer, in training order.
    pub layers: Vec<LayerReport>,
    /// Training sequences.
    pub sequences: usize,
    /// Training frames.
    pub frames: usize,
    /// Frames that reached the top with a label.
    pub labelled_top_frames: usize,
    /// Wall-clock seconds in all.
    pub seconds: f64,
}

/// The result of one frame of inference.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FramePrediction {
    /// Frame index in the sequence.
    pub frame: usize,
    /// The top BMU's label (None before the hierarchy's warm-up ends, or if no label exists).
    pub label: Option<u32>,
    /// The share of that label in the node's histogram.
    pub confidence: f64,
    /// The top BMU (None during warm-up).
    pub node: Option<usize>,
    /// The top BMU's activity.
    pub activity: f64,
}

/// The result of inference over a whole sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SequencePrediction {
    /// One entry per input frame.
    pub frames: Vec<FramePrediction>,
    /// The decisions (one per `decision_interval` ready frames).
    pub decisions: Vec<Decision>,
    /// The sequence's label: the majority of the decisions (ties to the lowest id), or the argmax of the
    /// summed label histograms ([`crate::SequenceVote`]).
    pub label: Option<u32>,
    /// Per layer (training order), the BMU of each frame from the layer's start on.
    pub layers: Vec<Vec<Bmu>>,
}

/// A trained pose-motion hierarchy. Build with [`Hierarchy::train`], infer with
/// [`Hierarchy::predict_sequence`] or a [`crate::Stream`], persist with [`Hierarchy::to_bytes`] /
/// [`Hierarchy::from_bytes`].
#[derive(Debug, Clone, PartialEq)]
pub struct Hierarchy {
    pub(crate) config: ArchitectureConfig,
    pub(crate) pose_dim: usize,
    pub(crate) pose_scaler: Scaler,
    pub(crate) motion_scaler: Scaler,
    /// In training order; the top is last.
    pub(crate) layers: Vec<Layer>,
    pub(crate) labels: LabelTable,
    pub(crate) class_names: Vec<String>,
}

/// Normalised sources and per-layer BMUs of one sequence.
pub(crate) struct Trace {
    pub pose: Array2<f64>,
    /// Row t = normalised `pose_t - pose_{t-1}`; row 0 is unused (zeros).
    pub motion: Array2<f64>,
    pub bmus: Vec<Vec<Bmu>>,
}

impl Trace {
    fn frames(&self) -> usize {
        self.pose.nrows()
    }
}

/// Writes a layer's input at frame `t` into `out`, reading each source's vector at a frame through `get`.
#[inline]
pub(crate) fn assemble<'a, F>(layer: &Layer, t: usize, mut get: F, out: &mut [f64])
where
    F: FnMut(Source, usize) -> &'a [f64],
{
    let q = layer.window;
    match layer.pool {
        Pool::Concat => {
            let mut off = 0;
            for k in 0..q {
                let f = t + 1 + k - q;
                for (&s, &w) in layer.sources.iter().zip(&layer.weights) {
                    let v = get(s, f);
                    let dst = &mut out[off..off + v.len()];
                    if w == 1.0 {
                        dst.copy_from_slice(v);
                    } else {
                        dst.iter_mut().zip(v).for_each(|(o, &x)| *o = w * x);
                    }
                    off += v.len();
                }
            }
        }
        Pool::Max | Pool::Mean => {
            let max = layer.pool == Pool::Max;
            out.iter_mut()
                .for_each(|o| *o = if max { f64::NEG_INFINITY } else { 0.0 });
            for k in 0..q {
                let f = t + 1 + k - q;
                let mut off = 0;
                for (&s, &w) in layer.sources.iter().zip(&layer.weights) {
                    let v = get(s, f);
                    for (o, &x) in out[off..off + v.len()].iter_mut().zip(v) {
                        let x = w * x;
                        if max {
                            *o = o.max(x);
                        } else {
                            *o += x;
                        }
                    }
                    off += v.len();
                }
            }
            if !max {
                let inv = 1.0 / q as f64;
                out.iter_mut().for_each(|o| *o *= inv);
            }
        }
    }
}

/// A layer resolved from its config: sources, frame dimension, input dimension, start frame.
pub(crate) type Resolved = (Vec<Source>, usize, usize, usize);

/// Resolves the layers of a validated config in training order, with dimensions and starts.
pub(crate) fn resolve(
    config: &ArchitectureConfig,
    pose_dim: usize,
) -> std::result::Result<Vec<Resolved>, crate::ConfigError> {
    let order = config.order()?;
    let mut out: Vec<Resolved> = Vec::new();
    for &i in &order {
        let l = &config.layers[i];
        let mut sources = Vec::new();
        let (mut frame_dim, mut start) = (0, 0);
        for input in l.parsed_inputs() {
            let (s, d, st) = match input {
                Input::Pose => (Source::Pose, pose_dim, 0),
                Input::Motion => (Source::Motion, pose_dim, 1),
                Input::Layer(n) => {
                    let pos = order
                        .iter()
                        .position(|&j| config.layers[j].name == n)
                        .expect("validated input");
                    (Source::Layer(pos), out[pos].2, out[pos].3)
                }
            };
            sources.push(s);
            frame_dim += d;
            start = start.max(st);
        }
        let input_dim = match l.pool {
            Pool::Concat => frame_dim * l.window,
            _ => frame_dim,
        };
        out.push((sources, frame_dim, input_dim, start + l.window - 1));
    }
    Ok(out)
}

fn check_sequences(
    sequences: &[TrainingSequence<'_>],
    classes: usize,
) -> std::result::Result<usize, DataError> {
    let mut dim = None;
    let mut frames = 0;
    for (s, seq) in sequences.iter().enumerate() {
        let d = seq.poses.ncols();
        match dim {
            None => dim = Some(d),
            Some(e) if e != d => {
                return Err(DataError::PoseDimension {
                    sequence: s,
                    expected: e,
                    got: d,
                })
            }
            _ => {}
        }
        if let Some(l) = seq.frame_labels {
            if l.len() != seq.poses.nrows() {
                return Err(DataError::LabelCount {
                    sequence: s,
                    frames: seq.poses.nrows(),
                    labels: l.len(),
                });
            }
        }
        for t in 0..seq.poses.nrows() {
            if let Some(label) = seq.label_at(t) {
                if label as usize >= classes {
                    return Err(DataError::LabelOutOfRange {
                        sequence: s,
                        label,
                        classes,
                    });
                }
            }
        }
        for ((frame, column), &value) in seq.poses.indexed_iter() {
            if !value.is_finite() {
                return Err(DataError::NonFinite {
                    sequence: s,
                    frame,
                    column,
                    value,
                });
            }
        }
        frames += seq.poses.nrows();
    }
    match dim {
        Some(d) if d > 0 && frames > 0 => Ok(d),
        _ => Err(DataError::Empty),
    }
}

impl Hierarchy {
    /// Trains a hierarchy layer by layer: fits the pose and motion scalers on all training frames, then
    /// trains each layer (in [`ArchitectureConfig::order`]) fully on the frozen outputs of the layers below,
    /// then counts the labels at the top. `class_names[i]` names label id `i`; every label must be
    /// `< class_names.len()`. Deterministic for a given config (its seed) and data.
    pub fn train(
        config: &ArchitectureConfig,
        class_names: &[String],
        sequences: &[TrainingSequence<'_>],
        progress: &mut dyn FnMut(TrainProgress<'_>),
    ) -> Result<(Hierarchy, TrainingReport)> {
        let started = Instant::now();
        config.validate()?;
        let pose_dim = check_sequences(sequences, class_names.len())?;
        let resolved = resolve(config, pose_dim)?;
        let order = config.order()?;

        // Scalers: pose over every frame, motion over every consecutive pair.
        let pose_scaler = Scaler::fit(
            config.normalization,
            pose_dim,
            sequences
                .iter()
                .flat_map(|s| s.poses.rows().into_iter())
                .map(|r| {
                    r.to_slice()
                        .map(<[f64]>::to_vec)
                        .unwrap_or_else(|| r.to_vec())
                })
                .collect::<Vec<_>>()
                .iter()
                .map(Vec::as_slice),
        );
        let mut motion_rows = Vec::new();
        let lag = config.motion_lag.max(1);
        for s in sequences {
            for t in 1..s.poses.nrows() {
                let d: Vec<f64> = s
                    .poses
                    .row(t)
                    .iter()
                    .zip(s.poses.row(t.saturating_sub(lag)).iter())
                    .map(|(a, b)| a - b)
                    .collect();
                motion_rows.push(d);
            }
        }
        let motion_scaler = Scaler::fit(
            config.normalization,
            pose_dim,
            motion_rows.iter().map(Vec::as_slice),
        );
        drop(motion_rows);

        let mut model = Hierarchy {
            config: config.clone(),
            pose_dim,
            pose_scaler,
            motion_scaler,
            layers: Vec::new(),
            labels: LabelTable::empty(class_names.len()),
            class_names: class_names.to_vec(),
        };
        let mut traces: Vec<Trace> = sequences.iter().map(|s| model.normalise(s.poses)).collect();
        let mut report = TrainingReport {
            layers: Vec::new(),
            sequences: sequences.len(),
            frames: sequences.iter().map(|s| s.poses.nrows()).sum(),
            labelled_top_frames: 0,
            seconds: 0.0,
        };
        let top_index = order.len() - 1;
        for (pos, &ci) in order.iter().enumerate() {
            let layer_started = Instant::now();
            let lc = &config.layers[ci];
            let (sources, frame_dim, input_dim, start) = resolved[pos].clone();
            let is_top = pos == top_index;
            let online_labels = is_top && config.labelling == Labelling::Online;
            // The training rows: (sequence, frame), subsampled, shuffled when asked.
            let mut rows: Vec<(u32, u32)> = Vec::new();
            for (s, tr) in traces.iter().enumerate() {
                for t in (start..tr.frames()).step_by(lc.subsample) {
                    rows.push((s as u32, t as u32));
                }
            }
            if rows.len() < 2 {
                return Err(DataError::TooFewInputs {
                    layer: lc.name.clone(),
                    rows: rows.len(),
                }
                .into());
            }
            let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
            rng.set_stream(pos as u64 + 1);
            if lc.shuffle {
                rows.shuffle(&mut rng);
            }
            // A placeholder network to assemble with; replaced right after initialisation.
            let mut layer = Layer {
                name: lc.name.clone(),
                weights: layer_weights(lc),
                sources,
                window: lc.window,
                pool: lc.pool,
                network: placeholder_network(),
                frame_dim,
                input_dim,
                start,
            };
            // Initialisation sample: the first rows in training order (Init::First takes the first two).
            let init_rows = rows.len().min(1024);
            let mut init = Array2::zeros((init_rows, input_dim));
            for (r, &(s, t)) in rows[..init_rows].iter().enumerate() {
                let out = init.row_mut(r).into_slice().expect("standard layout");
                model.assemble_trace(&layer, &traces[s as usize], t as usize, out);
            }
            layer.network = lc
                .network
                .build(init.view(), &mut rng)
                .map_err(|e| HierarchyError::network(&lc.name, e))?;
            drop(init);
            let mut scratch = vec![0.0; input_dim];
            let (mut insertions, mut activity_sum) = (0usize, 0.0);
            for epoch in 1..=lc.epochs {
                activity_sum = 0.0;
                let mut last_seq = u32::MAX;
                for (done, &(s, t)) in rows.iter().enumerate() {
                    if s != last_seq {
                        layer.network.reset_context();
                        last_seq = s;
                    }
                    model.assemble_trace(&layer, &traces[s as usize], t as usize, &mut scratch);
                    let label = if online_labels {
                        sequences[s as usize].label_at(t as usize)
                    } else {
                        None
                    };
                    let step = layer
                        .network
                        .partial_fit(&scratch, label)
                        .map_err(|e| HierarchyError::network(&lc.name, e))?;
                    insertions += step.inserted.is_some() as usize;
                    activity_sum += step.activity;
                    if (done + 1) % 4096 == 0 {
                        progress(TrainProgress {
                            layer: &lc.name,
                            layer_index: pos,
                            layers: order.len(),
                            epoch,
                            rows: done + 1,
                            rows_per_epoch: rows.len(),
                            nodes: layer.network.node_count(),
                        });
                    }
                }
                layer.network.end_epoch();
            }
            layer.network.finish_training();
            // The frozen pass: this layer's BMUs over every frame of every sequence.
            let (mut qe, mut n) = (0.0, 0usize);
            for tr in traces.iter_mut() {
                let bmus = model.layer_bmus(&layer, tr)?;
                qe += bmus.iter().map(|b| b.quantization_error).sum::<f64>();
                n += bmus.len();
                tr.bmus.push(bmus);
            }
            report.layers.push(LayerReport {
                name: lc.name.clone(),
                network: layer.network.kind(),
                input_dim,
                rows: rows.len(),
                epochs: lc.epochs,
                nodes: layer.network.node_count(),
                edges: layer.network.edge_count(),
                peak_nodes: layer.network.peak_nodes(),
                insertions,
                mean_activity: activity_sum / rows.len() as f64,
                quantization_error: if n > 0 { qe / n as f64 } else { f64::NAN },
                seconds: layer_started.elapsed().as_secs_f64(),
            });
            model.layers.push(layer);
        }
        // Label association at the top.
        let top = model.layers.last().expect("at least one layer");
        let labels = match config.labelling {
            Labelling::Online => {
                let mut table = LabelTable::from_store(
                    top.network.labels(),
                    top.network.node_count(),
                    class_names.len(),
                );
                table.fill_unlabelled(top.network.weights());
                table
            }
            Labelling::Frozen => {
                let mut table = LabelTable::zeros(top.network.node_count(), class_names.len());
                for (s, tr) in traces.iter().enumerate() {
                    let bmus = tr.bmus.last().expect("top BMUs");
                    for (k, b) in bmus.iter().enumerate() {
                        if let Some(l) = sequences[s].label_at(top.start + k) {
                            table.count(b.node, l);
                        }
                    }
                }
                table.fill_unlabelled(top.network.weights());
                table
            }
        };
        report.labelled_top_frames = traces
            .iter()
            .enumerate()
            .map(|(s, tr)| {
                (top.start..tr.frames())
                    .filter(|&t| sequences[s].label_at(t).is_some())
                    .count()
            })
            .sum();
        if report.labelled_top_frames == 0 || labels.is_empty() {
            return Err(DataError::NoLabels.into());
        }
        model.labels = labels.finish();
        report.seconds = started.elapsed().as_secs_f64();
        Ok((model, report))
    }

    /// Normalised pose and motion of a sequence (no BMUs yet).
    pub(crate) fn normalise(&self, poses: ArrayView2<'_, f64>) -> Trace {
        let frames = poses.nrows();
        let d = self.pose_dim;
        let mut pose = Array2::zeros((frames, d));
        let mut motion = Array2::zeros((frames, d));
        let lag = self.config.motion_lag.max(1);
        let mut raw = vec![0.0; d];
        let mut prev = vec![0.0; d];
        for t in 0..frames {
            raw.iter_mut()
                .zip(poses.row(t).iter())
                .for_each(|(r, v)| *r = *v);
            self.pose_scaler
                .apply(&raw, pose.row_mut(t).into_slice().expect("standard layout"));
            if t > 0 {
                prev.iter_mut()
                    .zip(poses.row(t.saturating_sub(lag)).iter())
                    .for_each(|(r, v)| *r = *v);
                self.motion_scaler.apply_difference(
                    &raw,
                    &prev,
                    motion.row_mut(t).into_slice().expect("standard layout"),
                );
            }
        }
        Trace {
            pose,
            motion,
            bmus: Vec::new(),
        }
    }

    fn assemble_trace(&self, layer: &Layer, trace: &Trace, t: usize, out: &mut [f64]) {
        let layers = &self.layers;
        assemble(
            layer,
            t,
            |s, f| match s {
                Source::Pose => trace.pose.row(f).to_slice().expect("standard layout"),
                Source::Motion => trace.motion.row(f).to_slice().expect("standard layout"),
                Source::Layer(i) => {
                    let l = &layers[i];
                    l.network.weight(trace.bmus[i][f - l.start].node)
                }
            },
            out,
        );
    }

    /// The BMUs of `layer` over every frame of a trace from the layer's start on (batched for networks
    /// without context).
    fn layer_bmus(&self, layer: &Layer, trace: &Trace) -> Result<Vec<Bmu>> {
        let frames = trace.frames();
        if frames <= layer.start {
            return Ok(Vec::new());
        }
        let rows = frames - layer.start;
        let mut input = Array2::zeros((rows, layer.input_dim));
        for r in 0..rows {
            let out = input.row_mut(r).into_slice().expect("standard layout");
            self.assemble_trace(layer, trace, layer.start + r, out);
        }
        let net = &layer.network;
        if net.context_depth() > 0 {
            net.bmu_sequence(input.view())
                .map_err(|e| HierarchyError::network(&layer.name, e))
        } else {
            Ok(bmu_batch(net, input.view())
                .map_err(|e| HierarchyError::network(&layer.name, e))?
                .into_iter()
                .map(|(node, d)| Bmu {
                    node,
                    distance: d,
                    quantization_error: d,
                    activity: (-d).exp(),
                })
                .collect())
        }
    }

    /// Batch inference over one whole sequence (rows = frames of raw poses): every layer's BMUs, the top's
    /// label per frame, the decisions and the sequence's majority label. Equal to pushing the frames through
    /// a fresh [`crate::Stream`].
    pub fn predict_sequence(&self, poses: ArrayView2<'_, f64>) -> Result<SequencePrediction> {
        if poses.ncols() != self.pose_dim {
            return Err(DataError::PoseDimension {
                sequence: 0,
                expected: self.pose_dim,
                got: poses.ncols(),
            }
            .into());
        }
        if let Some(((frame, column), &value)) = poses.indexed_iter().find(|(_, v)| !v.is_finite())
        {
            return Err(DataError::NonFinite {
                sequence: 0,
                frame,
                column,
                value,
            }
            .into());
        }
        let mut trace = self.normalise(poses);
        for l in &self.layers {
            let bmus = self.layer_bmus(l, &trace)?;
            trace.bmus.push(bmus);
        }
        let top = self.layers.last().expect("a model has layers");
        let top_bmus = trace.bmus.last().expect("top BMUs");
        let mut frames = Vec::with_capacity(poses.nrows());
        let mut block = DecisionBlock::new(self.labels.classes(), self.config.decision_interval);
        let mut decisions = Vec::new();
        for t in 0..poses.nrows() {
            let fp = if t >= top.start {
                let b = top_bmus[t - top.start];
                let label = self.labels.predict(b.node);
                let confidence = self.labels.confidence(b.node);
                if let Some(d) = block.push(t, label, confidence) {
                    decisions.push(d);
                }
                FramePrediction {
                    frame: t,
                    label,
                    confidence,
                    node: Some(b.node),
                    activity: b.activity,
                }
            } else {
                FramePrediction {
                    frame: t,
                    label: None,
                    confidence: 0.0,
                    node: None,
                    activity: 0.0,
                }
            };
            frames.push(fp);
        }
        let label = match self.config.sequence_vote {
            SequenceVote::Majority => {
                majority(decisions.iter().map(|d| d.label), self.labels.classes())
            }
            SequenceVote::Histograms => {
                let mut sum = vec![0.0; self.labels.classes()];
                for b in top_bmus {
                    let h = self.labels.histogram(b.node);
                    let total: f64 = h.iter().sum();
                    if total > 0.0 {
                        sum.iter_mut().zip(h).for_each(|(s, &v)| *s += v / total);
                    }
                }
                let mut best: Option<(usize, f64)> = None;
                for (l, &v) in sum.iter().enumerate() {
                    if v > 0.0 && best.is_none_or(|(_, b)| v > b) {
                        best = Some((l, v));
                    }
                }
                best.map(|(l, _)| l as u32)
            }
        };
        Ok(SequencePrediction {
            frames,
            decisions,
            label,
            layers: trace.bmus,
        })
    }

    /// The configuration it was trained with.
    pub fn config(&self) -> &ArchitectureConfig {
        &self.config
    }
    /// The layers in training order (the top last).
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }
    /// A layer by name.
    pub fn layer(&self, name: &str) -> Option<&Layer> {
        self.layers.iter().find(|l| l.name == name)
    }
    /// The top layer.
    pub fn top(&self) -> &Layer {
        self.layers.last().expect("a model has layers")
    }
    /// The pose dimension it expects.
    pub fn pose_dim(&self) -> usize {
        self.pose_dim
    }
    /// The class names (label id = index).
    pub fn class_names(&self) -> &[String] {
        &self.class_names
    }
    /// The top layer's label table.
    pub fn labels(&self) -> &LabelTable {
        &self.labels
    }
    /// The pose scaler.
    pub fn pose_scaler(&self) -> &Scaler {
        &self.pose_scaler
    }
    /// The motion scaler.
    pub fn motion_scaler(&self) -> &Scaler {
        &self.motion_scaler
    }
    /// The frames a stream needs before its first label: the top layer's start.
    pub fn warm_up(&self) -> usize {
        self.top().start
    }
}

/// The per-source factors of a layer (all 1 when the config gives none).
pub(crate) fn layer_weights(lc: &crate::config::LayerConfig) -> Vec<f64> {
    if lc.input_weights.is_empty() {
        vec![1.0; lc.inputs.len()]
    } else {
        lc.input_weights.clone()
    }
}

/// A tiny valid network standing in for a layer's network while its training input is assembled (the
/// input of a layer never reads the layer's own network).
fn placeholder_network() -> Network {
    let data = ndarray::array![[0.0], [1.0]];
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    som_core::NetworkParams::Gwr(som_core::GwrParams::new(2).init(som_core::Init::First))
        .build(data.view(), &mut rng)
        .expect("a two-node GWR on two points builds")
}
