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

/// DTW distance (mean cost along the optimal warping path) between two sequences of `dim`-value rows given
/// row-major. 0 when either is empty.
pub fn dtw(a: &[f64], b: &[f64], dim: usize) -> f64 {
    if dim == 0 {
        return 0.0;
    }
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

#[cfg(test)]
mod tests {
    use super::*;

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
