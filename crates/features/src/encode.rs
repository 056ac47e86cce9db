//! Pose and motion encodings: the common 13-joint body, hip-relative poses (the chapter's 39 values), optional
//! scale normalisation by torso length, and motion as differences of consecutive frames.
//!
//! Every encoding has a per-frame form ([`hip_relative_frame`]) used by live streams and a per-sequence form
//! built on it, so training and inference compute the same numbers.

use ndarray::{Array1, Array2, Array3, ArrayView2, Axis, Slice};
use serde::{Deserialize, Serialize};

use crate::error::{FeatureError, Result};
use crate::layout::{common, Layout, COMMON13};
use crate::nd::{rows, span};
use crate::skeleton::{check_frame, SkeletonSequence};

/// Number of values of a hip-relative pose: 13 joints x (x, y, z).
pub const POSE_DIM: usize = 3 * COMMON13.len();

/// Number of values of a hip-relative pose with the feet ([`recognition_joints_with_feet`]): the 13
/// common joints, then the left and the right foot.
pub const FEET_POSE_DIM: usize = POSE_DIM + 6;

/// Torso lengths below this (in the sequence's units) cannot be normalised by.
const MIN_TORSO_LENGTH: f64 = 1e-9;

/// Scale normalisation of hip-relative poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PoseScaling {
    /// Keep the sequence's units (the chapter's encoding).
    #[default]
    None,
    /// Divide each frame by its torso length, the distance from the neck to the hip centre, so bodies of
    /// different size (and sensors in different units) give comparable poses. Per frame, so that a stream
    /// is normalised exactly as a recording.
    TorsoLength,
}

/// Selects the 13 common joints of any layout (table in [`crate::layout`]).
///
/// Output: layout [`Layout::Common13`], positions `(frames, 13, 3)` in the input's units, confidences (if any)
/// `(frames, 13)`.
pub fn to_common13(seq: &SkeletonSequence) -> SkeletonSequence {
    let map = seq.layout().to_common13();
    let positions = seq.positions().select(Axis(1), map);
    let confidence = seq.confidence().map(|c| c.select(Axis(1), map));
    // Selecting joints of a valid sequence gives a valid sequence.
    SkeletonSequence::new(Layout::Common13, positions, confidence)
        .expect("a selection of a valid sequence's joints is valid")
}

/// Hip centre of each frame: the mean of the two hips. Shape `(frames, 3)`.
pub fn hip_centres(seq: &SkeletonSequence) -> Array2<f64> {
    let map = seq.layout().to_common13();
    let p = seq.positions();
    let left = p.index_axis(Axis(1), map[common::LEFT_HIP]);
    let right = p.index_axis(Axis(1), map[common::RIGHT_HIP]);
    (&left + &right) * 0.5
}

/// Torso length of one frame `(joints, 3)` of `layout`: distance from the neck to the hip centre.
pub fn torso_length(frame: ArrayView2<'_, f64>, layout: Layout) -> Result<f64> {
    check_frame(layout, &frame, "frame")?;
    let map = layout.to_common13();
    let hip = (&frame.row(map[common::LEFT_HIP]) + &frame.row(map[common::RIGHT_HIP])) * 0.5;
    let d = &frame.row(map[common::NECK]) - &hip;
    Ok(d.dot(&d).sqrt())
}

/// Hip-relative pose of one frame: positions `(joints, 3)` of `layout` -> 39 values, the 13 common joints in
/// [`COMMON13`] order, each `x, y, z` minus the hip centre (mean of the two hips), so the hip centre is the
/// origin. With [`PoseScaling::TorsoLength`] the values are divided by the torso length (unitless).
///
/// Errors: wrong shape or non-finite values; [`FeatureError::DegenerateTorso`] when scaling by a torso
/// shorter than 1e-9.
pub fn hip_relative_frame(
    frame: ArrayView2<'_, f64>,
    layout: Layout,
    scaling: PoseScaling,
) -> Result<Array1<f64>> {
    check_frame(layout, &frame, "frame")?;
    let map = layout.to_common13();
    let hip = (&frame.row(map[common::LEFT_HIP]) + &frame.row(map[common::RIGHT_HIP])) * 0.5;
    let mut out = Array1::zeros(POSE_DIM);
    for (i, &joint) in map.iter().enumerate() {
        let rel = &frame.row(joint) - &hip;
        out.slice_axis_mut(Axis(0), Slice::from(3 * i..3 * i + 3))
            .assign(&rel);
    }
    if scaling == PoseScaling::TorsoLength {
        let neck = span(&out, 3 * common::NECK..3 * common::NECK + 3);
        let length = neck.dot(&neck).sqrt();
        if length < MIN_TORSO_LENGTH {
            return Err(FeatureError::DegenerateTorso { frame: 0, length });
        }
        out /= length;
    }
    Ok(out)
}

/// Hip-relative poses of a sequence (any layout): shape `(frames, 39)`, row `t` = [`hip_relative_frame`] of
/// frame `t`. Columns `3i, 3i+1, 3i+2` are `x, y, z` of common joint `i`.
pub fn hip_relative(seq: &SkeletonSequence, scaling: PoseScaling) -> Result<Array2<f64>> {
    let mut out = Array2::zeros((seq.frames(), POSE_DIM));
    for t in 0..seq.frames() {
        let frame = seq.positions().index_axis(Axis(0), t);
        let pose = hip_relative_frame(frame, seq.layout(), scaling).map_err(|e| match e {
            FeatureError::DegenerateTorso { length, .. } => {
                FeatureError::DegenerateTorso { frame: t, length }
            }
            other => other,
        })?;
        out.row_mut(t).assign(&pose);
    }
    Ok(out)
}

/// The recognition protocols' joint encoding: missing joints filled by [`crate::missing::RECOGNITION`],
/// then [`hip_relative`] without scaling, `(frames, 39)`.
pub fn recognition_joints(seq: &SkeletonSequence) -> Result<Array2<f64>> {
    let filled = crate::missing::fill_missing(seq, &crate::missing::RECOGNITION)?;
    hip_relative(&filled, PoseScaling::None)
}

/// [`recognition_joints`] with both feet appended, `(frames, 45)`: the 39 values, then the left and
/// the right foot ([`Layout::feet`]: the ankles where the layout has them), relative to the same hip
/// centre, missing values filled by the same policy. The 13 common joints keep their places, so
/// everything that reads them (the torso scaling, the head-relative hands, the mirror) reads these
/// frames too. An error for a layout without feet.
pub fn recognition_joints_with_feet(seq: &SkeletonSequence) -> Result<Array2<f64>> {
    let layout = seq.layout();
    layout.feet().ok_or(FeatureError::NoFeet { layout })?;
    let filled = crate::missing::fill_missing(seq, &crate::missing::RECOGNITION)?;
    let mut out = Array2::zeros((seq.frames(), FEET_POSE_DIM));
    for (t, mut row) in out.outer_iter_mut().enumerate() {
        let frame = filled.positions().index_axis(Axis(0), t);
        row.assign(&recognition_frame(frame, layout, true)?);
    }
    Ok(out)
}

/// One frame as a recognition model reads it: [`hip_relative_frame`] (unscaled), with both feet
/// appended relative to the same hip centre when `with_feet`. [`recognition_joints_with_feet`] is this
/// on every frame after the hold-last fill (which a live frame, without the frames before, skips).
pub fn recognition_frame(
    frame: ArrayView2<'_, f64>,
    layout: Layout,
    with_feet: bool,
) -> Result<Array1<f64>> {
    let pose = hip_relative_frame(frame, layout, PoseScaling::None)?;
    if !with_feet {
        return Ok(pose);
    }
    let [left, right] = layout.feet().ok_or(FeatureError::NoFeet { layout })?;
    let map = layout.to_common13();
    let hip = (&frame.row(map[common::LEFT_HIP]) + &frame.row(map[common::RIGHT_HIP])) * 0.5;
    let mut out = Array1::zeros(FEET_POSE_DIM);
    out.slice_mut(ndarray::s![..POSE_DIM]).assign(&pose);
    for (k, foot) in [left, right].into_iter().enumerate() {
        for c in 0..3 {
            out[POSE_DIM + 3 * k + c] = frame[[foot, c]] - hip[c];
        }
    }
    Ok(out)
}

/// Motion: differences of consecutive rows. Input `(frames, dims)`, output `(frames - 1, dims)` (zero rows for
/// fewer than two frames), row `i` = `x[i + 1] - x[i]`. Output row `i` is thus aligned with input frame `i + 1`
/// (the chapter's M_t = P_t - P_{t-1}); pair it with rows `1..` of the poses, as [`pose_and_motion`] does.
pub fn motion(poses: ArrayView2<'_, f64>) -> Array2<f64> {
    let frames = poses.nrows();
    if frames < 2 {
        return Array2::zeros((0, poses.ncols()));
    }
    &rows(&poses, 1..frames) - &rows(&poses, 0..frames - 1)
}

/// Poses and motion aligned frame by frame: `(poses[1..], motion(poses))`, both `(frames - 1, dims)`.
pub fn pose_and_motion(poses: ArrayView2<'_, f64>) -> (Array2<f64>, Array2<f64>) {
    let m = motion(poses);
    let p = if poses.nrows() < 2 {
        Array2::zeros((0, poses.ncols()))
    } else {
        rows(&poses, 1..poses.nrows()).to_owned()
    };
    (p, m)
}

/// Converts hip-relative rows `(frames, 39)` back to common-body positions `(frames, 13, 3)` (hip centre at
/// the origin), e.g. to draw a network's weight vector as a skeleton.
pub fn pose_rows_to_positions(poses: ArrayView2<'_, f64>) -> Result<Array3<f64>> {
    if poses.ncols() != POSE_DIM {
        return Err(FeatureError::BadShape {
            what: "poses",
            expected: format!("(frames, {POSE_DIM})"),
            got: poses.shape().to_vec(),
        });
    }
    let frames = poses.nrows();
    let data: Vec<f64> = poses.iter().copied().collect();
    Ok(Array3::from_shape_vec((frames, 13, 3), data).expect("39 = 13 x 3"))
}

/// The left-right mirror image of a 39-value hip-relative joint sequence (or a 45-value one with the
/// feet): x negated (a reflection of the scene in the camera's y-z plane) and the left and right joints
/// swapped, so a right-handed performance becomes a left-handed one (CAD-60 has one left-handed person).
/// Other widths are returned unchanged.
pub fn mirrored(poses: &Array2<f64>) -> Array2<f64> {
    // COMMON13: head, neck, torso, l-shoulder, l-elbow, l-hand, r-shoulder, r-elbow, r-hand, l-hip, l-knee,
    // r-hip, r-knee; then, with the feet, l-foot, r-foot.
    const SWAP: [usize; 15] = [0, 1, 2, 6, 7, 8, 3, 4, 5, 11, 12, 9, 10, 14, 13];
    let joints = match poses.ncols() {
        POSE_DIM => 13,
        FEET_POSE_DIM => 15,
        _ => return poses.clone(),
    };
    let swap = &SWAP[..joints];
    let mut out = Array2::zeros(poses.raw_dim());
    for (t, row) in poses.outer_iter().enumerate() {
        for (j, &src) in swap.iter().enumerate() {
            out[[t, 3 * j]] = -row[3 * src];
            out[[t, 3 * j + 1]] = row[3 * src + 1];
            out[[t, 3 * j + 2]] = row[3 * src + 2];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirroring_swaps_sides_negates_x_and_is_an_involution() {
        use crate::synth::{generate, Action, SynthConfig};
        let config = SynthConfig::single(Layout::Cad60, Action::ALL[0], 3);
        let s = generate(&config).unwrap().remove(0).skeleton;
        let poses = hip_relative(&s, PoseScaling::None).unwrap();
        let m = mirrored(&poses);
        // Left hand (5) of the mirror is the right hand (8) of the original, x negated.
        assert_eq!(m[[0, 15]], -poses[[0, 24]]);
        assert_eq!(m[[0, 16]], poses[[0, 25]]);
        assert_eq!(m[[0, 17]], poses[[0, 26]]);
        assert_eq!(m[[0, 0]], -poses[[0, 0]]);
        assert_ne!(m, poses);
        assert_eq!(mirrored(&m), poses);
    }

    #[test]
    fn the_feet_follow_the_common_joints_relative_to_the_hip_centre_and_swap_in_the_mirror() {
        use crate::synth::{generate, Action, SynthConfig};
        for layout in [
            Layout::Cad60,
            Layout::MsrAction3d,
            Layout::KinectV1,
            Layout::UiPrmd,
        ] {
            let config = SynthConfig::single(layout, Action::ALL[0], 3);
            let s = generate(&config).unwrap().remove(0).skeleton;
            let with = recognition_joints_with_feet(&s).unwrap();
            let without = recognition_joints(&s).unwrap();
            assert_eq!(with.ncols(), FEET_POSE_DIM);
            assert_eq!(with.slice(ndarray::s![.., ..POSE_DIM]), without);
            let [l, r] = layout.feet().unwrap();
            let map = layout.to_common13();
            let p = s.positions();
            for c in 0..3 {
                let hip =
                    0.5 * (p[[2, map[common::LEFT_HIP], c]] + p[[2, map[common::RIGHT_HIP], c]]);
                assert!((with[[2, POSE_DIM + c]] - (p[[2, l, c]] - hip)).abs() < 1e-12);
                assert!((with[[2, POSE_DIM + 3 + c]] - (p[[2, r, c]] - hip)).abs() < 1e-12);
            }
            // The left foot sits below the left hip: lower than the hip centre.
            assert!(with[[2, POSE_DIM + 1]] < with[[2, 3 * common::LEFT_HIP + 1]]);
            let m = mirrored(&with);
            assert_eq!(m[[1, POSE_DIM]], -with[[1, POSE_DIM + 3]]);
            assert_eq!(m[[1, POSE_DIM + 4]], with[[1, POSE_DIM + 1]]);
            assert_eq!(m.slice(ndarray::s![.., ..POSE_DIM]), mirrored(&without));
            assert_eq!(mirrored(&m), with);
            let live = recognition_frame(p.index_axis(Axis(0), 2), layout, true).unwrap();
            assert_eq!(live.view(), with.row(2));
            let plain = recognition_frame(p.index_axis(Axis(0), 2), layout, false).unwrap();
            assert_eq!(plain.view(), without.row(2));
        }
        let common = Array3::zeros((2, 13, 3));
        let s = SkeletonSequence::new(Layout::Common13, common, None).unwrap();
        assert!(matches!(
            recognition_joints_with_feet(&s),
            Err(FeatureError::NoFeet {
                layout: Layout::Common13
            })
        ));
    }

    fn cad60_frame_sequence(frames: usize) -> SkeletonSequence {
        let mut positions = Array3::zeros((frames, 15, 3));
        for t in 0..frames {
            for j in 0..15 {
                for c in 0..3 {
                    positions[[t, j, c]] = (j * 3 + c) as f64 * 0.1 + t as f64;
                }
            }
        }
        SkeletonSequence::new(Layout::Cad60, positions, None).unwrap()
    }

    #[test]
    fn hip_relative_puts_the_hip_centre_at_the_origin() {
        let seq = cad60_frame_sequence(3);
        for scaling in [PoseScaling::None, PoseScaling::TorsoLength] {
            let poses = hip_relative(&seq, scaling).unwrap();
            assert_eq!(poses.dim(), (3, 39));
            for row in poses.rows() {
                for c in 0..3 {
                    let hip =
                        (row[3 * common::LEFT_HIP + c] + row[3 * common::RIGHT_HIP + c]) / 2.0;
                    assert!(hip.abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn hip_relative_uses_the_common_order() {
        let seq = cad60_frame_sequence(1);
        let poses = hip_relative(&seq, PoseScaling::None).unwrap();
        let frame = seq.frame(0).unwrap();
        let hip = (&frame.row(7) + &frame.row(9)) * 0.5;
        // Common joint 5 (left hand) is CAD-60 joint 11.
        for c in 0..3 {
            assert!((poses[[0, 15 + c]] - (frame[[11, c]] - hip[c])).abs() < 1e-12);
        }
    }

    #[test]
    fn torso_scaling_gives_unit_neck_distance() {
        let seq = cad60_frame_sequence(2);
        let poses = hip_relative(&seq, PoseScaling::TorsoLength).unwrap();
        for row in poses.rows() {
            let n = span(&row, 3..6);
            assert!((n.dot(&n).sqrt() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn degenerate_torso_is_an_error() {
        let seq = SkeletonSequence::new(Layout::Common13, Array3::zeros((2, 13, 3)), None).unwrap();
        assert!(matches!(
            hip_relative(&seq, PoseScaling::TorsoLength),
            Err(FeatureError::DegenerateTorso { frame: 0, .. })
        ));
    }

    #[test]
    fn motion_of_a_still_pose_is_zero_and_of_a_ramp_is_constant() {
        let still = Array2::from_shape_fn((5, 39), |(_, j)| j as f64);
        let m = motion(still.view());
        assert_eq!(m.dim(), (4, 39));
        assert!(m.iter().all(|&v| v == 0.0));
        let ramp = Array2::from_shape_fn((4, 2), |(t, j)| (t * (j + 1)) as f64);
        let m = motion(ramp.view());
        assert_eq!(m, ndarray::array![[1.0, 2.0], [1.0, 2.0], [1.0, 2.0]]);
        assert_eq!(motion(Array2::<f64>::zeros((1, 3)).view()).dim(), (0, 3));
        let (p, m) = pose_and_motion(ramp.view());
        assert_eq!(p.row(0), ramp.row(1));
        assert_eq!(p.dim(), m.dim());
    }

    #[test]
    fn to_common13_selects_mapped_joints() {
        let seq = cad60_frame_sequence(2);
        let common = to_common13(&seq);
        assert_eq!(common.layout(), Layout::Common13);
        assert_eq!(common.positions().dim(), (2, 13, 3));
        assert_eq!(common.positions()[[1, 5, 2]], seq.positions()[[1, 11, 2]]);
        // Hip-relative of the common body equals hip-relative of the original.
        assert_eq!(
            hip_relative(&common, PoseScaling::None).unwrap(),
            hip_relative(&seq, PoseScaling::None).unwrap()
        );
        let back =
            pose_rows_to_positions(hip_relative(&seq, PoseScaling::None).unwrap().view()).unwrap();
        assert_eq!(back.dim(), (2, 13, 3));
    }

    #[test]
    fn frame_of_wrong_shape_is_an_error() {
        let frame = Array2::<f64>::zeros((14, 3));
        assert!(hip_relative_frame(frame.view(), Layout::Cad60, PoseScaling::None).is_err());
        assert!(torso_length(frame.view(), Layout::Cad60).is_err());
    }
}
