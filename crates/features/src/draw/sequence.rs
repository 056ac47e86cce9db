//! A recorded sequence drawn for people to look at (`bench-eval render`): skeletons prepared for drawing
//! (metres, missing joints filled, the sensor's frame turned to the drawing convention), frames drawn at
//! one scale, image frames, strips of panels.
//!
//! - Skeletons in metres, orthographic, one scale for every frame drawn (fitted to all the frames drawn, so
//!   that motion shows as motion; the panels of a strip are each centred horizontally on their pose), bones
//!   of the person's left side blue, right side orange, midline grey.
//! - Front view = as seen from the sensor. Sensor data with the body in front of a sensor at the origin
//!   (mean depth `z > 0`: CAD-60, MSR Action3D, UTKinect, Kinect v2) has the person facing `-z`; [`prepare`]
//!   turns it 180 degrees about the vertical axis (`x -> -x`, `z -> -z`) into the convention of
//!   [`View`] (person facing `+z`). UI-PRMD (waist at `z` about -2.4 m) and the synthetic data already face
//!   `+z` and are drawn as they are.
//! - Missing joints (confidence below [`CONFIDENCE_THRESHOLD`]) are filled by the project's policy
//!   ([`crate::missing`], linear interpolation between the good frames around the gap, holding at the ends)
//!   before drawing, and their dots are drawn light grey in the frames where they were filled. A joint never
//!   seen in the whole sequence is put on its parent joint (its bone shrinks to a dot), so that it cannot pull
//!   the picture towards the sensor's origin.
//! - Image frames (masks, grey frames) are drawn as their pixels (masks white on black), resized when asked.

use image::{Rgb, RgbImage};
use ndarray::{Array2, Array3, ArrayView2, Axis};

use super::{Canvas, PoseStyle};
use crate::error::{FeatureError, Result};
use crate::layout::Layout;
use crate::missing::{fill_missing, MissingJointPolicy, MissingJoints, UnseenJoint};
use crate::projection::{BoundingBox, Projection, View};
use crate::skeleton::SkeletonSequence;

/// Default drawing size in pixels (one panel of a strip).
pub const DEFAULT_SIZE: (u32, u32) = (320, 320);

/// The largest width or height accepted (a strip may be several panels wide).
pub const MAX_SIDE: u32 = 4096;

/// The confidence below which a joint counts as missing.
pub const CONFIDENCE_THRESHOLD: f64 = 0.5;

/// The background of skeleton drawings.
pub const WHITE: Rgb<u8> = Rgb([255, 255, 255]);

/// The dot colour of joints filled by the missing-joint policy.
const FILLED_COLOUR: [u8; 3] = [190, 190, 190];

/// Free pixels around the drawing.
const MARGIN: f64 = 12.0;

/// Positions prepared for drawing: metres, missing joints filled, turned to face `+z`, and which joint
/// positions were filled `(frames, joints)`.
#[derive(Debug)]
pub struct Prepared {
    /// The sequence to draw.
    pub skeleton: SkeletonSequence,
    /// `true` where the missing-joint policy replaced a position.
    pub filled: Array2<bool>,
}

/// Prepares the sequence `file` (its name in errors) for drawing (see the module documentation): positions
/// `(frames, joints, 3)` of `layout` in metres, with their confidences if any; the missing-joint policy
/// applied (interpolation, threshold [`CONFIDENCE_THRESHOLD`]; never-seen joints put on their parent), and
/// sensor-frame data turned to face `+z` when `turn_sensor_frame` and the body's mean depth is positive.
pub fn prepare(
    file: &str,
    layout: Layout,
    positions: Array3<f64>,
    confidence: Option<&Array2<f64>>,
    turn_sensor_frame: bool,
) -> Result<Prepared> {
    let frames = positions.shape()[0];
    if frames == 0 {
        return Err(FeatureError::NoFrames { name: file.into() });
    }
    let mut positions = positions;
    let joints = layout.joint_count();
    let mut filled = Array2::from_elem((frames, joints), false);
    let mut never_seen = vec![false; joints];
    if let Some(conf) = confidence {
        // Checks the shapes (confidence `(frames, joints)`) and values before anything is indexed.
        let raw = SkeletonSequence::new(layout, positions, Some(conf.clone()))
            .map_err(|e| FeatureError::named(file, "invalid positions or confidences", e))?;
        never_seen = conf
            .columns()
            .into_iter()
            .map(|c| c.iter().all(|&v| v < CONFIDENCE_THRESHOLD))
            .collect();
        if never_seen.iter().all(|&n| n) {
            return Err(FeatureError::NothingSeen {
                name: file.into(),
                threshold: CONFIDENCE_THRESHOLD,
            });
        }
        filled = conf.mapv(|c| c < CONFIDENCE_THRESHOLD);
        let config = MissingJoints {
            policy: MissingJointPolicy::Interpolate,
            confidence_threshold: CONFIDENCE_THRESHOLD,
            unseen: UnseenJoint::Keep,
        };
        positions = fill_missing(&raw, &config)
            .map_err(|e| FeatureError::named(file, "filling missing joints", e))?
            .into_parts()
            .1;
        // Never-seen joints: onto the nearest seen ancestor (parents precede children), else the nearest seen
        // descendant is not looked for; a root never seen takes the first seen joint.
        let parents = layout.parents();
        let fallback = never_seen.iter().position(|&n| !n).unwrap_or(0);
        for j in 0..joints {
            if !never_seen[j] {
                continue;
            }
            let mut anchor = parents[j];
            while let Some(a) = anchor {
                if !never_seen[a] {
                    break;
                }
                anchor = parents[a];
            }
            let anchor = anchor.unwrap_or(fallback);
            for t in 0..frames {
                for k in 0..3 {
                    positions[[t, j, k]] = positions[[t, anchor, k]];
                }
            }
        }
    }
    if turn_sensor_frame {
        let mean_z = positions.index_axis(Axis(2), 2).mean().unwrap_or(0.0);
        if mean_z > 0.0 {
            positions.index_axis_mut(Axis(2), 0).mapv_inplace(|v| -v);
            positions.index_axis_mut(Axis(2), 2).mapv_inplace(|v| -v);
        }
    }
    let skeleton = SkeletonSequence::new(layout, positions, None)
        .map_err(|e| FeatureError::named(file, "invalid positions", e))?;
    Ok(Prepared { skeleton, filled })
}

/// Draws the frames `picks`, all at one scale. With `recentre` (strips) each panel is centred horizontally on
/// its own pose, heights staying comparable; otherwise (GIFs) one box holds every frame drawn, so that a
/// person walking about moves in the picture. Never the whole sequence's box: a long take in which the
/// person walks about would shrink every pose to a few pixels.
pub fn draw_skeleton_frames(
    prepared: &Prepared,
    picks: &[usize],
    view: View,
    (width, height): (u32, u32),
    recentre: bool,
) -> Result<Vec<RgbImage>> {
    let skeleton = &prepared.skeleton;
    let layout = skeleton.layout();
    let boxes = picks
        .iter()
        .map(|&t| BoundingBox::of_points(skeleton.positions().index_axis(Axis(0), t), view))
        .collect::<Result<Vec<_>>>()?;
    let union = boxes
        .iter()
        .copied()
        .reduce(BoundingBox::union)
        .ok_or(FeatureError::NothingToDraw)?;
    let widest = boxes.iter().map(|b| b.max_h - b.min_h).fold(0.0, f64::max);
    let margin = MARGIN.min(f64::from(width.min(height)) / 4.0);
    let base = PoseStyle::by_side(layout);
    picks
        .iter()
        .zip(&boxes)
        .map(|(&t, own)| {
            let bbox = if recentre {
                let centre = (own.min_h + own.max_h) / 2.0;
                BoundingBox {
                    min_h: centre - widest / 2.0,
                    max_h: centre + widest / 2.0,
                    ..union
                }
            } else {
                union
            };
            let projection = Projection::fit(bbox, view, width, height, margin)?;
            let mut style = base.clone();
            for j in 0..layout.joint_count() {
                if prepared.filled[[t, j]] {
                    style.joint_colours[j] = FILLED_COLOUR;
                }
            }
            let mut canvas = Canvas::new(projection, WHITE);
            canvas.draw_pose(skeleton.positions().index_axis(Axis(0), t), layout, &style)?;
            Ok(canvas.into_image())
        })
        .collect()
}

/// One frame `(height, width)` of an image sequence named `id` as a picture: masks (0/1) white on black,
/// grey frames as they are, resized (nearest neighbour) to `size` when it is given and differs.
pub fn image_frame(
    id: &str,
    frame: ArrayView2<'_, u8>,
    size: Option<(u32, u32)>,
) -> Result<RgbImage> {
    let (h, w) = frame.dim();
    let max = frame.iter().copied().max().unwrap_or(0);
    // Masks are 0/1: draw them white on black; grey frames as they are.
    let scale = if max <= 1 { 255u8 } else { 1 };
    let (Ok(w32), Ok(h32)) = (u32::try_from(w), u32::try_from(h)) else {
        return Err(FeatureError::FrameTooLarge {
            name: id.into(),
            width: w,
            height: h,
        });
    };
    let mut image = RgbImage::new(w32, h32);
    for ((r, c), &v) in frame.indexed_iter() {
        let g = v.saturating_mul(scale);
        image.put_pixel(c as u32, r as u32, Rgb([g, g, g]));
    }
    Ok(match size {
        Some((tw, th)) if (tw, th) != (w32, h32) => {
            image::imageops::resize(&image, tw, th, image::imageops::FilterType::Nearest)
        }
        _ => image,
    })
}

/// The panels side by side on a white background, each as wide as the first (at most 8 x [`MAX_SIDE`]
/// pixels in all).
pub fn side_by_side(panels: &[RgbImage]) -> Result<RgbImage> {
    let Some(first) = panels.first() else {
        return Err(FeatureError::NothingToDraw);
    };
    let (w, h) = first.dimensions();
    let total = u32::try_from(panels.len())
        .ok()
        .and_then(|n| n.checked_mul(w))
        .filter(|&t| t <= 8 * MAX_SIDE)
        .ok_or(FeatureError::StripTooWide {
            panels: panels.len(),
            width: w,
        })?;
    let mut strip = RgbImage::from_pixel(total, h, WHITE);
    for (k, panel) in panels.iter().enumerate() {
        image::imageops::replace(&mut strip, panel, i64::from(w) * k as i64, 0);
    }
    Ok(strip)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A CAD-60 person standing 2 m in front of the sensor, facing it (person's left at -x), metres.
    const STANDING: [[f64; 3]; 15] = [
        [0.0, 0.7, 2.0],    // head
        [0.0, 0.5, 2.0],    // neck
        [0.0, 0.25, 2.0],   // torso
        [-0.2, 0.5, 2.0],   // left shoulder
        [-0.25, 0.25, 2.0], // left elbow
        [0.2, 0.5, 2.0],    // right shoulder
        [0.25, 0.25, 2.0],  // right elbow
        [-0.1, 0.0, 2.0],   // left hip
        [-0.1, -0.4, 2.0],
        [0.1, 0.0, 2.0], // right hip
        [0.1, -0.4, 2.0],
        [-0.27, 0.0, 2.0], // left hand
        [0.27, 0.0, 2.0],  // right hand
        [-0.1, -0.8, 2.0], // left foot
        [0.1, -0.8, 2.0],
    ];

    /// Three frames; the head lost in the middle one (at the sensor's origin, as OpenNI gives it), the right
    /// foot never seen.
    fn standing() -> (Array3<f64>, Array2<f64>) {
        let mut positions = Array3::zeros((3, 15, 3));
        let mut confidence = Array2::ones((3, 15));
        for t in 0..3 {
            for (j, p) in STANDING.iter().enumerate() {
                for k in 0..3 {
                    positions[[t, j, k]] = if t == 1 && j == 0 { 0.0 } else { p[k] };
                }
            }
            confidence[[t, 14]] = 0.0;
        }
        confidence[[1, 0]] = 0.0;
        (positions, confidence)
    }

    #[test]
    fn missing_joints_are_filled_and_sensor_data_turned_to_face_the_viewer() {
        let (positions, confidence) = standing();
        let prepared = prepare("take", Layout::Cad60, positions, Some(&confidence), true).unwrap();
        let p = prepared.skeleton.positions();
        // Filled head: interpolated between its good frames, not at the sensor's origin.
        assert!((p[[1, 0, 1]] - 0.7).abs() < 1e-9, "head y {}", p[[1, 0, 1]]);
        // Never-seen right foot: on its parent, the right knee.
        assert_eq!(p[[0, 14, 1]], p[[0, 10, 1]]);
        // Turned to face +z: the person's left shoulder now at +x (the viewer's right in the front view).
        assert!(p[[0, 3, 0]] > p[[0, 5, 0]]);
        assert!(p[[0, 0, 2]] < 0.0);
        assert_eq!(prepared.filled.iter().filter(|&&f| f).count(), 4);
        assert!(prepared.filled[[1, 0]] && prepared.filled[[0, 14]]);

        let kept = prepare("take", Layout::Cad60, standing().0, None, false).unwrap();
        assert_eq!(kept.skeleton.positions()[[0, 3, 0]], -0.2);
    }

    #[test]
    fn nothing_to_draw_is_an_error_naming_the_sequence() {
        let (positions, _) = standing();
        let unseen = Array2::zeros((3, 15));
        let e = prepare("take", Layout::Cad60, positions, Some(&unseen), true).unwrap_err();
        assert_eq!(
            e.to_string(),
            "take: no joint has confidence >= 0.5 in any frame: nothing to draw"
        );
        let e = prepare(
            "empty",
            Layout::Cad60,
            Array3::zeros((0, 15, 3)),
            None,
            true,
        )
        .unwrap_err();
        assert_eq!(e.to_string(), "empty: the sequence has no frames");
        let bad = Array2::ones((2, 15));
        let e = prepare("take", Layout::Cad60, standing().0, Some(&bad), true).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("take: invalid positions or confidences"),
            "{e}"
        );
        assert!(std::error::Error::source(&e).is_some());
    }

    #[test]
    fn frames_are_drawn_at_the_size_asked_and_strips_put_panels_side_by_side() {
        let (positions, confidence) = standing();
        let prepared = prepare("take", Layout::Cad60, positions, Some(&confidence), true).unwrap();
        let frames = draw_skeleton_frames(&prepared, &[0, 2], View::Front, (60, 80), true).unwrap();
        assert_eq!(frames.len(), 2);
        assert!(frames.iter().all(|f| f.dimensions() == (60, 80)));
        assert!(frames[0].pixels().any(|p| p.0 != [255, 255, 255]));
        // The filled head of frame 1 is drawn light grey.
        let grey = draw_skeleton_frames(&prepared, &[1], View::Front, (60, 80), false).unwrap();
        assert!(grey[0].pixels().any(|p| p.0 == FILLED_COLOUR));
        assert!(draw_skeleton_frames(&prepared, &[], View::Front, (60, 80), false).is_err());

        let strip = side_by_side(&frames).unwrap();
        assert_eq!(strip.dimensions(), (120, 80));
        assert_eq!(
            side_by_side(&[]).unwrap_err().to_string(),
            "no frames to draw"
        );
    }

    #[test]
    fn masks_are_drawn_white_on_black_and_resized() {
        let mut mask = Array2::<u8>::zeros((4, 6));
        mask[[1, 2]] = 1;
        let image = image_frame("mask", mask.view(), None).unwrap();
        assert_eq!(image.dimensions(), (6, 4));
        assert_eq!(image.get_pixel(2, 1).0, [255, 255, 255]);
        assert_eq!(image.get_pixel(0, 0).0, [0, 0, 0]);
        let grey = Array2::<u8>::from_elem((4, 6), 100);
        assert_eq!(
            image_frame("grey", grey.view(), None)
                .unwrap()
                .get_pixel(0, 0)
                .0,
            [100; 3]
        );
        assert_eq!(
            image_frame("mask", mask.view(), Some((12, 8)))
                .unwrap()
                .dimensions(),
            (12, 8)
        );
    }
}
