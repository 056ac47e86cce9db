//! Pivot bounds: lower bounds on every node's distance to a training input in any order (shuffled
//! data, where the stream bounds of `crate::bounds` do not pay), for the GWR scan (K = 0).
//!
//! A few fixed points (pivots: the first [`PIVOTS`] training inputs the network sees) and every node's
//! distance to each are kept; the triangle inequality gives `||q - w|| >= | ||q - p|| - ||p - w|| |`
//! for every pivot p, so one distance from the query to each pivot bounds every node. A node moved by a
//! step, or inserted, gets its pivot distances again (a handful a step). The two nodes with the smallest
//! bounds are measured first: two nodes at most that far, so any node surely farther is neither best
//! nor second. The scan then runs in node order with the plain scan's comparisons and reads only the
//! nodes not surely farther than the smaller of that ceiling and the running second best, each by the
//! row-by-row distance (the same bits as the blocked scan's lane), so the result is the plain scan's,
//! bit for bit. Bounds carry a relative and an absolute margin of 1e-9.
//!
//! The bounds switch themselves off for a while where they do not pay (checked every [`WINDOW`] scans
//! on the share of nodes read and the cost of the bounds themselves).

use crate::kernel;

/// Pivots a network keeps.
pub(crate) const PIVOTS: usize = 12;
/// Scans between two checks of whether the bounds pay.
const WINDOW: u32 = 256;
/// Scans the bounds stay off once they did not pay.
const REST: u32 = 4096;
/// Relative and absolute margin of a bound over the cut.
const MARGIN: f64 = 1e-9;

/// The pivot bounds of one network (a cache in the engine's scratch: never serialized).
#[derive(Debug, Clone, Default)]
pub(crate) struct PivotBounds {
    /// The pivots, `PIVOTS x dim` (fewer while they are being chosen).
    pivots: Vec<f64>,
    /// Per node, its distances to the pivots (`nodes x PIVOTS`), once every pivot is chosen.
    to_pivots: Vec<f64>,
    /// Nodes in `to_pivots`.
    nodes: usize,
    /// The query's distances to the pivots, and each node's bound, for the current scan.
    query_to_pivots: Vec<f64>,
    bound: Vec<f64>,
    /// Scans left to rest; 0 when on.
    resting: u32,
    /// Scans, nodes seen and nodes read in the current window.
    scans: u32,
    seen: u64,
    read: u64,
    /// Nodes seen and read since the start (for tests).
    #[cfg(test)]
    lifetime: (u64, u64),
}

impl PivotBounds {
    /// The two nearest nodes of `rows` (`dim` values a node, node-major) to `query` by squared
    /// Euclidean distance, as the plain scan finds them; None when the bounds are off (resting, still
    /// choosing pivots, or too few nodes), and the caller scans plainly.
    pub fn scan(
        &mut self,
        rows: &[f64],
        dim: usize,
        query: &[f64],
    ) -> Option<((usize, f64), (usize, f64))> {
        let n = rows.len() / dim.max(1);
        if self.resting > 0 {
            self.resting -= 1;
            return None;
        }
        if self.pivots.len() < PIVOTS * dim {
            // The first inputs become the pivots (the same ones whatever the scan).
            self.pivots.extend_from_slice(query);
            self.nodes = 0;
            self.to_pivots.clear();
            return None;
        }
        if n < 4 * PIVOTS {
            return None;
        }
        if self.nodes != n {
            self.rebuild(rows, dim);
        }
        self.query_to_pivots.clear();
        for p in self.pivots.chunks_exact(dim) {
            self.query_to_pivots.push(kernel::distance(query, p));
        }
        self.bound.clear();
        let (mut first, mut second) = ((0usize, f64::INFINITY), (0usize, f64::INFINITY));
        for (j, d) in self.to_pivots.chunks_exact(PIVOTS).enumerate() {
            let lb = d
                .iter()
                .zip(&self.query_to_pivots)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            self.bound.push(lb);
            if lb < first.1 {
                second = first;
                first = (j, lb);
            } else if lb < second.1 {
                second = (j, lb);
            }
        }
        // Two nodes at most `ceiling` away (squared, with the margin).
        let da = kernel::distance(query, &rows[first.0 * dim..(first.0 + 1) * dim]);
        let db = kernel::distance(query, &rows[second.0 * dim..(second.0 + 1) * dim]);
        let top = da.max(db);
        let ceiling = top + MARGIN * (1.0 + top);
        let ceiling_sq = ceiling * ceiling;
        let mut best = (0usize, f64::INFINITY);
        let mut next = (0usize, f64::INFINITY);
        let mut cut = ceiling;
        let mut read = 0u64;
        for (j, (w, &lb)) in rows.chunks_exact(dim).zip(&self.bound).enumerate() {
            if lb > cut + MARGIN * (1.0 + cut) {
                continue;
            }
            read += 1;
            // A node whose partial sum reaches the second best (or the ceiling) is neither best nor
            // second.
            let Some(d) = kernel::squared_distance_bounded(query, w, next.1.min(ceiling_sq)) else {
                continue;
            };
            if d < best.1 {
                next = best;
                best = (j, d);
            } else if d < next.1 {
                next = (j, d);
            } else {
                continue;
            }
            cut = ceiling.min(next.1.sqrt());
        }
        if next.1 == f64::INFINITY {
            next = best;
        }
        self.end_scan(n, read, dim);
        Some((best, next))
    }

    /// Every node's pivot distances afresh.
    fn rebuild(&mut self, rows: &[f64], dim: usize) {
        self.to_pivots.clear();
        for w in rows.chunks_exact(dim) {
            for p in self.pivots.chunks_exact(dim) {
                self.to_pivots.push(kernel::distance(w, p));
            }
        }
        self.nodes = rows.len() / dim;
    }

    /// Ends a scan of `n` nodes that read `read`; at the end of a window, rests when the bounds' cost
    /// (counted in distance values) is above half the plain scan's: a node read alone costs more than
    /// a lane of the blocked scan, and on real data (CAD-60) the bounds paid at 702 values a node
    /// (about 0.14 of the plain cost) and not at 39 (about 0.62, and 10 % slower).
    fn end_scan(&mut self, n: usize, read: u64, dim: usize) {
        self.scans += 1;
        self.seen += n as u64;
        self.read += read;
        #[cfg(test)]
        {
            self.lifetime.0 += n as u64;
            self.lifetime.1 += read;
        }
        if self.scans < WINDOW {
            return;
        }
        // Cost in distance values: the nodes read (d each), the bounds (PIVOTS each) and the pivot
        // distances of the query and of the moved nodes (about 8 x PIVOTS x d a scan).
        let plain = self.seen as f64 * dim as f64;
        let cost = self.read as f64 * dim as f64
            + self.seen as f64 * PIVOTS as f64
            + f64::from(self.scans) * 8.0 * (PIVOTS * dim) as f64;
        self.scans = 0;
        self.seen = 0;
        self.read = 0;
        if cost > 0.5 * plain {
            self.resting = REST;
            self.nodes = 0;
            self.to_pivots.clear();
        }
    }

    /// Whether node pivot distances are being kept.
    fn tracking(&self, dim: usize) -> bool {
        self.resting == 0 && self.nodes > 0 && self.pivots.len() == PIVOTS * dim
    }

    /// Node `j` (now `row`) moved.
    pub fn moved(&mut self, j: usize, row: &[f64]) {
        let dim = row.len();
        if !self.tracking(dim) || j >= self.nodes {
            return;
        }
        for (slot, p) in self.to_pivots[j * PIVOTS..(j + 1) * PIVOTS]
            .iter_mut()
            .zip(self.pivots.chunks_exact(dim))
        {
            *slot = kernel::distance(row, p);
        }
    }

    /// A node `row` was appended.
    pub fn inserted(&mut self, row: &[f64]) {
        let dim = row.len();
        if !self.tracking(dim) {
            return;
        }
        for p in self.pivots.chunks_exact(dim) {
            self.to_pivots.push(kernel::distance(row, p));
        }
        self.nodes += 1;
    }

    /// The nodes whose `remove` flag is set were removed (the rest keep their order).
    pub fn removed(&mut self, remove: &[bool]) {
        if self.nodes == 0 || remove.len() != self.nodes {
            self.nodes = 0;
            self.to_pivots.clear();
            return;
        }
        let kept: Vec<f64> = self
            .to_pivots
            .chunks_exact(PIVOTS)
            .zip(remove)
            .filter(|(_, &gone)| !gone)
            .flat_map(|(d, _)| d.iter().copied())
            .collect();
        self.nodes = kept.len() / PIVOTS;
        self.to_pivots = kept;
    }

    /// Nodes seen and read by the scans that used the bounds.
    #[cfg(test)]
    pub fn lifetime(&self) -> (u64, u64) {
        self.lifetime
    }
}
