//! `continual`: class-incremental learning without revisiting old data (the chapter's Section 5).
//!
//! Classes arrive one at a time; a model sees the training clips of class i (several passes) and never
//! sees them again. After each step every class seen so far is tested: `R[i][j]` is the accuracy on the
//! test clips of class j after step i. Reported: the average accuracy after the last step
//! `ACC = mean_j R[T-1][j]`, backward transfer `BWT = mean_{j<T-1} (R[T-1][j] - R[j][j])` (Lopez-Paz &
//! Ranzato 2017) and forgetting `F = mean_{j<T-1} max_{l<T-1} (R[l][j] - R[T-1][j])` (Chaudhry et al. 2018).
//!
//! Models:
//! - **Skeletons, growing**: a two-layer GWR model written here (the hierarchy crate's architectures A and
//!   B train in batch only, with no call that learns one sequence at a time): layer 1 a GWR on each frame's
//!   pose-motion vector, layer 2 a Gamma-GWR (K = 2) on the sequence of layer-1 BMU weights that counts the
//!   labels. A clip's label is the majority of its frames' layer-2 BMU labels.
//! - **Images, growing**: `hierarchy::deep::DeepModel::learn_sequence` on the rendered silhouettes.
//! - **Baseline**: `crate::baseline::Softmax` (multinomial logistic regression, SGD) on the same per-frame
//!   features (for images: the deep model's pooled STS inputs as its patch layers give them at that
//!   step), trained the same sequential way; a clip's label is the majority of its frames'.
//!
//! Labels: 0%, 25% or 50% of the training clips have their label missing (the growing model learns from
//! them without counting; the softmax cannot use them) or wrong (replaced by another class drawn
//! uniformly).

use std::time::Instant;

use anyhow::Result;
use features::encode::{hip_relative, PoseScaling};
use hierarchy::deep::{DeepConfig, DeepModel};
use ndarray::{Array2, Array3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::json;
use som_core::{GammaGwr, GammaGwrParams, GrowingNetwork, Gwr, GwrParams, Network};

use super::deep::{clip_sets, protocol_config, render_all, ClipSet};
use super::{markdown_table, parallel_map, Context, Outcome, SummaryRow};
use crate::baseline::Softmax;
use crate::plot::{line_panels, Panel, Series, PALETTE};

/// One line on the protocol.
pub const TITLE: &str =
    "Continual learning, one class at a time: accuracy matrix, BWT, forgetting (Section 5)";

/// Motion is multiplied by this before it joins the pose (frame-to-frame motion is about a tenth of a
/// torso length or less; the gain makes both halves count in the distance).
pub const MOTION_GAIN: f64 = 5.0;

/// The per-frame pose-motion vectors of a skeleton clip: `[pose_t, MOTION_GAIN (pose_t - pose_{t-1})]` for
/// t >= 1, hip-relative poses divided by the torso length (units and body size cancel), divided by the
/// square root of the dimension so that distances are root-mean-square.
pub fn pose_motion(skeleton: &features::SkeletonSequence) -> Result<Array2<f64>> {
    let poses = hip_relative(skeleton, PoseScaling::TorsoLength)?;
    let (n, d) = poses.dim();
    let scale = 1.0 / ((2 * d) as f64).sqrt();
    Ok(Array2::from_shape_fn(
        (n.saturating_sub(1), 2 * d),
        |(r, c)| {
            let t = r + 1;
            if c < d {
                poses[[t, c]] * scale
            } else {
                MOTION_GAIN * (poses[[t, c - d]] - poses[[t - 1, c - d]]) * scale
            }
        },
    ))
}

/// Settings of the two-layer GWR model.
#[derive(Debug, Clone, PartialEq)]
pub struct TwoLayerSettings {
    /// Layer 1 (a GWR on the per-frame vectors).
    pub layer1: GwrParams,
    /// Layer 2's GWR part (a Gamma-GWR on the layer-1 BMU weights; it counts the labels).
    pub layer2: GwrParams,
    /// Layer 2's K.
    pub context_depth: usize,
    /// Passes of each network over each sequence.
    pub passes: usize,
}

impl TwoLayerSettings {
    /// The setting used before the forgetting was diagnosed: layer 1 a_T 0.9 on RMS distance, 300 nodes;
    /// layer 2 K = 2, a_T 0.92, 1500 nodes; the documented defaults otherwise.
    pub fn previous(passes: usize) -> Self {
        Self {
            layer1: GwrParams::new(300).activity_threshold(0.9),
            layer2: GwrParams::new(1500).activity_threshold(0.92),
            context_depth: 2,
            passes,
        }
    }

    /// One line on the setting.
    pub fn describe(&self) -> String {
        let net = |p: &GwrParams| {
            let d = GwrParams::new(p.max_nodes);
            let mut s = format!("a_T {}, {} nodes", p.activity_threshold, p.max_nodes);
            if p.bmu_learning_rate != d.bmu_learning_rate
                || p.neighbor_learning_rate != d.neighbor_learning_rate
            {
                s.push_str(&format!(
                    ", eps_b {} / eps_n {}",
                    p.bmu_learning_rate, p.neighbor_learning_rate
                ));
            }
            if p.kappa != d.kappa {
                s.push_str(&format!(
                    ", kappa {} (habituation floor {:.4})",
                    p.kappa,
                    1.0 - 1.0 / p.kappa
                ));
            }
            if p.label_decay > 0.0 {
                s.push_str(&format!(", label decay {}", p.label_decay));
            }
            if p.max_edge_age != d.max_edge_age {
                s.push_str(&format!(", max edge age {}", p.max_edge_age));
            }
            s
        };
        format!(
            "layer 1 GWR {}; layer 2 Gamma-GWR K = {}, {}",
            net(&self.layer1),
            self.context_depth,
            net(&self.layer2)
        )
    }
}

/// Stable identities of a network's nodes across removals (ids compact when nodes go), the step at which
/// each was born, and insertion / removal counts since the last [`NodeIds::take_growth`].
#[derive(Debug, Clone, Default)]
struct NodeIds {
    /// Current node id -> stable id.
    uid: Vec<u64>,
    /// Stable id -> the step (class) during which the node was created.
    born: Vec<u32>,
    inserted: usize,
    removed: usize,
}

impl NodeIds {
    fn push(&mut self, step: u32) {
        self.uid.push(self.born.len() as u64);
        self.born.push(step);
    }

    fn start(&mut self, nodes: usize, step: u32) {
        for _ in 0..nodes {
            self.push(step);
        }
    }

    /// Follows one update: an inserted node is appended, removals compact the ids.
    fn follow(&mut self, s: &som_core::Step, step: u32) {
        if s.inserted.is_some() {
            self.push(step);
            self.inserted += 1;
        }
        if let Some(map) = &s.remap {
            let old = std::mem::take(&mut self.uid);
            self.uid = old
                .into_iter()
                .zip(map)
                .filter_map(|(u, m)| m.map(|_| u))
                .collect();
            self.removed += s.removed_nodes;
        }
    }

    fn take_growth(&mut self) -> (usize, usize) {
        let g = (self.inserted, self.removed);
        self.inserted = 0;
        self.removed = 0;
        g
    }

    fn alive(&self, uid: u64) -> bool {
        self.uid.contains(&uid)
    }
}

/// The two-layer GWR model for skeleton features, learning one sequence at a time.
#[derive(Debug, Clone)]
pub struct TwoLayerGwr {
    layer1: Option<Network>,
    layer2: Option<Network>,
    settings: TwoLayerSettings,
    seed: u64,
    learned: u64,
    step: u32,
    ids1: NodeIds,
    ids2: NodeIds,
}

impl TwoLayerGwr {
    /// The previous setting ([`TwoLayerSettings::previous`]) with `passes` over each sequence.
    pub fn new(seed: u64, passes: usize) -> Self {
        Self::with_settings(seed, TwoLayerSettings::previous(passes))
    }

    /// A model with the given settings.
    pub fn with_settings(seed: u64, settings: TwoLayerSettings) -> Self {
        Self {
            layer1: None,
            layer2: None,
            settings,
            seed,
            learned: 0,
            step: 0,
            ids1: NodeIds::default(),
            ids2: NodeIds::default(),
        }
    }

    /// The step (class) now being learned: nodes created from here on are born in it.
    pub fn set_step(&mut self, step: u32) {
        self.step = step;
    }

    fn layer1_bmus(net: &Network, x: &Array2<f64>) -> Result<(Vec<usize>, Array2<f64>)> {
        let bmus = som_core::bmu_batch(net, x.view())?;
        let d = net.dim();
        let mut out = Array2::zeros((x.nrows(), d));
        let mut nodes = Vec::with_capacity(x.nrows());
        for (r, (node, _)) in bmus.into_iter().enumerate() {
            nodes.push(node);
            out.row_mut(r)
                .iter_mut()
                .zip(net.weight(node))
                .for_each(|(o, w)| *o = *w);
        }
        Ok((nodes, out))
    }

    fn layer1_weights(net: &Network, x: &Array2<f64>) -> Result<Array2<f64>> {
        Ok(Self::layer1_bmus(net, x)?.1)
    }

    /// Learns one clip's per-frame features.
    pub fn learn(&mut self, x: &Array2<f64>, label: Option<u32>) -> Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(self.learned);
        self.learned += 1;
        let passes = self.settings.passes;
        if self.layer1.is_none() {
            let net = Network::Gwr(Gwr::new(self.settings.layer1.clone(), x.view(), &mut rng)?);
            self.ids1.start(net.node_count(), self.step);
            self.layer1 = Some(net);
        }
        if let Some(l1) = self.layer1.as_mut() {
            for _ in 0..passes {
                for row in x.rows() {
                    let s = l1.partial_fit(&row.to_vec(), None)?;
                    self.ids1.follow(&s, self.step);
                }
            }
        }
        let Some(l1) = self.layer1.as_ref() else {
            return Ok(());
        };
        let h = Self::layer1_weights(l1, x)?;
        if self.layer2.is_none() {
            let params =
                GammaGwrParams::from_gwr(self.settings.layer2.clone(), self.settings.context_depth);
            let net = Network::GammaGwr(GammaGwr::new(params, h.view(), &mut rng)?);
            self.ids2.start(net.node_count(), self.step);
            self.layer2 = Some(net);
        }
        if let Some(l2) = self.layer2.as_mut() {
            for _ in 0..passes {
                l2.reset_context();
                for row in h.rows() {
                    let s = l2.partial_fit(&row.to_vec(), label)?;
                    self.ids2.follow(&s, self.step);
                }
            }
        }
        Ok(())
    }

    /// The majority of the frames' layer-2 labels.
    pub fn predict(&self, x: &Array2<f64>) -> Result<Option<u32>> {
        let Some(l1) = self.layer1.as_ref() else {
            return Ok(None);
        };
        let h = Self::layer1_weights(l1, x)?;
        self.predict_from_inputs(&h)
    }

    /// The majority of the layer-2 labels of a sequence of layer-2 inputs.
    pub fn predict_from_inputs(&self, h: &Array2<f64>) -> Result<Option<u32>> {
        let Some(l2) = self.layer2.as_ref() else {
            return Ok(None);
        };
        let bmus = l2.bmu_sequence(h.view())?;
        Ok(majority(
            bmus.iter().filter_map(|b| l2.labels().predict(b.node)),
        ))
    }

    /// What each frame of a clip meets in both layers now.
    fn trace(&self, x: &Array2<f64>) -> Result<Option<ClipTrace>> {
        let (Some(l1), Some(l2)) = (self.layer1.as_ref(), self.layer2.as_ref()) else {
            return Ok(None);
        };
        let (lower, h) = Self::layer1_bmus(l1, x)?;
        let bmus = l2.bmu_sequence(h.view())?;
        let frames = bmus
            .iter()
            .zip(&lower)
            .map(|(b, &n1)| {
                let uid = self.ids2.uid[b.node];
                FrameTrace {
                    node: uid,
                    born: self.ids2.born[uid as usize],
                    label: l2.labels().predict(b.node),
                    histogram: l2.labels().histogram(b.node).to_vec(),
                    quantization_error: b.quantization_error,
                    lower: Some(self.ids1.uid[n1]),
                }
            })
            .collect();
        Ok(Some(ClipTrace { frames, inputs: h }))
    }

    fn growth(&mut self) -> Vec<Growth> {
        let (i1, r1) = self.ids1.take_growth();
        let (i2, r2) = self.ids2.take_growth();
        let (n1, n2) = self.nodes();
        vec![
            Growth {
                network: "layer 1".into(),
                inserted: Some(i1),
                removed: Some(r1),
                nodes: n1,
                cap: self.settings.layer1.max_nodes,
            },
            Growth {
                network: "layer 2".into(),
                inserted: Some(i2),
                removed: Some(r2),
                nodes: n2,
                cap: self.settings.layer2.max_nodes,
            },
        ]
    }

    /// Node counts of both layers.
    pub fn nodes(&self) -> (usize, usize) {
        (
            self.layer1.as_ref().map_or(0, GrowingNetwork::node_count),
            self.layer2.as_ref().map_or(0, GrowingNetwork::node_count),
        )
    }
}

/// What one test frame met in the label-carrying layer.
#[derive(Debug, Clone)]
struct FrameTrace {
    /// The BMU's stable id.
    node: u64,
    /// The step the BMU was created in.
    born: u32,
    /// The BMU's label.
    label: Option<u32>,
    /// The BMU's label histogram.
    histogram: Vec<f64>,
    /// `||x - w_b||` of the label layer.
    quantization_error: f64,
    /// The stable id of the lower layer's BMU (two-layer GWR only).
    lower: Option<u64>,
}

/// A test clip as the model sees it at one moment: each frame's trace and the label layer's inputs.
#[derive(Debug, Clone)]
struct ClipTrace {
    frames: Vec<FrameTrace>,
    inputs: Array2<f64>,
}

/// How one network grew during a step.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Growth {
    /// Which network.
    pub network: String,
    /// Nodes inserted during the step (None: not visible from outside the model).
    pub inserted: Option<usize>,
    /// Nodes removed by pruning during the step.
    pub removed: Option<usize>,
    /// Nodes after the step.
    pub nodes: usize,
    /// The node cap.
    pub cap: usize,
}

fn majority(labels: impl Iterator<Item = u32>) -> Option<u32> {
    let mut counts: Vec<usize> = Vec::new();
    for l in labels {
        if counts.len() <= l as usize {
            counts.resize(l as usize + 1, 0);
        }
        counts[l as usize] += 1;
    }
    let mut best: Option<(usize, usize)> = None;
    for (l, &c) in counts.iter().enumerate() {
        if c > 0 && best.is_none_or(|(_, b)| c > b) {
            best = Some((l, c));
        }
    }
    best.map(|(l, _)| l as u32)
}

fn softmax_predict(model: &Softmax, x: &Array2<f64>) -> Option<u32> {
    majority(
        x.rows()
            .into_iter()
            .filter_map(|r| model.predict(&r.to_vec())),
    )
}

/// The continual-learning metrics of an accuracy matrix (`r[i][j]`, j <= i).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// Mean accuracy over all classes after the last step.
    pub accuracy: f64,
    /// Backward transfer (Lopez-Paz & Ranzato 2017): negative = forgetting.
    pub backward_transfer: f64,
    /// Forgetting (Chaudhry et al. 2018): mean drop from the best earlier accuracy.
    pub forgetting: f64,
}

/// ACC, BWT and forgetting of `r` (T x T, lower triangle used).
pub fn metrics(r: &[Vec<f64>]) -> Metrics {
    let t = r.len();
    if t == 0 {
        return Metrics {
            accuracy: 0.0,
            backward_transfer: 0.0,
            forgetting: 0.0,
        };
    }
    let last = &r[t - 1];
    let accuracy = last.iter().take(t).sum::<f64>() / t as f64;
    if t == 1 {
        return Metrics {
            accuracy,
            backward_transfer: 0.0,
            forgetting: 0.0,
        };
    }
    let bwt = (0..t - 1).map(|j| last[j] - r[j][j]).sum::<f64>() / (t - 1) as f64;
    let forgetting = (0..t - 1)
        .map(|j| {
            (j..t - 1)
                .map(|l| r[l][j])
                .fold(f64::NEG_INFINITY, f64::max)
                - last[j]
        })
        .sum::<f64>()
        / (t - 1) as f64;
    Metrics {
        accuracy,
        backward_transfer: bwt,
        forgetting,
    }
}

/// How the training labels are corrupted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Noise {
    /// Every label right.
    Clean,
    /// This share of the training clips unlabelled.
    Missing(f64),
    /// This share of the training clips labelled with another class.
    Wrong(f64),
}

impl Noise {
    fn name(self) -> String {
        match self {
            Noise::Clean => "labels clean".into(),
            Noise::Missing(p) => format!("{:.0}% labels missing", 100.0 * p),
            Noise::Wrong(p) => format!("{:.0}% labels wrong", 100.0 * p),
        }
    }

    /// The training labels: `None` = missing.
    fn apply(self, labels: &[u32], classes: usize, seed: u64) -> Vec<Option<u32>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x006e_6f69_7365);
        labels
            .iter()
            .map(|&l| match self {
                Noise::Clean => Some(l),
                Noise::Missing(p) => (rng.random::<f64>() >= p).then_some(l),
                Noise::Wrong(p) => {
                    if rng.random::<f64>() < p && classes > 1 {
                        let other = rng.random_range(0..classes as u32 - 1);
                        Some(if other >= l { other + 1 } else { other })
                    } else {
                        Some(l)
                    }
                }
            })
            .collect()
    }
}

/// A model under the protocol: learns a clip, predicts a clip (by index into the set's clips); the growing
/// models also report their growth and what each test frame meets, for the diagnosis.
trait Learner {
    fn learn(&mut self, clip: usize, label: Option<u32>) -> Result<()>;
    fn predict(&self, clip: usize) -> Result<Option<u32>>;
    /// A step (class) begins.
    fn begin_step(&mut self, _step: u32) {}
    /// How each network grew since the last call.
    fn growth(&mut self) -> Vec<Growth> {
        Vec::new()
    }
    /// What the frames of a test clip meet now (None: no diagnosis for this model).
    fn trace(&self, _clip: usize) -> Result<Option<ClipTrace>> {
        Ok(None)
    }
    /// The clip label the label layer gives these label-layer inputs as they are now.
    fn predict_from_inputs(&self, _inputs: &Array2<f64>) -> Result<Option<u32>> {
        Ok(None)
    }
    /// Whether the label-layer node with this stable id still exists.
    fn alive(&self, _node: u64) -> bool {
        true
    }
    /// Whether node identities are exact (false when nodes were removed and ids could not be followed).
    fn identity_exact(&self) -> bool {
        true
    }
    /// -ln a_T of the label layer: a frame farther than this from its BMU (in the label layer's distance)
    /// may make a new node.
    fn insertion_distance(&self) -> Option<f64> {
        None
    }
}

struct SkeletonGrowing<'a> {
    features: &'a [Array2<f64>],
    model: TwoLayerGwr,
}

impl Learner for SkeletonGrowing<'_> {
    fn learn(&mut self, clip: usize, label: Option<u32>) -> Result<()> {
        self.model.learn(&self.features[clip], label)
    }
    fn predict(&self, clip: usize) -> Result<Option<u32>> {
        self.model.predict(&self.features[clip])
    }
    fn begin_step(&mut self, step: u32) {
        self.model.set_step(step);
    }
    fn growth(&mut self) -> Vec<Growth> {
        self.model.growth()
    }
    fn trace(&self, clip: usize) -> Result<Option<ClipTrace>> {
        self.model.trace(&self.features[clip])
    }
    fn predict_from_inputs(&self, inputs: &Array2<f64>) -> Result<Option<u32>> {
        self.model.predict_from_inputs(inputs)
    }
    fn alive(&self, node: u64) -> bool {
        self.model.ids2.alive(node)
    }
    fn insertion_distance(&self) -> Option<f64> {
        Some(-self.model.settings.layer2.activity_threshold.ln())
    }
}

struct SoftmaxOn<'a> {
    features: &'a [Array2<f64>],
    model: Softmax,
    epochs: usize,
}

impl Learner for SoftmaxOn<'_> {
    fn learn(&mut self, clip: usize, label: Option<u32>) -> Result<()> {
        if let Some(l) = label {
            for _ in 0..self.epochs {
                for r in self.features[clip].rows() {
                    self.model.partial_fit(&r.to_vec(), l);
                }
            }
        }
        Ok(())
    }
    fn predict(&self, clip: usize) -> Result<Option<u32>> {
        Ok(softmax_predict(&self.model, &self.features[clip]))
    }
}

/// Settings of the deep hierarchy under the protocol.
#[derive(Debug, Clone, PartialEq)]
pub struct DeepSettings {
    /// The architecture.
    pub config: DeepConfig,
    /// Patch layers frozen after this step (None: they learn at every step). Frozen layers give the STS
    /// layer the same features for a clip at every later step (`DeepModel::learn_sequence_sts_only`).
    pub freeze_patches_after: Option<u32>,
}

impl DeepSettings {
    /// One line on how the setting differs from the architecture file's defaults.
    pub fn describe(&self) -> String {
        let d = DeepConfig::default();
        let mut parts = Vec::new();
        let first = self.config.pose_layers.first();
        let dfirst = d.pose_layers.first();
        if let (Some(a), Some(b)) = (first, dfirst) {
            if a.bmu_learning_rate != b.bmu_learning_rate
                || a.neighbor_learning_rate != b.neighbor_learning_rate
            {
                parts.push(format!(
                    "patch layers eps_b {} / eps_n {}",
                    a.bmu_learning_rate, a.neighbor_learning_rate
                ));
            }
        }
        if self.config.sts.activity_threshold != d.sts.activity_threshold {
            parts.push(format!("STS a_T {}", self.config.sts.activity_threshold));
        }
        if self.config.sts.max_nodes != d.sts.max_nodes {
            parts.push(format!("STS {} nodes", self.config.sts.max_nodes));
        }
        if let Some(f) = self.freeze_patches_after {
            parts.push(format!(
                "patch layers frozen after step {f} (they learn only from the first {} class{})",
                f + 1,
                if f == 0 { "" } else { "es" }
            ));
        }
        if parts.is_empty() {
            "the architecture below, every layer learning at every step".into()
        } else {
            parts.join("; ")
        }
    }
}

/// The deep model under the protocol.
struct DeepLearner<'a> {
    frames: &'a [Array3<f64>],
    model: DeepModel,
    freeze_patches_after: Option<u32>,
    step: u32,
    /// STS node id -> the step it was created in (ids are indices: exact while nothing is removed).
    born: Vec<u32>,
    sts_inserted: usize,
    sts_removed: usize,
    any_removed: bool,
}

impl<'a> DeepLearner<'a> {
    fn new(frames: &'a [Array3<f64>], settings: &DeepSettings) -> Result<Self> {
        Ok(Self {
            frames,
            model: DeepModel::new(settings.config.clone())?,
            freeze_patches_after: settings.freeze_patches_after,
            step: 0,
            born: Vec::new(),
            sts_inserted: 0,
            sts_removed: 0,
            any_removed: false,
        })
    }
}

impl Learner for DeepLearner<'_> {
    fn learn(&mut self, clip: usize, label: Option<u32>) -> Result<()> {
        let frozen = self.freeze_patches_after.is_some_and(|f| self.step > f);
        let frames = self.frames[clip].view();
        let step = if frozen {
            self.model.learn_sequence_sts_only(frames, label)?
        } else {
            self.model.learn_sequence(frames, label)?
        };
        self.sts_inserted += step.sts_inserted;
        self.sts_removed += step.sts_removed;
        if step.sts_removed > 0 {
            self.any_removed = true;
            self.born.truncate(step.sts_nodes);
        }
        while self.born.len() < step.sts_nodes {
            self.born.push(self.step);
        }
        Ok(())
    }
    fn predict(&self, clip: usize) -> Result<Option<u32>> {
        Ok(self.model.predict_sequence(self.frames[clip].view())?.label)
    }
    fn begin_step(&mut self, step: u32) {
        self.step = step;
    }
    fn growth(&mut self) -> Vec<Growth> {
        let counts = self.model.node_counts();
        let config = self.model.config();
        let mut out = Vec::new();
        for (motion, nodes) in [(false, &counts.pose), (true, &counts.motion)] {
            for (l, &n) in nodes.iter().enumerate() {
                out.push(Growth {
                    network: format!("{} {l}", if motion { "motion" } else { "pose" }),
                    inserted: None,
                    removed: None,
                    nodes: n,
                    cap: config.pathway(motion)[l].max_nodes,
                });
            }
        }
        out.push(Growth {
            network: "STS".into(),
            inserted: Some(std::mem::take(&mut self.sts_inserted)),
            removed: Some(std::mem::take(&mut self.sts_removed)),
            nodes: counts.sts,
            cap: config.sts.max_nodes,
        });
        out
    }
    fn trace(&self, clip: usize) -> Result<Option<ClipTrace>> {
        let Some(sts) = self.model.sts() else {
            return Ok(None);
        };
        let frames = self.frames[clip].view();
        let inputs = self.model.features(frames)?;
        let bmus = sts.bmu_sequence(inputs.view())?;
        let frames = bmus
            .iter()
            .map(|b| FrameTrace {
                node: b.node as u64,
                born: self.born.get(b.node).copied().unwrap_or(self.step),
                label: sts.labels().predict(b.node),
                histogram: sts.labels().histogram(b.node).to_vec(),
                quantization_error: b.quantization_error,
                lower: None,
            })
            .collect();
        Ok(Some(ClipTrace { frames, inputs }))
    }
    fn predict_from_inputs(&self, inputs: &Array2<f64>) -> Result<Option<u32>> {
        let Some(sts) = self.model.sts() else {
            return Ok(None);
        };
        let bmus = sts.bmu_sequence(inputs.view())?;
        Ok(majority(
            bmus.iter().filter_map(|b| sts.labels().predict(b.node)),
        ))
    }
    fn alive(&self, node: u64) -> bool {
        (node as usize) < self.model.sts().map_or(0, GrowingNetwork::node_count)
    }
    fn identity_exact(&self) -> bool {
        !self.any_removed
    }
    fn insertion_distance(&self) -> Option<f64> {
        Some(-self.model.config().sts.activity_threshold.ln())
    }
}

/// A softmax on the features of a deep model that itself learns in the same order (the features are
/// taken from the deep model as it is when the clip is learned or tested).
struct DeepSoftmax<'a> {
    frames: &'a [Array3<f64>],
    features: DeepModel,
    model: Softmax,
    epochs: usize,
}

impl Learner for DeepSoftmax<'_> {
    fn learn(&mut self, clip: usize, label: Option<u32>) -> Result<()> {
        // The feature extractor learns unsupervised (no label counted matters to the softmax).
        self.features
            .learn_sequence(self.frames[clip].view(), None)?;
        if let Some(l) = label {
            let x = self.features.features(self.frames[clip].view())?;
            for _ in 0..self.epochs {
                for r in x.rows() {
                    if self.model.classes() == 0 {
                        self.model = Softmax::new(r.len(), 0.5, 0.0);
                    }
                    self.model.partial_fit(&r.to_vec(), l);
                }
            }
        }
        Ok(())
    }
    fn predict(&self, clip: usize) -> Result<Option<u32>> {
        if self.model.classes() == 0 {
            return Ok(None);
        }
        let x = self.features.features(self.frames[clip].view())?;
        Ok(softmax_predict(&self.model, &x))
    }
}

/// One step of a growing model: how its networks grew and how the new class's test frames landed.
#[derive(Debug, Clone, serde::Serialize)]
pub struct StepRecord {
    /// The class learned.
    pub class: u32,
    /// Training frames of the class presented to the label layer (one pass of the protocol).
    pub train_frames: usize,
    /// Growth of every network.
    pub growth: Vec<Growth>,
    /// Test frames of the new class.
    pub new_test_frames: usize,
    /// Of these, frames whose label-layer BMU was created in an earlier step.
    pub new_at_older_nodes: usize,
    /// Of these, frames whose BMU is labelled with another class (or nothing).
    pub new_labelled_other: usize,
}

/// Where the forgetting comes from: the old classes' test frames at their own step against the end.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Diagnosis {
    /// Per step.
    pub steps: Vec<StepRecord>,
    /// Old-class (j < T-1) test frames whose label was right at step j.
    pub old_frames_right: usize,
    /// Of these, frames wrong after the last step.
    pub old_frames_lost: usize,
    /// Lost with the same BMU: its label flipped.
    pub lost_label_flip_same_bmu: usize,
    /// Lost to a different BMU created after step j.
    pub lost_to_newer_node: usize,
    /// Lost to a different BMU that existed at step j.
    pub lost_to_older_node: usize,
    /// Lost frames whose step-j BMU was pruned since.
    pub lost_bmu_pruned: usize,
    /// Lost frames whose lower-layer BMU changed (two-layer GWR only).
    pub lost_lower_bmu_changed: Option<usize>,
    /// Over the label flips: the mean count of the frame's own class at the BMU, at step j and at the end,
    /// and of the winning label at the end.
    pub flip_own_count_then: f64,
    /// See `flip_own_count_then`.
    pub flip_own_count_end: f64,
    /// See `flip_own_count_then`.
    pub flip_winner_count_end: f64,
    /// Mean clip accuracy over j < T-1: at step j (R[j][j]), at the end (R[T-1][j]), and at the end with
    /// the final label layer fed the label-layer inputs the clip had at step j (no representation drift).
    pub old_accuracy_own: f64,
    /// See `old_accuracy_own`.
    pub old_accuracy_end: f64,
    /// See `old_accuracy_own`.
    pub old_accuracy_end_no_drift: f64,
    /// Mean per old-class test frame of `||x_end - x_j||` of the label layer's input (RMS-scaled).
    pub input_drift: f64,
    /// Mean per old-class test frame of `||x_j - w_b||` at step j.
    pub own_quantization_error: f64,
    /// -ln a_T of the label layer.
    pub insertion_distance: f64,
    /// Node identities exact (no removal the model could not follow).
    pub identity_exact: bool,
}

/// Result of one class-incremental run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Run {
    /// `r[i][j]`, j <= i (entries for unseen classes are left out).
    pub matrix: Vec<Vec<f64>>,
    /// Mean accuracy on the seen classes after each step.
    pub seen_accuracy: Vec<f64>,
    /// The metrics.
    pub metrics: Metrics,
    /// Wall seconds of learning (testing excluded).
    pub learn_seconds: f64,
    /// Training clips learned.
    pub clips_learned: usize,
    /// The diagnosis (growing models).
    pub diagnosis: Option<Diagnosis>,
}

fn distance(a: ndarray::ArrayView1<'_, f64>, b: ndarray::ArrayView1<'_, f64>) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// Per old class: test clips, right at their step, right at the end, right at the end with no drift.
type ClassCounts = (usize, usize, usize, usize);

/// Compares the old classes' test clips at their own step (`own`) with the end.
fn diagnose(
    learner: &dyn Learner,
    test: &[(usize, u32)],
    own: &[Option<ClipTrace>],
    classes: usize,
    steps: Vec<StepRecord>,
) -> Result<Diagnosis> {
    let mut d = Diagnosis {
        steps,
        identity_exact: learner.identity_exact(),
        insertion_distance: learner.insertion_distance().unwrap_or(f64::NAN),
        ..Diagnosis::default()
    };
    let old = classes.saturating_sub(1);
    let mut per_class: Vec<ClassCounts> = vec![(0, 0, 0, 0); old];
    let mut lower_changed = 0;
    let mut any_lower = false;
    let (mut drift, mut qe, mut frames) = (0.0, 0.0, 0usize);
    for (k, &(clip, l)) in test.iter().enumerate() {
        if l as usize >= old {
            continue;
        }
        let Some(then) = &own[k] else { continue };
        let Some(now) = learner.trace(clip)? else {
            continue;
        };
        let c = &mut per_class[l as usize];
        c.0 += 1;
        let label_then = majority(then.frames.iter().filter_map(|f| f.label));
        let label_now = majority(now.frames.iter().filter_map(|f| f.label));
        c.1 += usize::from(label_then == Some(l));
        c.2 += usize::from(label_now == Some(l));
        c.3 += usize::from(learner.predict_from_inputs(&then.inputs)? == Some(l));
        for (r, (a, b)) in then.frames.iter().zip(&now.frames).enumerate() {
            frames += 1;
            drift += distance(then.inputs.row(r), now.inputs.row(r));
            qe += a.quantization_error;
            if a.label != Some(l) {
                continue;
            }
            d.old_frames_right += 1;
            if b.label == Some(l) {
                continue;
            }
            d.old_frames_lost += 1;
            if let (Some(x), Some(y)) = (a.lower, b.lower) {
                any_lower = true;
                lower_changed += usize::from(x != y);
            }
            if a.node == b.node {
                d.lost_label_flip_same_bmu += 1;
                let count = |h: &[f64], i: usize| h.get(i).copied().unwrap_or(0.0);
                d.flip_own_count_then += count(&a.histogram, l as usize);
                d.flip_own_count_end += count(&b.histogram, l as usize);
                d.flip_winner_count_end += b.label.map_or(0.0, |w| count(&b.histogram, w as usize));
            } else {
                if b.born > l {
                    d.lost_to_newer_node += 1;
                } else {
                    d.lost_to_older_node += 1;
                }
                if !learner.alive(a.node) {
                    d.lost_bmu_pruned += 1;
                }
            }
        }
    }
    if d.lost_label_flip_same_bmu > 0 {
        let n = d.lost_label_flip_same_bmu as f64;
        d.flip_own_count_then /= n;
        d.flip_own_count_end /= n;
        d.flip_winner_count_end /= n;
    }
    d.lost_lower_bmu_changed = any_lower.then_some(lower_changed);
    if frames > 0 {
        d.input_drift = drift / frames as f64;
        d.own_quantization_error = qe / frames as f64;
    }
    let seen: Vec<_> = per_class.iter().filter(|c| c.0 > 0).collect();
    if !seen.is_empty() {
        let mean = |f: &dyn Fn(&ClassCounts) -> usize| {
            seen.iter().map(|c| f(c) as f64 / c.0 as f64).sum::<f64>() / seen.len() as f64
        };
        d.old_accuracy_own = mean(&|c| c.1);
        d.old_accuracy_end = mean(&|c| c.2);
        d.old_accuracy_end_no_drift = mean(&|c| c.3);
    }
    Ok(d)
}

/// Runs the protocol for one learner: classes in id order; each class's training clips shuffled and
/// learned `passes` times over (the learner's own passes come on top); tests after each step.
fn run_incremental(
    learner: &mut dyn Learner,
    train: &[(usize, u32, Option<u32>)],
    test: &[(usize, u32)],
    classes: usize,
    passes: usize,
    seed: u64,
    frame_counts: &[usize],
) -> Result<Run> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut matrix = Vec::new();
    let mut seen_accuracy = Vec::new();
    let mut learn_seconds = 0.0;
    let mut clips_learned = 0;
    let mut own: Vec<Option<ClipTrace>> = vec![None; test.len()];
    let mut steps = Vec::new();
    let mut traced = false;
    for class in 0..classes as u32 {
        let mut mine: Vec<&(usize, u32, Option<u32>)> =
            train.iter().filter(|(_, l, _)| *l == class).collect();
        learner.begin_step(class);
        let start = Instant::now();
        for _ in 0..passes {
            for i in (1..mine.len()).rev() {
                let j = rng.random_range(0..=i);
                mine.swap(i, j);
            }
            for &&(clip, _, given) in &mine {
                learner.learn(clip, given)?;
                clips_learned += 1;
            }
        }
        learn_seconds += start.elapsed().as_secs_f64();
        let growth = learner.growth();
        let mut row = Vec::new();
        for c in 0..=class {
            let mut right = 0;
            let mut total = 0;
            for &(clip, l) in test.iter().filter(|(_, l)| *l == c) {
                total += 1;
                if learner.predict(clip)? == Some(l) {
                    right += 1;
                }
            }
            row.push(if total == 0 {
                0.0
            } else {
                right as f64 / total as f64
            });
        }
        seen_accuracy.push(row.iter().sum::<f64>() / row.len() as f64);
        matrix.push(row);
        let mut record = StepRecord {
            class,
            train_frames: mine
                .iter()
                .map(|(clip, _, _)| frame_counts.get(*clip).copied().unwrap_or(0))
                .sum(),
            growth,
            new_test_frames: 0,
            new_at_older_nodes: 0,
            new_labelled_other: 0,
        };
        for (k, &(clip, l)) in test.iter().enumerate() {
            if l != class {
                continue;
            }
            if let Some(t) = learner.trace(clip)? {
                traced = true;
                for f in &t.frames {
                    record.new_test_frames += 1;
                    record.new_at_older_nodes += usize::from(f.born < class);
                    record.new_labelled_other += usize::from(f.label != Some(class));
                }
                own[k] = Some(t);
            }
        }
        steps.push(record);
    }
    let diagnosis = if traced {
        Some(diagnose(&*learner, test, &own, classes, steps)?)
    } else {
        None
    };
    let metrics = metrics(&matrix);
    Ok(Run {
        matrix,
        seen_accuracy,
        metrics,
        learn_seconds,
        clips_learned,
        diagnosis,
    })
}

fn matrix_table(run: &Run, classes: &[String]) -> String {
    let header: Vec<String> = std::iter::once("after step".to_string())
        .chain((0..classes.len()).map(|j| format!("c{j}")))
        .collect();
    let rows: Vec<Vec<String>> = run
        .matrix
        .iter()
        .enumerate()
        .map(|(i, row)| {
            std::iter::once(format!("{i} (+{})", classes[i]))
                .chain(
                    (0..classes.len())
                        .map(|j| row.get(j).map_or(String::new(), |v| format!("{:.2}", v))),
                )
                .collect()
        })
        .collect();
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    markdown_table(&h, &rows)
}

const NOISES: [Noise; 5] = [
    Noise::Clean,
    Noise::Missing(0.25),
    Noise::Missing(0.5),
    Noise::Wrong(0.25),
    Noise::Wrong(0.5),
];

struct Track {
    data: String,
    model: String,
    noise: Noise,
    run: Run,
}

/// A candidate setting and its validation runs.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Scored {
    /// Short name.
    pub name: String,
    /// The setting.
    pub setting: String,
    /// Per data set: (data set, validation metrics).
    pub validation: Vec<(String, Metrics)>,
    /// The mean validation ACC over the data sets (the selection score).
    pub score: f64,
}

/// The skeleton model's candidates (all within docs/algorithms: GWR / Gamma-GWR parameters and the
/// author's label decay). The first is the previous setting.
fn skeleton_candidates(passes: usize) -> Vec<(String, TwoLayerSettings)> {
    let p = TwoLayerSettings::previous(passes);
    let l2 = |a: f64, n: usize| p.layer2.clone().activity_threshold(a).max_nodes(n);
    let slow1 = p
        .layer1
        .clone()
        .bmu_learning_rate(0.01)
        .neighbor_learning_rate(0.001);
    let mut out = vec![("previous".to_string(), p.clone())];
    let mut add = |name: &str, l1: GwrParams, l2: GwrParams| {
        out.push((
            name.to_string(),
            TwoLayerSettings {
                layer1: l1,
                layer2: l2,
                ..p.clone()
            },
        ));
    };
    add("L2 a_T 0.95", p.layer1.clone(), l2(0.95, 3000));
    add("L2 a_T 0.97", p.layer1.clone(), l2(0.97, 3000));
    add(
        "L2 label decay 0.1",
        p.layer1.clone(),
        p.layer2.clone().label_decay(0.1),
    );
    add(
        "L2 max edge age 1000",
        p.layer1.clone(),
        p.layer2.clone().max_edge_age(1000),
    );
    add(
        "kappa 1.01",
        p.layer1.clone().kappa(1.01),
        p.layer2.clone().kappa(1.01),
    );
    add("L1 eps / 10", slow1.clone(), p.layer2.clone());
    add(
        "L1 a_T 0.95",
        p.layer1.clone().activity_threshold(0.95).max_nodes(600),
        p.layer2.clone(),
    );
    add("L1 eps / 10, L2 a_T 0.95", slow1.clone(), l2(0.95, 3000));
    add(
        "L1 eps / 10, L2 a_T 0.95, kappa 1.01",
        slow1.clone().kappa(1.01),
        l2(0.95, 3000).kappa(1.01),
    );
    add(
        "L2 a_T 0.95, max edge age 1000",
        p.layer1.clone(),
        l2(0.95, 3000).max_edge_age(1000),
    );
    // The diagnosis found layer 1 at its cap after a few classes (UI-PRMD: step 2, CAD-60: step 7), so
    // later classes could only take over old nodes: the same settings with caps that leave room to grow.
    let big1 = |l1: GwrParams| l1.max_nodes(LARGE_LAYER1);
    add("L1 2000 nodes", big1(p.layer1.clone()), p.layer2.clone());
    add(
        "L1 2000 nodes, L2 a_T 0.95",
        big1(p.layer1.clone()),
        l2(0.95, LARGE_LAYER2),
    );
    add(
        "L1 2000 nodes, L1 eps / 10, L2 a_T 0.95, kappa 1.01",
        big1(slow1.clone().kappa(1.01)),
        l2(0.95, LARGE_LAYER2).kappa(1.01),
    );
    out
}

/// Node caps of the candidates that leave room to grow (layer 1, layer 2 of the two-layer GWR; the
/// deep model's STS).
const LARGE_LAYER1: usize = 2000;
const LARGE_LAYER2: usize = 8000;
const LARGE_STS: usize = 10_000;

/// The deep model's candidates; the first is the previous setting.
fn deep_candidates(base: &DeepConfig) -> Vec<(String, DeepSettings)> {
    let previous = DeepSettings {
        config: base.clone(),
        freeze_patches_after: None,
    };
    let mut slow = base.clone();
    for l in slow
        .pose_layers
        .iter_mut()
        .chain(slow.motion_layers.iter_mut())
    {
        l.bmu_learning_rate /= 10.0;
        l.neighbor_learning_rate /= 10.0;
    }
    let mut sts95 = base.clone();
    sts95.sts.activity_threshold = 0.95;
    // Room to grow: with a_T 0.95 a 3000-node cap was reached on the full UI-PRMD training clips (not
    // on the smaller fitting part, where 3000 and 10000 nodes score the same).
    sts95.sts.max_nodes = LARGE_STS;
    vec![
        ("previous".into(), previous),
        (
            "patches frozen after step 0".into(),
            DeepSettings {
                config: base.clone(),
                freeze_patches_after: Some(0),
            },
        ),
        (
            "patch eps / 10".into(),
            DeepSettings {
                config: slow,
                freeze_patches_after: None,
            },
        ),
        (
            "STS a_T 0.95".into(),
            DeepSettings {
                config: sts95.clone(),
                freeze_patches_after: None,
            },
        ),
        (
            "patches frozen after step 0, STS a_T 0.95".into(),
            DeepSettings {
                config: sts95,
                freeze_patches_after: Some(0),
            },
        ),
    ]
}

/// A data set ready for the protocol.
struct Prepared {
    features: Vec<Array2<f64>>,
    frames: Vec<Array3<f64>>,
    labels: Vec<u32>,
    train_idx: Vec<usize>,
    test: Vec<(usize, u32)>,
    /// Validation: training clips of the training part, validation clips, how they were split.
    fit_idx: Vec<usize>,
    val: Vec<(usize, u32)>,
    frame_counts: Vec<usize>,
}

/// Splits the training clips into a fitting part and a validation part, never touching the test clips:
/// when the test persons are new persons, the last training persons validate (about 30% of them);
/// otherwise, per person and class, the last third of the training clips (in recording order).
fn validation_split(set: &ClipSet) -> (Vec<usize>, Vec<usize>, String) {
    let train: Vec<usize> = (0..set.clips.len())
        .filter(|&i| !set.clips[i].test)
        .collect();
    let mut train_subjects: Vec<u32> = train.iter().map(|&i| set.clips[i].subject).collect();
    train_subjects.sort_unstable();
    train_subjects.dedup();
    let test_subjects: Vec<u32> = (0..set.clips.len())
        .filter(|&i| set.clips[i].test)
        .map(|i| set.clips[i].subject)
        .collect();
    let disjoint = test_subjects.iter().all(|s| !train_subjects.contains(s));
    if disjoint && train_subjects.len() >= 2 {
        let n = train_subjects.len();
        let nval = ((0.3 * n as f64).round() as usize).clamp(1, n - 1);
        let val_subjects = &train_subjects[n - nval..];
        let (val, fit): (Vec<usize>, Vec<usize>) = train
            .iter()
            .partition(|&&i| val_subjects.contains(&set.clips[i].subject));
        let names: Vec<String> = val_subjects.iter().map(u32::to_string).collect();
        return (
            fit,
            val,
            format!(
                "training persons {} validate, the other training persons train",
                names.join(", ")
            ),
        );
    }
    let mut groups: Vec<((u32, u32), Vec<usize>)> = Vec::new();
    for &i in &train {
        let key = (set.clips[i].subject, set.clips[i].label);
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, g)) => g.push(i),
            None => groups.push((key, vec![i])),
        }
    }
    let mut fit = Vec::new();
    let mut val = Vec::new();
    for (_, g) in &groups {
        let n = g.len();
        for (k, &i) in g.iter().enumerate() {
            if n >= 2 && 3 * (k + 1) > 2 * n {
                val.push(i);
            } else {
                fit.push(i);
            }
        }
    }
    fit.sort_unstable();
    val.sort_unstable();
    (
        fit,
        val,
        "per person and class, the last third of the training clips (in recording order) validate, the \
         first two thirds train"
            .into(),
    )
}

fn clean_train(p: &Prepared, idx: &[usize]) -> Vec<(usize, u32, Option<u32>)> {
    idx.iter()
        .map(|&i| (i, p.labels[i], Some(p.labels[i])))
        .collect()
}

/// Picks a candidate on validation data. The protocol's aim is learning without forgetting, so the
/// candidates whose validation BWT is near zero (at or above -[`NEAR_ZERO`]) on every data set come
/// first; among them (or among all, when none is) the best mean validation ACC wins; ties keep the
/// earlier one (the previous setting first).
/// Runs the sequential protocol on a data set's fitting clips (clean labels) and scores it on its
/// validation clips; the test clips are not touched.
fn validate(
    learner: &mut dyn Learner,
    p: &Prepared,
    classes: usize,
    passes: usize,
    seed: u64,
) -> Result<Metrics> {
    let train = clean_train(p, &p.fit_idx);
    let run = run_incremental(
        learner,
        &train,
        &p.val,
        classes,
        passes,
        seed,
        &p.frame_counts,
    )?;
    Ok(run.metrics)
}

fn pick_by_accuracy(scored: &[Scored]) -> usize {
    let mut best = 0;
    for (i, s) in scored.iter().enumerate() {
        if s.score > scored[best].score + 1e-12 {
            best = i;
        }
    }
    best
}

fn pick(scored: &[Scored]) -> usize {
    let near_zero = |s: &Scored| {
        !s.validation.is_empty()
            && s.validation
                .iter()
                .all(|(_, m)| m.backward_transfer >= -NEAR_ZERO)
    };
    let any_near_zero = scored.iter().any(near_zero);
    let mut best: Option<usize> = None;
    for (i, s) in scored.iter().enumerate() {
        if any_near_zero && !near_zero(s) {
            continue;
        }
        if best.is_none_or(|b| s.score > scored[b].score + 1e-12) {
            best = Some(i);
        }
    }
    best.unwrap_or(0)
}

/// Runs the protocol.
pub fn run(ctx: &Context) -> Result<Outcome> {
    let passes = 2;
    let mut tracks: Vec<Track> = Vec::new();
    let mut md_data = String::new();
    let deep_config: DeepConfig = protocol_config(ctx);
    let mut sets: Vec<ClipSet> = clip_sets(ctx)?;
    if ctx.quick {
        // A smoke test: the first data set, its first 6 classes, three label conditions, the deep model
        // with clean labels only.
        sets.truncate(1);
        for set in &mut sets {
            set.classes.truncate(6);
            set.clips.retain(|c| c.label < 6);
            set.source.push_str(" (quick: the first 6 classes)");
        }
    }
    let noises: Vec<Noise> = if ctx.quick {
        vec![Noise::Clean, Noise::Missing(0.5), Noise::Wrong(0.5)]
    } else {
        NOISES.to_vec()
    };
    let mut prepared = Vec::new();
    for set in &sets {
        let labels: Vec<u32> = set.clips.iter().map(|c| c.label).collect();
        let train_idx: Vec<usize> = (0..set.clips.len())
            .filter(|&i| !set.clips[i].test)
            .collect();
        let test: Vec<(usize, u32)> = (0..set.clips.len())
            .filter(|&i| set.clips[i].test)
            .map(|i| (i, labels[i]))
            .collect();
        let features: Vec<Array2<f64>> = set
            .clips
            .iter()
            .map(|c| pose_motion(&c.skeleton))
            .collect::<Result<_>>()?;
        let frames = render_all(set, deep_config.width, deep_config.height)?;
        let (fit_idx, val_idx, val_split) = validation_split(set);
        let val = val_idx.iter().map(|&i| (i, labels[i])).collect();
        md_data.push_str(&format!(
            "- {}: {}. Split: {}. Validation (for choosing settings): {} ({} fitting clips, {} \
             validation clips).\n",
            set.name,
            set.source,
            set.split,
            val_split,
            fit_idx.len(),
            val_idx.len()
        ));
        let frame_counts = features.iter().map(Array2::nrows).collect();
        prepared.push(Prepared {
            features,
            frames,
            labels,
            train_idx,
            test,
            fit_idx,
            val,
            frame_counts,
        });
    }
    let classes_of: Vec<usize> = sets.iter().map(|s| s.classes.len()).collect();

    // Validation: every candidate runs the sequential protocol on the fitting part of the training clips
    // and is scored on the validation clips. The test clips are not used.
    ctx.say("validation: two-layer GWR candidates");
    let skel_cands = skeleton_candidates(passes);
    let mut skel_scored = Vec::new();
    for (name, settings) in &skel_cands {
        let mut validation = Vec::new();
        for (k, p) in prepared.iter().enumerate() {
            let mut l = SkeletonGrowing {
                features: &p.features,
                model: TwoLayerGwr::with_settings(ctx.seed, settings.clone()),
            };
            let metrics = validate(&mut l, p, classes_of[k], passes, ctx.seed)?;
            validation.push((sets[k].name.clone(), metrics));
        }
        let score =
            validation.iter().map(|v| v.1.accuracy).sum::<f64>() / validation.len().max(1) as f64;
        ctx.say(format!("  {name}: {validation:?}"));
        skel_scored.push(Scored {
            name: name.clone(),
            setting: settings.describe(),
            validation,
            score,
        });
    }
    let skel_choice = pick(&skel_scored);
    let mut deep_cands = deep_candidates(&deep_config);
    if ctx.quick {
        deep_cands.truncate(2);
    }
    ctx.say("validation: deep candidates");
    let jobs: Vec<(usize, usize)> = (0..prepared.len())
        .flat_map(|k| (0..deep_cands.len()).map(move |c| (k, c)))
        .collect();
    let results = parallel_map(&jobs, &|&(k, c): &(usize, usize)| -> Result<Metrics> {
        let p = &prepared[k];
        let mut l = DeepLearner::new(&p.frames, &deep_cands[c].1)?;
        validate(&mut l, p, classes_of[k], passes, ctx.seed)
    });
    let mut deep_scored: Vec<Scored> = deep_cands
        .iter()
        .map(|(name, s)| Scored {
            name: name.clone(),
            setting: s.describe(),
            validation: Vec::new(),
            score: 0.0,
        })
        .collect();
    for (&(k, c), r) in jobs.iter().zip(results) {
        deep_scored[c].validation.push((sets[k].name.clone(), r?));
    }
    for s in &mut deep_scored {
        s.score = s.validation.iter().map(|v| v.1.accuracy).sum::<f64>()
            / s.validation.len().max(1) as f64;
        ctx.say(format!("  {}: {:?}", s.name, s.validation));
    }
    let deep_choice = pick(&deep_scored);
    let skel_settings = skel_cands[skel_choice].1.clone();
    let deep_settings = deep_cands[deep_choice].1.clone();

    for (k, set) in sets.iter().enumerate() {
        let p = &prepared[k];
        let classes = classes_of[k];
        for &noise in &noises {
            let given = noise.apply(
                &p.train_idx.iter().map(|&i| p.labels[i]).collect::<Vec<_>>(),
                classes,
                ctx.seed,
            );
            let train: Vec<(usize, u32, Option<u32>)> = p
                .train_idx
                .iter()
                .zip(&given)
                .map(|(&i, g)| (i, p.labels[i], *g))
                .collect();
            ctx.say(format!("{} {}", set.name, noise.name()));
            // Every model learns the same training clips in the same order and is tested on the test clips.
            let test_run = |learner: &mut dyn Learner| {
                run_incremental(
                    learner,
                    &train,
                    &p.test,
                    classes,
                    passes,
                    ctx.seed,
                    &p.frame_counts,
                )
            };
            let mut variants = vec![(GROWING.to_string(), skel_settings.clone())];
            if noise == Noise::Clean && skel_choice != 0 {
                variants.push((format!("{GROWING}, {PREVIOUS}"), skel_cands[0].1.clone()));
            }
            for (model, settings) in variants {
                let mut growing = SkeletonGrowing {
                    features: &p.features,
                    model: TwoLayerGwr::with_settings(ctx.seed, settings),
                };
                let run = test_run(&mut growing)?;
                tracks.push(Track {
                    data: format!("{} skeletons", set.name),
                    model,
                    noise,
                    run,
                });
            }
            let mut soft = SoftmaxOn {
                features: &p.features,
                model: Softmax::new(p.features[0].ncols(), 0.5, 0.0),
                epochs: 2,
            };
            let run = test_run(&mut soft)?;
            tracks.push(Track {
                data: format!("{} skeletons", set.name),
                model: "softmax (SGD)".into(),
                noise,
                run,
            });
            if ctx.quick && noise != Noise::Clean {
                continue;
            }
            let mut variants = vec![(DEEP.to_string(), deep_settings.clone())];
            if noise == Noise::Clean && deep_choice != 0 {
                variants.push((format!("{DEEP}, {PREVIOUS}"), deep_cands[0].1.clone()));
            }
            for (model, settings) in variants {
                let mut deep = DeepLearner::new(&p.frames, &settings)?;
                let run = test_run(&mut deep)?;
                tracks.push(Track {
                    data: format!("{} silhouettes", set.name),
                    model,
                    noise,
                    run,
                });
            }
            if noise == Noise::Clean {
                let mut ds = DeepSoftmax {
                    frames: &p.frames,
                    features: DeepModel::new(deep_config.clone())?,
                    model: Softmax::new(1, 0.5, 0.0),
                    epochs: 2,
                };
                let run = test_run(&mut ds)?;
                tracks.push(Track {
                    data: format!("{} silhouettes", set.name),
                    model: "softmax (SGD) on deep features".into(),
                    noise,
                    run,
                });
            }
        }
    }
    let selection = Selection {
        skeleton: skel_scored,
        skeleton_choice: skel_choice,
        deep: deep_scored,
        deep_choice,
        skeleton_settings: skel_settings,
        deep_settings,
    };
    write_results(
        ctx,
        &sets,
        &tracks,
        &md_data,
        &deep_config,
        passes,
        &selection,
    )
}

/// BWT at or above minus this counts as near zero in the results text.
pub const NEAR_ZERO: f64 = 0.05;

const CAUSES_INTRO: &str = "Measured on the test clips of the clean-label runs, per growing model. For each \
old class j (all but the last), its test frames are looked up in the label-carrying layer (layer 2 of the \
two-layer GWR, the STS layer of the deep hierarchy) right after step j and again after the last step. A \
frame is *lost* when its BMU's label was right at step j and is wrong at the end; it is lost either at the \
same BMU whose label flipped (the node's histogram took counts of a later class), or because it now has a \
different BMU (a node created later, or one that already existed: the frame's input or the nodes moved). \
Node identities follow insertions and pruning exactly (the deep model's STS ids are exact while it prunes \
nothing, which is reported). *No drift* feeds the final label layer the label-layer inputs the clip had at \
its own step: the lower layers' change (representation drift) is undone, the label layer's own change is \
kept. Growth per step: `+inserted -removed = nodes / cap` (patch layers: nodes only).\n";

fn pct(a: usize, b: usize) -> String {
    if b == 0 {
        "-".into()
    } else {
        format!("{:.0}%", 100.0 * a as f64 / b as f64)
    }
}

fn diagnosis_md(t: &Track, d: &Diagnosis) -> String {
    let m = t.run.metrics;
    let mut out = format!("### {}, {}\n\n", t.data, t.model);
    let mut header: Vec<String> = vec!["step".into(), "training frames".into()];
    if let Some(first) = d.steps.first() {
        header.extend(first.growth.iter().map(|g| g.network.clone()));
    }
    header.extend([
        "new-class test frames at older nodes".to_string(),
        "new-class test frames labelled otherwise".to_string(),
        "R[i][i]".to_string(),
    ]);
    let rows: Vec<Vec<String>> = d
        .steps
        .iter()
        .enumerate()
        .map(|(i, st)| {
            let mut r = vec![format!("{}", st.class), st.train_frames.to_string()];
            r.extend(st.growth.iter().map(|g| match (g.inserted, g.removed) {
                (Some(a), Some(b)) => format!("+{a} -{b} = {} / {}", g.nodes, g.cap),
                _ => format!("{} / {}", g.nodes, g.cap),
            }));
            r.push(pct(st.new_at_older_nodes, st.new_test_frames));
            r.push(pct(st.new_labelled_other, st.new_test_frames));
            r.push(
                t.run
                    .matrix
                    .get(i)
                    .and_then(|row| row.get(i))
                    .map_or("-".into(), |v| format!("{v:.2}")),
            );
            r
        })
        .collect();
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    out.push_str(&markdown_table(&h, &rows));
    let lost = d.old_frames_lost;
    out.push_str(&format!(
        "\nOld-class test frames right at their own step: {}; lost by the end: {} ({}). Of the lost frames: \
         same BMU, label flipped: {} ({}); a different BMU created after the class's step: {} ({}); a \
         different BMU that already existed: {} ({}); the step-j BMU was pruned meanwhile: {} ({}).",
        d.old_frames_right,
        lost,
        pct(lost, d.old_frames_right),
        d.lost_label_flip_same_bmu,
        pct(d.lost_label_flip_same_bmu, lost),
        d.lost_to_newer_node,
        pct(d.lost_to_newer_node, lost),
        d.lost_to_older_node,
        pct(d.lost_to_older_node, lost),
        d.lost_bmu_pruned,
        pct(d.lost_bmu_pruned, lost),
    ));
    if let Some(c) = d.lost_lower_bmu_changed {
        out.push_str(&format!(
            " The layer-1 BMU of the frame changed for {c} ({}) of the lost frames.",
            pct(c, lost)
        ));
    }
    if d.lost_label_flip_same_bmu > 0 {
        out.push_str(&format!(
            " At the flipped BMUs the frame's own class had {:.1} counts at its step and {:.1} at the end, the \
             winning class {:.1} at the end.",
            d.flip_own_count_then, d.flip_own_count_end, d.flip_winner_count_end
        ));
    }
    if !d.identity_exact {
        out.push_str(
            " (The STS layer pruned nodes during the run: node identities after a removal are compared by \
             index and are approximate.)",
        );
    }
    out.push_str(&format!(
        "\n\nInput drift of the label layer: old-class test frames moved {:.4} on average between their step \
         and the end, against a distance of {:.4} to their BMU at their step and an insertion distance \
         -ln a_T = {:.4}. Old classes' clip accuracy: {:.2} at their own step, {:.2} at the end, {:.2} at \
         the end with no drift.\n\n",
        d.input_drift,
        d.own_quantization_error,
        d.insertion_distance,
        d.old_accuracy_own,
        d.old_accuracy_end,
        d.old_accuracy_end_no_drift,
    ));
    // The verdict, from the numbers above.
    let mut verdict = Vec::new();
    if m.backward_transfer >= -NEAR_ZERO {
        verdict.push(format!(
            "BWT {:+.3} is near zero (at or above -{NEAR_ZERO}).",
            m.backward_transfer
        ));
    } else {
        verdict.push(format!(
            "BWT {:+.3} is not near zero (below -{NEAR_ZERO}).",
            m.backward_transfer
        ));
    }
    let drop = d.old_accuracy_own - d.old_accuracy_end;
    let recovered = d.old_accuracy_end_no_drift - d.old_accuracy_end;
    if drop > 0.02 {
        if recovered >= 0.5 * drop {
            verdict.push(format!(
                "Undoing the drift of the lower layers recovers {:.2} of the {:.2} drop in old-class \
                 accuracy: the representation drift is the main cause.",
                recovered, drop
            ));
        } else {
            verdict.push(format!(
                "Undoing the drift of the lower layers recovers {:.2} of the {:.2} drop: most of the \
                 forgetting is in the label layer itself.",
                recovered.max(0.0),
                drop
            ));
        }
    }
    if lost > 0 {
        let cats = [
            (
                d.lost_label_flip_same_bmu,
                "label flips at an unchanged BMU",
            ),
            (
                d.lost_to_newer_node,
                "frames captured by nodes created later",
            ),
            (
                d.lost_to_older_node,
                "frames moving to another node that already existed",
            ),
        ];
        if let Some((n, what)) = cats.iter().max_by_key(|c| c.0) {
            verdict.push(format!(
                "The largest share of the lost frames ({}) is {what}.",
                pct(*n, lost)
            ));
        }
    }
    // A growing layer at its cap before the last class arrives: later classes can only take over nodes.
    if let Some(first) = d.steps.first() {
        for (layer, g0) in first.growth.iter().enumerate() {
            if g0.inserted.is_none() {
                continue;
            }
            let full = d.steps.iter().position(|st| {
                st.growth
                    .get(layer)
                    .is_some_and(|g| g.cap > 0 && g.nodes >= g.cap)
            });
            if let Some(k) = full.filter(|&k| k + 1 < d.steps.len()) {
                let mut name = g0.network.clone();
                if let Some(first) = name.get_mut(..1) {
                    first.make_ascii_uppercase();
                }
                verdict.push(format!(
                    "{name} reached its cap of {} nodes at step {k}: from then on a new class could \
                     only take over existing nodes.",
                    g0.cap
                ));
            }
        }
    }
    let weak: Vec<String> = d
        .steps
        .iter()
        .enumerate()
        .filter_map(|(i, st)| {
            let r = *t.run.matrix.get(i)?.get(i)?;
            (r < 0.5).then(|| {
                format!(
                    "c{i} (R[{i}][{i}] = {r:.2}; {} of its test frames at nodes from earlier steps, {} \
                     labelled otherwise)",
                    pct(st.new_at_older_nodes, st.new_test_frames),
                    pct(st.new_labelled_other, st.new_test_frames)
                )
            })
        })
        .collect();
    if !weak.is_empty() {
        verdict.push(format!(
            "Classes hardly learned at their own step (not forgetting, but they lower ACC and are counted in \
             BWT from a low start): {}.",
            weak.join("; ")
        ));
    }
    out.push_str(&format!("**Verdict.** {}\n\n", verdict.join(" ")));
    out
}

/// One sentence a model: the chosen setting against the previous one on the test clips (clean labels),
/// saying plainly when the choice made on validation data did worse on test.
fn versus_previous(tracks: &[Track]) -> String {
    let mut lines = Vec::new();
    for t in tracks.iter().filter(|t| t.noise == Noise::Clean) {
        let previous_name = format!("{}, {PREVIOUS}", t.model);
        let Some(p) = tracks
            .iter()
            .find(|p| p.noise == Noise::Clean && p.data == t.data && p.model == previous_name)
        else {
            continue;
        };
        let (c, o) = (t.run.metrics, p.run.metrics);
        let verdict = match (
            c.accuracy >= o.accuracy,
            c.backward_transfer >= o.backward_transfer,
        ) {
            (true, true) => "better or equal on both",
            (false, false) => {
                "lower on both: here the validation choice did not carry over to the test clips"
            }
            (true, false) => "higher ACC, more forgetting",
            (false, true) => "less forgetting, lower ACC",
        };
        let verdict = format!(
            "ACC {:+.1} points, BWT {:+.3}: {verdict}",
            100.0 * (c.accuracy - o.accuracy),
            c.backward_transfer - o.backward_transfer
        );
        lines.push(format!(
            "- {}, {}: chosen setting ACC {:.1}% / BWT {:+.3} against the previous setting's {:.1}% / {:+.3} \
             on the test clips ({verdict}).",
            t.data,
            t.model,
            100.0 * c.accuracy,
            c.backward_transfer,
            100.0 * o.accuracy,
            o.backward_transfer
        ));
    }
    if lines.is_empty() {
        return String::new();
    }
    format!(
        "The settings chosen on validation data against the previous ones, on the test clips:\n{}\n\n",
        lines.join("\n")
    )
}

fn selection_md(sel: &Selection) -> String {
    let mut out = String::from(
        "Every candidate runs the same sequential protocol (clean labels) on the fitting part of the training \
         clips and is tested, after each step, on the validation part (see Data); the test clips are not \
         used. The choice: among the candidates whose validation BWT is near zero (at or above -0.05) on every \
         data set (among all of them, if none is), the best score, the mean over the data sets of the \
         validation ACC (accuracy on all classes after the last step, which falls both with forgetting and \
         with classes never learned); ties keep the earlier candidate. The aim of the protocol is learning \
         without forgetting, hence BWT first (a first version of this selection ranked by ACC alone and \
         chose settings that forgot more on the test clips; each table says what ACC alone would choose). The candidates stay within docs/algorithms (GWR and Gamma-GWR parameters, the author's \
         label decay); freezing the deep patch layers after the first class (`DeepModel::learn_sequence_sts_only`) \
         is a training schedule the chapter does not describe (its deep model learns every layer \
         incrementally): a departure, named as such.\n\n",
    );
    for (title, scored, choice) in [
        (
            "two-layer GWR (skeletons)",
            &sel.skeleton,
            sel.skeleton_choice,
        ),
        (
            "deep GWR hierarchy (silhouettes)",
            &sel.deep,
            sel.deep_choice,
        ),
    ] {
        out.push_str(&format!("### {title}\n\n"));
        let sets: Vec<String> = scored
            .first()
            .map(|s| s.validation.iter().map(|v| v.0.clone()).collect())
            .unwrap_or_default();
        let mut header = vec!["candidate".to_string(), "setting".to_string()];
        for d in &sets {
            header.push(format!("{d} ACC"));
            header.push(format!("{d} BWT"));
        }
        header.push("score".into());
        let rows: Vec<Vec<String>> = scored
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let mut r = vec![
                    if i == choice {
                        format!("**{}** (chosen)", s.name)
                    } else {
                        s.name.clone()
                    },
                    s.setting.clone(),
                ];
                for (_, m) in &s.validation {
                    r.push(format!("{:.1}%", 100.0 * m.accuracy));
                    r.push(format!("{:+.3}", m.backward_transfer));
                }
                r.push(format!("{:.1}%", 100.0 * s.score));
                r
            })
            .collect();
        let h: Vec<&str> = header.iter().map(String::as_str).collect();
        out.push_str(&markdown_table(&h, &rows));
        let by_accuracy = pick_by_accuracy(scored);
        if by_accuracy != choice {
            out.push_str(&format!(
                "\nBy validation ACC alone the choice would be `{}`.\n",
                scored[by_accuracy].name
            ));
        }
        out.push('\n');
    }
    out
}

const GROWING: &str = "two-layer GWR";
const DEEP: &str = "deep GWR hierarchy";
const PREVIOUS: &str = "previous setting";

/// The validation runs and the choice.
struct Selection {
    skeleton: Vec<Scored>,
    skeleton_choice: usize,
    deep: Vec<Scored>,
    deep_choice: usize,
    skeleton_settings: TwoLayerSettings,
    deep_settings: DeepSettings,
}

fn write_results(
    ctx: &Context,
    sets: &[ClipSet],
    tracks: &[Track],
    md_data: &str,
    deep_config: &DeepConfig,
    passes: usize,
    selection: &Selection,
) -> Result<Outcome> {
    let real = sets.iter().all(|s| s.real);
    let mut summary = Vec::new();
    let mut table = Vec::new();
    for t in tracks {
        let m = t.run.metrics;
        table.push(vec![
            t.data.clone(),
            t.model.clone(),
            t.noise.name(),
            format!("{:.1}%", 100.0 * m.accuracy),
            format!("{:+.3}", m.backward_transfer),
            format!("{:.3}", m.forgetting),
            format!(
                "{:.0}",
                t.run.clips_learned as f64 / (t.run.learn_seconds / 60.0).max(1e-9)
            ),
        ]);
        if t.noise == Noise::Clean {
            let data = if real && t.data.ends_with("silhouettes") {
                format!("{} rendered from real skeletons", t.data)
            } else if real {
                format!("{} (real)", t.data)
            } else {
                format!("synthetic {}", t.data)
            };
            summary.push(SummaryRow {
                protocol: "continual".into(),
                measure: format!("{}, {}: ACC / BWT / forgetting", t.data, t.model),
                chapter: "deep self-organization mitigates catastrophic forgetting (no numbers)"
                    .into(),
                ours: format!(
                    "{:.1}% / {:+.3} / {:.3}",
                    100.0 * m.accuracy,
                    m.backward_transfer,
                    m.forgetting
                ),
                data,
            });
        }
    }
    let mut panels = Vec::new();
    let data_names: Vec<String> = {
        let mut unique: Vec<String> = Vec::new();
        for t in tracks {
            if !unique.contains(&t.data) {
                unique.push(t.data.clone());
            }
        }
        unique
    };
    for d in &data_names {
        let series: Vec<Series> = tracks
            .iter()
            .filter(|t| &t.data == d && (t.noise == Noise::Clean || t.noise == Noise::Missing(0.5)))
            .enumerate()
            .map(|(k, t)| Series {
                name: format!("{}, {}", t.model, t.noise.name()),
                points: t
                    .run
                    .seen_accuracy
                    .iter()
                    .enumerate()
                    .map(|(i, a)| ((i + 1) as f64, *a))
                    .collect(),
                color: PALETTE[k % PALETTE.len()],
            })
            .collect();
        panels.push(Panel {
            title: d.clone(),
            x_label: "classes learned".into(),
            y_label: "mean accuracy on seen classes".into(),
            series,
        });
    }
    let png = "continual.png";
    line_panels(
        &ctx.out_dir.join(png),
        "Class-incremental learning: accuracy on the classes seen so far",
        &panels,
        (520 * panels.len().max(1)) as u32,
        480,
    )?;
    let mut matrices = String::new();
    for t in tracks.iter().filter(|t| t.noise == Noise::Clean) {
        let set = sets
            .iter()
            .find(|s| t.data.starts_with(&s.name))
            .map(|s| s.classes.clone())
            .unwrap_or_default();
        matrices.push_str(&format!(
            "### {}, {}\n\nClasses: {}.\n\n{}\n",
            t.data,
            t.model,
            set.iter()
                .enumerate()
                .map(|(j, c)| format!("c{j} {c}"))
                .collect::<Vec<_>>()
                .join(", "),
            matrix_table(&t.run, &set)
        ));
    }
    let mut causes = String::new();
    for t in tracks.iter().filter(|t| t.noise == Noise::Clean) {
        if let Some(d) = &t.run.diagnosis {
            causes.push_str(&diagnosis_md(t, d));
        }
    }
    let selection_md = selection_md(selection);
    let md = format!(
        "# continual: learning one class at a time without revisiting old data\n\n\
         Command: `{cmd}` (also run by `cargo xtask reproduce-paper`). Seed {seed}.\n\n\
         Data{synthetic}:\n{md_data}\n\
         Silhouettes are **rendered from the real skeleton recordings** (front view, 180 x 144, downscaled to \
         {w} x {h}), not filmed.\n\n\
         Protocol: the classes arrive in id order; each class's training clips are shuffled and learned \
         {passes} times over, then never seen again. After each step every seen class is tested. R[i][j] is \
         the accuracy on class j after learning class i; ACC the mean over all classes after the last step; \
         BWT = mean over j < T-1 of R[T-1][j] - R[j][j] (Lopez-Paz & Ranzato 2017); forgetting = mean over \
         j < T-1 of the best earlier R[l][j] minus R[T-1][j] (Chaudhry et al. 2018).\n\n\
         Models:\n\
         - two-layer GWR (skeletons; written in this protocol because the hierarchy crate's architectures A \
         and B train in batch only): layer 1 a GWR on each frame's hip-relative pose (torso-length units, \
         RMS distance) and {gain} x its motion; layer 2 a Gamma-GWR on the layer-1 BMU weights, counting \
         labels. {passes} passes of each network over each clip. Setting (chosen on validation data, see \
         below): {skel}.\n\
         - deep GWR hierarchy (silhouettes): `hierarchy::deep::DeepModel::learn_sequence`, architecture below. \
         Setting (chosen on validation data): {deep}.\n\
         - softmax (SGD): multinomial logistic regression, learning rate 0.5, no weight decay, 2 epochs over \
         each clip's frames, on the same per-frame vectors (skeletons), or on the pooled STS inputs of a \
         deep hierarchy learning the same clips in the same order without labels (silhouettes). It cannot \
         use unlabelled clips.\n\
         - A clip's label is the majority of its frames' labels, for every model.\n\n\
         Labels missing: the growing networks learn from the clip without counting its label. Labels wrong: \
         replaced by another class drawn uniformly. The architectures were first chosen on training data of \
         the synthetic generator; the settings against forgetting were then chosen on validation clips cut \
         from the training clips (below), never on the test clips. Rows marked `previous setting` are the \
         setting in force before the diagnosis, run on the same test clips for comparison.\n\n\
         ![accuracy over steps]({png})\n\n\
         ## Summary\n\n{table}\n\
         Clips/min: training clips learned per minute of learning wall time (release, one thread).\n\n\
         {versus}\
         ## Accuracy matrices (labels clean)\n\n{matrices}\n\
         ## What causes the forgetting\n\n{causes_intro}\n{causes}\n\
         ## Choosing the setting on validation data\n\n{selection_md}\n\
         ## Deep architecture\n\n```toml\n{config}```\n",
        cmd = ctx.command("continual"),
        seed = ctx.seed,
        synthetic = if real { "" } else { " (SYNTHETIC: SOM_DATASETS has no cad60 or ui-prmd)" },
        w = deep_config.width,
        h = deep_config.height,
        gain = MOTION_GAIN,
        table = markdown_table(
            &["data", "model", "labels", "ACC", "BWT", "forgetting", "clips/min"],
            &table
        ),
        config = deep_config.to_toml_string().unwrap_or_default(),
        skel = selection.skeleton_settings.describe(),
        deep = selection.deep_settings.describe(),
        causes_intro = CAUSES_INTRO,
        versus = versus_previous(tracks),
    );
    std::fs::write(ctx.out_dir.join("continual.md"), md)?;
    let metrics: Vec<_> = tracks
        .iter()
        .map(|t| json!({"data": t.data, "model": t.model, "labels": t.noise.name(), "run": t.run}))
        .collect();
    Ok(Outcome {
        rows: summary,
        files: vec!["continual.md".into(), png.into()],
        metrics: json!(metrics),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The choice puts near-zero BWT on every data set first, then ACC; without such a candidate, ACC.
    #[test]
    fn the_choice_puts_no_forgetting_first_then_accuracy() {
        let scored = |name: &str, runs: &[(f64, f64)]| Scored {
            name: name.into(),
            setting: String::new(),
            validation: runs
                .iter()
                .map(|&(accuracy, backward_transfer)| {
                    (
                        "set".to_string(),
                        Metrics {
                            accuracy,
                            backward_transfer,
                            forgetting: -backward_transfer,
                        },
                    )
                })
                .collect(),
            score: runs.iter().map(|r| r.0).sum::<f64>() / runs.len() as f64,
        };
        let candidates = vec![
            scored("previous", &[(0.85, -0.04), (0.62, -0.19)]),
            scored("accurate, forgets", &[(0.89, -0.08), (0.79, -0.08)]),
            scored("no forgetting", &[(0.85, -0.04), (0.74, -0.02)]),
            scored("no forgetting, later tie", &[(0.85, -0.04), (0.74, -0.02)]),
        ];
        assert_eq!(pick(&candidates), 2);
        assert_eq!(pick_by_accuracy(&candidates), 1);
        // Nobody near zero on every set: ACC decides.
        assert_eq!(pick(&candidates[..2]), 1);
    }

    #[test]
    fn metrics_follow_the_definitions() {
        let r = vec![vec![1.0], vec![0.5, 0.8], vec![0.25, 0.6, 0.9]];
        let m = metrics(&r);
        assert!((m.accuracy - (0.25 + 0.6 + 0.9) / 3.0).abs() < 1e-12);
        assert!((m.backward_transfer - ((0.25 - 1.0) + (0.6 - 0.8)) / 2.0).abs() < 1e-12);
        assert!((m.forgetting - ((1.0 - 0.25) + (0.8 - 0.6)) / 2.0).abs() < 1e-12);
    }

    /// Easy synthetic features: 4 classes, each a cluster of 6-dimensional frames with its own centre.
    fn easy() -> (Vec<Array2<f64>>, Vec<u32>) {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut xs = Vec::new();
        let mut ys = Vec::new();
        for i in 0..32 {
            let class = (i % 4) as u32;
            xs.push(Array2::from_shape_fn((12, 6), |(t, d)| {
                let centre = if d == class as usize { 0.8 } else { 0.1 };
                centre + 0.02 * (t as f64 * 0.3).sin() + 0.03 * rng.random::<f64>()
            }));
            ys.push(class);
        }
        (xs, ys)
    }

    #[test]
    fn the_growing_model_keeps_old_classes_and_the_softmax_forgets() {
        let (xs, ys) = easy();
        let train: Vec<(usize, u32, Option<u32>)> =
            (0..24).map(|i| (i, ys[i], Some(ys[i]))).collect();
        let test: Vec<(usize, u32)> = (24..32).map(|i| (i, ys[i])).collect();
        let mut growing = SkeletonGrowing {
            features: &xs,
            model: TwoLayerGwr::new(1, 2),
        };
        let counts: Vec<usize> = xs.iter().map(Array2::nrows).collect();
        let g = run_incremental(&mut growing, &train, &test, 4, 2, 1, &counts).unwrap();
        let mut soft = SoftmaxOn {
            features: &xs,
            model: Softmax::new(6, 0.5, 0.0),
            epochs: 2,
        };
        let s = run_incremental(&mut soft, &train, &test, 4, 2, 1, &counts).unwrap();
        assert!(g.metrics.accuracy > 0.9, "growing ACC {:?}", g.metrics);
        assert!(
            g.metrics.backward_transfer > -0.1,
            "growing {:?}",
            g.metrics
        );
        assert!(
            s.metrics.backward_transfer < -0.5,
            "softmax {:?}",
            s.metrics
        );
        // Each class is learned when it arrives.
        assert!(s.matrix.iter().enumerate().all(|(i, row)| row[i] > 0.9));
        // The diagnosis: only the growing model has one; node counts follow insertions and removals.
        assert!(s.diagnosis.is_none());
        let d = g.diagnosis.as_ref().expect("growing model diagnosis");
        assert_eq!(d.steps.len(), 4);
        for layer in 0..2 {
            let mut nodes = 2;
            for st in &d.steps {
                let gr = &st.growth[layer];
                nodes += gr.inserted.unwrap() - gr.removed.unwrap();
                assert_eq!(gr.nodes, nodes, "layer {layer} step {}", st.class);
            }
        }
        assert!(d.steps.iter().all(|st| st.new_test_frames == 2 * 12));
        assert!(d.steps.iter().all(|st| st.train_frames == 6 * 12));
        assert!(d.old_frames_lost <= d.old_frames_right);
        assert_eq!(
            d.old_frames_lost,
            d.lost_label_flip_same_bmu + d.lost_to_newer_node + d.lost_to_older_node
        );
        assert!(d.insertion_distance > 0.0 && d.identity_exact);
    }

    #[test]
    fn label_noise_hits_the_requested_share() {
        let labels: Vec<u32> = (0..400).map(|i| i % 4).collect();
        let missing = Noise::Missing(0.25).apply(&labels, 4, 1);
        let share = missing.iter().filter(|l| l.is_none()).count() as f64 / 400.0;
        assert!((share - 0.25).abs() < 0.06, "{share}");
        let wrong = Noise::Wrong(0.5).apply(&labels, 4, 1);
        let share = wrong
            .iter()
            .zip(&labels)
            .filter(|(g, l)| **g != Some(**l))
            .count() as f64
            / 400.0;
        assert!((share - 0.5).abs() < 0.07, "{share}");
        assert!(wrong.iter().all(|g| g.is_some_and(|l| l < 4)));
        assert_eq!(Noise::Clean.apply(&labels, 4, 1)[5], Some(1));
    }
}
