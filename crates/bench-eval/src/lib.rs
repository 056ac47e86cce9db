//! Dataset loaders, evaluation protocols, metrics and the `bench-eval` command-line program.
//!
//! This is the only crate that reads dataset files. Protocols (`protocols`) reproduce the chapter's
//! experiments and write `docs/results/`; `cargo xtask reproduce-paper` runs them all in release mode.
#![warn(missing_docs)]

pub mod assess_cli;
pub mod baseline;
pub mod commands;
pub mod csv;
pub mod datasets;
pub mod metrics;
pub mod plot;
pub mod protocols;
pub mod render;
