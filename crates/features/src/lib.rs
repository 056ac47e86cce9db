//! Features for the self-organizing action systems: skeleton layouts, pose and motion encodings,
//! simplified body models, silhouettes and image patches.
//!
//! Pure functions over `ndarray` arrays; no file IO (loaders live in `bench-eval`).
#![warn(missing_docs)]

pub mod layout;
