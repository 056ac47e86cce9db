//! Growing self-organizing networks: GWR, Gamma-GWR and GNG, with label association and persistence.
//!
//! The update rules follow `docs/algorithms/` (and the shared `algorithms.md`) to the last detail: step
//! order, tie-breaking, id compaction on node removal, the habituation rule and the context recursion.
//!
//! # How the crate works
//! - **Params**: `Gwr::params(max_nodes)` (and `GammaGwr::params`, `Gng::params`) return a builder with the
//!   documented defaults; `Gwr::new(params, data, rng)` checks it first, so an unchecked network cannot
//!   exist. Every rule has its own [`ParamError`] variant carrying the bad value.
//! - **Shapes**: data are `ndarray` matrices, rows = samples, columns = dimensions; single samples are
//!   `&[f64]`. Weights come back as an N x d view.
//! - **RNG**: only the initialisation draws random numbers, from the caller's RNG (use a seeded
//!   `rand_chacha::ChaCha8Rng`). The networks hold no RNG, so a saved model continues exactly.
//! - **Errors**: bad input gets a typed [`DataError`] (dimension, NaN, empty), never a panic.
//! - **Results** never depend on thread count or hash order: scans run in a fixed order.
//! - **Speed**: the BMU scan reads eight nodes at a time (the same bits on every instruction set), and
//!   data in temporal order skip most of it: lower bounds on each node's distance, carried from one
//!   step or look-up to the next by the triangle inequality, leave unread the nodes that cannot be
//!   best or second (`bounds.rs`); data in any order (shuffled) get bounds from a few fixed pivots
//!   instead (`pivots.rs`, K = 0). Either way the result is the plain scan's, bit for bit.
//!
//! ```
//! use ndarray::array;
//! use rand::SeedableRng;
//! use som_core::{train, GrowingNetwork, Network, NetworkParams, GwrParams, SequenceRef, TrainOptions};
//! let data = array![[0.0, 0.1], [0.9, 1.0], [0.1, 0.9], [1.0, 0.0]];
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let params = NetworkParams::Gwr(GwrParams::new(20).activity_threshold(0.95));
//! let mut net = params.build(data.view(), &mut rng).unwrap();
//! let labels = [Some(0), Some(1), Some(1), Some(0)];
//! let report = train(&mut net, &[SequenceRef::labelled(data.view(), &labels)], &TrainOptions::epochs(10), &mut |_| {}).unwrap();
//! assert_eq!(report.epochs.len(), 10);
//! let bytes = net.to_snapshot().unwrap();
//! let back = Network::from_snapshot(&bytes).unwrap();
//! assert_eq!(back.node_count(), net.node_count());
//! ```
#![warn(missing_docs)]

mod batch;
mod bounds;
pub mod config;
mod engine;
pub mod error;
pub mod gamma_gwr;
pub mod gng;
pub mod graph;
pub mod gwr;
mod kernel;
pub mod labels;
pub mod network;
pub mod persist;
mod pivots;
pub mod snapshot;
pub mod step;
mod store;
pub mod train;

pub use batch::bmu_batch;
pub use config::{ConfigError, HabituationForm, NetworkConfig};
pub use error::{DataError, ParamError, SnapshotError, SomError, MAX_ABS_INPUT};
pub use gamma_gwr::{ContextRule, GammaGwr, GammaGwrParams};
pub use gng::{Gng, GngParams};
pub use graph::Graph;
pub use gwr::{EdgeAging, Gwr, GwrParams, Habituation, Init, Pruning};
pub use labels::LabelStore;
pub use network::{GrowingNetwork, Network, NetworkKind, NetworkParams};
pub use step::{Bmu, InferenceState, Removal, Step};
pub use train::{
    train, train_until, ContextReset, EpochMetrics, Progress, SequenceRef, TrainOptions,
    TrainReport,
};

/// The README's library example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;
