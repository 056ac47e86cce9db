//! The distance kernels of the BMU scan. Fixed accumulation order, so results never depend on threads
//! or on the instruction set.
//!
//! The scan reads the nodes in blocks of eight ([`Blocks`], kept beside the node-major weights by
//! `crate::store::NodeStore`): lane `l` of every vector operation belongs to node `8b + l` and does
//! exactly the scalar arithmetic of [`squared_distance`] (eight accumulators, a tail, one fixed
//! combination; Rust never fuses or reorders floating-point operations), so one AVX-512 instruction
//! (or two AVX2 ones, or eight scalar ones) serves eight nodes and the result is bit-identical on
//! every path. The scans are `#[inline(always)]` so that [`scan`] can compile them for the widest
//! vector unit the processor has (pulp's runtime detection, safe code).

/// Nodes per block of [`Blocks`]: the scan computes eight distances side by side.
pub(crate) const LANES: usize = 8;

/// The node vectors in blocks of [`LANES`] nodes, value-major inside a block: value `i` of node `j`
/// sits at `(j / LANES) * stride * LANES + i * LANES + j % LANES`. The last block is padded with
/// zeros (lanes past `len` are computed and ignored).
///
/// This layout lets the scan keep the summation order of [`squared_distance`] for every node (each
/// lane does exactly the scalar arithmetic) while one vector instruction serves eight nodes, so the
/// result is bit-identical to the node-by-node scan on every instruction set.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Blocks {
    stride: usize,
    len: usize,
    values: Vec<f64>,
}

impl Blocks {
    /// Blocks the node-major `rows` (`stride` values a node; a partial last row is ignored).
    pub fn build(rows: &[f64], stride: usize) -> Self {
        let mut blocks = Self {
            stride,
            len: 0,
            values: Vec::new(),
        };
        if let Some(n) = rows.len().checked_div(stride) {
            blocks.values.reserve(n.div_ceil(LANES) * stride * LANES);
            for row in rows.chunks_exact(stride) {
                blocks.push_row(row);
            }
        }
        blocks
    }

    pub fn stride(&self) -> usize {
        self.stride
    }

    /// Nodes held.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn push_row(&mut self, row: &[f64]) {
        if self.len % LANES == 0 {
            let grown = self.values.len() + self.stride * LANES;
            self.values.resize(grown, 0.0);
        }
        self.len += 1;
        self.set_row(self.len - 1, row);
    }

    #[inline]
    pub fn set_row(&mut self, j: usize, row: &[f64]) {
        debug_assert_eq!(row.len(), self.stride);
        let base = (j / LANES) * self.stride * LANES + j % LANES;
        for (i, &v) in row.iter().enumerate() {
            self.values[base + i * LANES] = v;
        }
    }
}

/// Lower bounds on the nodes' distances to the query, read and refreshed by the scans (the stream
/// bounds of `crate::engine`): a block whose every node is bounded above the cut is not computed.
///
/// Distances here are in the network's metric: Euclidean for K = 0 (the square root of what the
/// plain scan compares), `sum_k alpha_k ||q_k - node_k||` for K > 0. Skipping a block changes nothing
/// when each of its nodes is sure to be farther than the second best the scan ends with: such a node
/// is neither best nor second, and the scan over the other nodes, in the same order and with the
/// same comparisons, keeps the same two (ties included).
pub(crate) trait Bounds {
    /// False for [`NoBounds`]: the scan is then exactly the plain one.
    const ACTIVE: bool;
    /// An upper bound (with its margin) on the second-nearest distance known before the scan;
    /// infinity when none.
    fn ceiling(&self) -> f64;
    /// True when every node of the block starting at node `first` is sure to be farther than `cut`.
    fn above(&self, first: usize, cut: f64) -> bool;
    /// Lower bounds (the exact distances, or partial sums of them) of the block's nodes.
    fn record(&mut self, first: usize, values: &[f64; LANES]);
}

/// The plain scan: nothing known, nothing recorded.
pub(crate) struct NoBounds;

impl Bounds for NoBounds {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn ceiling(&self) -> f64 {
        f64::INFINITY
    }
    #[inline(always)]
    fn above(&self, _first: usize, _cut: f64) -> bool {
        false
    }
    #[inline(always)]
    fn record(&mut self, _first: usize, _values: &[f64; LANES]) {}
}

/// The two-nearest scan of [`two_nearest_blocked`] (no `alphas`) or [`two_nearest_context_blocked`],
/// run through pulp so that its body is compiled inside a function with the detected target features
/// (AVX-512, AVX2 and FMA where present). A plain closure would not do: it is compiled on its own, for
/// the baseline instruction set.
pub(crate) struct Scan<'a, B: Bounds = NoBounds> {
    pub blocks: &'a Blocks,
    pub dim: usize,
    pub query: &'a [f64],
    pub alphas: Option<&'a [f64]>,
    pub bounds: &'a mut B,
}

impl<B: Bounds> pulp::WithSimd for Scan<'_, B> {
    type Output = ((usize, f64), (usize, f64));

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        match self.alphas {
            None => two_nearest_blocked_with(self.blocks, self.query, self.bounds),
            Some(alphas) => two_nearest_context_blocked_with(
                self.blocks,
                self.dim,
                alphas,
                self.query,
                self.bounds,
            ),
        }
    }
}

/// Runs the scan for the best instruction set found at run time.
#[inline]
pub(crate) fn scan(
    blocks: &Blocks,
    dim: usize,
    query: &[f64],
    alphas: Option<&[f64]>,
) -> ((usize, f64), (usize, f64)) {
    scan_with(blocks, dim, query, alphas, &mut NoBounds)
}

/// [`scan`] with lower bounds that let it skip blocks (the same result, bit for bit).
#[inline]
pub(crate) fn scan_with<B: Bounds>(
    blocks: &Blocks,
    dim: usize,
    query: &[f64],
    alphas: Option<&[f64]>,
    bounds: &mut B,
) -> ((usize, f64), (usize, f64)) {
    pulp::Arch::new().dispatch(Scan {
        blocks,
        dim,
        query,
        alphas,
        bounds,
    })
}

/// `acc[l] += (q - w[l])^2` for the eight lanes: straight-line code over a constant range, which LLVM
/// turns into one vector subtract, multiply and add (never fused) on every instruction set.
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn accumulate(acc: &mut [f64; LANES], q: f64, w: &[f64]) {
    let w: &[f64; LANES] = w.try_into().expect("a lane group");
    for l in 0..LANES {
        let d = q - w[l];
        acc[l] += d * d;
    }
}

/// [`squared_distance`] from `x` to each of the eight nodes of one block level (`x.len()` values a
/// node, value-major). Lane by lane the operations and their order are those of [`squared_distance`]:
/// accumulator `k` takes values `k, k + 8, ...`, the rest goes to a separate tail, and the same
/// combination closes. The eight accumulators are written out so that each stays in one register
/// (an indexed 8 x 8 array was left in memory by LLVM when the function is inlined into a loop).
#[inline(always)]
fn block_squared(level: &[f64], x: &[f64]) -> [f64; LANES] {
    const Z: [f64; LANES] = [0.0; LANES];
    let full = x.len() / 8 * 8;
    let (mut a0, mut a1, mut a2, mut a3, mut a4, mut a5, mut a6, mut a7) = (Z, Z, Z, Z, Z, Z, Z, Z);
    for (xc, wc) in x[..full]
        .chunks_exact(8)
        .zip(level[..full * LANES].chunks_exact(8 * LANES))
    {
        let xc: &[f64; 8] = xc.try_into().expect("chunks of 8");
        let wc: &[f64; 8 * LANES] = wc.try_into().expect("chunks of 8 * LANES");
        accumulate(&mut a0, xc[0], &wc[0..LANES]);
        accumulate(&mut a1, xc[1], &wc[LANES..2 * LANES]);
        accumulate(&mut a2, xc[2], &wc[2 * LANES..3 * LANES]);
        accumulate(&mut a3, xc[3], &wc[3 * LANES..4 * LANES]);
        accumulate(&mut a4, xc[4], &wc[4 * LANES..5 * LANES]);
        accumulate(&mut a5, xc[5], &wc[5 * LANES..6 * LANES]);
        accumulate(&mut a6, xc[6], &wc[6 * LANES..7 * LANES]);
        accumulate(&mut a7, xc[7], &wc[7 * LANES..8 * LANES]);
    }
    let mut tail = Z;
    for (&q, w) in x[full..]
        .iter()
        .zip(level[full * LANES..].chunks_exact(LANES))
    {
        accumulate(&mut tail, q, w);
    }
    let mut out = Z;
    for (l, o) in out.iter_mut().enumerate() {
        *o = ((a0[l] + a4[l]) + (a1[l] + a5[l])) + ((a2[l] + a6[l]) + (a3[l] + a7[l])) + tail[l];
    }
    out
}

/// True when some lane is below `limit` (no early exit, so it vectorises).
#[inline(always)]
fn any_below(values: &[f64; LANES], limit: f64) -> bool {
    values.iter().fold(false, |any, &v| any | (v < limit))
}

/// Offers the lanes of one block, in node order, to the running best and second (the comparisons of
/// the node-by-node scan, so ties go to the lowest id).
#[inline(always)]
fn offer(
    values: &[f64; LANES],
    first: usize,
    len: usize,
    best: &mut (usize, f64),
    second: &mut (usize, f64),
) {
    for (l, &d) in values.iter().enumerate().take(len - first) {
        if d < best.1 {
            *second = *best;
            *best = (first + l, d);
        } else if d < second.1 {
            *second = (first + l, d);
        }
    }
}

/// The two nearest nodes to `x` by squared Euclidean distance, eight nodes at a time; bit-identical
/// to [`two_nearest`] on the same rows. Ties go to the lowest id; second is best when only one node.
#[cfg(test)]
#[inline(always)]
pub(crate) fn two_nearest_blocked(blocks: &Blocks, x: &[f64]) -> ((usize, f64), (usize, f64)) {
    two_nearest_blocked_with(blocks, x, &mut NoBounds)
}

/// [`two_nearest_blocked`], skipping the blocks `bounds` puts beyond the second best (metric: the
/// Euclidean distance, the square root of the values compared).
#[inline(always)]
pub(crate) fn two_nearest_blocked_with<B: Bounds>(
    blocks: &Blocks,
    x: &[f64],
    bounds: &mut B,
) -> ((usize, f64), (usize, f64)) {
    debug_assert_eq!(x.len(), blocks.stride);
    let mut best = (0usize, f64::INFINITY);
    let mut second = (0usize, f64::INFINITY);
    let width = blocks.stride * LANES;
    let ceiling = bounds.ceiling();
    if width > 0 {
        for (bi, block) in blocks.values.chunks_exact(width).enumerate() {
            let first = bi * LANES;
            if B::ACTIVE && bounds.above(first, ceiling.min(second.1.sqrt())) {
                continue;
            }
            let d = block_squared(block, x);
            if B::ACTIVE {
                bounds.record(first, &d.map(f64::sqrt));
            }
            // A block none of whose nodes beats the second best changes nothing.
            if any_below(&d, second.1) {
                offer(&d, first, blocks.len, &mut best, &mut second);
            }
        }
    }
    if second.1 == f64::INFINITY {
        second = best;
    }
    (best, second)
}

/// The two nearest nodes by the Gamma-GWR distance `sum_k alpha_k ||q_k - node_k||`, eight nodes at a
/// time; bit-identical to [`two_nearest_context`]. A block is dropped as soon as none of its partial
/// sums is below the second best: the remaining terms are non-negative and floating-point addition of
/// non-negative terms never decreases, so no node that could win is dropped.
#[cfg(test)]
#[inline(always)]
pub(crate) fn two_nearest_context_blocked(
    blocks: &Blocks,
    dim: usize,
    alphas: &[f64],
    query: &[f64],
) -> ((usize, f64), (usize, f64)) {
    two_nearest_context_blocked_with(blocks, dim, alphas, query, &mut NoBounds)
}

/// [`two_nearest_context_blocked`] with `bounds`: a block they put beyond the second best is skipped,
/// and the partial sums are also dropped once none is below the bounds' ceiling (strictly above an
/// upper bound of the second best: no such node is best or second). The partial sums of a dropped
/// block are lower bounds of its nodes' distances, and are recorded as such.
#[inline(always)]
pub(crate) fn two_nearest_context_blocked_with<B: Bounds>(
    blocks: &Blocks,
    dim: usize,
    alphas: &[f64],
    query: &[f64],
    bounds: &mut B,
) -> ((usize, f64), (usize, f64)) {
    debug_assert_eq!(blocks.stride, dim * alphas.len());
    let mut best = (0usize, f64::INFINITY);
    let mut second = (0usize, f64::INFINITY);
    let width = blocks.stride * LANES;
    let ceiling = bounds.ceiling();
    if width > 0 {
        'blocks: for (bi, block) in blocks.values.chunks_exact(width).enumerate() {
            let first = bi * LANES;
            let limit = if B::ACTIVE {
                let limit = second.1.min(ceiling);
                if bounds.above(first, limit) {
                    continue;
                }
                limit
            } else {
                second.1
            };
            let mut levels = block.chunks_exact(dim * LANES).zip(query.chunks_exact(dim));
            let mut total = [0.0f64; LANES];
            let Some((level, q)) = levels.next() else {
                continue;
            };
            let ss = block_squared(level, q);
            for (t, s) in total.iter_mut().zip(ss) {
                *t = alphas[0] * s.sqrt();
            }
            if !any_below(&total, limit) {
                bounds.record(first, &total);
                continue;
            }
            for ((level, q), &alpha) in levels.zip(&alphas[1..]) {
                let ss = block_squared(level, q);
                for (t, s) in total.iter_mut().zip(ss) {
                    *t += alpha * s.sqrt();
                }
                if !any_below(&total, limit) {
                    bounds.record(first, &total);
                    continue 'blocks;
                }
            }
            bounds.record(first, &total);
            offer(&total, first, blocks.len, &mut best, &mut second);
        }
    }
    if second.1 == f64::INFINITY {
        second = best;
    }
    (best, second)
}

/// Squared Euclidean distance with eight independent accumulators (vectorises well, fixed order).
#[inline(always)]
pub(crate) fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let mut acc = [0.0f64; 8];
    let chunks_a = a.chunks_exact(8);
    let chunks_b = b.chunks_exact(8);
    let rest_a = chunks_a.remainder();
    let rest_b = chunks_b.remainder();
    for (ca, cb) in chunks_a.zip(chunks_b) {
        for i in 0..8 {
            let d = ca[i] - cb[i];
            acc[i] += d * d;
        }
    }
    let mut tail = 0.0;
    for (x, y) in rest_a.iter().zip(rest_b) {
        let d = x - y;
        tail += d * d;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

/// [`squared_distance`], or None as soon as a partial sum reaches `limit` (checked after every 16
/// values). The partial sum combines the same accumulators the full sum does, and every term is
/// non-negative, so a None means the full result would be `>= limit` too; a Some is bit-identical to
/// [`squared_distance`].
#[inline(always)]
pub(crate) fn squared_distance_bounded(a: &[f64], b: &[f64], limit: f64) -> Option<f64> {
    debug_assert_eq!(a.len(), b.len());
    let mut acc = [0.0f64; 8];
    let chunks_a = a.chunks_exact(8);
    let chunks_b = b.chunks_exact(8);
    let rest_a = chunks_a.remainder();
    let rest_b = chunks_b.remainder();
    for (c, (ca, cb)) in chunks_a.zip(chunks_b).enumerate() {
        for i in 0..8 {
            let d = ca[i] - cb[i];
            acc[i] += d * d;
        }
        if c % 2 == 1 {
            let partial =
                ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
            if partial >= limit {
                return None;
            }
        }
    }
    let mut tail = 0.0;
    for (x, y) in rest_a.iter().zip(rest_b) {
        let d = x - y;
        tail += d * d;
    }
    Some(((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail)
}

/// Euclidean distance, `sqrt(sum((a - b)^2))`.
#[inline(always)]
pub(crate) fn distance(a: &[f64], b: &[f64]) -> f64 {
    squared_distance(a, b).sqrt()
}

#[cfg(test)]
/// The two nearest rows of `rows` (row-major, `dim` wide) to `x` by squared Euclidean distance.
/// Ties go to the lowest id. Returns ((best, best_sq), (second, second_sq)); second is best when only one row.
#[inline(always)]
pub(crate) fn two_nearest(rows: &[f64], dim: usize, x: &[f64]) -> ((usize, f64), (usize, f64)) {
    let mut best = (0usize, f64::INFINITY);
    let mut second = (0usize, f64::INFINITY);
    for (j, w) in rows.chunks_exact(dim).enumerate() {
        // A node whose partial sum reaches the second best can be neither best nor second.
        let Some(d) = squared_distance_bounded(x, w, second.1) else {
            continue;
        };
        if d < best.1 {
            second = best;
            best = (j, d);
        } else if d < second.1 {
            second = (j, d);
        }
    }
    if second.1 == f64::INFINITY {
        second = best;
    }
    (best, second)
}

#[cfg(test)]
/// Gamma-GWR distance of one node: `sum_k alpha_k ||q_k - node_k||` over the K+1 levels.
#[inline(always)]
pub(crate) fn context_distance(query: &[f64], node: &[f64], dim: usize, alphas: &[f64]) -> f64 {
    let mut total = 0.0;
    for (k, &alpha) in alphas.iter().enumerate() {
        let span = k * dim..(k + 1) * dim;
        total += alpha * distance(&query[span.clone()], &node[span]);
    }
    total
}

#[cfg(test)]
/// The two nearest nodes by the Gamma-GWR distance. `nodes` holds (K+1)*dim values a node.
///
/// Levels are summed in order and a node is dropped as soon as its partial sum reaches the current
/// second-best distance: the remaining terms are non-negative and floating-point addition of
/// non-negative terms never decreases, so the result is exactly that of the full scan.
#[inline(always)]
pub(crate) fn two_nearest_context(
    nodes: &[f64],
    dim: usize,
    alphas: &[f64],
    query: &[f64],
) -> ((usize, f64), (usize, f64)) {
    let stride = dim * alphas.len();
    let mut best = (0usize, f64::INFINITY);
    let mut second = (0usize, f64::INFINITY);
    'nodes: for (j, node) in nodes.chunks_exact(stride).enumerate() {
        // Level 0 first, abandoned early when even its partial sum puts the node past the second best:
        // alpha_0 sqrt(ss) >= second  <=  ss >= (second / alpha_0)^2, with a relative margin far above
        // the rounding of that bound, so no node that could win is dropped.
        let bound = if second.1.is_finite() {
            (second.1 / alphas[0]).powi(2) * (1.0 + 1e-9)
        } else {
            f64::INFINITY
        };
        let Some(ss0) = squared_distance_bounded(&query[..dim], &node[..dim], bound) else {
            continue;
        };
        let mut total = alphas[0] * ss0.sqrt();
        if total >= second.1 {
            continue;
        }
        for (k, &alpha) in alphas.iter().enumerate().skip(1) {
            let span = k * dim..(k + 1) * dim;
            total += alpha * distance(&query[span.clone()], &node[span]);
            if total >= second.1 {
                continue 'nodes;
            }
        }
        if total < best.1 {
            second = best;
            best = (j, total);
        } else {
            second = (j, total);
        }
    }
    if second.1 == f64::INFINITY {
        second = best;
    }
    (best, second)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn squared_distance_matches_naive_for_every_length() {
        for len in 0..40 {
            let a: Vec<f64> = (0..len).map(|i| (i as f64 * 0.37).sin()).collect();
            let b: Vec<f64> = (0..len).map(|i| (i as f64 * 0.11).cos()).collect();
            let naive: f64 = a.iter().zip(&b).map(|(x, y)| (x - y) * (x - y)).sum();
            assert!(
                (squared_distance(&a, &b) - naive).abs() < 1e-12,
                "len {len}"
            );
        }
    }

    #[test]
    fn pruned_context_scan_equals_the_full_scan() {
        let dim = 5;
        let alphas = [0.5, 0.3, 0.2];
        let nodes: Vec<f64> = (0..60 * 15)
            .map(|i| ((i * 7919) % 97) as f64 / 97.0)
            .collect();
        for q in 0..20 {
            let query: Vec<f64> = (0..15)
                .map(|i| (((i + q) * 31) % 89) as f64 / 89.0)
                .collect();
            let mut all: Vec<(usize, f64)> = nodes
                .chunks_exact(15)
                .enumerate()
                .map(|(j, n)| (j, context_distance(&query, n, dim, &alphas)))
                .collect();
            all.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
            let (b, s) = two_nearest_context(&nodes, dim, &alphas, &query);
            assert_eq!((b.0, s.0), (all[0].0, all[1].0));
            assert_eq!((b.1, s.1), (all[0].1, all[1].1));
        }
    }

    /// Values in [0, 1) with many repeats, so that ties between nodes are common.
    fn values(count: usize, seed: usize, levels: usize) -> Vec<f64> {
        (0..count)
            .map(|i| (((i + seed) * 7919 + seed * 104_729) % levels) as f64 / levels as f64)
            .collect()
    }

    /// The blocked scans return exactly (ids and bits) what the node-by-node scans return, for every
    /// dimension around the chunk and lane sizes, node counts around block edges, and K = 0..3.
    #[test]
    fn blocked_scans_are_bit_identical_to_the_row_scans() {
        for dim in [1, 3, 7, 8, 9, 15, 16, 17, 24, 39, 41, 64, 65, 117, 702] {
            for n in [1, 2, 7, 8, 9, 16, 17, 63] {
                for levels in [3, 97] {
                    let rows = values(n * dim, dim + n, levels);
                    let blocks = Blocks::build(&rows, dim);
                    for q in 0..6 {
                        let x = values(dim, q * 13 + n, levels);
                        let want = two_nearest(&rows, dim, &x);
                        let got = two_nearest_blocked(&blocks, &x);
                        let got_simd = scan(&blocks, dim, &x, None);
                        assert_eq!(got.0 .0, want.0 .0, "dim {dim} n {n} q {q}");
                        assert_eq!(got.1 .0, want.1 .0, "dim {dim} n {n} q {q}");
                        assert_eq!(got.0 .1.to_bits(), want.0 .1.to_bits());
                        assert_eq!(got.1 .1.to_bits(), want.1 .1.to_bits());
                        assert_eq!(got_simd, got);
                    }
                    for alphas in [
                        &[1.0][..],
                        &[0.6, 0.4],
                        &[0.5, 0.3, 0.2],
                        &[0.4, 0.3, 0.2, 0.1],
                    ] {
                        let stride = dim * alphas.len();
                        let nodes = values(n * stride, dim * 3 + n, levels);
                        let blocks = Blocks::build(&nodes, stride);
                        for q in 0..4 {
                            let x = values(stride, q * 7 + dim, levels);
                            let want = two_nearest_context(&nodes, dim, alphas, &x);
                            let got = two_nearest_context_blocked(&blocks, dim, alphas, &x);
                            let got_simd = scan(&blocks, dim, &x, Some(alphas));
                            assert_eq!((got.0 .0, got.1 .0), (want.0 .0, want.1 .0));
                            assert_eq!(got.0 .1.to_bits(), want.0 .1.to_bits());
                            assert_eq!(got.1 .1.to_bits(), want.1 .1.to_bits());
                            assert_eq!(got_simd, got);
                        }
                    }
                }
            }
        }
    }

    /// Near nodes scattered among far ones (the best and second change late in the scan) and an exact
    /// tie with the best: the blocked scan returns exactly what the row scan returns.
    #[test]
    fn the_blocked_scan_follows_late_changes_and_ties() {
        for dim in [33, 40, 64, 117, 702] {
            let n = 203;
            let x = values(dim, dim, 97);
            let mut rows = Vec::with_capacity((n + 1) * dim);
            for j in 0..n {
                let scale = if j % 17 == 5 {
                    1.0 / (j as f64 + 1.0)
                } else {
                    3.0
                };
                let noise = values(dim, j * 31 + dim, 89);
                rows.extend(x.iter().zip(&noise).map(|(q, e)| q + scale * (e - 0.5)));
            }
            let nearest = (0..n).filter(|j| j % 17 == 5).max().unwrap();
            let copy: Vec<f64> = rows[nearest * dim..(nearest + 1) * dim].to_vec();
            rows.extend(copy);
            let blocks = Blocks::build(&rows, dim);
            let want = two_nearest(&rows, dim, &x);
            let got = two_nearest_blocked(&blocks, &x);
            assert_eq!((got.0 .0, got.1 .0), (want.0 .0, want.1 .0), "dim {dim}");
            assert_eq!((got.0 .0, got.1 .0), (nearest, n), "dim {dim}");
            assert_eq!(got.0 .1.to_bits(), want.0 .1.to_bits());
            assert_eq!(got.1 .1.to_bits(), want.1 .1.to_bits());
            assert_eq!(scan(&blocks, dim, &x, None), got);
        }
    }

    #[test]
    fn blocks_lay_node_values_out_by_lane() {
        let rows: Vec<f64> = (0..9 * 2).map(|v| v as f64).collect();
        let blocks = Blocks::build(&rows, 2);
        assert_eq!(blocks.len(), 9);
        assert_eq!(blocks.values.len(), 2 * 2 * LANES);
        // Node 3, value 1 is rows[7]; node 8 (second block, lane 0), value 1 is rows[17].
        assert_eq!(blocks.values[LANES + 3], 7.0);
        assert_eq!(blocks.values[2 * LANES + LANES], 17.0);
        // Padding lanes are zero.
        assert_eq!(blocks.values[2 * LANES + 1], 0.0);
    }

    #[test]
    fn two_nearest_breaks_ties_to_lowest_id() {
        let rows = [1.0, 0.0, -1.0, 0.0, 1.0, 0.0];
        let ((b, _), (s, _)) = two_nearest(&rows, 2, &[0.0, 0.0]);
        assert_eq!((b, s), (0, 1));
        let ((b, _), (s, _)) = two_nearest_blocked(&Blocks::build(&rows, 2), &[0.0, 0.0]);
        assert_eq!((b, s), (0, 1));
    }
}
