//! Per-dimension input scaling, fitted on the training data and stored in the model.
//!
//! Why: a GWR inserts a node when the activity `exp(-||x - w_b||)` falls below a_T, so a_T is a distance
//! threshold in the input's units. The same a_T means a millimetre on raw Kinect data and a whole body
//! width on data in metres. Fitting the scale on the training data and storing it in the model makes the
//! thresholds in an architecture file mean the same on every data set, and applies the identical scaling at
//! inference. Pose and motion get separate scalers (motion is much smaller than pose).

use serde::{Deserialize, Serialize};

use crate::config::Normalization;

/// Scales below this are treated as constant dimensions (scale 1), so a constant training column maps to
/// 0 instead of dividing by zero.
const MIN_SCALE: f64 = 1e-12;

/// `x' = (x - offset) * factor` per dimension.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scaler {
    /// The method it was fitted with.
    pub method: Normalization,
    /// Subtracted per dimension.
    pub offset: Vec<f64>,
    /// Multiplied per dimension (after the offset).
    pub factor: Vec<f64>,
}

impl Scaler {
    /// The identity on `dim` dimensions.
    pub fn identity(dim: usize) -> Self {
        Scaler {
            method: Normalization::None,
            offset: vec![0.0; dim],
            factor: vec![1.0; dim],
        }
    }

    /// Fits the scaling on rows (every row `dim` long, all finite; checked by the caller).
    pub fn fit<'a>(
        method: Normalization,
        dim: usize,
        rows: impl Iterator<Item = &'a [f64]>,
    ) -> Self {
        let mut s = Scaler::identity(dim);
        s.method = method;
        match method {
            Normalization::None => {}
            Normalization::MinMax => {
                let mut lo = vec![f64::INFINITY; dim];
                let mut hi = vec![f64::NEG_INFINITY; dim];
                for r in rows {
                    for (i, &v) in r.iter().enumerate() {
                        lo[i] = lo[i].min(v);
                        hi[i] = hi[i].max(v);
                    }
                }
                for i in 0..dim {
                    if lo[i].is_finite() {
                        let range = hi[i] - lo[i];
                        s.offset[i] = lo[i];
                        s.factor[i] = if range > MIN_SCALE { 1.0 / range } else { 1.0 };
                    }
                }
            }
            Normalization::RobustMinMax => {
                let mut cols: Vec<Vec<f64>> = vec![Vec::new(); dim];
                for r in rows {
                    for (i, &v) in r.iter().enumerate() {
                        cols[i].push(v);
                    }
                }
                for (i, c) in cols.iter_mut().enumerate() {
                    if c.is_empty() {
                        continue;
                    }
                    c.sort_by(f64::total_cmp);
                    let at = |q: f64| c[((c.len() - 1) as f64 * q).round() as usize];
                    let (lo, hi) = (at(0.01), at(0.99));
                    s.offset[i] = lo;
                    s.factor[i] = if hi - lo > MIN_SCALE {
                        1.0 / (hi - lo)
                    } else {
                        1.0
                    };
                }
            }
            Normalization::TotalSpread => {
                let rows: Vec<&[f64]> = rows.collect();
                if let Ok(t) = Scaler::fit_total_spread(dim, rows.into_iter()) {
                    s = t;
                }
            }
            Normalization::ZScore => {
                let mut n = 0usize;
                let mut sum = vec![0.0; dim];
                let mut sq = vec![0.0; dim];
                for r in rows {
                    n += 1;
                    for (i, &v) in r.iter().enumerate() {
                        sum[i] += v;
                        sq[i] += v * v;
                    }
                }
                if n > 0 {
                    for i in 0..dim {
                        let mean = sum[i] / n as f64;
                        let var = (sq[i] / n as f64 - mean * mean).max(0.0);
                        let std = var.sqrt();
                        s.offset[i] = mean;
                        s.factor[i] = if std > MIN_SCALE { 1.0 / std } else { 1.0 };
                    }
                }
            }
        }
        s
    }

    /// [`Normalization::TotalSpread`] fitted on rows (each `dim` long): the per-dimension mean as the
    /// offset and one factor `1 / sqrt(sum_d var_d)` for every dimension. Training data without any
    /// variation (no rows, or a total standard deviation of 1e-12 or less) is an error carrying the
    /// spread found, where [`Scaler::fit`] would fall back to the identity factor.
    pub fn fit_total_spread<'a>(
        dim: usize,
        rows: impl Iterator<Item = &'a [f64]> + Clone,
    ) -> Result<Self, f64> {
        let mut n = 0usize;
        let mut mean = vec![0.0; dim];
        for r in rows.clone() {
            n += 1;
            for (m, v) in mean.iter_mut().zip(r) {
                *m += v;
            }
        }
        if n == 0 {
            return Err(0.0);
        }
        mean.iter_mut().for_each(|m| *m /= n as f64);
        let mut total = 0.0;
        for r in rows {
            for (m, v) in mean.iter().zip(r) {
                total += (v - m) * (v - m);
            }
        }
        let spread = (total / n as f64).sqrt();
        if !(spread.is_finite() && spread > MIN_SCALE) {
            return Err(spread);
        }
        Ok(Scaler {
            method: Normalization::TotalSpread,
            offset: mean,
            factor: vec![1.0 / spread; dim],
        })
    }

    /// The inverse of [`Scaler::apply`] for one value of dimension `d` (0 for a dimension it lacks).
    pub fn invert(&self, d: usize, value: f64) -> f64 {
        match (self.offset.get(d), self.factor.get(d)) {
            (Some(a), Some(f)) => value / f + a,
            _ => 0.0,
        }
    }

    /// The input units one scaled unit of dimension `d` is (`1 / factor`; the same for every dimension
    /// of a [`Normalization::TotalSpread`] scaler): what a scaled difference is multiplied by to be a
    /// difference in input units again.
    pub fn unit(&self, d: usize) -> f64 {
        self.factor.get(d).map_or(1.0, |f| 1.0 / f)
    }

    /// Number of dimensions.
    pub fn dim(&self) -> usize {
        self.offset.len()
    }

    /// Scales `x` into `out` (both `dim` long).
    #[inline]
    pub fn apply(&self, x: &[f64], out: &mut [f64]) {
        for ((o, &v), (&a, &f)) in out
            .iter_mut()
            .zip(x)
            .zip(self.offset.iter().zip(&self.factor))
        {
            *o = (v - a) * f;
        }
    }

    /// Checks a loaded scaler: `dim` offsets and factors, all finite, and every factor non-zero.
    pub fn validate(&self, dim: usize) -> Result<(), String> {
        if self.offset.len() != dim || self.factor.len() != dim {
            return Err(format!(
                "scaler has {} offsets and {} factors for {dim} dimensions",
                self.offset.len(),
                self.factor.len()
            ));
        }
        if self
            .offset
            .iter()
            .chain(&self.factor)
            .any(|v| !v.is_finite())
        {
            return Err("scaler has a non-finite value".into());
        }
        if self.factor.contains(&0.0) {
            return Err("scaler has a zero factor".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_max_maps_training_range_to_unit_and_constant_columns_to_zero() {
        let rows = [vec![0.0, 5.0, 2.0], vec![10.0, 5.0, 4.0]];
        let s = Scaler::fit(Normalization::MinMax, 3, rows.iter().map(|r| r.as_slice()));
        let mut out = [0.0; 3];
        s.apply(&rows[1], &mut out);
        assert_eq!(out, [1.0, 0.0, 1.0]);
        s.apply(&[5.0, 5.0, 3.0], &mut out);
        assert_eq!(out, [0.5, 0.0, 0.5]);
    }

    #[test]
    fn z_score_gives_zero_mean_unit_std() {
        let rows = [vec![1.0], vec![3.0]];
        let s = Scaler::fit(Normalization::ZScore, 1, rows.iter().map(|r| r.as_slice()));
        let mut out = [0.0];
        s.apply(&[3.0], &mut out);
        assert!((out[0] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn robust_min_max_ignores_the_outlying_percent() {
        // 0..=99 and one glitch at 10,000: p1 = 1, p99 = 99 (nearest rank), the glitch does not stretch the
        // scale.
        let mut rows: Vec<Vec<f64>> = (0..100).map(|v| vec![v as f64]).collect();
        rows.push(vec![10_000.0]);
        let s = Scaler::fit(
            Normalization::RobustMinMax,
            1,
            rows.iter().map(|r| r.as_slice()),
        );
        assert_eq!(s.offset, vec![1.0]);
        assert!((s.factor[0] - 1.0 / 98.0).abs() < 1e-12);
    }
}
