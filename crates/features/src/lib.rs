//! Features for the self-organizing action systems: skeleton layouts, pose and motion encodings,
//! simplified body models, silhouettes and image patches, skeleton drawing, and a synthetic motion generator.
//!
//! Pure functions over `ndarray` arrays; no file IO (loaders live in `bench-eval`; the image encoders write
//! into a writer the caller gives).
//!
//! # How the crate works
//! - **Shapes**: rows are frames (or patches), columns are dimensions. A skeleton is `(frames, joints, 3)`;
//!   a pose encoding `(frames, 39)`; an image `(height, width)`; an image sequence `(frames, height, width)`.
//! - **Units**: whatever the source uses (synthetic data: metres), y up. Angles in radians.
//! - **Errors**: every function checks its input and returns [`FeatureError`]; none panics on bad input.
//! - **Randomness**: only [`synth`], through a seeded `ChaCha8Rng`; everything else is deterministic.
//! - **Training = inference**: each encoding has a per-frame form used by streams and a per-sequence form
//!   built on it; the missing-joint policy ([`missing`]) is one code path for both.
//!
//! # Modules
//! [`layout`] (joint layouts, common 13-joint body), [`skeleton`] (validated sequences), [`missing`]
//! (missing-joint policy), [`encode`] (hip-relative pose, torso scaling, motion), [`body_model`] (three
//! centroids and two slopes), [`projection`], [`silhouette`] (silhouettes, frame differences, patches),
//! [`draw`] (skeleton drawings, PNG, GIF), [`synth`] (synthetic motion).
//!
//! # Example
//! ```
//! use features::encode::{hip_relative, motion, PoseScaling};
//! use features::synth::{generate_sequence, Action, SynthConfig};
//! use features::Layout;
//!
//! let config = SynthConfig { layout: Layout::Cad60, ..SynthConfig::default() };
//! let seq = generate_sequence(&config, 0, Action::Squat, None, 0)?;
//! let poses = hip_relative(&seq.skeleton, PoseScaling::None)?; // (frames, 39)
//! let moves = motion(poses.view()); // (frames - 1, 39), row i aligned with frame i + 1
//! assert_eq!(poses.ncols(), 39);
//! assert_eq!(moves.nrows(), poses.nrows() - 1);
//! # Ok::<(), features::FeatureError>(())
//! ```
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
