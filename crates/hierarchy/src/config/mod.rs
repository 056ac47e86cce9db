//! The architecture file: one TOML document describing a whole hierarchy, parsed into a checked
//! [`ArchitectureConfig`].
//!
//! # Format
//! ```toml
//! name = "architecture-a"      # free text, default "hierarchy"
//! seed = 7                     # seeds initialisation and shuffling, default 0
//! normalization = "min-max"    # min-max (default) | robust-min-max | z-score | total-spread | none: per-dimension scaling fitted on training data
//! labelling = "frozen"         # frozen (default) | online: when the top layer's label histograms are counted
//! decision_interval = 1        # one decision every n ready frames (architecture B: 10), default 1
//! vote_window = 15             # frames of the streaming sliding-window majority, default 15
//! sequence_vote = "majority"   # majority (default) | histograms: how a whole sequence is labelled
//! motion_lag = 1               # motion M_t = P_t - P_(t-lag) (the chapter: 1), default 1
//! frame_window = 1             # a frame's label: argmax of the summed label histograms of the last n ready frames, default 1
//! readout_neighbours = 1       # a frame's histogram: the k nearest top nodes, weighted by 1/distance, default 1
//! torso_scaling = false        # divide each 39-value frame by its torso length before anything, default false
//! head_relative_hands = false  # append both hands minus the head (6 values) to each 39-value frame, default false
//! hand_spread = 0              # append each hand coordinate's spread over the last n frames (6 values), 0 (default): none
//! motion = "difference"        # difference (default, the chapter's M_t) | speed: one |P_t - P_(t-lag)| per joint
//!
//! [layers.pose1]               # one table per layer; the name is free except "pose" and "motion"
//! inputs = ["pose"]            # sources ("pose", "motion") or layer names; `input = "pose"` also works
//! window = 1                   # q consecutive input vectors per sample, default 1
//! stride = 1                   # frames between two vectors of the window (a dilation), default 1
//! pool = "concat"              # concat (default) | max | mean: how the q vectors of the window combine
//! epochs = 1                   # training epochs of this layer, default 1
//! subsample = 1                # train on every n-th input row, default 1 (gamma-gwr: must be 1)
//! shuffle = true               # shuffle the training rows (default true; gamma-gwr: must be false)
//! input_weights = [1.0, 0.5]   # one factor per input, multiplied into its vectors (default all 1)
//! network = "gwr"              # gwr (default) | gamma-gwr | gng
//! max_nodes = 500              # required: the node cap
//! activity_threshold = 0.9     # any other parameter of the network, named as in som-core (snake_case)
//! ```
//! Network parameters are the fields of `som_core::NetworkConfig`, the one description of a network's
//! parameters (the same names as `bench-eval train`'s flags and the Python estimators' arguments), with
//! the networks' defaults; enum values are kebab-case (`init = "first"`, `edge_aging = "global"`,
//! `pruning = "per-epoch"`, `habituation = "closed-form"` with `bmu_tau` and `neighbor_tau`).
//!
//! # Rules
//! Every key is known; each layer has inputs, all of them sources or layers; no cycles; exactly one top
//! layer (read by no other layer), which carries the labels; below the top no layer sees both the pose and
//! the motion stream (the two streams meet only at the integration layer); window in 1..=64, epochs and
//! subsample >= 1; a gamma-gwr layer sees consecutive frames (subsample 1, no shuffling); the network
//! parameters pass som-core's checks. Each rule has its own [`ConfigError`] variant.
//!
//! # Input of a layer at frame t
//! For window q and inputs `[i_1, .., i_m]`: the vectors of frames `t-q+1 ..= t`, oldest first, each the
//! concatenation of its inputs' vectors at that frame (a source's normalised value, a layer's BMU weight);
//! `concat` joins the q frame vectors (q x the inputs' dimension: the chapter's trajectory
//! concatenation), `max` and `mean` pool them elementwise (the inputs' dimension).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use som_core::{GammaGwrParams, GngParams, GwrParams, NetworkConfig, NetworkKind, NetworkParams};
use toml::{Table, Value};

use crate::error::ConfigError;

/// The largest window accepted.
pub const MAX_WINDOW: usize = 64;

/// The longest [`ArchitectureConfig::hand_spread`] window, in frames (10 s at 30 Hz).
pub const MAX_HAND_SPREAD: usize = 300;

/// The most frames a layer's window may span, (q - 1) s + 1 (window q, stride s).
pub const MAX_SPAN: usize = 1024;

/// Per-dimension scaling fitted on the training data.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Normalization {
    /// `(x - min) / (max - min)` per dimension, so the training data spans [0, 1] (default).
    #[default]
    MinMax,
    /// `(x - mean) / std` per dimension.
    ZScore,
    /// `(x - p1) / (p99 - p1)` per dimension, p1 and p99 the 1st and 99th percentiles of the training
    /// data (not clipped): min-max without letting a few outliers (tracking glitches, which dominate
    /// the range of frame-to-frame motion) squash the bulk of the data into a sliver of [0, 1].
    RobustMinMax,
    /// `(x - mean) / s` with one `s` for every dimension, the *total* standard deviation
    /// `sqrt(sum_d var_d)`: a typical input lies about 1 from the mean whatever the unit, and the
    /// geometry inside the stream is kept (a centimetre counts the same in every dimension), which the
    /// motion assessment needs to split its feedback by joint ([`crate::predictive`]).
    TotalSpread,
    /// No scaling.
    None,
}

/// What the motion stream carries.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MotionEncoding {
    /// `M_t = P_t - P_{t-lag}`, one difference per pose value (the chapter's motion; default).
    #[default]
    Difference,
    /// One speed per joint: the length `|P_t - P_{t-lag}|` of each joint's (x, y, z) difference, so a
    /// 39-value pose gives 13 values (the pose width must be a multiple of 3). Not in the chapter (a
    /// departure, chosen by validation in the protocols): how fast each joint moves, not where to;
    /// a direction of a few millimetres per frame is mostly tracking jitter, its length much less so.
    Speed,
}

impl MotionEncoding {
    /// The motion's width for poses of `pose_dim` values (None: this encoding cannot read them).
    pub fn dim(self, pose_dim: usize) -> Option<usize> {
        match self {
            MotionEncoding::Difference => Some(pose_dim),
            MotionEncoding::Speed => (pose_dim % 3 == 0).then_some(pose_dim / 3),
        }
    }

    /// The raw (unscaled) motion of frame `x` against the earlier frame `prev` into `out`
    /// ([`MotionEncoding::dim`] values).
    pub fn encode(self, x: &[f64], prev: &[f64], out: &mut [f64]) {
        match self {
            MotionEncoding::Difference => {
                out.iter_mut()
                    .zip(x.iter().zip(prev))
                    .for_each(|(o, (a, b))| *o = a - b);
            }
            MotionEncoding::Speed => {
                for (j, o) in out.iter_mut().enumerate() {
                    let d = |c: usize| x[3 * j + c] - prev[3 * j + c];
                    *o = (d(0) * d(0) + d(1) * d(1) + d(2) * d(2)).sqrt();
                }
            }
        }
    }
}

/// When the top layer's label histograms are counted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Labelling {
    /// After training, in one pass over the training data with the whole hierarchy frozen; nodes that no
    /// labelled frame reached take the label of the nearest labelled node (default). The histograms then
    /// describe the final prototypes, not the positions the nodes held while they moved.
    #[default]
    Frozen,
    /// During the top layer's training, by som-core's associative matrix (the chapter's description).
    Online,
}

/// How a sequence's label is formed from its frames.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SequenceVote {
    /// The majority of the decisions' labels (ties to the lowest id; default).
    #[default]
    Majority,
    /// The argmax of the summed, normalised label histograms of the top BMUs of all ready frames: every
    /// frame votes with its node's whole class distribution instead of its winner only (a departure
    /// from the chapter, which does not say how a sequence is labelled).
    Histograms,
}

/// How the q vectors of a window combine.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Pool {
    /// Concatenate them (oldest first): the chapter's trajectories (default).
    #[default]
    Concat,
    /// Elementwise maximum.
    Max,
    /// Elementwise mean.
    Mean,
}

/// One input of a layer.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Input {
    /// The normalised pose of each frame.
    Pose,
    /// The normalised motion of each frame (pose minus the previous frame's pose).
    Motion,
    /// The BMU weight of a layer.
    Layer(String),
}

impl Input {
    /// Parses an input name.
    pub fn parse(name: &str) -> Input {
        match name {
            "pose" => Input::Pose,
            "motion" => Input::Motion,
            other => Input::Layer(other.to_string()),
        }
    }
    /// The input's name in the config.
    pub fn name(&self) -> &str {
        match self {
            Input::Pose => "pose",
            Input::Motion => "motion",
            Input::Layer(n) => n,
        }
    }
}

/// One layer of the architecture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayerConfig {
    /// The layer's name (not `pose` or `motion`).
    pub name: String,
    /// Its inputs, by name: `pose`, `motion` or layer names.
    pub inputs: Vec<String>,
    /// q, the number of consecutive input vectors per sample. Default 1 (the chapter's layer 2: 3).
    pub window: usize,
    /// The frames between two vectors of the window (a dilation; TOML key `stride`): the window at frame
    /// t holds the inputs of frames t - (q - 1) s, ..., t - s, t. Default 1, the chapter's consecutive
    /// vectors. Not in the chapter: a window of q vectors then spans (q - 1) s + 1 frames, so a short
    /// window can see a movement of a second or more without more values per sample.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub stride: usize,
    /// How the window's vectors combine. Default [`Pool::Concat`].
    pub pool: Pool,
    /// Training epochs. Default 1.
    pub epochs: usize,
    /// Train on every n-th input row. Default 1.
    pub subsample: usize,
    /// Shuffle the training rows (seeded). Default true for networks without context.
    pub shuffle: bool,
    /// One factor per input, multiplied into that input's vectors before the network sees them (a
    /// weighted concatenation; empty: all 1). Not in the chapter: lets the integration layer weigh a
    /// noisy stream less.
    #[serde(default)]
    pub input_weights: Vec<f64>,
    /// The network and its parameters.
    pub network: NetworkParams,
}

impl LayerConfig {
    /// A layer with the defaults.
    pub fn new(name: &str, inputs: &[&str], network: NetworkParams) -> Self {
        let context = network.kind() == NetworkKind::GammaGwr;
        LayerConfig {
            name: name.to_string(),
            inputs: inputs.iter().map(|s| s.to_string()).collect(),
            window: 1,
            stride: 1,
            pool: Pool::Concat,
            epochs: 1,
            subsample: 1,
            shuffle: !context,
            input_weights: Vec::new(),
            network,
        }
    }
    /// Sets the window q.
    pub fn window(mut self, q: usize) -> Self {
        self.window = q;
        self
    }
    /// Sets the window's stride s.
    pub fn stride(mut self, s: usize) -> Self {
        self.stride = s;
        self
    }
    /// The frames a window spans: (q - 1) s + 1.
    pub fn span(&self) -> usize {
        (self.window.max(1) - 1) * self.stride.max(1) + 1
    }
    /// Sets the epochs.
    pub fn epochs(mut self, e: usize) -> Self {
        self.epochs = e;
        self
    }
    /// Sets the training subsampling.
    pub fn subsample(mut self, s: usize) -> Self {
        self.subsample = s;
        self
    }
    /// Sets the pooling.
    pub fn pool(mut self, p: Pool) -> Self {
        self.pool = p;
        self
    }
    /// The parsed inputs.
    pub fn parsed_inputs(&self) -> Vec<Input> {
        self.inputs.iter().map(|s| Input::parse(s)).collect()
    }
}

/// A whole architecture. Build with [`ArchitectureConfig::from_toml_str`], a preset
/// ([`ArchitectureConfig::architecture_a`], [`ArchitectureConfig::architecture_b`]) or by hand; training
/// calls [`ArchitectureConfig::validate`] first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArchitectureConfig {
    /// Free text.
    pub name: String,
    /// Seeds the networks' initialisation and the shuffling.
    pub seed: u64,
    /// Input scaling.
    pub normalization: Normalization,
    /// Label counting at the top.
    pub labelling: Labelling,
    /// One decision every n ready frames (a decision is the majority of the top's labels over them).
    pub decision_interval: usize,
    /// Length of the streaming sliding-window majority, in decisions.
    pub vote_window: usize,
    /// How [`crate::Hierarchy::predict_sequence`] labels a whole sequence.
    #[serde(default)]
    pub sequence_vote: SequenceVote,
    /// The motion's lag in frames: `M_t = P_t - P_{t-lag}` (`P_0` while `t < lag`). The chapter: 1.
    #[serde(default = "one")]
    pub motion_lag: usize,
    /// The soft windowed vote: a frame's label is the argmax of the sum of the normalised label
    /// histograms of the last `frame_window` ready frames (the current one included; fewer at a
    /// sequence's start). 1 (default): the top BMU's own label, the chapter's setting. Not in the
    /// chapter (a departure, chosen by validation in the protocols): every frame votes with its whole
    /// class distribution over a short causal window instead of one winner. At most
    /// [`MAX_FRAME_WINDOW`].
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub frame_window: usize,
    /// The readout over the k nearest top-layer nodes: a frame's histogram is the sum of the normalised
    /// histograms of the `readout_neighbours` nodes nearest to the top layer's input, each weighted by
    /// `1 / distance` (exact Euclidean distances, ties to the lowest id). 1 (default): the BMU's histogram
    /// only, the chapter's setting. Not in the chapter (a departure): a distance-weighted k-NN over the
    /// labelled prototypes instead of the single winner. Only for a top network without temporal context
    /// (GWR, GNG); at most [`MAX_READOUT_NEIGHBOURS`].
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub readout_neighbours: usize,
    /// Divide every raw frame of 39 hip-relative joint values by its torso length before anything else
    /// ([`crate::scaling`]), in training, batch inference and streaming alike, so a saved model reads
    /// the same raw poses either way. Not in the chapter (a departure, chosen by validation in the
    /// protocols). Default false; frames of other widths are never scaled.
    #[serde(default, skip_serializing_if = "is_false")]
    pub torso_scaling: bool,
    /// Append both hands relative to the head (left hand - head, right hand - head: 6 values) to every
    /// 39-value frame, after the torso scaling ([`crate::scaling`]): where the hands are near the face
    /// (drinking, a phone at the ear, brushing teeth) in the head's own terms, which hip-relative
    /// coordinates give only as a difference of two joints. Not in the chapter (a departure, chosen by
    /// validation in the protocols); the raw frames a model reads stay the 39 values. Default false.
    #[serde(default, skip_serializing_if = "is_false")]
    pub head_relative_hands: bool,
    /// Append, to every 39-value frame, the spread (standard deviation) of each hand coordinate over the
    /// last `hand_spread` frames, the frame itself included (6 values, after the torso scaling and the
    /// head-relative hands; [`crate::scaling::HandSpread`]): how much the hands have been moving lately,
    /// which a single pose lacks (a hand held at the ear against one that comes and goes to the mouth).
    /// Causal, so streaming gives what batch inference gives. Not in the chapter (a departure, chosen by
    /// validation in the protocols); 0, the default, appends nothing.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub hand_spread: usize,
    /// What the motion stream carries ([`MotionEncoding`]; default the chapter's differences).
    #[serde(default, skip_serializing_if = "is_difference")]
    pub motion: MotionEncoding,
    /// The layers (any order; the training order is topological, ties by name).
    pub layers: Vec<LayerConfig>,
}

fn one() -> usize {
    1
}

fn is_one(v: &usize) -> bool {
    *v == 1
}

fn is_difference(v: &MotionEncoding) -> bool {
    *v == MotionEncoding::Difference
}

fn is_zero(v: &usize) -> bool {
    *v == 0
}

fn is_false(v: &bool) -> bool {
    !*v
}

/// The largest `readout_neighbours` accepted.
pub const MAX_READOUT_NEIGHBOURS: usize = 64;

/// The largest `frame_window` accepted (its ring buffer holds `frame_window x classes` values).
pub const MAX_FRAME_WINDOW: usize = 4096;

pub mod overlay;
mod parse;
pub mod variant;

pub use parse::default_network;
use parse::*;

impl ArchitectureConfig {
    /// Parses and validates an architecture file.
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let doc: Table = text
            .parse::<Table>()
            .map_err(|e| ConfigError::Toml(e.to_string().trim().to_string()))?;
        for k in doc.keys() {
            if !TOP_KEYS.contains(&k.as_str()) {
                return Err(ConfigError::UnknownKey {
                    table: "top level".into(),
                    key: k.clone(),
                    expected: TOP_KEYS.join(", "),
                });
            }
        }
        let name = match doc.get("name") {
            None => "hierarchy".to_string(),
            Some(Value::String(s)) => s.clone(),
            Some(v) => return Err(bad("top level", "name", format!("expected text, got {v}"))),
        };
        let seed = get_usize(&doc, "top level", "seed", 0)? as u64;
        let layers_table = match doc.get("layers") {
            None => return Err(ConfigError::NoLayers),
            Some(Value::Table(t)) => t,
            Some(v) => {
                return Err(bad(
                    "top level",
                    "layers",
                    format!("expected tables, got {v}"),
                ))
            }
        };
        let mut layers = Vec::new();
        for (name, v) in layers_table {
            match v {
                Value::Table(t) => layers.push(parse_layer(name, t)?),
                other => {
                    return Err(bad(
                        "layers",
                        name,
                        format!("expected a [layers.{name}] table, got {other}"),
                    ))
                }
            }
        }
        let config = ArchitectureConfig {
            name,
            seed,
            normalization: get_enum(&doc, "top level", "normalization", Normalization::MinMax)?,
            labelling: get_enum(&doc, "top level", "labelling", Labelling::Frozen)?,
            decision_interval: get_usize(&doc, "top level", "decision_interval", 1)?,
            vote_window: get_usize(&doc, "top level", "vote_window", 15)?,
            sequence_vote: get_enum(&doc, "top level", "sequence_vote", SequenceVote::Majority)?,
            motion_lag: get_usize(&doc, "top level", "motion_lag", 1)?,
            frame_window: get_usize(&doc, "top level", "frame_window", 1)?,
            readout_neighbours: get_usize(&doc, "top level", "readout_neighbours", 1)?,
            torso_scaling: parse::get_bool(&doc, "top level", "torso_scaling", false)?,
            motion: get_enum(&doc, "top level", "motion", MotionEncoding::Difference)?,
            head_relative_hands: parse::get_bool(&doc, "top level", "head_relative_hands", false)?,
            hand_spread: get_usize(&doc, "top level", "hand_spread", 0)?,
            layers,
        };
        config.validate()?;
        Ok(config)
    }

    /// Writes the configuration as an architecture file, every parameter spelled out (parses back to an
    /// equal config).
    pub fn to_toml_string(&self) -> String {
        let mut doc = Table::new();
        doc.insert("name".into(), Value::String(self.name.clone()));
        doc.insert("seed".into(), Value::Integer(self.seed as i64));
        let enum_value = |v: Value| v;
        doc.insert(
            "normalization".into(),
            enum_value(Value::try_from(self.normalization).expect("enum")),
        );
        doc.insert(
            "labelling".into(),
            Value::try_from(self.labelling).expect("enum"),
        );
        doc.insert(
            "decision_interval".into(),
            Value::Integer(self.decision_interval as i64),
        );
        doc.insert(
            "vote_window".into(),
            Value::Integer(self.vote_window as i64),
        );
        doc.insert(
            "sequence_vote".into(),
            Value::try_from(self.sequence_vote).expect("enum"),
        );
        doc.insert("motion_lag".into(), Value::Integer(self.motion_lag as i64));
        // Written only when set, so files of the chapter's setting read as before.
        if self.frame_window != 1 {
            doc.insert(
                "frame_window".into(),
                Value::Integer(self.frame_window as i64),
            );
        }
        if self.readout_neighbours != 1 {
            doc.insert(
                "readout_neighbours".into(),
                Value::Integer(self.readout_neighbours as i64),
            );
        }
        if self.torso_scaling {
            doc.insert("torso_scaling".into(), Value::Boolean(true));
        }
        if self.head_relative_hands {
            doc.insert("head_relative_hands".into(), Value::Boolean(true));
        }
        if self.hand_spread != 0 {
            doc.insert(
                "hand_spread".into(),
                Value::Integer(self.hand_spread as i64),
            );
        }
        if self.motion != MotionEncoding::Difference {
            doc.insert("motion".into(), Value::try_from(self.motion).expect("enum"));
        }
        let mut layers = Table::new();
        for l in &self.layers {
            let mut t = Table::new();
            t.insert(
                "inputs".into(),
                Value::Array(l.inputs.iter().cloned().map(Value::String).collect()),
            );
            t.insert("window".into(), Value::Integer(l.window as i64));
            if l.stride != 1 {
                t.insert("stride".into(), Value::Integer(l.stride as i64));
            }
            t.insert("pool".into(), Value::try_from(l.pool).expect("enum"));
            t.insert("epochs".into(), Value::Integer(l.epochs as i64));
            t.insert("subsample".into(), Value::Integer(l.subsample as i64));
            t.insert("shuffle".into(), Value::Boolean(l.shuffle));
            if !l.input_weights.is_empty() {
                t.insert(
                    "input_weights".into(),
                    Value::Array(l.input_weights.iter().map(|&w| Value::Float(w)).collect()),
                );
            }
            t.extend(network_table(&l.network));
            layers.insert(l.name.clone(), Value::Table(t));
        }
        doc.insert("layers".into(), Value::Table(layers));
        toml::to_string(&doc).expect("a TOML table serializes")
    }

    /// Checks every rule (module documentation).
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.layers.is_empty() {
            return Err(ConfigError::NoLayers);
        }
        if self.decision_interval < 1 {
            return Err(ConfigError::DecisionInterval(self.decision_interval));
        }
        if self.vote_window < 1 {
            return Err(ConfigError::VoteWindow(self.vote_window));
        }
        if !(1..=MAX_WINDOW).contains(&self.motion_lag) {
            return Err(ConfigError::MotionLag(self.motion_lag));
        }
        if !(1..=MAX_FRAME_WINDOW).contains(&self.frame_window) {
            return Err(parse::bad(
                "top level",
                "frame_window",
                format!(
                    "must be in 1..={MAX_FRAME_WINDOW} (1: the top BMU's own label), got {}",
                    self.frame_window
                ),
            ));
        }
        if self.hand_spread > MAX_HAND_SPREAD {
            return Err(parse::bad(
                "top level",
                "hand_spread",
                format!(
                    "must be in 0..={MAX_HAND_SPREAD} (0: none; n: the last n frames), got {}",
                    self.hand_spread
                ),
            ));
        }
        if !(1..=MAX_READOUT_NEIGHBOURS).contains(&self.readout_neighbours) {
            return Err(parse::bad(
                "top level",
                "readout_neighbours",
                format!(
                    "must be in 1..={MAX_READOUT_NEIGHBOURS}, got {}",
                    self.readout_neighbours
                ),
            ));
        }
        let mut names = BTreeMap::new();
        for (i, l) in self.layers.iter().enumerate() {
            if l.name == "pose" || l.name == "motion" {
                return Err(ConfigError::ReservedName(l.name.clone()));
            }
            if names.insert(l.name.clone(), i).is_some() {
                return Err(ConfigError::DuplicateLayer(l.name.clone()));
            }
        }
        for l in &self.layers {
            if l.inputs.is_empty() {
                return Err(ConfigError::NoInputs(l.name.clone()));
            }
            for (k, input) in l.inputs.iter().enumerate() {
                if l.inputs[..k].contains(input) {
                    return Err(ConfigError::DuplicateInput {
                        layer: l.name.clone(),
                        input: input.clone(),
                    });
                }
                if let Input::Layer(n) = Input::parse(input) {
                    if !names.contains_key(&n) {
                        return Err(ConfigError::UnknownInput {
                            layer: l.name.clone(),
                            input: n,
                        });
                    }
                }
            }
            if !l.input_weights.is_empty()
                && (l.input_weights.len() != l.inputs.len()
                    || l.input_weights.iter().any(|w| !w.is_finite() || *w <= 0.0))
            {
                return Err(ConfigError::InputWeights {
                    layer: l.name.clone(),
                    inputs: l.inputs.len(),
                    weights: l.input_weights.clone(),
                });
            }
            if l.window < 1 {
                return Err(ConfigError::Window {
                    layer: l.name.clone(),
                    value: l.window,
                });
            }
            if l.window > MAX_WINDOW {
                return Err(ConfigError::WindowTooLarge {
                    layer: l.name.clone(),
                    value: l.window,
                    max: MAX_WINDOW,
                });
            }
            if l.stride < 1 || l.span() > MAX_SPAN {
                return Err(ConfigError::Stride {
                    layer: l.name.clone(),
                    stride: l.stride,
                    window: l.window,
                    max: MAX_SPAN,
                });
            }
            if l.epochs < 1 {
                return Err(ConfigError::Epochs {
                    layer: l.name.clone(),
                    value: l.epochs,
                });
            }
            if l.subsample < 1 {
                return Err(ConfigError::Subsample {
                    layer: l.name.clone(),
                    value: l.subsample,
                });
            }
            if l.network.kind() == NetworkKind::GammaGwr && (l.subsample != 1 || l.shuffle) {
                return Err(ConfigError::ContextSubsample {
                    layer: l.name.clone(),
                });
            }
            l.network.check().map_err(|source| ConfigError::Network {
                layer: l.name.clone(),
                source,
            })?;
        }
        let order = self.order_unchecked(&names)?;
        let tops: Vec<String> = self
            .layers
            .iter()
            .filter(|l| {
                !self
                    .layers
                    .iter()
                    .any(|o| o.inputs.iter().any(|i| i == &l.name))
            })
            .map(|l| l.name.clone())
            .collect();
        if tops.len() != 1 {
            return Err(ConfigError::Tops(tops));
        }
        if self.readout_neighbours > 1
            && self.layer(&tops[0]).map(|l| l.network.kind()) == Some(NetworkKind::GammaGwr)
        {
            return Err(parse::bad(
                "top level",
                "readout_neighbours",
                format!(
                    "the top layer '{}' is a gamma-gwr, whose winner depends on its context: \
                     the k-nearest readout needs a top network without context (gwr, gng)",
                    tops[0]
                ),
            ));
        }
        // Which sources each layer sees, in training order.
        let mut sees: Vec<(bool, bool)> = vec![(false, false); self.layers.len()];
        for &i in &order {
            let mut s = (false, false);
            for input in &self.layers[i].inputs {
                match Input::parse(input) {
                    Input::Pose => s.0 = true,
                    Input::Motion => s.1 = true,
                    Input::Layer(n) => {
                        let o = sees[names[&n]];
                        s.0 |= o.0;
                        s.1 |= o.1;
                    }
                }
            }
            sees[i] = s;
            if s.0 && s.1 && self.layers[i].name != tops[0] {
                return Err(ConfigError::StreamsMeetEarly(self.layers[i].name.clone()));
            }
        }
        Ok(())
    }

    fn order_unchecked(&self, names: &BTreeMap<String, usize>) -> Result<Vec<usize>, ConfigError> {
        let n = self.layers.len();
        let mut done = vec![false; n];
        let mut order = Vec::with_capacity(n);
        // Names sorted, so ties go by name.
        let sorted: Vec<usize> = names.values().copied().collect();
        while order.len() < n {
            let next = sorted.iter().copied().find(|&i| {
                !done[i]
                    && self.layers[i]
                        .inputs
                        .iter()
                        .all(|inp| match Input::parse(inp) {
                            Input::Layer(name) => names.get(&name).is_some_and(|&j| done[j]),
                            _ => true,
                        })
            });
            match next {
                Some(i) => {
                    done[i] = true;
                    order.push(i);
                }
                None => {
                    let stuck = sorted.iter().find(|&&i| !done[i]).copied().unwrap_or(0);
                    return Err(ConfigError::Cycle(self.layers[stuck].name.clone()));
                }
            }
        }
        Ok(order)
    }

    /// The training order: indices into `layers`, each layer after its inputs, ties by name.
    pub fn order(&self) -> Result<Vec<usize>, ConfigError> {
        let names: BTreeMap<String, usize> = self
            .layers
            .iter()
            .enumerate()
            .map(|(i, l)| (l.name.clone(), i))
            .collect();
        self.order_unchecked(&names)
    }

    /// The layer of a name.
    pub fn layer(&self, name: &str) -> Option<&LayerConfig> {
        self.layers.iter().find(|l| l.name == name)
    }

    /// The layer of a name, mutable.
    pub fn layer_mut(&mut self, name: &str) -> Option<&mut LayerConfig> {
        self.layers.iter_mut().find(|l| l.name == name)
    }

    /// Architecture A (Section 3.1; Parisi, Weber & Wermter 2015): GWR `pose1` on poses and `motion1` on
    /// motion; GWR `pose2` and `motion2` on windows of q = 3 consecutive layer-1 BMU weights; GWR `sts` on the
    /// concatenation of the `pose2` and `motion2` BMU weights over a window of 3, carrying the labels.
    /// Thresholds are for min-max-normalised input ([`Normalization::MinMax`]); the CAD-60 protocol tunes
    /// them on its training persons.
    pub fn architecture_a() -> Self {
        let gwr = |max_nodes: usize, a_t: f64| {
            NetworkParams::Gwr(
                GwrParams::new(max_nodes)
                    .activity_threshold(a_t)
                    .bmu_learning_rate(0.1)
                    .neighbor_learning_rate(0.01),
            )
        };
        let mut config = ArchitectureConfig {
            name: "architecture-a".into(),
            seed: 0,
            normalization: Normalization::MinMax,
            labelling: Labelling::Frozen,
            decision_interval: 1,
            vote_window: 15,
            sequence_vote: SequenceVote::Majority,
            motion_lag: 1,
            torso_scaling: false,
            motion: MotionEncoding::Difference,
            head_relative_hands: false,
            hand_spread: 0,
            frame_window: 1,
            readout_neighbours: 1,
            layers: vec![
                LayerConfig::new("pose1", &["pose"], gwr(400, 0.7)).epochs(2),
                LayerConfig::new("motion1", &["motion"], gwr(400, 0.8)).epochs(2),
                LayerConfig::new("pose2", &["pose1"], gwr(600, 0.55))
                    .window(3)
                    .epochs(2),
                LayerConfig::new("motion2", &["motion1"], gwr(600, 0.6))
                    .window(3)
                    .epochs(2),
                LayerConfig::new("sts", &["pose2", "motion2"], gwr(1000, 0.35))
                    .window(3)
                    .epochs(2),
            ],
        };
        config.sort_layers();
        config
    }

    /// Architecture B (Section 3.2; Elfaramawy et al. 2017): GWR `pose1` (G^P) and `motion1` (G^M) layers, then the
    /// Gamma-GWR `integration` (K = 2) on the per-frame concatenation of their BMU weights, carrying the
    /// labels, one decision per 10 frames.
    pub fn architecture_b() -> Self {
        let gwr = |max_nodes: usize, a_t: f64| {
            NetworkParams::Gwr(GwrParams::new(max_nodes).activity_threshold(a_t))
        };
        let integration = NetworkParams::GammaGwr(GammaGwrParams::from_gwr(
            GwrParams::new(1500).activity_threshold(0.4),
            2,
        ));
        let mut config = ArchitectureConfig {
            name: "architecture-b".into(),
            seed: 0,
            normalization: Normalization::MinMax,
            labelling: Labelling::Frozen,
            decision_interval: 10,
            vote_window: 3,
            sequence_vote: SequenceVote::Majority,
            motion_lag: 1,
            torso_scaling: false,
            motion: MotionEncoding::Difference,
            head_relative_hands: false,
            hand_spread: 0,
            frame_window: 1,
            readout_neighbours: 1,
            layers: vec![
                LayerConfig::new("pose1", &["pose"], gwr(400, 0.6)).epochs(2),
                LayerConfig::new("motion1", &["motion"], gwr(400, 0.85)).epochs(2),
                LayerConfig::new("integration", &["pose1", "motion1"], integration).epochs(2),
            ],
        };
        config.sort_layers();
        config
    }

    /// Sorts the layers by name: the order an architecture file parses to, so that configs built in code
    /// and parsed from files compare equal.
    pub fn sort_layers(&mut self) {
        self.layers.sort_by(|a, b| a.name.cmp(&b.name));
    }

    /// The same architecture with every layer's network replaced by a GNG of the same node cap (Fritzke's
    /// defaults otherwise; a Gamma-GWR layer becomes a GNG as well), for the chapter's GWR-vs-GNG comparison.
    pub fn with_gng_layers(&self, insertion_interval: usize) -> Self {
        let mut out = self.clone();
        for l in &mut out.layers {
            l.network = NetworkParams::Gng(
                GngParams::new(l.network.max_nodes()).insertion_interval(insertion_interval),
            );
            l.shuffle = true;
        }
        out.name = format!("{}-gng", self.name);
        out
    }
}
