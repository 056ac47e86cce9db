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
/// distance to several trajectories: a trajectory that cannot beat the best so far is left early). After
/// each row of `a` the smallest accumulated cost of that row is a lower bound on the final cost (every
/// warping path crosses every row and no cost is negative), and no path has more than `n + m - 1` steps, so
/// the final mean is at least that cost / (n + m - 1); when this exceeds `bound` the rest is skipped.
/// Otherwise the value is exactly [`dtw`]'s, bit for bit, so the smallest of several distances is the same
/// whichever are left early.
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

#[inline(always)]
fn dtw_blocked(a: &[f64], b: &[f64], dim: usize, bound: f64) -> f64 {
    let m = b.len() / dim;
    // The most steps a warping path can take, as the divisor of the lower bound.
    let most_steps = (a.len() / dim + m - 1) as f64;
    let blocks = m.div_ceil(LANES);
    // Value d of row j of b at (j / LANES) * dim * LANES + d * LANES + j % LANES (padding rows are zeros,
    // computed and ignored).
    let mut bt = vec![0.0; blocks * dim * LANES];
    for (j, row) in b.chunks_exact(dim).enumerate() {
        let base = (j / LANES) * dim * LANES + j % LANES;
        for (d, &v) in row.iter().enumerate() {
            bt[base + d * LANES] = v;
        }
    }
    let mut dist = vec![0.0; blocks * LANES];
    let mut prev = vec![(f64::INFINITY, 0u32); m + 1];
    let mut cur = vec![(f64::INFINITY, 0u32); m + 1];
    prev[0] = (0.0, 0);
    for ra in a.chunks_exact(dim) {
        for (block, out) in bt
            .chunks_exact(dim * LANES)
            .zip(dist.chunks_exact_mut(LANES))
        {
            let mut acc = [0.0; LANES];
            for (&x, w) in ra.iter().zip(block.chunks_exact(LANES)) {
                accumulate(&mut acc, x, w);
            }
            for (o, s) in out.iter_mut().zip(acc) {
                *o = s.sqrt();
            }
        }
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
        if bound < f64::INFINITY {
            let least = prev[1..].iter().fold(f64::INFINITY, |l, c| l.min(c.0));
            if least / most_steps > bound {
                return f64::INFINITY;
            }
        }
    }
    prev[m].0 / f64::from(prev[m].1.max(1))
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
