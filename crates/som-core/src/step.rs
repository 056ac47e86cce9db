//! What one update did, what a frozen look-up found, and the state a frozen look-up carries.

use serde::{Deserialize, Serialize};

/// The report of one online update ([`crate::GrowingNetwork::partial_fit`]).
///
/// Node ids are those before this step's removals; `remap` maps them to the ids after.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// The best-matching unit b.
    pub bmu: usize,
    /// The second-best unit s.
    pub second: usize,
    /// d_b: the network's distance of b (for GWR and GNG `||x - w_b||`, for Gamma-GWR Eq. 6).
    pub distance: f64,
    /// `||x - w_b||` before the update (the online quantization error).
    pub quantization_error: f64,
    /// a = exp(-d_b).
    pub activity: f64,
    /// h_b at the start of the step (None for GNG, which has no habituation).
    pub habituation: Option<f64>,
    /// The id of a node inserted this step (for GNG, which prunes before it inserts, an id after `remap`).
    pub inserted: Option<usize>,
    /// Edges removed this step.
    pub removed_edges: usize,
    /// Nodes removed this step.
    pub removed_nodes: usize,
    /// When nodes were removed: old id -> new id (None for a removed node).
    pub remap: Option<Vec<Option<u32>>>,
}

/// What pruning at an epoch's end or at the end of training removed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Removal {
    /// Edges removed.
    pub edges: usize,
    /// Nodes removed.
    pub nodes: usize,
    /// old id -> new id, when nodes were removed.
    pub remap: Option<Vec<Option<u32>>>,
}

/// The result of a frozen look-up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bmu {
    /// The best-matching node.
    pub node: usize,
    /// d_b in the network's own distance.
    pub distance: f64,
    /// `||x - w_b||`.
    pub quantization_error: f64,
    /// exp(-d_b).
    pub activity: f64,
}

/// The recursive state of frozen inference: the global context C_1..C_K of a Gamma-GWR (empty for GWR and
/// GNG), and scratch space so that a look-up allocates nothing.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct InferenceState {
    pub(crate) context: Vec<f64>,
    pub(crate) query: Vec<f64>,
    /// Lower bounds carried between look-ups (`crate::bounds`), for the network generation named.
    pub(crate) bounds: crate::bounds::StreamBounds,
    pub(crate) generation: u64,
}

impl InferenceState {
    /// Zeroes the context (a sequence start).
    pub fn reset(&mut self) {
        self.context.iter_mut().for_each(|c| *c = 0.0);
    }

    /// The current global context, K x d values, level by level.
    pub fn context(&self) -> &[f64] {
        &self.context
    }
}
