//! Skeleton drawings: bones as lines, joints as dots, several poses on one canvas with a colour and an
//! opacity each (for joints in error drawn red, or a predicted continuation drawn as fading poses), and PNG and
//! animated-GIF encoders that write into a writer the caller gives.
//!
//! All poses of a canvas share one [`Projection`], fitted to a bounding box that the caller gives or that is
//! computed from the poses, so that their positions are comparable. Sizes (line width, joint radius) are in
//! pixels.

use std::io::Write;

use image::{Rgb, RgbImage};
use ndarray::{ArrayView2, Axis};
use serde::{Deserialize, Serialize};

use crate::error::{FeatureError, Result};
use crate::layout::Layout;
use crate::projection::{BoundingBox, Projection, View};
use crate::raster;
use crate::skeleton::{check_frame, SkeletonSequence};

mod sequence;
pub use sequence::*;

/// Red, for joints and bones in error.
pub const RED: Rgb<u8> = Rgb([220, 30, 30]);
/// The default bone colour of a person's left side (blue).
pub const LEFT_COLOUR: Rgb<u8> = Rgb([40, 110, 220]);
/// The default bone colour of a person's right side (orange).
pub const RIGHT_COLOUR: Rgb<u8> = Rgb([235, 140, 30]);
/// The default colour of the midline bones and of the joints (dark grey).
pub const CENTRE_COLOUR: Rgb<u8> = Rgb([60, 60, 60]);

/// How one pose is drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseStyle {
    /// Colour of each bone, in the order of [`Layout::bones`] (its length must match).
    pub bone_colours: Vec<[u8; 3]>,
    /// Colour of each joint, in the layout's joint order (its length must match).
    pub joint_colours: Vec<[u8; 3]>,
    /// Opacity in `[0, 1]` of the whole pose.
    pub alpha: f64,
    /// Bone line width in pixels.
    pub line_width: f64,
    /// Joint dot radius in pixels (0 draws no joints).
    pub joint_radius: f64,
}

impl PoseStyle {
    /// Left bones blue, right bones orange, midline and joints dark grey, opaque, 3-pixel lines, 3-pixel dots.
    pub fn by_side(layout: Layout) -> PoseStyle {
        let names = layout.names();
        let side = |joint: usize| {
            let name = names[joint];
            if name.contains("left") {
                LEFT_COLOUR
            } else if name.contains("right") {
                RIGHT_COLOUR
            } else {
                CENTRE_COLOUR
            }
        };
        PoseStyle {
            bone_colours: layout
                .bones()
                .iter()
                .map(|&(_, child)| side(child).0)
                .collect(),
            joint_colours: vec![CENTRE_COLOUR.0; layout.joint_count()],
            alpha: 1.0,
            line_width: 3.0,
            joint_radius: 3.0,
        }
    }

    /// Every bone and joint in one colour, with opacity `alpha`.
    pub fn uniform(layout: Layout, colour: Rgb<u8>, alpha: f64) -> PoseStyle {
        PoseStyle {
            bone_colours: vec![colour.0; layout.bones().len()],
            joint_colours: vec![colour.0; layout.joint_count()],
            alpha,
            line_width: 2.0,
            joint_radius: 2.0,
        }
    }

    /// Paints the given joints, and the bones ending at them, in `colour` (e.g. [`RED`] for joints in error).
    pub fn highlight_joints(
        mut self,
        layout: Layout,
        joints: &[usize],
        colour: Rgb<u8>,
    ) -> PoseStyle {
        for &j in joints {
            if let Some(c) = self.joint_colours.get_mut(j) {
                *c = colour.0;
            }
        }
        for (k, &(_, child)) in layout.bones().iter().enumerate() {
            if joints.contains(&child) {
                if let Some(c) = self.bone_colours.get_mut(k) {
                    *c = colour.0;
                }
            }
        }
        self
    }

    fn check(&self, layout: Layout) -> Result<()> {
        if self.bone_colours.len() != layout.bones().len() {
            return Err(FeatureError::LengthMismatch {
                what: "bone_colours",
                expected: layout.bones().len(),
                got: self.bone_colours.len(),
            });
        }
        if self.joint_colours.len() != layout.joint_count() {
            return Err(FeatureError::LengthMismatch {
                what: "joint_colours",
                expected: layout.joint_count(),
                got: self.joint_colours.len(),
            });
        }
        for (name, value, ok) in [
            ("alpha", self.alpha, (0.0..=1.0).contains(&self.alpha)),
            (
                "line_width",
                self.line_width,
                self.line_width.is_finite() && self.line_width >= 0.0,
            ),
            (
                "joint_radius",
                self.joint_radius,
                self.joint_radius.is_finite() && self.joint_radius >= 0.0,
            ),
        ] {
            if !ok {
                return Err(FeatureError::InvalidParameter {
                    name,
                    value,
                    expected: "alpha in [0, 1], sizes finite and >= 0",
                });
            }
        }
        Ok(())
    }
}

/// An RGB image with a fixed projection, on which poses and trajectories are drawn in turn (later on top).
#[derive(Debug, Clone)]
pub struct Canvas {
    image: RgbImage,
    projection: Projection,
}

impl Canvas {
    /// A canvas of the projection's size filled with `background`.
    pub fn new(projection: Projection, background: Rgb<u8>) -> Canvas {
        Canvas {
            image: RgbImage::from_pixel(projection.width, projection.height, background),
            projection,
        }
    }

    /// A `width` x `height` canvas whose projection fits `bbox` with `margin` free pixels (see
    /// [`Projection::fit`]).
    pub fn fitted(
        bbox: BoundingBox,
        view: View,
        width: u32,
        height: u32,
        margin: f64,
        background: Rgb<u8>,
    ) -> Result<Canvas> {
        Ok(Canvas::new(
            Projection::fit(bbox, view, width, height, margin)?,
            background,
        ))
    }

    /// The projection in use.
    pub fn projection(&self) -> Projection {
        self.projection
    }

    /// Starts a layer: the elements of one pose are composited among themselves at full opacity, and the
    /// layer is blended onto the image once with the pose's opacity, so overlapping bones of a faded pose do
    /// not darken where they meet.
    fn layer(&self) -> Layer {
        let n = (self.projection.width as usize) * (self.projection.height as usize);
        Layer {
            width: self.projection.width,
            height: self.projection.height,
            premultiplied: vec![[0.0; 3]; n],
            coverage: vec![0.0; n],
        }
    }

    fn apply(&mut self, layer: &Layer, alpha: f64) {
        let width = layer.width as usize;
        for (index, (&premultiplied, &coverage)) in
            layer.premultiplied.iter().zip(&layer.coverage).enumerate()
        {
            if coverage <= 0.0 {
                continue;
            }
            let pixel = self
                .image
                .get_pixel_mut((index % width) as u32, (index / width) as u32);
            for (channel, &p) in pixel.0.iter_mut().zip(premultiplied.iter()) {
                let old = f64::from(*channel);
                *channel = (old * (1.0 - alpha * coverage) + alpha * p)
                    .round()
                    .clamp(0.0, 255.0) as u8;
            }
        }
    }

    /// Draws one pose, positions `(joints, 3)` of `layout`, in `style`: bones first, then joints on top.
    pub fn draw_pose(
        &mut self,
        positions: ArrayView2<'_, f64>,
        layout: Layout,
        style: &PoseStyle,
    ) -> Result<()> {
        check_frame(layout, &positions, "positions")?;
        style.check(layout)?;
        let px = |j: usize| {
            self.projection
                .project(positions[[j, 0]], positions[[j, 1]], positions[[j, 2]])
        };
        let points: Vec<(f64, f64)> = (0..layout.joint_count()).map(px).collect();
        let mut layer = self.layer();
        for (k, &(a, b)) in layout.bones().iter().enumerate() {
            layer.segment(
                points[a],
                points[b],
                style.line_width / 2.0,
                style.bone_colours[k],
            );
        }
        if style.joint_radius > 0.0 {
            for (j, &p) in points.iter().enumerate() {
                layer.segment(p, p, style.joint_radius, style.joint_colours[j]);
            }
        }
        self.apply(&layer, style.alpha);
        Ok(())
    }

    /// Draws a polyline through points `(n, 3)` (e.g. the trajectory of one joint), `width` pixels wide.
    pub fn draw_polyline(
        &mut self,
        points: ArrayView2<'_, f64>,
        colour: Rgb<u8>,
        alpha: f64,
        width: f64,
    ) -> Result<()> {
        if points.ncols() != 3 {
            return Err(FeatureError::BadShape {
                what: "points",
                expected: "(n, 3)".into(),
                got: points.shape().to_vec(),
            });
        }
        if !((0.0..=1.0).contains(&alpha) && width.is_finite() && width >= 0.0) {
            return Err(FeatureError::InvalidParameter {
                name: "alpha or width",
                value: if (0.0..=1.0).contains(&alpha) {
                    width
                } else {
                    alpha
                },
                expected: "alpha in [0, 1], width finite and >= 0",
            });
        }
        let projected: Vec<(f64, f64)> = points
            .rows()
            .into_iter()
            .map(|p| self.projection.project(p[0], p[1], p[2]))
            .collect();
        let mut layer = self.layer();
        for pair in projected.windows(2) {
            layer.segment(pair[0], pair[1], width / 2.0, colour.0);
        }
        self.apply(&layer, alpha);
        Ok(())
    }

    /// The image drawn so far.
    pub fn image(&self) -> &RgbImage {
        &self.image
    }

    /// Takes the image.
    pub fn into_image(self) -> RgbImage {
        self.image
    }
}

/// One pose's pixels before blending: premultiplied colour and coverage per pixel, row-major.
struct Layer {
    width: u32,
    height: u32,
    premultiplied: Vec<[f64; 3]>,
    coverage: Vec<f64>,
}

impl Layer {
    fn segment(&mut self, a: (f64, f64), b: (f64, f64), radius: f64, colour: [u8; 3]) {
        let width = self.width as usize;
        let (premultiplied, coverage) = (&mut self.premultiplied, &mut self.coverage);
        raster::capsule(self.width, self.height, a, b, radius, |r, c, cover| {
            let index = r * width + c;
            for (p, &target) in premultiplied[index].iter_mut().zip(colour.iter()) {
                *p = f64::from(target) * cover + *p * (1.0 - cover);
            }
            coverage[index] = cover + coverage[index] * (1.0 - cover);
        });
    }
}

/// Options of [`draw_skeleton`] and [`draw_sequence`]. `Default`: 320 x 320 pixels, white, front view,
/// margin 12 pixels, box fitted to the poses, style [`PoseStyle::by_side`].
#[derive(Debug, Clone, PartialEq)]
pub struct DrawOptions {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Background colour.
    pub background: Rgb<u8>,
    /// Plane drawn.
    pub view: View,
    /// Free pixels on every side of the box.
    pub margin: f64,
    /// The world box to fit; `None` fits the pose (or the whole sequence).
    pub bounds: Option<BoundingBox>,
    /// The style; `None` uses [`PoseStyle::by_side`] of the layout.
    pub style: Option<PoseStyle>,
}

impl Default for DrawOptions {
    fn default() -> Self {
        DrawOptions {
            width: 320,
            height: 320,
            background: Rgb([255, 255, 255]),
            view: View::Front,
            margin: 12.0,
            bounds: None,
            style: None,
        }
    }
}

/// Draws one pose, positions `(joints, 3)` of `layout`.
pub fn draw_skeleton(
    positions: ArrayView2<'_, f64>,
    layout: Layout,
    options: &DrawOptions,
) -> Result<RgbImage> {
    check_frame(layout, &positions, "positions")?;
    let bbox = match options.bounds {
        Some(b) => b,
        None => BoundingBox::of_points(positions, options.view)?,
    };
    let mut canvas = Canvas::fitted(
        bbox,
        options.view,
        options.width,
        options.height,
        options.margin,
        options.background,
    )?;
    let style = options
        .style
        .clone()
        .unwrap_or_else(|| PoseStyle::by_side(layout));
    canvas.draw_pose(positions, layout, &style)?;
    Ok(canvas.into_image())
}

/// Draws every frame of a sequence with one projection fitted to the whole sequence (or to
/// `options.bounds`), e.g. for [`encode_gif`].
pub fn draw_sequence(seq: &SkeletonSequence, options: &DrawOptions) -> Result<Vec<RgbImage>> {
    let bbox = match options.bounds {
        Some(b) => b,
        None => BoundingBox::of_sequence(seq, options.view)?,
    };
    let projection = Projection::fit(
        bbox,
        options.view,
        options.width,
        options.height,
        options.margin,
    )?;
    let style = options
        .style
        .clone()
        .unwrap_or_else(|| PoseStyle::by_side(seq.layout()));
    (0..seq.frames())
        .map(|t| {
            let mut canvas = Canvas::new(projection, options.background);
            canvas.draw_pose(seq.positions().index_axis(Axis(0), t), seq.layout(), &style)?;
            Ok(canvas.into_image())
        })
        .collect()
}

/// Writes an RGB image as PNG.
pub fn encode_png<W: Write>(image: &RgbImage, writer: W) -> Result<()> {
    use image::ImageEncoder;
    image::codecs::png::PngEncoder::new(writer).write_image(
        image.as_raw(),
        image.width(),
        image.height(),
        image::ExtendedColorType::Rgb8,
    )?;
    Ok(())
}

/// Writes a grey image `(height, width)` (a silhouette, 0/255) as an 8-bit greyscale PNG.
pub fn encode_gray_png<W: Write>(image: ArrayView2<'_, u8>, writer: W) -> Result<()> {
    use image::ImageEncoder;
    let (h, w) = image.dim();
    let (Ok(width), Ok(height)) = (u32::try_from(w), u32::try_from(h)) else {
        return Err(FeatureError::BadShape {
            what: "image",
            expected: "at most u32::MAX pixels a side".into(),
            got: vec![h, w],
        });
    };
    let data: Vec<u8> = image.iter().copied().collect();
    image::codecs::png::PngEncoder::new(writer).write_image(
        &data,
        width,
        height,
        image::ExtendedColorType::L8,
    )?;
    Ok(())
}

/// Writes frames as an endlessly looping animated GIF, `delay_ms` milliseconds a frame (e.g. 33 for 30 Hz;
/// GIF stores hundredths of a second). All frames must have the first frame's size.
pub fn encode_gif<W: Write>(frames: &[RgbImage], delay_ms: u32, writer: W) -> Result<()> {
    use image::codecs::gif::{GifEncoder, Repeat};
    use image::{Delay, DynamicImage, Frame};
    let Some(first) = frames.first() else {
        return Err(FeatureError::EmptySequence { what: "gif frames" });
    };
    if let Some(bad) = frames.iter().find(|f| f.dimensions() != first.dimensions()) {
        return Err(FeatureError::BadShape {
            what: "gif frame",
            expected: format!("{} x {}", first.width(), first.height()),
            got: vec![bad.height() as usize, bad.width() as usize],
        });
    }
    let mut encoder = GifEncoder::new_with_speed(writer, 10);
    encoder.set_repeat(Repeat::Infinite)?;
    let delay = Delay::from_numer_denom_ms(delay_ms, 1);
    encoder.encode_frames(frames.iter().map(|f| {
        Frame::from_parts(DynamicImage::ImageRgb8(f.clone()).into_rgba8(), 0, 0, delay)
    }))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    fn t_pose() -> Array2<f64> {
        let mut p = Array2::zeros((13, 3));
        let joints: [[f64; 3]; 13] = [
            [0.0, 1.7, 0.0],
            [0.0, 1.45, 0.0],
            [0.0, 1.2, 0.0],
            [0.2, 1.45, 0.0],
            [0.5, 1.45, 0.0],
            [0.75, 1.45, 0.0],
            [-0.2, 1.45, 0.0],
            [-0.5, 1.45, 0.0],
            [-0.75, 1.45, 0.0],
            [0.1, 0.95, 0.0],
            [0.1, 0.5, 0.0],
            [-0.1, 0.95, 0.0],
            [-0.1, 0.5, 0.0],
        ];
        for (j, v) in joints.iter().enumerate() {
            p.row_mut(j).assign(&ndarray::arr1(v));
        }
        p
    }

    #[test]
    fn red_joints_are_drawn_red() {
        let layout = Layout::Common13;
        let style = PoseStyle::by_side(layout).highlight_joints(layout, &[5], RED);
        let options = DrawOptions {
            style: Some(style),
            ..DrawOptions::default()
        };
        let pose = t_pose();
        let image = draw_skeleton(pose.view(), layout, &options).unwrap();
        let bbox = BoundingBox::of_points(pose.view(), View::Front).unwrap();
        let proj = Projection::fit(bbox, View::Front, 320, 320, 12.0).unwrap();
        let (c, r) = proj.project(0.75, 1.45, 0.0);
        assert_eq!(*image.get_pixel(c as u32, r as u32), RED);
        assert_eq!(*image.get_pixel(0, 0), Rgb([255, 255, 255]));
    }

    #[test]
    fn png_and_gif_encode_and_bad_styles_are_errors() {
        let layout = Layout::Common13;
        let image = draw_skeleton(t_pose().view(), layout, &DrawOptions::default()).unwrap();
        let mut png = Vec::new();
        encode_png(&image, &mut png).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let mut gif = Vec::new();
        encode_gif(&[image.clone(), image.clone()], 33, &mut gif).unwrap();
        assert_eq!(&gif[0..3], b"GIF");
        assert!(encode_gif(&[], 33, &mut Vec::new()).is_err());
        let mut bad = PoseStyle::by_side(layout);
        bad.bone_colours.pop();
        let mut canvas = Canvas::new(
            Projection::fit(
                BoundingBox::of_points(t_pose().view(), View::Front).unwrap(),
                View::Front,
                50,
                50,
                0.0,
            )
            .unwrap(),
            Rgb([0, 0, 0]),
        );
        assert!(matches!(
            canvas.draw_pose(t_pose().view(), layout, &bad),
            Err(FeatureError::LengthMismatch { .. })
        ));
        let mut gray = Vec::new();
        encode_gray_png(Array2::<u8>::zeros((4, 6)).view(), &mut gray).unwrap();
        assert_eq!(&gray[1..4], b"PNG");
    }

    #[test]
    fn fading_poses_blend_with_the_background() {
        let layout = Layout::Common13;
        let pose = t_pose();
        let bbox = BoundingBox::of_points(pose.view(), View::Front).unwrap();
        let mut canvas =
            Canvas::fitted(bbox, View::Front, 100, 100, 5.0, Rgb([255, 255, 255])).unwrap();
        canvas
            .draw_pose(
                pose.view(),
                layout,
                &PoseStyle::uniform(layout, Rgb([0, 0, 0]), 0.5),
            )
            .unwrap();
        let (c, r) = canvas.projection().project(0.0, 1.7, 0.0);
        let p = canvas.image().get_pixel(c as u32, r as u32);
        assert!((120..=135).contains(&p.0[0]), "{p:?}");
    }
}
