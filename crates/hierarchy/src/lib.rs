//! Hierarchies of growing self-organizing networks for action recognition from skeleton sequences: the
//! pose-motion integration hierarchy of Parisi, Weber & Wermter (2015; the chapter's Section 3.1,
//! "architecture A") and the Gamma-GWR emotion architecture of Elfaramawy et al. (2017; Section 3.2,
//! "architecture B"), and any other layered arrangement of som-core networks a config describes.
//!
//! # How it works
//! - **Input**: one raw pose vector per frame (e.g. the 39 hip-relative values of `features::encode`, or the
//!   11 body-model values of `features::body_model`). The motion M_t = P_t - P_{t-lag} (`motion_lag`, the
//!   chapter's 1 by default) is computed inside, so training, batch inference and streams see the same
//!   numbers.
//! - **Normalisation** ([`normalize`]): per-dimension min-max (default), percentile (1st-99th) min-max or
//!   z-score scaling, fitted on the
//!   training data and stored in the model, separately for pose and motion. GWR activity thresholds are
//!   distance thresholds in the input's units, so this is what makes a_T portable across data sets.
//! - **Layers** ([`config`]): each layer holds any som-core network (`gwr`, `gamma-gwr`, `gng`) and reads
//!   its input from sources (`pose`, `motion`) or layers below, through an input builder: a window of q
//!   consecutive vectors, concatenated (the chapter's trajectories) or pooled (max, mean), each frame's
//!   vector being the concatenation of its inputs (a layer's output is its BMU's weight). The pose and
//!   motion streams meet only at the top layer, which carries the labels.
//! - **Training** ([`Hierarchy::train`]): layer by layer; each layer is trained fully (its epochs over all
//!   training sequences, optionally on every n-th frame and shuffled) before the next one sees its frozen
//!   BMU trajectories. Labels are counted at the top after training, with the hierarchy frozen (or online,
//!   by som-core's associative matrix).
//! - **Inference**: batch over whole sequences ([`Hierarchy::predict_sequence`]) or frame by frame
//!   ([`Stream`], ring buffers, no allocation per frame). A frame's label is its top BMU's label; a
//!   decision is the majority over `decision_interval` frames (architecture B: 10); a sequence's label is the
//!   majority of its decisions, and a stream's smoothed label the majority of its last `vote_window`
//!   decisions. The first frames of a sequence warm the windows up and carry no label
//!   ([`Hierarchy::warm_up`]).
//! - **Model selection** ([`select`]): a grid of architecture variants and readouts scored by
//!   leave-one-subject-out on training subjects only ([`metrics`]: macro precision, recall and F), the
//!   best chosen; the same whatever the thread count.
//! - **Persistence** ([`snapshot`]): one versioned MessagePack file, validated on load.
//! - **Errors**: [`HierarchyError`], split into [`ConfigError`] (one variant per config rule),
//!   [`DataError`], network errors and [`SnapshotError`]. No input makes the crate panic.
//! - **Randomness**: the config's `seed` drives a `ChaCha8Rng` (one stream per layer) for initialisation and
//!   shuffling; training is deterministic for a given config and data.
//!
//! # Architecture files
//! One TOML file describes a whole architecture; see [`config`] for every key. Architecture A:
//! ```toml
//! name = "architecture-a"
//! [layers.pose1]
//! inputs = ["pose"]
//! max_nodes = 400
//! activity_threshold = 0.6
//! [layers.motion1]
//! inputs = ["motion"]
//! max_nodes = 400
//! [layers.pose2]
//! inputs = ["pose1"]
//! window = 3
//! max_nodes = 600
//! [layers.motion2]
//! inputs = ["motion1"]
//! window = 3
//! max_nodes = 600
//! [layers.sts]
//! inputs = ["pose2", "motion2"]
//! window = 3
//! max_nodes = 1000
//! network = "gwr"              # or "gng" for the chapter's comparison
//! ```
//! The presets [`ArchitectureConfig::architecture_a`] and [`ArchitectureConfig::architecture_b`] ship as
//! `configs/architecture-a.toml` and `configs/architecture-b.toml` ([`presets`]).
//!
//! # Example
//! ```
//! use hierarchy::{ArchitectureConfig, Hierarchy, TrainingSequence};
//! use ndarray::Array2;
//!
//! // Two classes of 2-D "poses": slow circles and fast back-and-forth strokes.
//! let make = |class: usize, phase: f64| {
//!     Array2::from_shape_fn((60, 2), |(t, k)| {
//!         let t = t as f64 * 0.2 + phase;
//!         match (class, k) {
//!             (0, 0) => t.cos(),
//!             (0, _) => t.sin(),
//!             (_, 0) => (3.0 * t).sin(),
//!             _ => 0.5,
//!         }
//!     })
//! };
//! let data: Vec<(Array2<f64>, u32)> = (0..4).map(|i| (make(i % 2, i as f64), (i % 2) as u32)).collect();
//! let sequences: Vec<TrainingSequence> =
//!     data.iter().map(|(p, l)| TrainingSequence::labelled(p.view(), *l)).collect();
//! let config = ArchitectureConfig::from_toml_str(hierarchy::presets::ARCHITECTURE_A)?;
//! let names = vec!["circle".to_string(), "stroke".to_string()];
//! let (model, _report) = Hierarchy::train(&config, &names, &sequences, &mut |_| {})?;
//!
//! let test = make(1, 0.3);
//! let batch = model.predict_sequence(test.view())?;
//! let mut stream = model.stream();
//! for row in test.rows() {
//!     let out = stream.push(row.as_slice().unwrap())?;
//!     assert_eq!(out.label, batch.frames[out.frame].label);
//! }
//! let bytes = model.to_bytes()?;
//! let back = Hierarchy::from_bytes(&bytes)?;
//! assert_eq!(back.predict_sequence(test.view())?, batch);
//! # Ok::<(), hierarchy::HierarchyError>(())
//! ```
#![warn(missing_docs)]

pub mod config;
pub mod deep;
pub mod error;
pub mod incremental;
pub mod labels;
pub mod memo;
pub mod metrics;
pub mod model;
pub mod normalize;
pub mod predictive;
mod readout;
pub mod scaling;
pub mod select;
pub mod snapshot;
pub mod stream;
pub mod vote;

pub use config::{
    ArchitectureConfig, Input, Labelling, LayerConfig, MotionEncoding, Normalization, Pool,
    SequenceVote, MAX_FRAME_WINDOW, MAX_READOUT_NEIGHBOURS, MAX_SPAN, MAX_WINDOW,
};
pub use error::{ConfigError, DataError, HierarchyError, Result, SnapshotError};
pub use labels::LabelTable;
pub use model::{
    FramePrediction, Hierarchy, Layer, LayerReport, SequencePrediction, SequenceVotes,
    TrainProgress, TrainingReport, TrainingSequence,
};
pub use normalize::Scaler;
pub use readout::{nearest_blocked, nearest_with_ties, NodeBlocks};
pub use scaling::{torso_scale_frame, torso_scaled};
pub use stream::{FrameOutput, LayerActivation, Stream};
pub use vote::{majority, Decision, SlidingVote};

/// The preset architecture files (the text of `configs/*.toml`).
pub mod presets {
    /// Architecture A (Section 3.1): equal to [`crate::ArchitectureConfig::architecture_a`].
    pub const ARCHITECTURE_A: &str = include_str!("../configs/architecture-a.toml");
    /// Architecture B (Section 3.2): equal to [`crate::ArchitectureConfig::architecture_b`].
    pub const ARCHITECTURE_B: &str = include_str!("../configs/architecture-b.toml");
}
