//! The errors of the crate, split by phase: architecture configuration, input data, training, snapshots.

use thiserror::Error;

/// A rule of the architecture configuration that a config breaks. One variant per rule, carrying the bad
/// value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConfigError {
    /// The TOML text does not parse, or a value has the wrong type.
    #[error("invalid TOML: {0}")]
    Toml(String),
    /// A key that no table of the format knows.
    #[error("unknown key '{key}' in [{table}]; expected one of: {expected}")]
    UnknownKey {
        /// The table (e.g. `layers.pose1`).
        table: String,
        /// The key.
        key: String,
        /// The keys allowed there.
        expected: String,
    },
    /// A key holding a value of the wrong type or an unknown name.
    #[error("[{table}] {key}: {message}")]
    BadValue {
        /// The table.
        table: String,
        /// The key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A key that must be given.
    #[error("[{table}] needs '{key}'")]
    MissingKey {
        /// The table.
        table: String,
        /// The key.
        key: String,
    },
    /// Two layers of one name.
    #[error("layer '{0}' is defined twice")]
    DuplicateLayer(String),
    /// No `[layers.*]` table.
    #[error("an architecture needs at least one layer")]
    NoLayers,
    /// A layer named like a source.
    #[error("layer name '{0}' is reserved for a source (pose, motion)")]
    ReservedName(String),
    /// A layer without inputs.
    #[error("layer '{0}' has no inputs")]
    NoInputs(String),
    /// An input that is neither a source nor a layer.
    #[error("layer '{layer}': unknown input '{input}' (expected pose, motion or a layer name)")]
    UnknownInput {
        /// The layer.
        layer: String,
        /// The input.
        input: String,
    },
    /// An input named twice.
    #[error("layer '{layer}': input '{input}' is named twice")]
    DuplicateInput {
        /// The layer.
        layer: String,
        /// The input.
        input: String,
    },
    /// The layers feed each other in a loop.
    #[error("the layers form a cycle through '{0}'")]
    Cycle(String),
    /// window must be >= 1.
    #[error("layer '{layer}': window must be >= 1, got {value}")]
    Window {
        /// The layer.
        layer: String,
        /// The value.
        value: usize,
    },
    /// window must stay below a bound, so that input vectors stay of sane size.
    #[error("layer '{layer}': window must be <= {max}, got {value}")]
    WindowTooLarge {
        /// The layer.
        layer: String,
        /// The value.
        value: usize,
        /// The bound.
        max: usize,
    },
    /// A window's stride must be >= 1 and its span at most the bound.
    #[error("layer '{layer}': stride {stride} with window {window} (at least 1, and (window - 1) x stride + 1 at most {max} frames)")]
    Stride {
        /// The layer.
        layer: String,
        /// The stride.
        stride: usize,
        /// The window.
        window: usize,
        /// The bound on the span.
        max: usize,
    },
    /// epochs must be >= 1.
    #[error("layer '{layer}': epochs must be >= 1, got {value}")]
    Epochs {
        /// The layer.
        layer: String,
        /// The value.
        value: usize,
    },
    /// subsample must be >= 1.
    #[error("layer '{layer}': subsample must be >= 1, got {value}")]
    Subsample {
        /// The layer.
        layer: String,
        /// The value.
        value: usize,
    },
    /// A network with temporal context must see every frame in order.
    #[error("layer '{layer}': a gamma-gwr layer must see consecutive frames: subsample must be 1 and shuffle false")]
    ContextSubsample {
        /// The layer.
        layer: String,
    },
    /// Exactly one layer may be the top (the one no other layer reads).
    #[error("exactly one top layer (read by no other layer) is required, found: {0:?}")]
    Tops(Vec<String>),
    /// The pose and motion streams must meet only at the top.
    #[error("layer '{0}' is not the top but sees both the pose and the motion stream; the streams meet only at the top")]
    StreamsMeetEarly(String),
    /// input_weights: one positive finite factor per input.
    #[error("layer '{layer}': input_weights must be one positive number per input ({inputs}), got {weights:?}")]
    InputWeights {
        /// The layer.
        layer: String,
        /// Its number of inputs.
        inputs: usize,
        /// The weights given.
        weights: Vec<f64>,
    },
    /// motion_lag must be in 1..=64.
    #[error("motion_lag must be in 1..=64, got {0}")]
    MotionLag(usize),
    /// decision_interval must be >= 1.
    #[error("decision_interval must be >= 1, got {0}")]
    DecisionInterval(usize),
    /// vote_window must be >= 1.
    #[error("vote_window must be >= 1, got {0}")]
    VoteWindow(usize),
    /// The network parameters of a layer break a rule of som-core.
    #[error("layer '{layer}': {source}")]
    Network {
        /// The layer.
        layer: String,
        /// The broken rule.
        #[source]
        source: som_core::ParamError,
    },
    /// A variant token ([`crate::config::variant`]) without the number it needs after its name.
    #[error("bad number in variant token {token}")]
    VariantNumber {
        /// The token.
        token: String,
        /// Why the number does not parse.
        #[source]
        error: std::num::ParseFloatError,
    },
    /// A variant token of the form `at:LAYER=A` or `subA/B` without its separator.
    #[error("bad token {0}")]
    VariantToken(String),
    /// A variant token whose value is not a number.
    #[error("bad token {token}")]
    VariantTokenNumber {
        /// The token.
        token: String,
        /// Why the number does not parse.
        #[source]
        error: std::num::ParseFloatError,
    },
    /// A `subA/B` variant token whose counts are not whole numbers.
    #[error("{0}")]
    VariantInteger(std::num::ParseIntError),
    /// A variant token naming a layer the architecture does not have.
    #[error("no layer {0}")]
    VariantLayer(String),
    /// A variant token the language does not know.
    #[error("unknown variant token {0}")]
    UnknownVariantToken(String),
    /// The architecture a variant makes breaks a rule.
    #[error("variant {spec}: {error}")]
    Variant {
        /// The variant.
        spec: String,
        /// The broken rule.
        error: Box<ConfigError>,
    },
}

/// Input data that cannot be trained on or inferred from.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DataError {
    /// No training sequences, or none with a frame.
    #[error("no training data")]
    Empty,
    /// A pose vector of the wrong length.
    #[error("sequence {sequence}: poses have {got} values, the model expects {expected}")]
    PoseDimension {
        /// Sequence index.
        sequence: usize,
        /// Expected length.
        expected: usize,
        /// Got.
        got: usize,
    },
    /// A NaN or infinite pose value.
    #[error("sequence {sequence}, frame {frame}, column {column}: value {value} is not finite")]
    NonFinite {
        /// Sequence index.
        sequence: usize,
        /// Frame index.
        frame: usize,
        /// Column.
        column: usize,
        /// The value.
        value: f64,
    },
    /// Frame labels and frames disagree in number.
    #[error("sequence {sequence}: {frames} frames but {labels} frame labels")]
    LabelCount {
        /// Sequence index.
        sequence: usize,
        /// Frames.
        frames: usize,
        /// Labels.
        labels: usize,
    },
    /// A label id outside the class names given.
    #[error("sequence {sequence}: label {label} but only {classes} class names")]
    LabelOutOfRange {
        /// Sequence index.
        sequence: usize,
        /// The label.
        label: u32,
        /// Number of classes.
        classes: usize,
    },
    /// A restricted prediction ([`crate::Hierarchy::predict_sequence_restricted`]) given no class.
    #[error("a restriction of the labels to an empty set of classes")]
    EmptyClassSubset,
    /// A class id the model does not have.
    #[error("class {class} is not one of the model's {classes} classes")]
    UnknownClass {
        /// The id given.
        class: u32,
        /// Number of classes.
        classes: usize,
    },
    /// A model selection without a candidate, or only candidates without readouts.
    #[error("model selection: an empty grid or a candidate without readouts")]
    NoCandidates,
    /// The top layer saw no labelled frame.
    #[error("no labelled frame reached the top layer")]
    NoLabels,
    /// Training data without any variation in a stream: its total-spread normalisation would divide by
    /// zero ([`crate::predictive`]).
    #[error("the training {stream} values do not vary (total standard deviation {spread}); cannot normalise")]
    Degenerate {
        /// `pose` or `motion`.
        stream: &'static str,
        /// The total standard deviation found.
        spread: f64,
    },
    /// A layer got fewer than the two inputs its initialisation needs (sequences too short for the windows).
    #[error("layer '{layer}' has {rows} training inputs; sequences are too short for the windows")]
    TooFewInputs {
        /// The layer.
        layer: String,
        /// Rows it got.
        rows: usize,
    },
}

/// A model file that cannot be read back.
#[derive(Debug, Error)]
pub enum SnapshotError {
    /// Not MessagePack of the expected shape, or not a hierarchy file.
    #[error("not a hierarchy model: {0}")]
    Decode(String),
    /// Encoding failed.
    #[error("could not encode the model: {0}")]
    Encode(String),
    /// Written by another version of the format.
    #[error(
        "model format version {found} is not supported (this build reads version {supported})"
    )]
    Version {
        /// The file's version.
        found: u32,
        /// The version this build reads.
        supported: u32,
    },
    /// Decoded, but inconsistent.
    #[error("invalid model: {0}")]
    Invalid(String),
    /// A layer's network snapshot is bad.
    #[error("layer '{layer}': {source}")]
    Network {
        /// The layer.
        layer: String,
        /// What som-core found.
        #[source]
        source: som_core::SnapshotError,
    },
    /// The file's checksum does not match its contents.
    #[error(transparent)]
    Damaged(#[from] som_core::persist::SealError),
}

impl From<som_core::persist::HeaderError> for SnapshotError {
    fn from(error: som_core::persist::HeaderError) -> Self {
        match error {
            som_core::persist::HeaderError::Version { found, supported } => {
                SnapshotError::Version { found, supported }
            }
            other => SnapshotError::Decode(other.to_string()),
        }
    }
}

/// Any error of this crate.
#[derive(Debug, Error)]
pub enum HierarchyError {
    /// A bad architecture configuration.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Bad input data.
    #[error(transparent)]
    Data(#[from] DataError),
    /// A network refused data while training or inferring.
    #[error("layer '{layer}': {source}")]
    Network {
        /// The layer.
        layer: String,
        /// What som-core said.
        #[source]
        source: som_core::SomError,
    },
    /// A bad model file.
    #[error(transparent)]
    Snapshot(#[from] SnapshotError),
    /// Training was stopped by its caller ([`crate::Hierarchy::train_until`]).
    #[error("training interrupted in layer '{layer}', epoch {epoch}")]
    Interrupted {
        /// The layer being trained.
        layer: String,
        /// Its epoch (1-based).
        epoch: usize,
    },
    /// Reading or writing a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The IO error.
        #[source]
        source: std::io::Error,
    },
}

impl HierarchyError {
    pub(crate) fn network(layer: &str, e: impl Into<som_core::SomError>) -> Self {
        HierarchyError::Network {
            layer: layer.to_string(),
            source: e.into(),
        }
    }
}

/// Result with [`HierarchyError`].
pub type Result<T, E = HierarchyError> = std::result::Result<T, E>;
