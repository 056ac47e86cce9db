//! Streaming inference: one frame in, the frame's label, confidence and per-layer activations out.
//!
//! A [`Stream`] owns every buffer it needs, sized when it is created: a ring buffer per source (normalised
//! pose and motion vectors) and per layer (BMU node ids; a layer's output vector is its BMU's weight, read
//! from the network), long enough for the widest window reading it; one input scratch vector and one
//! inference state per layer; the decision block and the sliding-window vote. Pushing a frame writes into
//! these buffers and allocates nothing (errors aside): frame `t` lives in ring slot `t mod capacity`.

use som_core::{GrowingNetwork, InferenceState};

use crate::error::{DataError, HierarchyError, Result};
use crate::model::{assemble, Hierarchy, Source};
use crate::readout::{nearest_blocked, NodeBlocks, Readout};
use crate::vote::{Decision, DecisionBlock, SlidingVote};

/// What one layer did on the current frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LayerActivation {
    /// False during the layer's warm-up (its window not yet full); the other fields are then 0.
    pub ready: bool,
    /// The BMU.
    pub node: usize,
    /// Its activity exp(-d_b).
    pub activity: f64,
    /// `||x - w_b||`.
    pub quantization_error: f64,
}

/// The result of pushing one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameOutput<'a> {
    /// The frame's index since the stream started (or was reset).
    pub frame: usize,
    /// The frame's label through the model's readout (by default the top BMU's label; see
    /// [`crate::ArchitectureConfig::readout_neighbours`] and [`crate::ArchitectureConfig::frame_window`]);
    /// None during warm-up.
    pub label: Option<u32>,
    /// Its share in the readout's histogram (by default the BMU's label histogram).
    pub confidence: f64,
    /// A decision, when this frame completes a block of `decision_interval` ready frames.
    pub decision: Option<Decision>,
    /// The majority of the last `vote_window` decisions (updated at each decision).
    pub smoothed_label: Option<u32>,
    /// Per layer, in training order (the top last).
    pub layers: &'a [LayerActivation],
}

/// A live stream through a trained [`Hierarchy`]. Create with [`Stream::new`], push frames with
/// [`Stream::push`], start a new sequence with [`Stream::reset`].
#[derive(Debug, Clone)]
pub struct Stream<'m> {
    model: &'m Hierarchy,
    /// Frames through the layers since the start or the last reset, the held copies included.
    frame: usize,
    /// Read each sequence as if its first pose had been held for the warm-up ([`Stream::hold_first_pose`]).
    hold: bool,
    /// The held copies of the current sequence's first pose (0 or the model's warm-up).
    held: usize,
    /// The last `motion_lag` raw poses: frame f in slot `f mod motion_lag`.
    raw_ring: Vec<f64>,
    lag: usize,
    pose_ring: Vec<f64>,
    pose_capacity: usize,
    motion_ring: Vec<f64>,
    motion_capacity: usize,
    /// The motion's width ([`Hierarchy::motion_dim`]).
    motion_dim: usize,
    /// One frame's raw motion before scaling.
    motion_raw: Vec<f64>,
    /// One frame as the layers read it ([`crate::scaling::frame_features`]).
    features: Vec<f64>,
    node_rings: Vec<Vec<usize>>,
    states: Vec<InferenceState>,
    inputs: Vec<Vec<f64>>,
    activations: Vec<LayerActivation>,
    block: DecisionBlock,
    vote: SlidingVote,
    smoothed: Option<u32>,
    readout: Readout,
    /// The top layer's nearest nodes of the current frame (capacity `readout_neighbours`).
    near: Vec<(usize, f64)>,
    /// With more than one neighbour read, the top's weights blocked for the scan (the plain scan's
    /// result to the bit, eight distances side by side).
    top_blocks: Option<NodeBlocks>,
    /// The hand spread's recent frames ([`crate::ArchitectureConfig::hand_spread`]), if the model has it.
    spread: Option<crate::scaling::HandSpread>,
}

impl<'m> Stream<'m> {
    /// A stream with every buffer allocated.
    pub fn new(model: &'m Hierarchy) -> Self {
        let d = model.feature_dim();
        let layers = &model.layers;
        let mut pose_capacity = 1;
        let mut motion_capacity = 1;
        let mut layer_capacity = vec![1usize; layers.len()];
        for l in layers {
            let span = l.span();
            for s in &l.sources {
                match *s {
                    Source::Pose => pose_capacity = pose_capacity.max(span),
                    Source::Motion => motion_capacity = motion_capacity.max(span),
                    Source::Layer(i) => layer_capacity[i] = layer_capacity[i].max(span),
                }
            }
        }
        Stream {
            model,
            frame: 0,
            hold: false,
            held: 0,
            raw_ring: vec![0.0; model.config.motion_lag.max(1) * d],
            lag: model.config.motion_lag.max(1),
            pose_ring: vec![0.0; pose_capacity * d],
            pose_capacity,
            motion_ring: vec![0.0; motion_capacity * model.motion_dim()],
            motion_capacity,
            motion_dim: model.motion_dim(),
            motion_raw: vec![0.0; model.motion_dim()],
            features: vec![0.0; model.feature_dim()],
            spread: (model.config.hand_spread > 0)
                .then(|| crate::scaling::HandSpread::new(model.config.hand_spread)),
            node_rings: layer_capacity.iter().map(|&c| vec![0; c]).collect(),
            states: layers.iter().map(|l| l.network.new_state()).collect(),
            inputs: layers.iter().map(|l| vec![0.0; l.input_dim]).collect(),
            activations: vec![LayerActivation::default(); layers.len()],
            block: DecisionBlock::new(model.labels.classes(), model.config.decision_interval),
            vote: SlidingVote::new(model.config.vote_window, model.labels.classes()),
            smoothed: None,
            readout: Readout::new(
                model.config.readout_neighbours,
                model.config.frame_window,
                model.labels.classes(),
            ),
            near: Vec::with_capacity(model.config.readout_neighbours.max(1)),
            top_blocks: (model.config.readout_neighbours > 1).then(|| {
                let net = &layers[layers.len() - 1].network;
                NodeBlocks::build(net.node_count(), net.dim(), |n| net.weight(n))
            }),
        }
    }

    /// Starts a new sequence: clears the windows, the recursive contexts, the decision block and the vote.
    pub fn reset(&mut self) {
        self.frame = 0;
        self.held = 0;
        self.states.iter_mut().for_each(InferenceState::reset);
        self.activations
            .iter_mut()
            .for_each(|a| *a = LayerActivation::default());
        self.block.reset();
        self.vote.reset();
        self.smoothed = None;
        self.readout.reset();
        if let Some(s) = self.spread.as_mut() {
            s.reset();
        }
    }

    /// Restricts the labels from here on to the classes `classes` (ids), the streaming form of
    /// [`Hierarchy::predict_sequence_restricted`]: each frame's label histogram keeps only those classes
    /// and is normalised over them (a room's activities, say). The readout's window starts empty; the
    /// layers, the decision block and the vote go on. An empty list, or an id that is not a class, is an
    /// error and leaves the stream as it was.
    pub fn restrict_to(&mut self, classes: &[u32]) -> Result<()> {
        let n = self.model.labels.classes();
        if classes.is_empty() {
            return Err(crate::DataError::EmptyClassSubset.into());
        }
        if let Some(&bad) = classes.iter().find(|&&c| c as usize >= n) {
            return Err(crate::DataError::UnknownClass {
                class: bad,
                classes: n,
            }
            .into());
        }
        self.readout = self.fresh_readout().restricted_to(classes);
        Ok(())
    }

    /// Lifts [`Stream::restrict_to`]: every class again, the readout's window empty.
    pub fn unrestricted(&mut self) {
        self.readout = self.fresh_readout();
    }

    fn fresh_readout(&self) -> Readout {
        let c = &self.model.config;
        Readout::new(
            c.readout_neighbours,
            c.frame_window,
            self.model.labels.classes(),
        )
    }

    /// Frames pushed since the start or the last reset (the held copies of
    /// [`Stream::hold_first_pose`] not counted).
    pub fn frames(&self) -> usize {
        self.frame - self.held
    }

    /// With `true`, each sequence (from the stream's start, and after every [`Stream::reset`]) is read as
    /// if its first pose had been held for the model's warm-up before it began, what
    /// [`crate::select::padded_for_warm_up`] does to a batch and how the recognition protocols score
    /// every frame: the first frame pushed already has a label, and the frames and decisions keep the
    /// sequence's own indices. Off by default (the first [`Hierarchy::warm_up`] frames have none).
    /// Takes effect at the next sequence's first frame.
    pub fn hold_first_pose(&mut self, on: bool) {
        self.hold = on;
    }

    /// Total capacity of the stream's buffers, in elements; constant over the stream's life (pushing
    /// never grows a buffer).
    pub fn footprint(&self) -> usize {
        self.raw_ring.capacity()
            + self.pose_ring.capacity()
            + self.motion_ring.capacity()
            + self.motion_raw.capacity()
            + self.features.capacity()
            + self.node_rings.iter().map(Vec::capacity).sum::<usize>()
            + self.inputs.iter().map(Vec::capacity).sum::<usize>()
            + self.states.iter().map(|s| s.context().len()).sum::<usize>()
            + self.activations.capacity()
            + self.readout.footprint()
            + self.near.capacity() * 2
            + self.top_blocks.as_ref().map_or(0, NodeBlocks::footprint)
            + self
                .spread
                .as_ref()
                .map_or(0, crate::scaling::HandSpread::footprint)
    }

    /// Pushes one frame's raw pose (the model's pose dimension, finite). Motion is computed inside from
    /// the previous frame.
    pub fn push(&mut self, pose: &[f64]) -> Result<FrameOutput<'_>> {
        if self.hold && self.frame == 0 {
            // The held copies are all inside the warm-up: no label, no decision, nothing to report.
            for _ in 0..self.model.warm_up() {
                self.push_frame(pose)?;
            }
            self.held = self.frame;
        }
        self.push_frame(pose)
    }

    fn push_frame(&mut self, pose: &[f64]) -> Result<FrameOutput<'_>> {
        let model = self.model;
        let d = model.feature_dim();
        if pose.len() != model.pose_dim {
            return Err(DataError::PoseDimension {
                sequence: 0,
                expected: model.pose_dim,
                got: pose.len(),
            }
            .into());
        }
        if let Some((column, &value)) = pose.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(DataError::NonFinite {
                sequence: 0,
                frame: self.frame - self.held,
                column,
                value,
            }
            .into());
        }
        // The config's torso scaling, head-relative hands and hand spread, as in training
        // (crate::scaling).
        let pose: &[f64] = if crate::scaling::changes_frames(&model.config) {
            crate::scaling::frame_features(&model.config, pose, &mut self.features);
            if let Some(s) = self.spread.as_mut() {
                let at = crate::scaling::spread_offset(&model.config, pose.len());
                let (frame, rest) = self.features.split_at_mut(at);
                s.push(frame, rest);
            }
            &self.features
        } else {
            pose
        };
        let t = self.frame;
        let slot = (t % self.pose_capacity) * d;
        model
            .pose_scaler
            .apply(pose, &mut self.pose_ring[slot..slot + d]);
        // The frame `max(t - lag, 0)`: while t < lag, frame 0 still sits in slot 0; after that, frame
        // t - lag sits in the slot frame t is about to take.
        let raw_slot = if t >= self.lag { (t % self.lag) * d } else { 0 };
        if t > 0 {
            let md = self.motion_dim;
            let slot = (t % self.motion_capacity) * md;
            let prev = &self.raw_ring[raw_slot..raw_slot + d];
            model.config.motion.encode(pose, prev, &mut self.motion_raw);
            model
                .motion_scaler
                .apply(&self.motion_raw, &mut self.motion_ring[slot..slot + md]);
        }
        let own = (t % self.lag) * d;
        self.raw_ring[own..own + d].copy_from_slice(pose);

        let layers = &model.layers;
        for (i, layer) in layers.iter().enumerate() {
            if t < layer.start {
                self.activations[i] = LayerActivation::default();
                continue;
            }
            let (pose_ring, pc) = (&self.pose_ring, self.pose_capacity);
            let (motion_ring, mc, md) = (&self.motion_ring, self.motion_capacity, self.motion_dim);
            let node_rings = &self.node_rings;
            assemble(
                layer,
                t,
                |s, f| match s {
                    Source::Pose => &pose_ring[(f % pc) * d..(f % pc) * d + d],
                    Source::Motion => &motion_ring[(f % mc) * md..(f % mc) * md + md],
                    Source::Layer(j) => {
                        let ring = &node_rings[j];
                        layers[j].network.weight(ring[f % ring.len()])
                    }
                },
                &mut self.inputs[i],
            );
            let bmu = layer
                .network
                .infer(&mut self.states[i], &self.inputs[i])
                .map_err(|e| HierarchyError::network(&layer.name, e))?;
            let ring = &mut self.node_rings[i];
            let cap = ring.len();
            ring[t % cap] = bmu.node;
            self.activations[i] = LayerActivation {
                ready: true,
                node: bmu.node,
                activity: bmu.activity,
                quantization_error: bmu.quantization_error,
            };
        }
        self.frame += 1;
        let top = *self.activations.last().expect("a model has layers");
        let (label, confidence, decision) = if top.ready {
            let k = self.readout.neighbours();
            if k > 1 {
                let blocks = self
                    .top_blocks
                    .as_ref()
                    .expect("built by Stream::new whenever more than one neighbour is read");
                let input = &self.inputs[layers.len() - 1];
                nearest_blocked(blocks, input, k, &mut self.near);
            } else {
                self.near.clear();
                self.near.push((top.node, top.quantization_error));
            }
            let (label, confidence) = self.readout.push(&model.labels, &self.near);
            let decision = self.block.push(t, label, confidence).map(|d| Decision {
                frame: d.frame - self.held,
                ..d
            });
            if let Some(dec) = decision {
                self.smoothed = self.vote.push(dec.label);
            }
            (label, confidence, decision)
        } else {
            (None, 0.0, None)
        };
        Ok(FrameOutput {
            frame: t - self.held,
            label,
            confidence,
            decision,
            smoothed_label: self.smoothed,
            layers: &self.activations,
        })
    }
}

impl Hierarchy {
    /// A new stream through this model.
    pub fn stream(&self) -> Stream<'_> {
        Stream::new(self)
    }
}
