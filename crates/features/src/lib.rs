//! Features for the self-organizing action systems: skeleton layouts, pose and motion encodings,
//! simplified body models, silhouettes and image patches, skeleton drawing, and a synthetic motion generator.
//!
//! Pure functions over `ndarray` arrays; no file IO (loaders live in `bench-eval`; the image encoders write
//! into a writer the caller gives).
#![warn(missing_docs)]

pub mod body_model;
pub mod draw;
pub mod encode;
pub mod error;
pub mod layout;
pub mod missing;
mod nd;
pub mod projection;
mod raster;
pub mod silhouette;
pub mod skeleton;
pub mod synth;

pub use error::{FeatureError, Result};
pub use layout::{Layout, COMMON13};
pub use skeleton::SkeletonSequence;
