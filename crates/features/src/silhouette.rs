//! Binary silhouettes rendered from skeletons, for the image-sequence systems (Section 5) when only skeleton
//! recordings exist.
//!
//! The body is drawn in an orthographic projection ([`crate::projection`]): every bone of the layout as a
//! capsule (a thick segment), the trunk as the filled quadrilateral of the shoulders and hips plus a thick
//! segment from the neck to the hip centre (so a person seen from the side keeps a trunk), and the head as a
//! disc. Thicknesses are fractions of the sequence's median torso length (neck to hip centre), so they are
//! independent of the units (mm, cm, m) and of the person's size. One projection is fitted to the whole
//! sequence, so a walking person crosses the image and a squatting one gets shorter.

use ndarray::{Array2, Array3, ArrayView2, ArrayView3, Axis};
use serde::{Deserialize, Serialize};

use crate::error::{FeatureError, Result};
use crate::layout::{common, Layout};
use crate::projection::{BoundingBox, Projection, View};
use crate::raster;
use crate::skeleton::{check_frame, SkeletonSequence};

/// Silhouette parameters. `Default`: 180 x 144 pixels (the Weizmann resolution of the chapter), front view,
/// limb radius 0.13, trunk radius 0.25 and head radius 0.22 torso lengths, margin 4 pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SilhouetteConfig {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Plane drawn.
    pub view: View,
    /// Radius of the limb capsules, in torso lengths (about 6.5 cm for a 50 cm torso).
    pub limb_radius: f64,
    /// Radius of the neck-to-hip capsule, in torso lengths.
    pub trunk_radius: f64,
    /// Radius of the head disc, in torso lengths.
    pub head_radius: f64,
    /// Free pixels kept on every side of the sequence's bounding box.
    pub margin: f64,
}

impl Default for SilhouetteConfig {
    fn default() -> Self {
        SilhouetteConfig {
            width: 180,
            height: 144,
            view: View::Front,
            limb_radius: 0.13,
            trunk_radius: 0.25,
            head_radius: 0.22,
            margin: 4.0,
        }
    }
}

impl SilhouetteConfig {
    fn check(&self) -> Result<()> {
        for (name, value) in [
            ("limb_radius", self.limb_radius),
            ("trunk_radius", self.trunk_radius),
            ("head_radius", self.head_radius),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(FeatureError::InvalidParameter {
                    name,
                    value,
                    expected: "finite and > 0",
                });
            }
        }
        Ok(())
    }
}

/// A renderer fitted to one sequence: fixed projection and thicknesses for all its frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SilhouetteRenderer {
    config: SilhouetteConfig,
    layout: Layout,
    projection: Projection,
    torso_length: f64,
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

fn frame_torso_length(frame: ArrayView2<'_, f64>, layout: Layout) -> f64 {
    let map = layout.to_common13();
    let hip = (&frame.row(map[common::LEFT_HIP]) + &frame.row(map[common::RIGHT_HIP])) * 0.5;
    let d = &frame.row(map[common::NECK]) - &hip;
    d.dot(&d).sqrt()
}

impl SilhouetteRenderer {
    /// Fits the projection to every frame of `seq` (plus the drawn thicknesses).
    ///
    /// Errors: an empty sequence, a torso of zero length in the median frame, bad parameters.
    pub fn fit(seq: &SkeletonSequence, config: &SilhouetteConfig) -> Result<Self> {
        config.check()?;
        if seq.is_empty() {
            return Err(FeatureError::EmptySequence { what: "silhouette" });
        }
        let lengths: Vec<f64> = (0..seq.frames())
            .map(|t| frame_torso_length(seq.positions().index_axis(Axis(0), t), seq.layout()))
            .collect();
        let torso_length = median(lengths);
        if torso_length.is_nan() || torso_length <= 1e-9 {
            return Err(FeatureError::DegenerateTorso {
                frame: 0,
                length: torso_length,
            });
        }
        let thickest = config
            .limb_radius
            .max(config.trunk_radius)
            .max(config.head_radius);
        let bbox = BoundingBox::of_sequence(seq, config.view)?.grown(thickest * torso_length);
        let projection = Projection::fit(
            bbox,
            config.view,
            config.width,
            config.height,
            config.margin,
        )?;
        Ok(SilhouetteRenderer {
            config: *config,
            layout: seq.layout(),
            projection,
            torso_length,
        })
    }

    /// The fitted projection.
    pub fn projection(&self) -> Projection {
        self.projection
    }

    /// Renders one frame `(joints, 3)` of the fitted layout: shape `(height, width)`, 255 for the body and 0
    /// for the background.
    pub fn render_frame(&self, frame: ArrayView2<'_, f64>) -> Result<Array2<u8>> {
        check_frame(self.layout, &frame, "frame")?;
        let (w, h) = (self.config.width, self.config.height);
        let mut image = Array2::<u8>::zeros((h as usize, w as usize));
        let px = |j: usize| {
            self.projection
                .project(frame[[j, 0]], frame[[j, 1]], frame[[j, 2]])
        };
        let to_px = self.projection.scale * self.torso_length;
        // Binary: a pixel is in when its centre is within the radius (coverage of at least one half).
        let mut set = |r: usize, c: usize, coverage: f64| {
            if coverage >= 0.5 {
                image[[r, c]] = 255;
            }
        };
        for (a, b) in self.layout.bones() {
            raster::capsule(
                w,
                h,
                px(a),
                px(b),
                self.config.limb_radius * to_px,
                &mut set,
            );
        }
        let map = self.layout.to_common13();
        let (ls, rs, lh, rh) = (
            px(map[common::LEFT_SHOULDER]),
            px(map[common::RIGHT_SHOULDER]),
            px(map[common::LEFT_HIP]),
            px(map[common::RIGHT_HIP]),
        );
        let hip_centre = ((lh.0 + rh.0) / 2.0, (lh.1 + rh.1) / 2.0);
        let neck = px(map[common::NECK]);
        raster::capsule(
            w,
            h,
            neck,
            hip_centre,
            self.config.trunk_radius * to_px,
            &mut set,
        );
        let head = px(map[common::HEAD]);
        raster::capsule(w, h, head, head, self.config.head_radius * to_px, &mut set);
        raster::polygon(w, h, &[ls, rs, rh, lh], |r, c| set(r, c, 1.0));
        Ok(image)
    }
}

/// Silhouettes of every frame: shape `(frames, height, width)`, values 0 or 255, one projection for the whole
/// sequence.
pub fn render_silhouettes(seq: &SkeletonSequence, config: &SilhouetteConfig) -> Result<Array3<u8>> {
    let renderer = SilhouetteRenderer::fit(seq, config)?;
    let mut out = Array3::zeros((seq.frames(), config.height as usize, config.width as usize));
    for t in 0..seq.frames() {
        let image = renderer.render_frame(seq.positions().index_axis(Axis(0), t))?;
        out.index_axis_mut(Axis(0), t).assign(&image);
    }
    Ok(out)
}

/// Any `u8` image `(height, width)` (or stack of them, any dimension) scaled to `[0, 1]` by dividing by 255.
pub fn to_unit<D: ndarray::Dimension>(image: &ndarray::Array<u8, D>) -> ndarray::Array<f64, D> {
    image.mapv(|v| f64::from(v) / 255.0)
}

/// Differences of consecutive images: input `(frames, height, width)`, output `(frames - 1, height, width)`
/// (none for fewer than two frames), image `i` = `frames[i + 1] - frames[i]`, or its absolute value when
/// `absolute` (the motion pathway's input). Image `i` is aligned with input frame `i + 1`.
pub fn frame_differences(frames: ArrayView3<'_, f64>, absolute: bool) -> Array3<f64> {
    let n = frames.len_of(Axis(0));
    let (h, w) = (frames.len_of(Axis(1)), frames.len_of(Axis(2)));
    if n < 2 {
        return Array3::zeros((0, h, w));
    }
    let later = frames.slice_axis(Axis(0), ndarray::Slice::from(1..n));
    let earlier = frames.slice_axis(Axis(0), ndarray::Slice::from(0..n - 1));
    let diff = &later - &earlier;
    if absolute {
        diff.mapv(f64::abs)
    } else {
        diff
    }
}

/// Number of patches `(down, across)` of side `size` taken every `stride` pixels from a `height` x `width`
/// image: `((height - size) / stride + 1, (width - size) / stride + 1)` (integer division; patches that would
/// cross the border are not taken).
pub fn patch_grid(
    height: usize,
    width: usize,
    size: usize,
    stride: usize,
) -> Result<(usize, usize)> {
    if size == 0 {
        return Err(FeatureError::InvalidParameter {
            name: "patch size",
            value: 0.0,
            expected: "at least 1",
        });
    }
    if stride == 0 {
        return Err(FeatureError::InvalidParameter {
            name: "patch stride",
            value: 0.0,
            expected: "at least 1",
        });
    }
    if size > height || size > width {
        return Err(FeatureError::PatchTooLarge {
            size,
            height,
            width,
        });
    }
    Ok(((height - size) / stride + 1, (width - size) / stride + 1))
}

/// Image patches as rows of a matrix: shape `(n_patches, size * size)`.
///
/// Patches are ordered row-major over the patch grid (left to right, then top to bottom): patch
/// `k = i * across + j` has its top-left pixel at `(i * stride, j * stride)`. Each row holds its patch's
/// pixels row-major: column `a * size + b` is pixel `(i * stride + a, j * stride + b)`.
pub fn patches(image: ArrayView2<'_, f64>, size: usize, stride: usize) -> Result<Array2<f64>> {
    let (height, width) = image.dim();
    let (down, across) = patch_grid(height, width, size, stride)?;
    let mut out = Array2::zeros((down * across, size * size));
    for i in 0..down {
        for j in 0..across {
            let mut row = out.row_mut(i * across + j);
            for a in 0..size {
                for b in 0..size {
                    row[a * size + b] = image[[i * stride + a, j * stride + b]];
                }
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patch_grid_follows_the_formula() {
        assert_eq!(patch_grid(144, 180, 10, 5).unwrap(), (27, 35));
        assert_eq!(patch_grid(3, 3, 3, 7).unwrap(), (1, 1));
        assert!(matches!(
            patch_grid(3, 30, 4, 1),
            Err(FeatureError::PatchTooLarge { .. })
        ));
        assert!(patch_grid(3, 3, 0, 1).is_err());
        assert!(patch_grid(3, 3, 1, 0).is_err());
    }

    #[test]
    fn patches_are_row_major() {
        let image = Array2::from_shape_fn((4, 5), |(r, c)| (10 * r + c) as f64);
        let p = patches(image.view(), 2, 2).unwrap();
        assert_eq!(p.dim(), (2 * 2, 4));
        assert_eq!(p.row(0).to_vec(), vec![0.0, 1.0, 10.0, 11.0]);
        assert_eq!(p.row(1).to_vec(), vec![2.0, 3.0, 12.0, 13.0]);
        assert_eq!(p.row(2).to_vec(), vec![20.0, 21.0, 30.0, 31.0]);
    }

    #[test]
    fn frame_differences_of_still_images_are_zero() {
        let frames = Array3::from_shape_fn((3, 4, 4), |(_, r, c)| (r + c) as f64);
        let d = frame_differences(frames.view(), false);
        assert_eq!(d.dim(), (2, 4, 4));
        assert!(d.iter().all(|&v| v == 0.0));
        let mut moving = frames.clone();
        moving[[1, 0, 0]] = 5.0;
        let d = frame_differences(moving.view(), true);
        assert_eq!(d[[0, 0, 0]], 5.0);
        assert_eq!(d[[1, 0, 0]], 5.0);
        assert_eq!(
            frame_differences(frames.slice_axis(Axis(0), ndarray::Slice::from(0..1)), true).dim(),
            (0, 4, 4)
        );
    }
}
