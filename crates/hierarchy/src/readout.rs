//! The top layer's readout: from the top layer's nearest nodes to a frame's label and confidence.
//!
//! Two departures from the chapter, both off by default (see [`crate::ArchitectureConfig::frame_window`]
//! and [`crate::ArchitectureConfig::readout_neighbours`]):
//! - a frame's histogram is the `1 / distance`-weighted sum of the normalised label histograms of the k
//!   nearest top nodes (k = 1: the BMU's histogram);
//! - a frame's label is the argmax of the sum of the last w frames' histograms (w = 1: the frame's own).
//!
//! With k = w = 1 the label and confidence are exactly [`LabelTable::predict`] and
//! [`LabelTable::confidence`] of the BMU. Batch inference and [`crate::Stream`] both run this one
//! [`Readout`], so they give identical numbers. A readout allocates only when created.

use crate::labels::LabelTable;

/// Added to a distance before it is inverted, so a node on the input does not divide by zero.
const DISTANCE_FLOOR: f64 = 1e-9;

/// The `k` nearest of `nodes` weight vectors (`weight(node)`) to `input`, nearest first, as (node,
/// Euclidean distance); ties to the lowest id. `out` is cleared and reused (it never holds more than `k`
/// entries, so with capacity `k` this allocates nothing). The plain scan, one node at a time: the
/// reference [`nearest_blocked`] is tested against (inference runs the blocked scan).
#[cfg(test)]
pub(crate) fn nearest<'w>(
    nodes: usize,
    weight: impl Fn(usize) -> &'w [f64],
    input: &[f64],
    k: usize,
    out: &mut Vec<(usize, f64)>,
) {
    out.clear();
    let k = k.max(1);
    for node in 0..nodes {
        let w = weight(node);
        let d2: f64 = w
            .iter()
            .zip(input)
            .map(|(a, b)| {
                let d = a - b;
                d * d
            })
            .sum();
        // Insert after every entry not farther (ties keep the lower id first).
        insert(out, k, node, d2);
    }
    out.iter_mut().for_each(|e| e.1 = e.1.sqrt());
}

/// Nodes a block of [`NodeBlocks`] holds: the blocked scan computes this many distances side by side.
const LANES: usize = 8;

/// Vectors (a frozen network's node weights, or any rows) in blocks of eight, value-major inside a
/// block (value `i` of vector `j` at `(j / 8) * dim * 8 + i * 8 + j % 8`; the last block padded with
/// zeros), for [`nearest_blocked`]. Built once for many queries (a batch prediction, a k-NN
/// classifier's training rows).
#[derive(Clone)]
pub struct NodeBlocks {
    dim: usize,
    len: usize,
    values: Vec<f64>,
}

impl std::fmt::Debug for NodeBlocks {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NodeBlocks")
            .field("nodes", &self.len)
            .field("dim", &self.dim)
            .finish_non_exhaustive()
    }
}

impl NodeBlocks {
    /// The blocks of `nodes` vectors of `dim` values (`weight(node)`, at least `dim` values each).
    pub fn build<'w>(nodes: usize, dim: usize, weight: impl Fn(usize) -> &'w [f64]) -> Self {
        let mut values = vec![0.0; nodes.div_ceil(LANES) * dim * LANES];
        for j in 0..nodes {
            let base = (j / LANES) * dim * LANES + j % LANES;
            for (i, &v) in weight(j).iter().take(dim).enumerate() {
                values[base + i * LANES] = v;
            }
        }
        NodeBlocks {
            dim,
            len: nodes,
            values,
        }
    }

    /// Vectors held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when no vector is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Values a vector.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Values held (the padded blocks).
    pub fn footprint(&self) -> usize {
        self.values.len()
    }
}

/// The `k` nearest vectors of `blocks` to `input` (its first `dim` values), nearest first, as (index,
/// Euclidean distance); ties to the lowest index. `out` is cleared and reused. Each vector's squared
/// distance is the plain sequential sum (one accumulator, the values in order, no fused multiply-add),
/// so eight independent sums run side by side instead of one long chain and the result is the plain
/// node-by-node scan's to the bit (tested); pulp compiles the scan for the widest vector unit found at
/// run time.
///
/// # Panics
/// When `input` has fewer than `blocks.dim()` values (callers check their rows' width first).
pub fn nearest_blocked(blocks: &NodeBlocks, input: &[f64], k: usize, out: &mut Vec<(usize, f64)>) {
    dispatch_scan(blocks, input, k, out, false)
}

/// As [`nearest_blocked`], keeping also every vector exactly as far as the `k`-th nearest (so `out` can
/// hold more than `k`): all vectors within the `k`-th smallest distance, nearest first, ties to the
/// lowest index. A vote over them need not pick among equally near vectors by their order (many
/// training frames can share one vector, e.g. one BMU's weights).
///
/// # Panics
/// When `input` has fewer than `blocks.dim()` values.
pub fn nearest_with_ties(
    blocks: &NodeBlocks,
    input: &[f64],
    k: usize,
    out: &mut Vec<(usize, f64)>,
) {
    dispatch_scan(blocks, input, k, out, true)
}

/// The scan of [`nearest_blocked`] (`ties` false) or [`nearest_with_ties`], run through pulp so that it
/// is compiled for the widest vector unit found at run time.
fn dispatch_scan(
    blocks: &NodeBlocks,
    input: &[f64],
    k: usize,
    out: &mut Vec<(usize, f64)>,
    ties: bool,
) {
    struct Scan<'a> {
        blocks: &'a NodeBlocks,
        input: &'a [f64],
        k: usize,
        out: &'a mut Vec<(usize, f64)>,
        ties: bool,
    }
    impl pulp::WithSimd for Scan<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _simd: S) {
            if self.ties {
                scan_blocks_with(self.blocks, self.input, self.k, self.out, insert_with_ties)
            } else {
                scan_blocks_with(self.blocks, self.input, self.k, self.out, insert)
            }
        }
    }
    pulp::Arch::new().dispatch(Scan {
        blocks,
        input,
        k,
        out,
        ties,
    })
}

#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn scan_blocks_with(
    blocks: &NodeBlocks,
    input: &[f64],
    k: usize,
    out: &mut Vec<(usize, f64)>,
    insert: impl Fn(&mut Vec<(usize, f64)>, usize, usize, f64),
) {
    out.clear();
    let k = k.max(1);
    let dim = blocks.dim;
    let input = &input[..dim];
    for (b, block) in blocks.values.chunks_exact(dim * LANES).enumerate() {
        let mut acc = [0.0f64; LANES];
        for (i, &x) in input.iter().enumerate() {
            let w: &[f64; LANES] = block[i * LANES..(i + 1) * LANES]
                .try_into()
                .expect("a lane group");
            for l in 0..LANES {
                let d = w[l] - x;
                acc[l] += d * d;
            }
        }
        for (l, &d2) in acc.iter().enumerate() {
            let node = b * LANES + l;
            if node >= blocks.len {
                break;
            }
            insert(out, k, node, d2);
        }
    }
    out.iter_mut().for_each(|e| e.1 = e.1.sqrt());
}

/// Keeps `out` the `k` smallest `(node, d2)` seen, nearest first (ties keep the lower id first).
#[inline(always)]
fn insert(out: &mut Vec<(usize, f64)>, k: usize, node: usize, d2: f64) {
    if out.len() == k && d2 >= out[k - 1].1 {
        return;
    }
    let pos = out.iter().position(|&(_, e)| e > d2).unwrap_or(out.len());
    if out.len() == k {
        out.pop();
    }
    out.insert(pos, (node, d2));
}

/// Keeps `out` every `(node, d2)` seen within the `k`-th smallest `d2`, nearest first (ties keep the
/// lower id first).
#[inline(always)]
fn insert_with_ties(out: &mut Vec<(usize, f64)>, k: usize, node: usize, d2: f64) {
    if out.len() >= k && d2 > out[k - 1].1 {
        return;
    }
    let pos = out.iter().position(|&(_, e)| e > d2).unwrap_or(out.len());
    out.insert(pos, (node, d2));
    if out.len() > k {
        let kth = out[k - 1].1;
        while out.last().is_some_and(|&(_, e)| e > kth) {
            out.pop();
        }
    }
}

/// The argmax of a histogram (values > 0 only; ties to the lowest id) and the winner's share of the sum.
pub(crate) fn argmax(h: &[f64]) -> (Option<u32>, f64) {
    let total: f64 = h.iter().sum();
    let mut best: Option<(u32, f64)> = None;
    for (l, &v) in h.iter().enumerate() {
        if v > 0.0 && best.is_none_or(|(_, b)| v > b) {
            best = Some((l as u32, v));
        }
    }
    (
        best.map(|(l, _)| l),
        best.map_or(0.0, |(_, v)| if total > 0.0 { v / total } else { 0.0 }),
    )
}

/// The readout state of one sequence or stream.
#[derive(Debug, Clone)]
pub(crate) struct Readout {
    neighbours: usize,
    window: usize,
    classes: usize,
    /// The last `window` frame histograms: frame f in slot `f mod window`.
    ring: Vec<f64>,
    /// Their sum (recomputed from the ring, never updated by subtraction, so no rounding drifts).
    sum: Vec<f64>,
    /// The current frame's histogram.
    frame: Vec<f64>,
    filled: usize,
    next: usize,
    /// The classes a label may take (None: every class); the others are zeroed in every frame's
    /// histogram before it is normalised ([`Readout::restricted_to`]).
    allowed: Option<Vec<bool>>,
}

impl Readout {
    /// A readout over `neighbours` nodes and `window` frames (both at least 1) for `classes` labels.
    pub(crate) fn new(neighbours: usize, window: usize, classes: usize) -> Self {
        let window = window.max(1);
        Readout {
            neighbours: neighbours.max(1),
            window,
            classes,
            ring: vec![0.0; window * classes],
            sum: vec![0.0; classes],
            frame: vec![0.0; classes],
            filled: 0,
            next: 0,
            allowed: None,
        }
    }

    /// The same readout with its labels restricted to `classes` (ids below the class count; others are
    /// ignored): each frame's histogram keeps only those classes and is normalised over them, the
    /// posterior given that the label is one of them. The plain readout then reads the BMU's histogram
    /// the same way instead of its own label.
    pub(crate) fn restricted_to(mut self, classes: &[u32]) -> Self {
        let mut allowed = vec![false; self.classes];
        for &c in classes {
            if let Some(a) = allowed.get_mut(c as usize) {
                *a = true;
            }
        }
        self.allowed = Some(allowed);
        self
    }

    /// True when its labels are restricted ([`Readout::restricted_to`]).
    pub(crate) fn is_restricted(&self) -> bool {
        self.allowed.is_some()
    }

    /// True for the chapter's readout (the BMU's own label).
    pub(crate) fn is_plain(&self) -> bool {
        self.neighbours == 1 && self.window == 1
    }

    /// The number of nearest nodes it reads.
    pub(crate) fn neighbours(&self) -> usize {
        self.neighbours
    }

    /// Forgets every frame.
    pub(crate) fn reset(&mut self) {
        self.ring.iter_mut().for_each(|v| *v = 0.0);
        self.filled = 0;
        self.next = 0;
    }

    /// The histogram of one frame from its nearest nodes (nearest first; only the first
    /// `neighbours` are read), written into `out` (`classes` values).
    pub(crate) fn frame_histogram(
        &self,
        labels: &LabelTable,
        near: &[(usize, f64)],
        out: &mut [f64],
    ) {
        out.iter_mut().for_each(|v| *v = 0.0);
        let k = self.neighbours.min(near.len());
        for &(node, d) in &near[..k] {
            let h = labels.histogram(node);
            let total: f64 = h.iter().sum();
            if total <= 0.0 {
                continue;
            }
            let w = if k == 1 {
                1.0
            } else {
                1.0 / (d + DISTANCE_FLOOR)
            };
            out.iter_mut()
                .zip(h)
                .for_each(|(o, &v)| *o += w * v / total);
        }
        if let Some(allowed) = &self.allowed {
            out.iter_mut()
                .zip(allowed)
                .filter(|(_, &a)| !a)
                .for_each(|(o, _)| *o = 0.0);
        }
        // Normalise so every frame weighs the same in the window and the sequence vote.
        let total: f64 = out.iter().sum();
        if total > 0.0 {
            out.iter_mut().for_each(|v| *v /= total);
        }
    }

    /// Adds a ready frame given its nearest top nodes (nearest first, the BMU first); returns the
    /// frame's label and confidence.
    pub(crate) fn push(
        &mut self,
        labels: &LabelTable,
        near: &[(usize, f64)],
    ) -> (Option<u32>, f64) {
        if self.is_plain() && self.allowed.is_none() {
            let node = near[0].0;
            return (labels.predict(node), labels.confidence(node));
        }
        let mut frame = std::mem::take(&mut self.frame);
        self.frame_histogram(labels, near, &mut frame);
        let c = self.classes;
        let slot = self.next * c;
        self.ring[slot..slot + c].copy_from_slice(&frame);
        self.frame = frame;
        self.next = (self.next + 1) % self.window;
        self.filled = (self.filled + 1).min(self.window);
        self.sum.iter_mut().for_each(|v| *v = 0.0);
        // Oldest to newest, so the sum is the same whatever slot the window starts in.
        for i in 0..self.filled {
            let s = (self.next + self.window - self.filled + i) % self.window;
            self.sum
                .iter_mut()
                .zip(&self.ring[s * c..(s + 1) * c])
                .for_each(|(a, &v)| *a += v);
        }
        argmax(&self.sum)
    }

    /// Elements held in its buffers.
    pub(crate) fn footprint(&self) -> usize {
        self.ring.capacity() + self.sum.capacity() + self.frame.capacity()
    }

    /// The current frame's histogram (after [`Readout::push`]; zeros for the plain readout).
    pub(crate) fn last_frame(&self) -> &[f64] {
        &self.frame
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> LabelTable {
        // node 0: class 0 (3), node 1: class 1 (2) and class 0 (1), node 2: class 1 (1).
        let mut t = LabelTable::zeros(3, 2);
        for (n, l) in [(0, 0), (0, 0), (0, 0), (1, 1), (1, 1), (1, 0), (2, 1)] {
            t.count(n, l);
        }
        t.finish()
    }

    #[test]
    fn nearest_sorts_by_distance_and_ties_to_the_lowest_id() {
        let w = [0.0, 0.0, 1.0, 0.0, -1.0, 0.0, 3.0, 0.0];
        let row = |n: usize| &w[2 * n..2 * n + 2];
        let mut out = Vec::with_capacity(3);
        nearest(4, row, &[0.1, 0.0], 3, &mut out);
        assert_eq!(out.iter().map(|e| e.0).collect::<Vec<_>>(), vec![0, 1, 2]);
        assert!((out[0].1 - 0.1).abs() < 1e-12 && (out[1].1 - 0.9).abs() < 1e-12);
        nearest(4, row, &[0.0, 0.0], 2, &mut out);
        assert_eq!(out.iter().map(|e| e.0).collect::<Vec<_>>(), vec![0, 1]);
        assert_eq!(out.capacity(), 3);
    }

    /// Near vectors scattered among far ones (the k nearest change late in the scan), with an exact
    /// tie: the blocked scan gives the plain scan's nodes and bits.
    #[test]
    fn the_blocked_scan_follows_late_changes_and_ties() {
        for dim in [33, 64, 117, 702] {
            let x: Vec<f64> = (0..dim).map(|i| ((i * 37) % 101) as f64 / 101.0).collect();
            let mut w = Vec::new();
            let nodes = 205;
            for j in 0..nodes {
                let scale = if j % 13 == 4 {
                    1.0 / (j as f64 + 1.0)
                } else {
                    3.0
                };
                w.extend(
                    x.iter()
                        .enumerate()
                        .map(|(i, v)| v + scale * ((((i + 7 * j) * 53) % 97) as f64 / 97.0 - 0.5)),
                );
            }
            let nearest_near = (0..nodes).filter(|j| j % 13 == 4).max().unwrap();
            let copy = w[nearest_near * dim..(nearest_near + 1) * dim].to_vec();
            w.extend(copy);
            let row = |n: usize| &w[dim * n..dim * (n + 1)];
            let blocks = NodeBlocks::build(nodes + 1, dim, row);
            for k in [1, 3, 5] {
                let (mut plain, mut blocked) = (Vec::new(), Vec::new());
                nearest(nodes + 1, row, &x, k, &mut plain);
                nearest_blocked(&blocks, &x, k, &mut blocked);
                let bits = |v: &[(usize, f64)]| {
                    v.iter().map(|&(n, d)| (n, d.to_bits())).collect::<Vec<_>>()
                };
                assert_eq!(bits(&plain), bits(&blocked), "dim {dim}, k {k}");
            }
        }
    }

    #[test]
    fn the_blocked_scan_gives_the_plain_scans_nodes_and_distances_to_the_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for (nodes, dim, k) in [
            (1, 3, 1),
            (7, 5, 3),
            (8, 1, 9),
            (23, 702, 9),
            (40, 39, 5),
            (3, 2, 1),
        ] {
            let mut w: Vec<f64> = (0..nodes * dim)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect();
            // Duplicates: ties go to the lower id in both scans.
            if nodes > 4 {
                let (a, b) = w.split_at_mut(dim);
                b[dim..2 * dim].copy_from_slice(a);
            }
            let row = |n: usize| &w[dim * n..dim * (n + 1)];
            let blocks = NodeBlocks::build(nodes, dim, row);
            for _ in 0..5 {
                let x: Vec<f64> = (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
                let (mut plain, mut blocked) = (Vec::new(), Vec::new());
                nearest(nodes, row, &x, k, &mut plain);
                nearest_blocked(&blocks, &x, k, &mut blocked);
                assert_eq!(plain.len(), k.min(nodes));
                let bits = |v: &[(usize, f64)]| {
                    v.iter().map(|&(n, d)| (n, d.to_bits())).collect::<Vec<_>>()
                };
                assert_eq!(
                    bits(&plain),
                    bits(&blocked),
                    "{nodes} nodes, dim {dim}, k {k}"
                );
            }
        }
    }

    #[test]
    fn the_scan_with_ties_keeps_every_vector_as_near_as_the_kth() {
        // Vector 0 nearest, then four copies of one point (ids 1, 3, 4, 6), then the rest farther.
        let w: Vec<[f64; 2]> = vec![
            [0.1, 0.0],
            [1.0, 0.0],
            [5.0, 0.0],
            [1.0, 0.0],
            [1.0, 0.0],
            [3.0, 0.0],
            [1.0, 0.0],
            [2.0, 0.0],
        ];
        let blocks = NodeBlocks::build(w.len(), 2, |j| &w[j][..]);
        let mut out = Vec::new();
        for k in [2, 3, 5] {
            nearest_with_ties(&blocks, &[0.0, 0.0], k, &mut out);
            let ids: Vec<usize> = out.iter().map(|e| e.0).collect();
            assert_eq!(ids, vec![0, 1, 3, 4, 6], "k {k}");
        }
        nearest_with_ties(&blocks, &[0.0, 0.0], 6, &mut out);
        assert_eq!(
            out.iter().map(|e| e.0).collect::<Vec<_>>(),
            vec![0, 1, 3, 4, 6, 7]
        );
        nearest_with_ties(&blocks, &[0.0, 0.0], 1, &mut out);
        assert_eq!(out, vec![(0, 0.1)]);
        // Without ties at the k-th it is the k nearest.
        let mut plain = Vec::new();
        nearest_blocked(&blocks, &[0.0, 0.0], 6, &mut plain);
        assert_eq!(out.len(), 1);
        nearest_with_ties(&blocks, &[0.0, 0.0], 6, &mut out);
        assert_eq!(out, plain);
    }

    #[test]
    fn the_plain_readout_is_the_bmus_label() {
        let t = table();
        let mut r = Readout::new(1, 1, 2);
        assert!(r.is_plain());
        assert_eq!(r.push(&t, &[(1, 0.5)]), (Some(1), 2.0 / 3.0));
        assert_eq!(r.push(&t, &[(0, 0.5)]), (Some(0), 1.0));
    }

    #[test]
    fn the_window_sums_the_last_frames_histograms() {
        let t = table();
        let mut r = Readout::new(1, 2, 2);
        // Frame 1: node 1 -> (1/3, 2/3): class 1.
        assert_eq!(r.push(&t, &[(1, 0.0)]).0, Some(1));
        // Frame 2: node 0 -> (1, 0); sum (4/3, 2/3): class 0, although the majority of winners ties.
        let (l, c) = r.push(&t, &[(0, 0.0)]);
        assert_eq!(l, Some(0));
        assert!((c - 2.0 / 3.0).abs() < 1e-12);
        // Frame 3: node 2 -> (0, 1); the window holds frames 2 and 3: (1, 1), a tie to class 0.
        assert_eq!(r.push(&t, &[(2, 0.0)]).0, Some(0));
        // Frame 4: node 2 again; frames 3 and 4: class 1.
        assert_eq!(r.push(&t, &[(2, 0.0)]).0, Some(1));
        r.reset();
        assert_eq!(r.push(&t, &[(1, 0.0)]).0, Some(1));
    }

    #[test]
    fn neighbours_are_weighted_by_inverse_distance() {
        let t = table();
        let r = Readout::new(2, 1, 2);
        let mut h = [0.0; 2];
        // Node 0 (class 0) at distance 1, node 2 (class 1) at 0.5: weights 1 and 2.
        r.frame_histogram(&t, &[(0, 1.0), (2, 0.5)], &mut h);
        assert!((h[0] - 1.0 / 3.0).abs() < 1e-6 && (h[1] - 2.0 / 3.0).abs() < 1e-6);
        let mut r = Readout::new(2, 1, 2);
        assert_eq!(r.push(&t, &[(0, 1.0), (2, 0.5)]).0, Some(1));
        // Only the first k are read.
        let mut r1 = Readout::new(2, 1, 2);
        assert_eq!(r1.push(&t, &[(0, 0.1), (2, 5.0), (2, 5.0)]).0, Some(0));
    }
}
