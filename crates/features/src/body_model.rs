//! The simplified body model of the chapter (Section 3.1, Fig. 4; Parisi, Weber & Wermter 2014): three
//! centroids (upper, middle and lower body) and two body slopes, from a skeleton or from a binary silhouette.
//!
//! # From a skeleton ([`skeleton_body_model`]), 11 values a frame
//! `[upper x, y, z, middle x, y, z, lower x, y, z, upper slope, lower slope]`, centroids in the sequence's
//! coordinates and units, slopes in radians. With the common joints:
//! - upper centroid: mean of head, neck, both shoulders, both elbows, both hands (the head-and-arms mass);
//! - middle centroid: mean of torso and both hips (the trunk and pelvis mass);
//! - lower centroid: mean of both knees (the legs; the common body has no feet).
//!
//! # From a mask ([`mask_body_model`]), 8 values
//! `[upper column, row, middle column, row, lower column, row, upper slope, lower slope]` in pixels
//! (continuous, pixel `(r, c)` has its centre at `(c + 0.5, r + 0.5)`; rows grow downwards). The rows of the
//! foreground's bounding box, `h` rows from `r0`, are split into thirds: row `r` belongs to band
//! `floor(3 (r - r0) / h)` (upper, middle, lower); each centroid is the mean position of that band's
//! foreground pixels.
//!
//! # Slopes
//! The upper slope is the angle between the segment from the middle to the upper centroid and the upward
//! vertical; the lower slope is the angle between the segment from the middle to the lower centroid and the
//! downward vertical. Both are unsigned, in `[0, pi]`: 0 for an upright body, about `pi/2` for a body bent
//! horizontal, whatever the direction of the bend (so the skeleton slopes do not depend on where the person
//! faces, and the mask slopes, which see one plane only, measure the same thing in that plane). A segment of
//! zero length has slope 0.

use ndarray::{Array1, Array2, ArrayView2, Axis};

use crate::error::{FeatureError, Result};
use crate::layout::{common, Layout};
use crate::skeleton::{check_frame, SkeletonSequence};

/// Values per frame of [`skeleton_body_model`].
pub const SKELETON_BODY_MODEL_DIM: usize = 11;
/// Values of [`mask_body_model`].
pub const MASK_BODY_MODEL_DIM: usize = 8;

const UPPER: [usize; 8] = [
    common::HEAD,
    common::NECK,
    common::LEFT_SHOULDER,
    common::RIGHT_SHOULDER,
    common::LEFT_ELBOW,
    common::RIGHT_ELBOW,
    common::LEFT_HAND,
    common::RIGHT_HAND,
];
const MIDDLE: [usize; 3] = [common::TORSO, common::LEFT_HIP, common::RIGHT_HIP];
const LOWER: [usize; 2] = [common::LEFT_KNEE, common::RIGHT_KNEE];

/// Angle in `[0, pi]` between a segment (horizontal length `horizontal`, vertical component `vertical`, up
/// positive) and the vertical pointing up (`sign` = 1) or down (`sign` = -1).
fn slope(horizontal: f64, vertical: f64, sign: f64) -> f64 {
    if horizontal == 0.0 && vertical == 0.0 {
        0.0
    } else {
        horizontal.abs().atan2(sign * vertical)
    }
}

/// The body model of one frame `(joints, 3)` of `layout`: 11 values (module documentation).
pub fn skeleton_body_model_frame(
    frame: ArrayView2<'_, f64>,
    layout: Layout,
) -> Result<Array1<f64>> {
    check_frame(layout, &frame, "frame")?;
    let map = layout.to_common13();
    let centroid = |set: &[usize]| -> [f64; 3] {
        let mut c = [0.0; 3];
        for &j in set {
            for (k, ck) in c.iter_mut().enumerate() {
                *ck += frame[[map[j], k]];
            }
        }
        c.map(|v| v / set.len() as f64)
    };
    let (u, m, l) = (centroid(&UPPER), centroid(&MIDDLE), centroid(&LOWER));
    let horizontal = |a: [f64; 3]| ((a[0] - m[0]).powi(2) + (a[2] - m[2]).powi(2)).sqrt();
    let upper_slope = slope(horizontal(u), u[1] - m[1], 1.0);
    let lower_slope = slope(horizontal(l), l[1] - m[1], -1.0);
    let mut out = Array1::zeros(SKELETON_BODY_MODEL_DIM);
    for k in 0..3 {
        out[k] = u[k];
        out[3 + k] = m[k];
        out[6 + k] = l[k];
    }
    out[9] = upper_slope;
    out[10] = lower_slope;
    Ok(out)
}

/// The body model of every frame of a sequence (any layout): shape `(frames, 11)`.
pub fn skeleton_body_model(seq: &SkeletonSequence) -> Result<Array2<f64>> {
    let mut out = Array2::zeros((seq.frames(), SKELETON_BODY_MODEL_DIM));
    for t in 0..seq.frames() {
        let row = skeleton_body_model_frame(seq.positions().index_axis(Axis(0), t), seq.layout())?;
        out.row_mut(t).assign(&row);
    }
    Ok(out)
}

/// A pixel type usable as a mask: says whether the pixel is foreground.
pub trait MaskPixel: Copy {
    /// True for a foreground (body) pixel.
    fn is_foreground(self) -> bool;
}

impl MaskPixel for bool {
    fn is_foreground(self) -> bool {
        self
    }
}

impl MaskPixel for u8 {
    /// Non-zero is foreground (binary masks as 0/1 or 0/255).
    fn is_foreground(self) -> bool {
        self != 0
    }
}

impl MaskPixel for f64 {
    /// Above 0.5 is foreground (masks scaled to `[0, 1]`; NaN is background).
    fn is_foreground(self) -> bool {
        self > 0.5
    }
}

/// The body model of a binary silhouette or thresholded depth mask, shape `(height, width)`: 8 values in
/// pixels and radians (module documentation).
///
/// Errors: [`FeatureError::EmptyMask`] without foreground, [`FeatureError::EmptyMaskBand`] when a third of
/// the bounding box has no foreground (a mask of fewer than three rows, or one in pieces).
pub fn mask_body_model<P: MaskPixel>(mask: ArrayView2<'_, P>) -> Result<Array1<f64>> {
    let foreground_rows: Vec<usize> = mask
        .rows()
        .into_iter()
        .enumerate()
        .filter(|(_, row)| row.iter().any(|p| p.is_foreground()))
        .map(|(r, _)| r)
        .collect();
    let (Some(&r0), Some(&r1)) = (foreground_rows.first(), foreground_rows.last()) else {
        return Err(FeatureError::EmptyMask);
    };
    let h = r1 - r0 + 1;
    let mut sums = [[0.0f64; 2]; 3];
    let mut counts = [0usize; 3];
    for ((r, c), p) in mask.indexed_iter() {
        if p.is_foreground() {
            let band = (3 * (r - r0) / h).min(2);
            sums[band][0] += c as f64 + 0.5;
            sums[band][1] += r as f64 + 0.5;
            counts[band] += 1;
        }
    }
    let names = ["upper", "middle", "lower"];
    let mut centroids = [[0.0; 2]; 3];
    for band in 0..3 {
        if counts[band] == 0 {
            return Err(FeatureError::EmptyMaskBand { band: names[band] });
        }
        centroids[band] = [
            sums[band][0] / counts[band] as f64,
            sums[band][1] / counts[band] as f64,
        ];
    }
    let [u, m, l] = centroids;
    // Rows grow downwards, so "up" is m.row - u.row.
    let upper_slope = slope(u[0] - m[0], m[1] - u[1], 1.0);
    let lower_slope = slope(l[0] - m[0], m[1] - l[1], -1.0);
    Ok(Array1::from(vec![
        u[0],
        u[1],
        m[0],
        m[1],
        l[0],
        l[1],
        upper_slope,
        lower_slope,
    ]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;
    use std::f64::consts::FRAC_PI_2;

    /// A symmetric cross-shaped silhouette about column 20 (columns 0..41 have centres symmetric about 20.5).
    fn symmetric_mask() -> Array2<u8> {
        Array2::from_shape_fn((60, 41), |(r, c)| {
            let dc = (c as f64 + 0.5 - 20.5).abs();
            let body = (5..55).contains(&r) && dc < 6.0;
            let arms = (15..20).contains(&r) && dc < 18.0;
            let head = (1..5).contains(&r) && dc < 3.0;
            u8::from(body || arms || head) * 255
        })
    }

    #[test]
    fn centroids_of_a_symmetric_silhouette_lie_on_its_axis() {
        let model = mask_body_model(symmetric_mask().view()).unwrap();
        for k in [0, 2, 4] {
            assert!((model[k] - 20.5).abs() < 1e-9, "column {k}: {}", model[k]);
        }
        assert!(
            model[1] < model[3] && model[3] < model[5],
            "upper above middle above lower"
        );
        assert!(
            model[6].abs() < 1e-9 && model[7].abs() < 1e-9,
            "upright: slopes 0"
        );
    }

    #[test]
    fn a_lying_mask_has_horizontal_slopes() {
        // A 3-row band that is longer to the right in its lower rows: slope depends on column offsets.
        let mut mask = Array2::from_elem((3, 30), false);
        mask[[0, 25]] = true;
        mask[[1, 15]] = true;
        mask[[2, 5]] = true;
        let model = mask_body_model(mask.view()).unwrap();
        assert!(
            model[6] > 1.4 && model[6] < FRAC_PI_2 + 1e-9,
            "{}",
            model[6]
        );
        assert!(
            model[7] > 1.4 && model[7] < FRAC_PI_2 + 1e-9,
            "{}",
            model[7]
        );
    }

    #[test]
    fn empty_mask_and_empty_band_are_errors() {
        assert!(matches!(
            mask_body_model(Array2::<u8>::zeros((5, 5)).view()),
            Err(FeatureError::EmptyMask)
        ));
        let mut two_blobs = Array2::<bool>::from_elem((9, 3), false);
        two_blobs[[0, 1]] = true;
        two_blobs[[8, 1]] = true;
        assert!(matches!(
            mask_body_model(two_blobs.view()),
            Err(FeatureError::EmptyMaskBand { band: "middle" })
        ));
    }

    #[test]
    fn skeleton_model_of_an_upright_symmetric_body() {
        let mut frame = Array2::<f64>::zeros((13, 3));
        let joints: [(usize, [f64; 3]); 13] = [
            (common::HEAD, [0.0, 1.7, 0.0]),
            (common::NECK, [0.0, 1.45, 0.0]),
            (common::TORSO, [0.0, 1.2, 0.0]),
            (common::LEFT_SHOULDER, [0.2, 1.45, 0.0]),
            (common::RIGHT_SHOULDER, [-0.2, 1.45, 0.0]),
            (common::LEFT_ELBOW, [0.25, 1.15, 0.0]),
            (common::RIGHT_ELBOW, [-0.25, 1.15, 0.0]),
            (common::LEFT_HAND, [0.25, 0.9, 0.0]),
            (common::RIGHT_HAND, [-0.25, 0.9, 0.0]),
            (common::LEFT_HIP, [0.1, 0.95, 0.0]),
            (common::RIGHT_HIP, [-0.1, 0.95, 0.0]),
            (common::LEFT_KNEE, [0.1, 0.5, 0.0]),
            (common::RIGHT_KNEE, [-0.1, 0.5, 0.0]),
        ];
        for (j, p) in joints {
            frame.row_mut(j).assign(&ndarray::arr1(&p));
        }
        let model = skeleton_body_model_frame(frame.view(), Layout::Common13).unwrap();
        assert_eq!(model.len(), 11);
        assert!(model[0].abs() < 1e-12 && model[3].abs() < 1e-12 && model[6].abs() < 1e-12);
        assert!(model[9].abs() < 1e-12 && model[10].abs() < 1e-12);
        // Bend the upper body forward (+z) by moving every upper joint: the upper slope grows.
        let mut bent = frame.clone();
        for j in UPPER {
            bent[[j, 2]] += 0.5;
        }
        let bent_model = skeleton_body_model_frame(bent.view(), Layout::Common13).unwrap();
        assert!(bent_model[9] > 0.5, "{}", bent_model[9]);
        let seq = SkeletonSequence::new(
            Layout::Common13,
            Array3::from_shape_fn((2, 13, 3), |(_, j, k)| frame[[j, k]]),
            None,
        )
        .unwrap();
        assert_eq!(skeleton_body_model(&seq).unwrap().dim(), (2, 11));
    }
}
