//! Input normalisation, fitted on the training repetitions and stored in the model.
//!
//! Each stream (pose, motion) is centred by its per-value training mean and divided by one number, its
//! *total* standard deviation `sqrt(sum_d var_d)`, so that a typical input lies about 1 from the mean
//! whatever the body size or the unit, and the geometry inside the stream is kept: a 1 cm error counts the
//! same at the knee as at the hand, and the per-joint split of the feedback stays a split of distances.
//! Differences (feedback, corrections) are turned back into input units by multiplying by the scale.

use ndarray::ArrayView2;
use serde::{Deserialize, Serialize};

use crate::error::{AssessError, Result};

/// The normalisation of one stream: `(x - mean) / scale`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StreamNormaliser {
    /// Per-value training mean.
    pub mean: Vec<f64>,
    /// The total standard deviation of the training values (> 0).
    pub scale: f64,
}

impl StreamNormaliser {
    /// Fits on rows = samples. Errors on no rows or on no variation.
    pub fn fit(rows: ArrayView2<'_, f64>, stream: &'static str) -> Result<Self> {
        let n = rows.nrows();
        if n == 0 {
            return Err(AssessError::NotEnoughData {
                given: 0,
                usable: 0,
            });
        }
        let dim = rows.ncols();
        let mut mean = vec![0.0; dim];
        for row in rows.rows() {
            for (m, v) in mean.iter_mut().zip(row.iter()) {
                *m += v;
            }
        }
        mean.iter_mut().for_each(|m| *m /= n as f64);
        let mut total = 0.0;
        for row in rows.rows() {
            for (m, v) in mean.iter().zip(row.iter()) {
                total += (v - m) * (v - m);
            }
        }
        let scale = (total / n as f64).sqrt();
        if !(scale.is_finite() && scale > 1e-12) {
            return Err(AssessError::Degenerate {
                stream,
                spread: scale,
            });
        }
        Ok(StreamNormaliser { mean, scale })
    }

    /// Writes `(x - mean) / scale` into `out` (same length as the mean).
    pub fn apply(&self, x: &[f64], out: &mut [f64]) {
        for ((o, v), m) in out.iter_mut().zip(x).zip(&self.mean) {
            *o = (v - m) / self.scale;
        }
    }

    /// The inverse of [`StreamNormaliser::apply`] for one value of dimension `d`.
    pub fn invert(&self, d: usize, value: f64) -> f64 {
        value * self.scale + self.mean.get(d).copied().unwrap_or(0.0)
    }

    pub(crate) fn validate(&self, dim: usize, stream: &str) -> std::result::Result<(), String> {
        if self.mean.len() != dim {
            return Err(format!(
                "{stream} normaliser has {} means, expected {dim}",
                self.mean.len()
            ));
        }
        if !(self.scale.is_finite() && self.scale > 0.0) || self.mean.iter().any(|m| !m.is_finite())
        {
            return Err(format!("{stream} normaliser has non-finite or zero values"));
        }
        Ok(())
    }
}

/// The normalisation of both streams.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normaliser {
    /// Hip-relative poses (39 values).
    pub pose: StreamNormaliser,
    /// Frame-to-frame differences of the poses (39 values).
    pub motion: StreamNormaliser,
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn fit_centres_and_scales_to_unit_total_spread() {
        let rows = array![[0.0, 10.0], [2.0, 10.0], [4.0, 10.0]];
        let n = StreamNormaliser::fit(rows.view(), "pose").unwrap();
        assert_eq!(n.mean, vec![2.0, 10.0]);
        let expected = (8.0f64 / 3.0).sqrt();
        assert!((n.scale - expected).abs() < 1e-12);
        let mut out = [0.0; 2];
        n.apply(&[4.0, 10.0], &mut out);
        assert!((n.invert(0, out[0]) - 4.0).abs() < 1e-12);
        let flat = array![[1.0, 1.0], [1.0, 1.0]];
        assert!(matches!(
            StreamNormaliser::fit(flat.view(), "motion"),
            Err(AssessError::Degenerate { .. })
        ));
    }
}
