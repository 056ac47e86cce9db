//! Deep self-organization over image sequences (Parisi, Tani, Weber & Wermter 2017, "Lifelong learning of
//! human actions with deep neural network self-organization", Neural Networks 96:137-149,
//! doi 10.1016/j.neunet.2017.09.001; the chapter's Section 5 and Eq. 10).
//!
//! # The architecture
//! - **Two pathways.** The pose (ventral) pathway reads frames, the motion (dorsal) pathway reads absolute
//!   differences of consecutive frames. Map i of both belongs to frame i + 1; frame 0 only feeds the
//!   first difference.
//! - **Patch layers.** Each layer is a Gamma-GWR with K = 0 (exactly a GWR, so the frozen look-up is the
//!   batched faer product of `som_core::bmu_batch`) over square patches of its input map, taken every
//!   `stride` values. MAX pooling follows (Eq. 10): for each patch the BMU is found and only its largest
//!   weight component goes on, `w~ = max_i w_{b,i}`, so each layer turns a map into the smaller map of its
//!   patch grid and the receptive field of one value grows along the hierarchy ([`DeepConfig::shapes`]).
//!   Temporal context is left to the STS layer: a patch layer's networks see patches from every position,
//!   and one training context cannot follow every position at once.
//! - **STS.** A Gamma-GWR with K context levels over the concatenated last maps of both pathways: a neuron
//!   is activated by the latest K + 1 samples (from t to t - K). It counts the labels of the labelled
//!   samples (the chapter's associative matrix); unlabelled samples train it and count nothing.
//! - **Scaling.** Patches are divided by their side and STS inputs by the square root of their length,
//!   so activity thresholds are thresholds on root-mean-square differences and do not depend on sizes.
//!
//! # Training
//! - Batch ([`DeepModel::fit`]): layer by layer, each trained for its epochs on patches drawn from every
//!   training frame (`patches_per_frame` a frame, half among the patches that hold any foreground) before
//!   the next sees its pooled maps; then the STS layer.
//! - Incremental ([`DeepModel::learn_sequence`]): one sequence at a time, old data never needed; each
//!   network grows when required. Learning a class is learning its sequences one after another.
//! - Randomness: the config's `seed` and a `ChaCha8Rng` stream per layer (batch) or per learned sequence
//!   (incremental), so a saved model that goes on learning does exactly what the unsaved one would.
//!
//! # Inference
//! Batch ([`DeepModel::predict_sequence`]: per-frame labels and the sequence's majority) or frame by frame
//! ([`DeepStream::push`]), which gives the same labels.
//!
//! # Files
//! [`DeepConfig::from_toml_str`] reads an architecture file (every key documented in [`config`]);
//! [`DeepModel::to_bytes`] / [`DeepModel::from_bytes`] write and read one versioned MessagePack file.
//!
//! ```
//! use hierarchy::deep::{Clip, DeepConfig, DeepModel, PatchLayerConfig};
//! use ndarray::Array3;
//! let config = DeepConfig {
//!     width: 12,
//!     height: 10,
//!     pose_layers: vec![PatchLayerConfig::new(3, 2)],
//!     motion_layers: vec![PatchLayerConfig::new(3, 2)],
//!     ..DeepConfig::default()
//! };
//! // A bar sweeping right (class 0) and left (class 1).
//! let clip = |right: bool| Array3::from_shape_fn((8, 10, 12), |(t, _, c)| {
//!     let x = if right { t + 2 } else { 9 - t };
//!     if c == x { 1.0 } else { 0.0 }
//! });
//! let mut model = DeepModel::new(config)?;
//! for _ in 0..3 {
//!     model.learn_sequence(clip(true).view(), Some(0))?;
//!     model.learn_sequence(clip(false).view(), Some(1))?;
//! }
//! let out = model.predict_sequence(clip(false).view())?;
//! assert!(out.label.is_some());
//! let back = DeepModel::from_bytes(&model.to_bytes()?)?;
//! assert_eq!(back.predict_sequence(clip(false).view())?, out);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod config;
pub mod error;
mod file;
mod model;
pub mod pool;
mod stream;

pub use config::{DeepConfig, LayerShape, PatchLayerConfig, StsConfig};
pub use error::{DeepConfigError, DeepDataError, DeepError, DeepResult, DeepSnapshotError};
pub use model::{
    Clip, DeepModel, FitReport, FrameOutput, LearnStep, NodeCounts, SequencePrediction,
    FORMAT_VERSION, MAGIC,
};
pub use stream::{DeepStream, StreamOutput};
