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
use crate::readout::{argmax, nearest_blocked, NodeBlocks, Readout};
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
    /// The frames between two vectors of the window ([`crate::LayerConfig::stride`]).
    pub(crate) stride: usize,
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
    /// The window's stride s.
    pub fn stride(&self) -> usize {
        self.stride
    }
    /// The frames a window spans: (q - 1) s + 1 (what a stream keeps of each input).
    pub fn span(&self) -> usize {
        (self.window - 1) * self.stride + 1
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
    /// The frame's label through the readout: by default the top BMU's label (see
    /// [`ArchitectureConfig::readout_neighbours`] and [`ArchitectureConfig::frame_window`]); None before
    /// the hierarchy's warm-up ends, or if no label exists.
    pub label: Option<u32>,
    /// The share of that label in the readout's histogram (by default the BMU's).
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
    /// summed label histograms, as the configuration's [`crate::SequenceVote`] says.
    pub label: Option<u32>,
    /// The sequence's label by each vote (`label` is the configured one's), so that a model selection
    /// can choose the vote without running the sequence again.
    #[serde(default)]
    pub votes: SequenceVotes,
    /// Per layer (training order), the BMU of each frame from the layer's start on.
    pub layers: Vec<Vec<Bmu>>,
}

/// A sequence's label by each [`SequenceVote`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SequenceVotes {
    /// The majority of the decisions' labels (ties to the lowest id).
    pub majority: Option<u32>,
    /// The argmax of the summed, normalised label histograms of the ready frames.
    pub histograms: Option<u32>,
}

impl SequenceVotes {
    /// The label by `vote`.
    pub fn get(&self, vote: SequenceVote) -> Option<u32> {
        match vote {
            SequenceVote::Majority => self.majority,
            SequenceVote::Histograms => self.histograms,
        }
    }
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
    // The k-th vector of the window (oldest first) is frame t - (q - 1 - k) s.
    let s = layer.stride;
    match layer.pool {
        Pool::Concat => {
            let mut off = 0;
            for k in 0..q {
                let f = t - (q - 1 - k) * s;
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
                let f = t - (q - 1 - k) * s;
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
                Input::Motion => (
                    Source::Motion,
                    config.motion.dim(pose_dim).unwrap_or(pose_dim),
                    1,
                ),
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
        out.push((sources, frame_dim, input_dim, start + l.span() - 1));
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

mod run;

pub(crate) use run::layer_weights;
