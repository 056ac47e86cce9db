//! What a hierarchy makes of the raw poses it reads before its scalers: the scale normalisation
//! ([`crate::ArchitectureConfig::torso_scaling`]: every frame of 39 hip-relative joint values divided by
//! its torso length, so that people of different size, and a camera at a different distance, give the
//! same numbers) and the hands relative to the head
//! ([`crate::ArchitectureConfig::head_relative_hands`]: 6 values appended). Applied by the hierarchy
//! itself at every entry (training, batch inference, streaming), so a saved model reads the same raw
//! poses as the one without them.

use ndarray::{Array2, ArrayView2};

use crate::ArchitectureConfig;

/// The values [`crate::ArchitectureConfig::head_relative_hands`] appends: the left and the right hand
/// minus the head, (x, y, z) each.
pub const HAND_FEATURES: usize = 6;

/// The values [`crate::ArchitectureConfig::hand_spread`] appends: the spread of the left and the
/// right hand's (x, y, z).
pub const SPREAD_FEATURES: usize = 6;

/// The width of the frames the layers read for raw frames of `input_dim` values under `config`.
pub fn feature_dim(config: &ArchitectureConfig, input_dim: usize) -> usize {
    spread_offset(config, input_dim)
        + if config.hand_spread > 0 {
            SPREAD_FEATURES
        } else {
            0
        }
}

/// Where the hand spread's values start in a prepared frame: after the raw values and the head-relative
/// hands.
pub fn spread_offset(config: &ArchitectureConfig, input_dim: usize) -> usize {
    input_dim
        + if config.head_relative_hands {
            HAND_FEATURES
        } else {
            0
        }
}

/// Whether `config` changes the raw frames at all (else the layers read them as they are).
pub fn changes_frames(config: &ArchitectureConfig) -> bool {
    config.torso_scaling || config.head_relative_hands || config.hand_spread > 0
}

/// The hand spread of [`crate::ArchitectureConfig::hand_spread`] over a stream of frames: the last
/// `window` frames' hands (torso-scaled when the config scales) and, for each of the 6 coordinates,
/// their standard deviation (the population one, over the frames seen so far while fewer than `window`
/// have come). Batch preparation ([`prepared`]) and [`crate::Stream`] both run one, frame by frame, so
/// the two give the same values to the bit.
#[derive(Debug, Clone)]
pub struct HandSpread {
    window: usize,
    ring: Vec<[f64; SPREAD_FEATURES]>,
    seen: usize,
}

impl HandSpread {
    /// An empty spread over `window` frames (at least 1).
    pub fn new(window: usize) -> Self {
        let window = window.max(1);
        HandSpread {
            window,
            ring: vec![[0.0; SPREAD_FEATURES]; window],
            seen: 0,
        }
    }

    /// The ring's capacity, in values (constant: pushing never grows it).
    pub fn footprint(&self) -> usize {
        self.ring.capacity() * SPREAD_FEATURES
    }

    /// Forgets every frame (a new sequence).
    pub fn reset(&mut self) {
        self.seen = 0;
    }

    /// Takes the hands of `frame` (a prepared 39-value frame, or longer: the common 13 joints, left hand
    /// sixth, right hand ninth) and writes the spread of the last `window` frames' hands, this one
    /// included, into `out` (6 values). Frames of other widths write zeros.
    pub fn push(&mut self, frame: &[f64], out: &mut [f64]) {
        if frame.len() < TORSO_SCALED_DIM {
            out[..SPREAD_FEATURES].fill(0.0);
            return;
        }
        let mut hands = [0.0; SPREAD_FEATURES];
        for (k, hand) in [5usize, 8].into_iter().enumerate() {
            hands[3 * k..3 * k + 3].copy_from_slice(&frame[3 * hand..3 * hand + 3]);
        }
        self.ring[self.seen % self.window] = hands;
        self.seen += 1;
        let n = self.seen.min(self.window);
        // Oldest first, so that the sums run in the same order whatever the ring's phase.
        let first = self.seen - n;
        for (c, o) in out[..SPREAD_FEATURES].iter_mut().enumerate() {
            let mut sum = 0.0;
            for t in first..self.seen {
                sum += self.ring[t % self.window][c];
            }
            let mean = sum / n as f64;
            let mut sq = 0.0;
            for t in first..self.seen {
                let d = self.ring[t % self.window][c] - mean;
                sq += d * d;
            }
            *o = (sq / n as f64).sqrt();
        }
    }
}

/// One raw frame as the layers read it: torso-scaled if the config asks (39 values only), then with
/// the hands relative to the head appended if it asks (39-value frames: the common 13 joints, head
/// first, left hand sixth, right hand ninth). `out` has [`feature_dim`] values.
pub fn frame_features(config: &ArchitectureConfig, raw: &[f64], out: &mut [f64]) {
    out[..raw.len()].copy_from_slice(raw);
    if config.torso_scaling {
        torso_scale_frame(&mut out[..raw.len()]);
    }
    if config.head_relative_hands && is_body_width(raw.len()) {
        // COMMON13: head 0, left hand 5, right hand 8.
        for (k, hand) in [5usize, 8].into_iter().enumerate() {
            for c in 0..3 {
                out[raw.len() + 3 * k + c] = out[3 * hand + c] - out[c];
            }
        }
    }
}

/// Every frame of a sequence as the layers read it ([`frame_features`], then the hand spread); None
/// when the config changes nothing (the raw frames are read as they are).
pub fn prepared(config: &ArchitectureConfig, poses: ArrayView2<'_, f64>) -> Option<Array2<f64>> {
    if !changes_frames(config) {
        return None;
    }
    let d = feature_dim(config, poses.ncols());
    let at = spread_offset(config, poses.ncols());
    let mut spread = (config.hand_spread > 0).then(|| HandSpread::new(config.hand_spread));
    let mut out = Array2::zeros((poses.nrows(), d));
    for (row, mut o) in poses.outer_iter().zip(out.outer_iter_mut()) {
        let raw = row
            .as_slice()
            .map_or_else(|| row.to_vec().into(), std::borrow::Cow::Borrowed);
        let o = o.as_slice_mut().expect("standard layout");
        frame_features(config, &raw, o);
        if let Some(s) = spread.as_mut() {
            let (frame, rest) = o.split_at_mut(at);
            s.push(frame, rest);
        }
    }
    Some(out)
}

/// The pose width the torso scaling applies to: 13 joints x (x, y, z), hip-relative, neck second
/// (`features::encode::recognition_joints`).
pub const TORSO_SCALED_DIM: usize = 39;

/// The same body with both feet after the 13 joints (`features::encode::recognition_joints_with_feet`).
pub const WITH_FEET_DIM: usize = TORSO_SCALED_DIM + 6;

/// Whether frames of `width` values are hip-relative bodies that the torso scaling, the head-relative
/// hands and the hand spread read: the 13 common joints (39 values), or those and the feet (45).
pub fn is_body_width(width: usize) -> bool {
    width == TORSO_SCALED_DIM || width == WITH_FEET_DIM
}

/// Divides one frame of 39 hip-relative joint values (or 45, with the feet) by its torso length (the
/// neck's distance from the hip centre, which is the origin: values 3..6). A frame with a torso shorter
/// than 1e-9, and frames of other widths, are left unchanged.
pub fn torso_scale_frame(frame: &mut [f64]) {
    if !is_body_width(frame.len()) {
        return;
    }
    let torso = (frame[3] * frame[3] + frame[4] * frame[4] + frame[5] * frame[5]).sqrt();
    if torso > 1e-9 {
        frame.iter_mut().for_each(|v| *v /= torso);
    }
}

/// [`torso_scale_frame`] on every frame (row) of a sequence.
pub fn torso_scaled(poses: ArrayView2<'_, f64>) -> Array2<f64> {
    let mut out = poses.to_owned();
    for mut row in out.outer_iter_mut() {
        if let Some(s) = row.as_slice_mut() {
            torso_scale_frame(s);
        } else {
            let mut v = row.to_vec();
            torso_scale_frame(&mut v);
            row.iter_mut().zip(v).for_each(|(r, x)| *r = x);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_is_divided_by_its_neck_distance_and_other_widths_are_kept() {
        let mut f = vec![1.0; 39];
        f[3] = 0.0;
        f[4] = 2.0;
        f[5] = 0.0;
        torso_scale_frame(&mut f);
        assert_eq!(f[4], 1.0);
        assert_eq!(f[0], 0.5);
        let mut g = vec![3.0; 11];
        torso_scale_frame(&mut g);
        assert_eq!(g, vec![3.0; 11]);
        let mut zero = vec![0.0; 39];
        torso_scale_frame(&mut zero);
        assert_eq!(zero, vec![0.0; 39]);
        let poses = Array2::from_shape_fn((2, 39), |(t, c)| (t + 1) as f64 * (c as f64 + 1.0));
        let s = torso_scaled(poses.view());
        let torso = (16.0f64 + 25.0 + 36.0).sqrt();
        assert!((s[[0, 0]] - 1.0 / torso).abs() < 1e-15);
        assert!((s[[1, 0]] - 2.0 / (2.0 * torso)).abs() < 1e-15);
    }
}
