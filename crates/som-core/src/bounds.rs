//! Stream bounds: lower bounds on every node's distance to the training input, carried from one step
//! to the next, so that the BMU scan of a network trained on a stream skips the nodes that cannot win.
//!
//! Training data in temporal order moves little from one frame to the next, and a GWR step moves only
//! the BMU and its neighbours. Both moves are known, and the network's distance is a metric (Euclidean
//! for K = 0; for K > 0 the weighted sum of Euclidean distances over the weight and the K contexts, a
//! sum of metrics), so the triangle inequality carries a bound over them (the idea of Elkan's exact
//! k-means, 2003):
//!
//! - the query moves from q to q': every bound drops by D(q, q') (one shared offset, so nothing is
//!   written per node);
//! - a node moves towards the query, w' = w + r (q - w): its distance becomes exactly (1 - r) times its
//!   distance, so its bound is multiplied by (1 - r);
//! - a node inserted between the BMU and the query sits at half the BMU's distance;
//! - a node whose distance the scan computes gets that distance (or, where the scan stopped part-way,
//!   the partial sum, which is a lower bound).
//!
//! Before each scan the distances to the previous step's best and second nodes are computed: two nodes
//! at most that far, so any node surely farther is neither best nor second. The scan then runs in node
//! order with the same comparisons and skips the blocks whose every node is bounded above the smaller
//! of that ceiling and the running second best; the result is the plain scan's, bit for bit (the
//! skipped nodes could not change it). The bounds carry a relative and an absolute margin of 1e-9, far
//! above the rounding of the sums they come from.
//!
//! Frozen look-ups ([`crate::GrowingNetwork::infer`]) keep the same bounds in their state, for the
//! network generation they were computed on ([`Generation`]); there only the query moves.
//!
//! Where the bounds do not pay (shuffled training data: consecutive inputs far apart), they switch
//! themselves off for a while: checked every [`WINDOW`] scans, off for [`REST`] scans when fewer than
//! one block in [`MIN_SKIP_SHARE`] was skipped. Either way the scan's result is the same.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::kernel::{Bounds, LANES};

/// The next [`Generation`].
static NEXT_GENERATION: AtomicU64 = AtomicU64::new(1);

/// A number naming one state of a network's nodes: fresh when a network is created or read, and on
/// every change of its nodes; a copy shares it (its nodes are the same). Bounds kept for a look-up state
/// hold only for the generation they were computed on. Equal to any other, so that it never makes two
/// networks unequal.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Generation(u64);

impl Generation {
    pub fn fresh() -> Self {
        Self(NEXT_GENERATION.fetch_add(1, Ordering::Relaxed))
    }

    pub fn get(self) -> u64 {
        self.0
    }
}

impl Default for Generation {
    fn default() -> Self {
        Self::fresh()
    }
}

impl PartialEq for Generation {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Scans between two checks of whether the bounds pay.
const WINDOW: u32 = 256;
/// Scans the bounds stay off once they did not pay.
const REST: u32 = 4096;
/// The bounds pay when at least one block in this many is skipped.
const MIN_SKIP_SHARE: u64 = 8;
/// Relative and absolute margin of a bound over the cut.
const MARGIN: f64 = 1e-9;
/// The shared offset is folded into the bounds when it grows past this (keeps the rounding small).
const REBASE: f64 = 1e3;

/// The bounds of one network (a cache beside the engine: never serialized, and equal to any other).
#[derive(Debug, Clone, Default)]
pub(crate) struct StreamBounds {
    /// Per node (padded with infinity to whole blocks), the bound plus `offset`.
    lb: Vec<f64>,
    /// What every bound has dropped since it was written.
    offset: f64,
    /// The query of the last scan; empty when none (after creation, a rest, or a reload).
    prev: Vec<f64>,
    /// Nodes in use.
    nodes: usize,
    /// The previous step's best and second nodes, in the current numbering.
    seeds: Option<(usize, usize)>,
    /// The ceiling of the current scan.
    ceiling: f64,
    /// Scans left to rest; 0 when on.
    resting: u32,
    /// Scans, blocks seen and blocks computed in the current window.
    scans: u32,
    blocks: u64,
    computed: u64,
    /// Blocks seen and computed in scans with the bounds, since the start (for tests).
    #[cfg(test)]
    lifetime: (u64, u64),
}

impl PartialEq for StreamBounds {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl StreamBounds {
    /// Whether the next scan should use the bounds (counts a rest down).
    pub fn begin_rest(&mut self) -> bool {
        if self.resting > 0 {
            self.resting -= 1;
            return false;
        }
        true
    }

    /// Prepares a scan of `nodes` nodes for `query`: `metric(a, b)` is the network's distance between
    /// two queries, `node_distance(j)` the distance from the query to node `j`.
    pub fn start(
        &mut self,
        nodes: usize,
        query: &[f64],
        metric: impl Fn(&[f64], &[f64]) -> f64,
        node_distance: impl Fn(usize) -> f64,
    ) {
        if self.prev.len() != query.len() || self.nodes != nodes || self.prev.is_empty() {
            // Nothing carried over (first scan, a rest, or a change the bounds did not see).
            self.reset(nodes);
            self.prev.clear();
            self.prev.extend_from_slice(query);
        } else {
            self.offset += metric(query, &self.prev);
            self.prev.copy_from_slice(query);
        }
        if self.offset > REBASE {
            let offset = self.offset;
            self.lb[..nodes]
                .iter_mut()
                .for_each(|v| *v = (*v - offset).max(0.0));
            self.offset = 0.0;
        }
        self.ceiling = f64::INFINITY;
        if let Some((a, b)) = self.seeds {
            if a != b && a < nodes && b < nodes {
                let (da, db) = (node_distance(a), node_distance(b));
                self.lb[a] = da + self.offset;
                self.lb[b] = db + self.offset;
                let top = da.max(db);
                self.ceiling = top + MARGIN * (1.0 + top);
            }
        }
        self.scans += 1;
    }

    /// Every bound 0 (always true) for `nodes` nodes.
    fn reset(&mut self, nodes: usize) {
        self.nodes = nodes;
        self.offset = 0.0;
        self.lb.clear();
        self.lb.resize(nodes.div_ceil(LANES) * LANES, f64::INFINITY);
        self.lb[..nodes].iter_mut().for_each(|v| *v = 0.0);
        self.seeds = None;
    }

    /// Ends a scan over `blocks` blocks, and a window when it is full: rests when too few blocks were
    /// skipped in it.
    pub fn end_scan(&mut self, blocks: usize) {
        self.blocks += blocks as u64;
        #[cfg(test)]
        {
            self.lifetime.0 += blocks as u64;
        }
        if self.scans < WINDOW {
            return;
        }
        let skipped = self.blocks.saturating_sub(self.computed);
        let pays = skipped * MIN_SKIP_SHARE >= self.blocks;
        self.scans = 0;
        self.blocks = 0;
        self.computed = 0;
        if !pays {
            self.resting = REST;
            self.prev.clear();
        }
    }

    /// A scan without the bounds happened: they no longer hold for the next query.
    pub fn forget(&mut self) {
        self.prev.clear();
    }

    /// The bound of node `j` (0 when unknown).
    fn bound(&self, j: usize) -> f64 {
        (self.lb[j] - self.offset).max(0.0)
    }

    /// Node `j` moved towards the query by `rate` (its distance is now `1 - rate` times what it was).
    pub fn moved(&mut self, j: usize, rate: f64) {
        if self.prev.is_empty() || j >= self.nodes {
            return;
        }
        let shrink = (1.0 - rate).clamp(0.0, 1.0);
        self.lb[j] = self.bound(j) * shrink + self.offset;
    }

    /// A node was appended at `distance` from the query.
    pub fn inserted(&mut self, distance: f64) {
        if self.prev.is_empty() {
            return;
        }
        let j = self.nodes;
        self.nodes += 1;
        if self.lb.len() < self.nodes {
            self.lb
                .resize(self.nodes.div_ceil(LANES) * LANES, f64::INFINITY);
        }
        self.lb[j] = distance.max(0.0) + self.offset;
    }

    /// The nodes whose `remove` flag is set were removed (the rest keep their order).
    pub fn removed(&mut self, remove: &[bool]) {
        if self.prev.is_empty() || remove.len() != self.nodes {
            self.prev.clear();
            return;
        }
        let kept: Vec<f64> = self.lb[..self.nodes]
            .iter()
            .zip(remove)
            .filter(|(_, &gone)| !gone)
            .map(|(&v, _)| v)
            .collect();
        self.nodes = kept.len();
        self.lb = kept;
        self.lb
            .resize(self.nodes.div_ceil(LANES) * LANES, f64::INFINITY);
        self.seeds = None;
    }

    /// The best and second of the step just taken (None after a removal renumbered them).
    pub fn set_seeds(&mut self, seeds: Option<(usize, usize)>) {
        self.seeds = seeds;
    }
}

impl Bounds for StreamBounds {
    const ACTIVE: bool = true;

    #[inline(always)]
    fn ceiling(&self) -> f64 {
        self.ceiling
    }

    #[inline(always)]
    fn above(&self, first: usize, cut: f64) -> bool {
        let cut = cut + MARGIN * (1.0 + cut);
        let lanes: &[f64; LANES] = self.lb[first..first + LANES]
            .try_into()
            .expect("bounds padded to whole blocks");
        let offset = self.offset;
        lanes.iter().fold(true, |all, &v| all & (v - offset > cut))
    }

    #[inline(always)]
    fn record(&mut self, first: usize, values: &[f64; LANES]) {
        self.computed += 1;
        #[cfg(test)]
        {
            self.lifetime.1 += 1;
        }
        let end = (first + LANES).min(self.nodes);
        let offset = self.offset;
        for (slot, &v) in self.lb[first..end].iter_mut().zip(values) {
            *slot = v + offset;
        }
    }
}

#[cfg(test)]
impl StreamBounds {
    /// Blocks seen and blocks computed by the scans that used the bounds.
    pub fn lifetime(&self) -> (u64, u64) {
        self.lifetime
    }
}
