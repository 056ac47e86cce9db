//! A validated skeleton sequence: joint positions over time in a named layout, with optional confidences.

use ndarray::{Array2, Array3, ArrayView2, Axis, Slice};
use serde::{Deserialize, Serialize};

use crate::error::{FeatureError, Result};
use crate::layout::Layout;
use crate::nd::point_mut;

/// Joint positions over time.
///
/// - `positions`: shape `(frames, joints, 3)`, joint order of `layout`, coordinates `x, y, z` in the units of the
///   source (metres for the synthetic data and most sensors, millimetres in raw CAD-60, centimetres in
///   UI-PRMD), y up. Every value is finite.
/// - `confidence`: optional, shape `(frames, joints)`, values in `[0, 1]`; 0 means the sensor lost the joint
///   (its position is then meaningless, see [`crate::missing`]).
///
/// Fields are private so an invalid sequence cannot exist; build one with [`SkeletonSequence::new`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SkeletonSequence {
    layout: Layout,
    positions: Array3<f64>,
    confidence: Option<Array2<f64>>,
}

impl SkeletonSequence {
    /// Checks and wraps positions `(frames, joints, 3)` and optional confidences `(frames, joints)`.
    ///
    /// Errors: [`FeatureError::BadShape`] for a last axis other than 3 or a confidence array of another shape,
    /// [`FeatureError::JointCountMismatch`] when `joints` is not the layout's joint count,
    /// [`FeatureError::NonFinite`] for a NaN or infinite coordinate, [`FeatureError::ConfidenceOutOfRange`].
    /// Zero frames is allowed (an empty sequence).
    pub fn new(
        layout: Layout,
        positions: Array3<f64>,
        confidence: Option<Array2<f64>>,
    ) -> Result<Self> {
        let (frames, joints, coords) = positions.dim();
        if coords != 3 {
            return Err(FeatureError::BadShape {
                what: "positions",
                expected: format!("(frames, {}, 3)", layout.joint_count()),
                got: positions.shape().to_vec(),
            });
        }
        if joints != layout.joint_count() {
            return Err(FeatureError::JointCountMismatch {
                layout,
                expected: layout.joint_count(),
                got: joints,
            });
        }
        for ((frame, joint, _), &value) in positions.indexed_iter() {
            if !value.is_finite() {
                return Err(FeatureError::NonFinite {
                    what: "positions",
                    frame,
                    joint,
                    value,
                });
            }
        }
        if let Some(conf) = &confidence {
            if conf.dim() != (frames, joints) {
                return Err(FeatureError::BadShape {
                    what: "confidence",
                    expected: format!("({frames}, {joints})"),
                    got: conf.shape().to_vec(),
                });
            }
            for ((frame, joint), &value) in conf.indexed_iter() {
                if !(0.0..=1.0).contains(&value) {
                    return Err(FeatureError::ConfidenceOutOfRange {
                        frame,
                        joint,
                        value,
                    });
                }
            }
        }
        Ok(SkeletonSequence {
            layout,
            positions,
            confidence,
        })
    }

    /// Builds a sequence from positions in which a lost joint is marked by NaN in any of its coordinates
    /// (as some converters write): such a joint gets confidence 0 and position 0, every other joint
    /// confidence 1. Infinite values are still an error.
    pub fn from_positions_with_nan_gaps(
        layout: Layout,
        mut positions: Array3<f64>,
    ) -> Result<Self> {
        let (frames, joints, coords) = positions.dim();
        let mut confidence = Array2::<f64>::ones((frames, joints));
        if coords == 3 {
            for frame in 0..frames {
                for joint in 0..joints {
                    let mut point = point_mut(&mut positions, frame, joint);
                    if point.iter().any(|v| v.is_nan()) {
                        point.fill(0.0);
                        confidence[[frame, joint]] = 0.0;
                    }
                }
            }
        }
        SkeletonSequence::new(layout, positions, Some(confidence))
    }

    /// The joint layout.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// Positions, shape `(frames, joints, 3)`.
    pub fn positions(&self) -> &Array3<f64> {
        &self.positions
    }

    /// Confidences, shape `(frames, joints)`, if the source has them.
    pub fn confidence(&self) -> Option<&Array2<f64>> {
        self.confidence.as_ref()
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.positions.len_of(Axis(0))
    }

    /// Whether the sequence has no frames.
    pub fn is_empty(&self) -> bool {
        self.frames() == 0
    }

    /// The positions of one frame, shape `(joints, 3)`, or `None` past the end.
    pub fn frame(&self, index: usize) -> Option<ArrayView2<'_, f64>> {
        (index < self.frames()).then(|| self.positions.index_axis(Axis(0), index))
    }

    /// Takes the parts apart: `(layout, positions, confidence)`.
    pub fn into_parts(self) -> (Layout, Array3<f64>, Option<Array2<f64>>) {
        (self.layout, self.positions, self.confidence)
    }

    /// Frames `start..end` (clamped to the sequence) as a new sequence.
    pub fn slice_frames(&self, start: usize, end: usize) -> SkeletonSequence {
        let end = end.min(self.frames());
        let start = start.min(end);
        SkeletonSequence {
            layout: self.layout,
            positions: self
                .positions
                .slice_axis(Axis(0), Slice::from(start..end))
                .to_owned(),
            confidence: self
                .confidence
                .as_ref()
                .map(|c| c.slice_axis(Axis(0), Slice::from(start..end)).to_owned()),
        }
    }
}

/// Checks that a single frame is `(joints, 3)` for `layout` with finite values.
pub(crate) fn check_frame(
    layout: Layout,
    frame: &ArrayView2<'_, f64>,
    what: &'static str,
) -> Result<()> {
    if frame.ncols() != 3 || frame.nrows() != layout.joint_count() {
        return Err(FeatureError::BadShape {
            what,
            expected: format!("({}, 3)", layout.joint_count()),
            got: frame.shape().to_vec(),
        });
    }
    for ((joint, _), &value) in frame.indexed_iter() {
        if !value.is_finite() {
            return Err(FeatureError::NonFinite {
                what,
                frame: 0,
                joint,
                value,
            });
        }
    }
    Ok(())
}

/// `frames` frames of `seq` evenly spaced in time, first to last (nearest frame; one frame: the first).
pub fn resample(seq: &SkeletonSequence, frames: usize) -> Result<SkeletonSequence> {
    let n = seq.frames();
    let index: Vec<usize> = (0..frames)
        .map(|i| {
            if frames == 1 {
                0
            } else {
                ((i as f64) * (n - 1) as f64 / (frames - 1) as f64).round() as usize
            }
        })
        .collect();
    let positions = seq.positions().select(Axis(0), &index);
    let confidence = seq.confidence().map(|c| c.select(Axis(0), &index));
    SkeletonSequence::new(seq.layout(), positions, confidence)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_a_valid_sequence() {
        let seq = SkeletonSequence::new(
            Layout::Cad60,
            Array3::zeros((4, 15, 3)),
            Some(Array2::ones((4, 15))),
        );
        let seq = seq.unwrap();
        assert_eq!(seq.frames(), 4);
        assert_eq!(seq.frame(3).unwrap().dim(), (15, 3));
        assert!(seq.frame(4).is_none());
    }

    #[test]
    fn rejects_wrong_joint_count_coords_and_confidence_shape() {
        assert!(matches!(
            SkeletonSequence::new(Layout::Cad60, Array3::zeros((4, 20, 3)), None),
            Err(FeatureError::JointCountMismatch {
                expected: 15,
                got: 20,
                ..
            })
        ));
        assert!(matches!(
            SkeletonSequence::new(Layout::Cad60, Array3::zeros((4, 15, 2)), None),
            Err(FeatureError::BadShape { .. })
        ));
        assert!(matches!(
            SkeletonSequence::new(
                Layout::Cad60,
                Array3::zeros((4, 15, 3)),
                Some(Array2::ones((3, 15)))
            ),
            Err(FeatureError::BadShape { .. })
        ));
    }

    #[test]
    fn rejects_non_finite_and_bad_confidence() {
        let mut positions = Array3::zeros((2, 13, 3));
        positions[[1, 4, 2]] = f64::INFINITY;
        assert!(matches!(
            SkeletonSequence::new(Layout::Common13, positions, None),
            Err(FeatureError::NonFinite {
                frame: 1,
                joint: 4,
                ..
            })
        ));
        let mut conf = Array2::ones((2, 13));
        conf[[0, 0]] = 1.5;
        assert!(matches!(
            SkeletonSequence::new(Layout::Common13, Array3::zeros((2, 13, 3)), Some(conf)),
            Err(FeatureError::ConfidenceOutOfRange { .. })
        ));
    }

    #[test]
    fn nan_gaps_become_zero_confidence() {
        let mut positions = Array3::ones((2, 13, 3));
        positions[[1, 4, 0]] = f64::NAN;
        let seq =
            SkeletonSequence::from_positions_with_nan_gaps(Layout::Common13, positions).unwrap();
        let conf = seq.confidence().unwrap();
        assert_eq!(conf[[1, 4]], 0.0);
        assert_eq!(conf[[1, 3]], 1.0);
        assert_eq!(seq.positions()[[1, 4, 1]], 0.0);
    }
}
