//! Input normalisation, fitted on the training repetitions and stored in the model: the layers'
//! [`hierarchy::normalize::Scaler`] with [`hierarchy::Normalization::TotalSpread`] ([`hierarchy::predictive`]).
//!
//! Each stream (pose, motion) is centred by its per-value training mean and multiplied by one number, the
//! inverse of its *total* standard deviation `sqrt(sum_d var_d)`, so that a typical input lies about 1
//! from the mean whatever the body size or the unit, and the geometry inside the stream is kept: a 1 cm
//! error counts the same at the knee as at the hand, and the per-joint split of the feedback stays a split
//! of distances. Differences (feedback, corrections) are turned back into input units by multiplying by
//! [`hierarchy::normalize::Scaler::unit`].

use hierarchy::normalize::Scaler;
use hierarchy::Normalization;
use serde::{Deserialize, Serialize};

/// The normalisation of both streams.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normaliser {
    /// Hip-relative poses (39 values).
    pub pose: Scaler,
    /// Frame-to-frame differences of the poses (39 values).
    pub motion: Scaler,
}

/// Checks a loaded stream scaler: `dim` finite values, a total-spread scaler (one positive factor for
/// every value, which the per-joint split of the feedback needs).
pub(crate) fn validate(scaler: &Scaler, dim: usize, stream: &str) -> Result<(), String> {
    scaler
        .validate(dim)
        .map_err(|e| format!("{stream} normaliser: {e}"))?;
    let first = scaler.factor.first().copied().unwrap_or(0.0);
    if scaler.method != Normalization::TotalSpread
        || first <= 0.0
        || scaler.factor.iter().any(|f| *f != first)
    {
        return Err(format!(
            "{stream} normaliser is not a total-spread scaler (one positive factor for every value)"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn a_total_spread_scaler_centres_scales_and_inverts() {
        let rows = array![[0.0, 10.0], [2.0, 10.0], [4.0, 10.0]];
        let n = Scaler::fit_total_spread(2, rows.rows().into_iter().map(|r| r.to_slice().unwrap()))
            .unwrap();
        assert_eq!(n.offset, vec![2.0, 10.0]);
        let expected = (8.0f64 / 3.0).sqrt();
        assert!((n.unit(0) - expected).abs() < 1e-12);
        assert!((n.unit(1) - expected).abs() < 1e-12);
        let mut out = [0.0; 2];
        n.apply(&[4.0, 10.0], &mut out);
        assert!((n.invert(0, out[0]) - 4.0).abs() < 1e-12);
        assert!(validate(&n, 2, "pose").is_ok());
        let flat = array![[1.0, 1.0], [1.0, 1.0]];
        assert!(Scaler::fit_total_spread(
            2,
            flat.rows().into_iter().map(|r| r.to_slice().unwrap())
        )
        .is_err());
        let mut per_value = n.clone();
        per_value.factor[1] *= 2.0;
        assert!(validate(&per_value, 2, "pose").is_err());
        assert!(validate(&n, 3, "pose").is_err());
    }
}
