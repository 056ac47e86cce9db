//! Orthographic projection of 3D joint positions into an image, shared by silhouettes and drawings.
//!
//! Image coordinates: column `c` grows to the right, row `r` grows downwards; pixel `(r, c)` covers
//! `[c, c + 1) x [r, r + 1)`, so its centre is `(c + 0.5, r + 0.5)`. One scale (pixels per world unit) is used
//! for a whole sequence, fitted to the bounding box of all its frames, so motion stays visible as motion
//! instead of being normalised away frame by frame.

use ndarray::{ArrayView2, Axis};
use serde::{Deserialize, Serialize};

use crate::error::{FeatureError, Result};
use crate::skeleton::SkeletonSequence;

/// Which world plane is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum View {
    /// Seen from the sensor, which is on the +z side of a person facing +z: image right = world +x (the
    /// person's left), image up = world +y.
    #[default]
    Front,
    /// Seen from the person's left (+x): image right = world -z, image up = world +y (a person facing +z looks
    /// to the left of the image).
    Side,
}

impl View {
    /// The horizontal image coordinate of a world point, before scaling.
    fn horizontal(self, x: f64, z: f64) -> f64 {
        match self {
            View::Front => x,
            View::Side => -z,
        }
    }
}

/// An axis-aligned box in the projected plane (world units): horizontal `min_h..max_h`, vertical
/// `min_v..max_v` (world y).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoundingBox {
    /// Smallest horizontal coordinate (x for [`View::Front`], -z for [`View::Side`]).
    pub min_h: f64,
    /// Largest horizontal coordinate.
    pub max_h: f64,
    /// Smallest y.
    pub min_v: f64,
    /// Largest y.
    pub max_v: f64,
}

impl BoundingBox {
    /// The box around points `(n, 3)` seen in `view`. Errors on no points or non-finite values.
    pub fn of_points(points: ArrayView2<'_, f64>, view: View) -> Result<BoundingBox> {
        let mut bbox: Option<BoundingBox> = None;
        if points.ncols() != 3 {
            return Err(FeatureError::BadShape {
                what: "points",
                expected: "(n, 3)".into(),
                got: points.shape().to_vec(),
            });
        }
        for (i, p) in points.rows().into_iter().enumerate() {
            if let Some(&value) = p.iter().find(|v| !v.is_finite()) {
                return Err(FeatureError::NonFinite {
                    what: "points",
                    frame: 0,
                    joint: i,
                    value,
                });
            }
            let h = view.horizontal(p[0], p[2]);
            let v = p[1];
            bbox = Some(match bbox {
                None => BoundingBox {
                    min_h: h,
                    max_h: h,
                    min_v: v,
                    max_v: v,
                },
                Some(b) => BoundingBox {
                    min_h: b.min_h.min(h),
                    max_h: b.max_h.max(h),
                    min_v: b.min_v.min(v),
                    max_v: b.max_v.max(v),
                },
            });
        }
        bbox.ok_or(FeatureError::EmptySequence { what: "points" })
    }

    /// The box around every joint of every frame of a sequence.
    pub fn of_sequence(seq: &SkeletonSequence, view: View) -> Result<BoundingBox> {
        let p = seq.positions();
        let flat = p
            .view()
            .into_shape_with_order((p.len_of(Axis(0)) * p.len_of(Axis(1)), 3))
            .map_err(|_| FeatureError::EmptySequence { what: "sequence" })?;
        BoundingBox::of_points(flat, view)
    }

    /// The smallest box holding both.
    pub fn union(self, other: BoundingBox) -> BoundingBox {
        BoundingBox {
            min_h: self.min_h.min(other.min_h),
            max_h: self.max_h.max(other.max_h),
            min_v: self.min_v.min(other.min_v),
            max_v: self.max_v.max(other.max_v),
        }
    }

    /// The box grown by `amount` (world units) on every side.
    pub fn grown(self, amount: f64) -> BoundingBox {
        BoundingBox {
            min_h: self.min_h - amount,
            max_h: self.max_h + amount,
            min_v: self.min_v - amount,
            max_v: self.max_v + amount,
        }
    }
}

/// Maps world points to continuous image coordinates `(column, row)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Projection {
    /// Plane drawn.
    pub view: View,
    /// Pixels per world unit.
    pub scale: f64,
    /// World point (horizontal, y) drawn at the image centre.
    pub centre: (f64, f64),
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl Projection {
    /// The largest scale at which `bbox` fits a `width` x `height` image with `margin` pixels free on every
    /// side, centred. A box of zero extent (a single point) gets scale 1 pixel per unit.
    pub fn fit(
        bbox: BoundingBox,
        view: View,
        width: u32,
        height: u32,
        margin: f64,
    ) -> Result<Projection> {
        if width == 0 || height == 0 {
            return Err(FeatureError::InvalidParameter {
                name: "image size",
                value: f64::from(width.min(height)),
                expected: "at least 1 x 1 pixels",
            });
        }
        let free_w = f64::from(width) - 2.0 * margin;
        let free_h = f64::from(height) - 2.0 * margin;
        if !margin.is_finite() || margin < 0.0 || free_w <= 0.0 || free_h <= 0.0 {
            return Err(FeatureError::InvalidParameter {
                name: "margin",
                value: margin,
                expected: "non-negative and less than half the image size",
            });
        }
        let extent_h = bbox.max_h - bbox.min_h;
        let extent_v = bbox.max_v - bbox.min_v;
        if !(extent_h.is_finite() && extent_v.is_finite()) || extent_h < 0.0 || extent_v < 0.0 {
            return Err(FeatureError::InvalidParameter {
                name: "bounding box extent",
                value: extent_h.min(extent_v),
                expected: "finite and non-negative",
            });
        }
        let mut scale = f64::INFINITY;
        if extent_h > 0.0 {
            scale = scale.min(free_w / extent_h);
        }
        if extent_v > 0.0 {
            scale = scale.min(free_h / extent_v);
        }
        if !scale.is_finite() {
            scale = 1.0;
        }
        Ok(Projection {
            view,
            scale,
            centre: (
                (bbox.min_h + bbox.max_h) / 2.0,
                (bbox.min_v + bbox.max_v) / 2.0,
            ),
            width,
            height,
        })
    }

    /// Continuous image coordinates `(column, row)` of world point `(x, y, z)`.
    pub fn project(&self, x: f64, y: f64, z: f64) -> (f64, f64) {
        let h = self.view.horizontal(x, z);
        let col = f64::from(self.width) / 2.0 + (h - self.centre.0) * self.scale;
        let row = f64::from(self.height) / 2.0 - (y - self.centre.1) * self.scale;
        (col, row)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn fit_centres_and_keeps_the_box_inside() {
        let pts = array![[0.0, 0.0, 0.0], [1.0, 2.0, 0.0]];
        let bbox = BoundingBox::of_points(pts.view(), View::Front).unwrap();
        let proj = Projection::fit(bbox, View::Front, 100, 50, 5.0).unwrap();
        assert!((proj.scale - 20.0).abs() < 1e-12);
        let (c, r) = proj.project(0.5, 1.0, 0.0);
        assert!((c - 50.0).abs() < 1e-12 && (r - 25.0).abs() < 1e-12);
        let (_, top) = proj.project(0.0, 2.0, 0.0);
        assert!((top - 5.0).abs() < 1e-12, "y up is row down");
        let side = BoundingBox::of_points(array![[0.0, 0.0, 1.0]].view(), View::Side).unwrap();
        assert_eq!(side.min_h, -1.0);
    }

    #[test]
    fn bad_arguments_are_errors() {
        let bbox = BoundingBox {
            min_h: 0.0,
            max_h: 1.0,
            min_v: 0.0,
            max_v: 1.0,
        };
        assert!(Projection::fit(bbox, View::Front, 0, 10, 0.0).is_err());
        assert!(Projection::fit(bbox, View::Front, 10, 10, 6.0).is_err());
        assert!(
            BoundingBox::of_points(ndarray::Array2::zeros((0, 3)).view(), View::Front).is_err()
        );
        assert!(BoundingBox::of_points(array![[f64::NAN, 0.0, 0.0]].view(), View::Front).is_err());
    }
}
