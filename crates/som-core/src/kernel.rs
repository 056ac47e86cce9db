//! The distance kernels of the BMU scan. Fixed accumulation order, so results never depend on threads.
//!
//! The scans are `#[inline(always)]` so that [`scan`] can compile them for the widest vector unit the
//! processor has (pulp's runtime detection, safe code). The arithmetic is the same on every path: Rust
//! never fuses or reorders floating-point operations, and the eight accumulators fix the summation
//! order, so wider vectors only pack more of the same operations into one instruction.

/// The two-nearest scan of [`two_nearest`] (no `alphas`) or [`two_nearest_context`], run through pulp so
/// that its body is compiled inside a function with the detected target features (AVX2 and FMA where
/// present). A plain closure would not do: it is compiled on its own, for the baseline instruction set.
pub(crate) struct Scan<'a> {
    pub nodes: &'a [f64],
    pub dim: usize,
    pub query: &'a [f64],
    pub alphas: Option<&'a [f64]>,
}

impl pulp::WithSimd for Scan<'_> {
    type Output = ((usize, f64), (usize, f64));

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        match self.alphas {
            None => two_nearest(self.nodes, self.dim, self.query),
            Some(alphas) => two_nearest_context(self.nodes, self.dim, alphas, self.query),
        }
    }
}

/// Runs the scan for the best instruction set found at run time.
#[inline]
pub(crate) fn scan(
    nodes: &[f64],
    dim: usize,
    query: &[f64],
    alphas: Option<&[f64]>,
) -> ((usize, f64), (usize, f64)) {
    pulp::Arch::new().dispatch(Scan {
        nodes,
        dim,
        query,
        alphas,
    })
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

    #[test]
    fn two_nearest_breaks_ties_to_lowest_id() {
        let rows = [1.0, 0.0, -1.0, 0.0, 1.0, 0.0];
        let ((b, _), (s, _)) = two_nearest(&rows, 2, &[0.0, 0.0]);
        assert_eq!((b, s), (0, 1));
    }
}
