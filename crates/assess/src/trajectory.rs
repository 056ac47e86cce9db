//! Time-normalised comparison of a repetition with learned trajectories (dynamic time warping).
//!
//! A trajectory is a sequence of normalised poses (39 values a frame): the pose half of the G^I BMU weights
//! along a training repetition (the path the integration network learned), the baseline network's BMU
//! weights for f_b, or the observed poses of an enrolled person's correct repetition. A repetition is
//! aligned to a trajectory by dynamic time warping (steps (1,0), (0,1), (1,1), Euclidean frame distance),
//! and the distance is the total cost divided by the number of steps of the warping path: the mean distance
//! between matched poses, whatever the speed of either execution.

use serde::{Deserialize, Serialize};

/// One learned (or enrolled) trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// Frames.
    pub frames: usize,
    /// Normalised poses along the trajectory for f_Omega, `frames x 39` row-major.
    pub pose: Vec<f64>,
    /// The same for f_b (the baseline network's BMU weights); equal to `pose` for an enrolled repetition.
    pub baseline: Vec<f64>,
    /// An enrolled person's repetition (observed poses) rather than a learned path.
    pub enrolled: bool,
}

/// Rows of `b` computed side by side by [`dtw`]'s distance kernel.
pub(crate) const LANES: usize = 8;

/// DTW distance (mean cost along the optimal warping path) between two sequences of `dim`-value rows given
/// row-major. 0 when either is empty.
///
/// The frame distances of one row of `a` against [`LANES`] rows of `b` at a time are computed side by side
/// (`b` is laid out value-major in blocks of [`LANES`] rows), each lane doing exactly the scalar arithmetic
/// `sqrt(sum_d (a_d - b_d)^2)` in order of `d`, so the result is bit-identical to the row-by-row loop on
/// every instruction set (compiled for the widest vector unit found at run time, as `som-core`'s BMU scan).
pub fn dtw(a: &[f64], b: &[f64], dim: usize) -> f64 {
    dtw_within(a, b, dim, f64::INFINITY)
}

/// [`dtw`], or `f64::INFINITY` as soon as the distance is sure to be above `bound` (for the smallest
/// distance to several trajectories: a trajectory that cannot beat the best so far is left early).
///
/// The lower bound, checked before the first row and after each row `i` of `a`: the optimal path leaves
/// row `i` from some cell `(i, j)` with the accumulated cost `C(i, j)` and steps `s(i, j)` of that cell;
/// the rest of it takes at most `(n - 1 - i) + (m - 1 - j)` steps and visits every later row of `a` and
/// every later row of `b` at least once. A row can be no nearer to any row of the other sequence than to
/// that sequence's bounding box (per value, its smallest and largest), so the rest costs at least the
/// larger of the two sums of box distances over the later rows. The final mean is therefore at least
/// the smallest over `j` of `(C(i, j) + rest(i, j)) / (s(i, j) + (n - 1 - i) + (m - 1 - j))`; when that
/// exceeds `bound` (by more than a relative 1e-9, far above the rounding of these sums) the rest is
/// skipped. Otherwise the value is exactly [`dtw`]'s, bit for bit, so the smallest of several distances is
/// the same whichever are left early.
pub fn dtw_within(a: &[f64], b: &[f64], dim: usize, bound: f64) -> f64 {
    if dim == 0 {
        return 0.0;
    }
    let (n, m) = (a.len() / dim, b.len() / dim);
    if n == 0 || m == 0 {
        return 0.0;
    }
    pulp::Arch::new().dispatch(Dtw {
        a: &a[..n * dim],
        b: &b[..m * dim],
        dim,
        bound,
    })
}

/// [`dtw_within`] run through pulp, so that its body is compiled with the detected target features.
struct Dtw<'a> {
    a: &'a [f64],
    b: &'a [f64],
    dim: usize,
    bound: f64,
}

impl pulp::WithSimd for Dtw<'_> {
    type Output = f64;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> f64 {
        dtw_blocked(self.a, self.b, self.dim, self.bound)
    }
}

/// `acc[l] += (x - w[l])^2` for the lanes: straight-line code that LLVM turns into vector subtract,
/// multiply and add (never fused).
#[inline(always)]
#[allow(clippy::needless_range_loop)]
pub(crate) fn accumulate(acc: &mut [f64; LANES], x: f64, w: &[f64]) {
    let w: &[f64; LANES] = w.try_into().expect("a lane group");
    for l in 0..LANES {
        let d = x - w[l];
        acc[l] += d * d;
    }
}

/// The bounding box of `rows` (`dim` values a row): per value, its smallest and largest.
fn bounding_box(rows: &[f64], dim: usize) -> (Vec<f64>, Vec<f64>) {
    let mut lo = vec![f64::INFINITY; dim];
    let mut hi = vec![f64::NEG_INFINITY; dim];
    for r in rows.chunks_exact(dim) {
        for ((l, h), &v) in lo.iter_mut().zip(hi.iter_mut()).zip(r) {
            *l = l.min(v);
            *h = h.max(v);
        }
    }
    (lo, hi)
}

/// The distance of `row` to the box `lo`..`hi` (no nearer to any row inside it).
#[inline(always)]
fn box_distance(row: &[f64], lo: &[f64], hi: &[f64]) -> f64 {
    let mut s = 0.0;
    for ((&l, &h), &v) in lo.iter().zip(hi).zip(row) {
        let gap = if v < l {
            l - v
        } else if v > h {
            v - h
        } else {
            0.0
        };
        s += gap * gap;
    }
    s.sqrt()
}

/// `out[k]` = the sum of `each[k + 1..]`, summed from the end; and the sum of all.
fn sums_after(each: impl DoubleEndedIterator<Item = f64> + ExactSizeIterator) -> (Vec<f64>, f64) {
    let mut after = vec![0.0; each.len()];
    let mut sum = 0.0;
    for (k, v) in each.enumerate().rev() {
        after[k] = sum;
        sum += v;
    }
    (after, sum)
}

/// The distance of each row of `rows` to the bounding box of the rows of `other` (no nearer to any of
/// them), `dim` values a row, summed over the rows after each: `out[k]` = the sum for rows `k + 1..`;
/// the second value is the sum over every row.
fn box_distances_after(rows: &[f64], other: &[f64], dim: usize) -> (Vec<f64>, f64) {
    let (lo, hi) = bounding_box(other, dim);
    let each: Vec<f64> = rows
        .chunks_exact(dim)
        .map(|r| box_distance(r, &lo, &hi))
        .collect();
    sums_after(each.into_iter())
}

/// The relative margin by which the lower bound must exceed the bound before a distance is left early.
const BOUND_MARGIN: f64 = 1e-9;

/// The box sums of a bounded DTW (see [`dtw_within`]): the rows of `a` after each, their total, the
/// rows of `b` after each, their total.
struct BoxSums {
    rows_after: Vec<f64>,
    rows_all: f64,
    cols_after: Vec<f64>,
    cols_all: f64,
}

#[inline(always)]
fn dtw_blocked(a: &[f64], b: &[f64], dim: usize, bound: f64) -> f64 {
    let (n, m) = (a.len() / dim, b.len() / dim);
    let sums = (bound < f64::INFINITY).then(|| {
        let (rows_after, rows_all) = box_distances_after(a, b, dim);
        let (cols_after, cols_all) = box_distances_after(b, a, dim);
        BoxSums {
            rows_after,
            rows_all,
            cols_after,
            cols_all,
        }
    });
    let bt = block_rows(b, dim);
    let mut dist = vec![0.0; m.div_ceil(LANES) * LANES];
    dtw_core(
        n,
        m,
        bound,
        sums.as_ref(),
        |i, dist| block_distances(&a[i * dim..(i + 1) * dim], &bt, dim, dist),
        &mut dist,
    )
}

/// `rows` (`dim` values a row) in blocks of [`LANES`] rows, value-major inside a block: value `d` of row
/// `j` at `(j / LANES) * dim * LANES + d * LANES + j % LANES`; padding rows are zeros (computed and
/// ignored by the scans).
fn block_rows(rows: &[f64], dim: usize) -> Vec<f64> {
    if dim == 0 {
        return Vec::new();
    }
    let n = rows.len() / dim;
    let mut bt = vec![0.0; n.div_ceil(LANES) * dim * LANES];
    for (j, row) in rows.chunks_exact(dim).enumerate() {
        let base = (j / LANES) * dim * LANES + j % LANES;
        for (d, &v) in row.iter().enumerate() {
            bt[base + d * LANES] = v;
        }
    }
    bt
}

/// The distances of `row` to every row of the blocked rows `bt` ([`LANES`] rows a block, value-major),
/// into `out` (one a row, padding included).
#[inline(always)]
fn block_distances(row: &[f64], bt: &[f64], dim: usize, out: &mut [f64]) {
    for (block, out) in bt
        .chunks_exact(dim * LANES)
        .zip(out.chunks_exact_mut(LANES))
    {
        let mut acc = [0.0; LANES];
        for (&x, w) in row.iter().zip(block.chunks_exact(LANES)) {
            accumulate(&mut acc, x, w);
        }
        for (o, s) in out.iter_mut().zip(acc) {
            *o = s.sqrt();
        }
    }
}

/// The dynamic programme of [`dtw_within`] over `n` rows of `a` and `m` of `b`: `distances(i, buf)`
/// writes the frame distances of row `i` of `a` to the rows of `b` into the first `m` values of `buf`.
/// With `sums`, the lower bound of [`dtw_within`] leaves early above `bound`.
#[inline(always)]
fn dtw_core(
    n: usize,
    m: usize,
    bound: f64,
    sums: Option<&BoxSums>,
    mut distances: impl FnMut(usize, &mut [f64]),
    buf: &mut [f64],
) -> f64 {
    if let Some(s) = sums {
        // Before any row: every row of either sequence is visited, in at most n + m - 1 steps.
        if s.rows_all.max(s.cols_all) / (n + m - 1) as f64 * (1.0 - BOUND_MARGIN) > bound {
            return f64::INFINITY;
        }
    }
    let mut prev = vec![(f64::INFINITY, 0u32); m + 1];
    let mut cur = vec![(f64::INFINITY, 0u32); m + 1];
    prev[0] = (0.0, 0);
    for i in 0..n {
        distances(i, buf);
        let dist = &*buf;
        cur[0] = (f64::INFINITY, 0);
        for j in 1..=m {
            let d = dist[j - 1];
            let mut best = prev[j - 1];
            if prev[j].0 < best.0 {
                best = prev[j];
            }
            if cur[j - 1].0 < best.0 {
                best = cur[j - 1];
            }
            cur[j] = (best.0 + d, best.1 + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
        if let Some(s) = sums.filter(|_| i + 1 < n) {
            // Every cell's bound above `bound` (without a division; the first cell that is not ends it).
            let rows_left = n - 1 - i;
            let rest_a = s.rows_after[i];
            let above = prev[1..]
                .iter()
                .zip(&s.cols_after)
                .enumerate()
                .all(|(j, (c, rest_b))| {
                    let steps = c.1 as usize + rows_left + (m - 1 - j);
                    (c.0 + rest_a.max(*rest_b)) * (1.0 - BOUND_MARGIN) > bound * steps as f64
                });
            if above {
                return f64::INFINITY;
            }
        }
    }
    prev[m].0 / f64::from(prev[m].1.max(1))
}

/// The rows of several trajectories with each distinct row stored once (a learned path is a sequence of
/// network nodes, and the paths of one model revisit the same nodes), so that the frame distances of a
/// repetition to every distinct row are computed once for all the trajectories ([`RowIndex::query`]).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RowIndex {
    dim: usize,
    distinct: usize,
    /// The distinct rows blocked as [`dtw`]'s copy of `b`: value `d` of row `u` at
    /// `(u / LANES) * dim * LANES + d * LANES + u % LANES`; padding rows are zeros.
    blocked: Vec<f64>,
    paths: Vec<IndexedPath>,
}

#[derive(Debug, Clone, PartialEq)]
struct IndexedPath {
    /// The distinct row of each frame.
    ids: Vec<u32>,
    /// The path's bounding box.
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl RowIndex {
    /// Indexes `paths` (`dim` values a row, row-major; a trailing partial row is ignored). Rows are the
    /// same when their values are the same bits; distinct rows are numbered in order of first appearance.
    pub(crate) fn build<'a>(dim: usize, paths: impl IntoIterator<Item = &'a [f64]>) -> Self {
        let mut ids_of: std::collections::HashMap<Vec<u64>, u32> = std::collections::HashMap::new();
        let mut rows: Vec<f64> = Vec::new();
        let mut indexed = Vec::new();
        for path in paths {
            let path = &path[..path.len() / dim.max(1) * dim];
            let ids = if dim == 0 {
                Vec::new()
            } else {
                path.chunks_exact(dim)
                    .map(|r| {
                        let key: Vec<u64> = r.iter().map(|v| v.to_bits()).collect();
                        *ids_of.entry(key).or_insert_with(|| {
                            rows.extend_from_slice(r);
                            (rows.len() / dim - 1) as u32
                        })
                    })
                    .collect()
            };
            let (lo, hi) = bounding_box(path, dim.max(1));
            indexed.push(IndexedPath { ids, lo, hi });
        }
        let distinct = rows.len().checked_div(dim).unwrap_or(0);
        let blocked = block_rows(&rows, dim);
        Self {
            dim,
            distinct,
            blocked,
            paths: indexed,
        }
    }

    /// Distinct rows over all paths.
    #[cfg(test)]
    pub(crate) fn distinct_rows(&self) -> usize {
        self.distinct
    }

    /// The comparisons of one repetition `a` (`dim` values a row) with the indexed paths.
    pub(crate) fn query<'a>(&'a self, a: &'a [f64]) -> Query<'a> {
        let n = a.len().checked_div(self.dim).unwrap_or(0);
        Query {
            index: self,
            a: &a[..n * self.dim],
            n,
            table: Vec::new(),
            ready: 0,
            col_box: None,
            a_box: None,
        }
    }
}

/// One repetition against a [`RowIndex`]: its frame distances to the distinct rows, computed a row of
/// the repetition at a time as far as some comparison needs them.
pub(crate) struct Query<'a> {
    index: &'a RowIndex,
    a: &'a [f64],
    n: usize,
    /// Row `i` of the repetition: its distances to the distinct rows (padding included), for `i < ready`.
    table: Vec<f64>,
    ready: usize,
    /// Per distinct row, its distance to the repetition's bounding box (on first bounded use).
    col_box: Option<Vec<f64>>,
    a_box: Option<(Vec<f64>, Vec<f64>)>,
}

impl Query<'_> {
    /// [`dtw_within`] of the repetition and path `path` of the index: the same value, bit for bit (the
    /// frame distances are the same arithmetic on the same values, only computed once a distinct row).
    pub(crate) fn dtw_within(&mut self, path: usize, bound: f64) -> f64 {
        let dim = self.index.dim;
        let ids = &self.index.paths[path].ids;
        if dim == 0 || self.n == 0 || ids.is_empty() {
            return 0.0;
        }
        pulp::Arch::new().dispatch(IndexedDtw {
            query: self,
            path,
            bound,
        })
    }
}

/// [`Query::dtw_within`] run through pulp, so that its body is compiled with the detected target
/// features.
struct IndexedDtw<'q, 'a> {
    query: &'q mut Query<'a>,
    path: usize,
    bound: f64,
}

impl pulp::WithSimd for IndexedDtw<'_, '_> {
    type Output = f64;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> f64 {
        let Self { query, path, bound } = self;
        let index = query.index;
        let dim = index.dim;
        let p = &index.paths[path];
        let (n, m) = (query.n, p.ids.len());
        let width = index.distinct.div_ceil(LANES) * LANES;
        let sums = (bound < f64::INFINITY).then(|| {
            let a = query.a;
            let each: Vec<f64> = a
                .chunks_exact(dim)
                .map(|r| box_distance(r, &p.lo, &p.hi))
                .collect();
            let (rows_after, rows_all) = sums_after(each.into_iter());
            let (lo, hi) = query.a_box.get_or_insert_with(|| bounding_box(a, dim));
            let col_box = query.col_box.get_or_insert_with(|| {
                let mut rows = vec![0.0; dim];
                (0..index.distinct)
                    .map(|u| {
                        let base = (u / LANES) * dim * LANES + u % LANES;
                        for (d, v) in rows.iter_mut().enumerate() {
                            *v = index.blocked[base + d * LANES];
                        }
                        box_distance(&rows, lo, hi)
                    })
                    .collect()
            });
            let (cols_after, cols_all) = sums_after(p.ids.iter().map(|&u| col_box[u as usize]));
            BoxSums {
                rows_after,
                rows_all,
                cols_after,
                cols_all,
            }
        });
        let mut dist = vec![0.0; m];
        let (a, table, ready) = (query.a, &mut query.table, &mut query.ready);
        dtw_core(
            n,
            m,
            bound,
            sums.as_ref(),
            |i, out| {
                while *ready <= i {
                    let r = *ready;
                    table.resize((r + 1) * width, 0.0);
                    block_distances(
                        &a[r * dim..(r + 1) * dim],
                        &index.blocked,
                        dim,
                        &mut table[r * width..(r + 1) * width],
                    );
                    *ready += 1;
                }
                let row = &table[i * width..(i + 1) * width];
                for (o, &u) in out.iter_mut().zip(&p.ids) {
                    *o = row[u as usize];
                }
            },
            &mut dist,
        )
    }
}

/// The optimal warping path of [`dtw`] (same steps and cost): the matched `(i, j)` row pairs from `(0, 0)`
/// to the last rows, in order. Empty when either sequence is empty. Ties prefer the diagonal step, then
/// the step that advances `a`, then the one that advances `b`, as [`dtw`] does.
pub fn dtw_path(a: &[f64], b: &[f64], dim: usize) -> Vec<(usize, usize)> {
    if dim == 0 {
        return Vec::new();
    }
    let (n, m) = (a.len() / dim, b.len() / dim);
    if n == 0 || m == 0 {
        return Vec::new();
    }
    let w = m + 1;
    let mut cost = vec![(f64::INFINITY, 0u32); (n + 1) * w];
    cost[0] = (0.0, 0);
    for i in 1..=n {
        let ra = &a[(i - 1) * dim..i * dim];
        for j in 1..=m {
            let rb = &b[(j - 1) * dim..j * dim];
            let d = ra
                .iter()
                .zip(rb)
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<f64>()
                .sqrt();
            let mut best = cost[(i - 1) * w + j - 1];
            if cost[(i - 1) * w + j].0 < best.0 {
                best = cost[(i - 1) * w + j];
            }
            if cost[i * w + j - 1].0 < best.0 {
                best = cost[i * w + j - 1];
            }
            cost[i * w + j] = (best.0 + d, best.1 + 1);
        }
    }
    let mut path = Vec::with_capacity(n + m);
    let (mut i, mut j) = (n, m);
    while i > 0 && j > 0 {
        path.push((i - 1, j - 1));
        let diag = cost[(i - 1) * w + j - 1].0;
        let up = cost[(i - 1) * w + j].0;
        let left = cost[i * w + j - 1].0;
        if diag <= up && diag <= left {
            i -= 1;
            j -= 1;
        } else if up < diag && up <= left {
            i -= 1;
        } else {
            j -= 1;
        }
    }
    path.reverse();
    path
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The row-by-row DTW [`dtw`] must equal bit for bit.
    fn dtw_rowwise(a: &[f64], b: &[f64], dim: usize) -> f64 {
        let (n, m) = (a.len() / dim, b.len() / dim);
        if n == 0 || m == 0 {
            return 0.0;
        }
        let mut prev = vec![(f64::INFINITY, 0u32); m + 1];
        let mut cur = vec![(f64::INFINITY, 0u32); m + 1];
        prev[0] = (0.0, 0);
        for i in 1..=n {
            cur[0] = (f64::INFINITY, 0);
            let ra = &a[(i - 1) * dim..i * dim];
            for j in 1..=m {
                let rb = &b[(j - 1) * dim..j * dim];
                let d = ra
                    .iter()
                    .zip(rb)
                    .map(|(x, y)| (x - y) * (x - y))
                    .sum::<f64>()
                    .sqrt();
                let mut best = prev[j - 1];
                if prev[j].0 < best.0 {
                    best = prev[j];
                }
                if cur[j - 1].0 < best.0 {
                    best = cur[j - 1];
                }
                cur[j] = (best.0 + d, best.1 + 1);
            }
            std::mem::swap(&mut prev, &mut cur);
        }
        prev[m].0 / f64::from(prev[m].1.max(1))
    }

    #[test]
    fn the_blocked_distances_equal_the_row_by_row_loop_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for (n, m, dim) in [
            (1, 1, 39),
            (7, 9, 39),
            (40, 17, 39),
            (33, 64, 39),
            (5, 8, 3),
            (12, 3, 1),
        ] {
            let a: Vec<f64> = (0..n * dim).map(|_| rng.random_range(-3.0..3.0)).collect();
            let b: Vec<f64> = (0..m * dim).map(|_| rng.random_range(-3.0..3.0)).collect();
            assert_eq!(
                dtw(&a, &b, dim).to_bits(),
                dtw_rowwise(&a, &b, dim).to_bits(),
                "{n} x {m} x {dim}"
            );
            assert_eq!(
                dtw(&b, &a, dim).to_bits(),
                dtw_rowwise(&b, &a, dim).to_bits()
            );
        }
        // A trailing partial row is ignored, NaN propagates as before.
        let a = [0.0, 1.0, 2.0, 3.0, 4.0];
        let b = [1.0, f64::NAN, 0.5, 0.5];
        let (x, y) = (dtw(&a, &b, 2), dtw_rowwise(&a, &b, 2));
        assert!(
            x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()),
            "{x} {y}"
        );
    }

    #[test]
    fn a_bounded_distance_is_exact_or_provably_above_its_bound() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let mut left_early = 0;
        for (n, m, dim) in [(30, 45, 39), (50, 20, 3), (9, 9, 1), (64, 60, 39)] {
            let a: Vec<f64> = (0..n * dim).map(|_| rng.random_range(-1.0..1.0)).collect();
            for shift in [0.0, 0.3, 2.0] {
                let b: Vec<f64> = (0..m * dim)
                    .map(|_| rng.random_range(-1.0..1.0) + shift)
                    .collect();
                let exact = dtw(&a, &b, dim);
                for bound in [0.0, exact * 0.5, exact, exact * 2.0, f64::INFINITY] {
                    let v = dtw_within(&a, &b, dim, bound);
                    if v.is_infinite() {
                        left_early += 1;
                        assert!(exact > bound, "{exact} left early under {bound}");
                    } else {
                        assert_eq!(v.to_bits(), exact.to_bits());
                    }
                }
                // At its own value the distance is never left early.
                assert_eq!(dtw_within(&a, &b, dim, exact).to_bits(), exact.to_bits());
            }
        }
        assert!(left_early > 0, "the bound never cut");
    }

    #[test]
    fn the_bounded_search_finds_the_smallest_distance_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
        let dim = 39;
        // A slowly moving query and references near it, some shifted away in a few values (so that
        // the bounding boxes, and not only the accumulated costs, separate them).
        let walk = |rng: &mut rand_chacha::ChaCha8Rng, n: usize, shift: f64| -> Vec<f64> {
            let mut x: Vec<f64> = (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut out = Vec::with_capacity(n * dim);
            for _ in 0..n {
                for (d, v) in x.iter_mut().enumerate() {
                    *v += rng.random_range(-0.1..0.1);
                    out.push(*v + if d < 4 { shift } else { 0.0 });
                }
            }
            out
        };
        let mut left_early = 0;
        for _ in 0..20 {
            let n = rng.random_range(20..60);
            let q = walk(&mut rng, n, 0.0);
            let refs: Vec<Vec<f64>> = (0..12)
                .map(|i| {
                    let m = rng.random_range(15..70);
                    walk(&mut rng, m, [0.0, 0.5, 3.0][i % 3])
                })
                .collect();
            let exact = refs
                .iter()
                .map(|r| dtw(&q, r, dim))
                .fold(f64::INFINITY, f64::min);
            let mut best = f64::INFINITY;
            for r in &refs {
                let d = dtw_within(&q, r, dim, best);
                left_early += usize::from(d.is_infinite());
                best = best.min(d);
            }
            assert_eq!(best.to_bits(), exact.to_bits());
        }
        assert!(left_early > 20, "the bound cut only {left_early} of 240");
    }

    /// Paths through a few shared rows (as learned paths go through network nodes) and one of its own
    /// rows (an enrolled repetition): the indexed distances equal [`dtw_within`]'s bit for bit, whatever
    /// the bound and the order of the comparisons, and the index stores each shared row once.
    #[test]
    fn indexed_distances_equal_the_plain_ones_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        for dim in [39, 5, 1] {
            let nodes: Vec<Vec<f64>> = (0..37)
                .map(|_| (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect())
                .collect();
            let mut paths: Vec<Vec<f64>> = (0..15)
                .map(|_| {
                    let m = rng.random_range(1..80);
                    let mut node = rng.random_range(0..nodes.len());
                    let mut out = Vec::new();
                    for _ in 0..m {
                        if rng.random_bool(0.3) {
                            node = (node + rng.random_range(1..4)) % nodes.len();
                        }
                        out.extend_from_slice(&nodes[node]);
                    }
                    out
                })
                .collect();
            paths.push((0..50 * dim).map(|_| rng.random_range(-1.0..1.0)).collect());
            let index = RowIndex::build(dim, paths.iter().map(|p| &p[..]));
            assert!(
                index.distinct_rows() <= nodes.len() + 50,
                "{}",
                index.distinct_rows()
            );
            for n in [1, 9, 60] {
                let a: Vec<f64> = (0..n * dim).map(|_| rng.random_range(-1.2..1.2)).collect();
                let mut query = index.query(&a);
                let mut best = f64::INFINITY;
                for (i, p) in paths.iter().enumerate().rev() {
                    let exact = dtw(&a, p, dim);
                    for bound in [0.0, exact * 0.9, exact, best, f64::INFINITY] {
                        let want = dtw_within(&a, p, dim, bound);
                        let got = query.dtw_within(i, bound);
                        assert_eq!(
                            got.to_bits(),
                            want.to_bits(),
                            "dim {dim} n {n} path {i} bound {bound}"
                        );
                    }
                    best = best.min(exact);
                }
            }
        }
    }

    #[test]
    fn the_path_of_a_slowed_copy_matches_each_row_to_its_twin() {
        let a: Vec<f64> = (0..5).map(|t| t as f64).collect();
        let slow: Vec<f64> = (0..10).map(|t| (t / 2) as f64).collect();
        let path = dtw_path(&a, &slow, 1);
        assert_eq!(path.first(), Some(&(0, 0)));
        assert_eq!(path.last(), Some(&(4, 9)));
        assert!(path.iter().all(|&(i, j)| a[i] == slow[j]), "{path:?}");
        assert!(dtw_path(&[], &a, 1).is_empty());
    }

    #[test]
    fn dtw_is_speed_independent_and_zero_on_itself() {
        let a: Vec<f64> = (0..10).map(|t| t as f64).collect();
        // The same path at half speed (every value twice).
        let slow: Vec<f64> = (0..20).map(|t| (t / 2) as f64).collect();
        assert_eq!(dtw(&a, &a, 1), 0.0);
        assert_eq!(dtw(&a, &slow, 1), 0.0);
        let shifted: Vec<f64> = a.iter().map(|v| v + 1.0).collect();
        assert!(dtw(&a, &shifted, 1) > 0.0);
        assert_eq!(dtw(&[], &a, 1), 0.0);
    }
}
