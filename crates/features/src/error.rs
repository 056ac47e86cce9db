//! The crate's error type.

use crate::layout::Layout;

/// Everything that can go wrong in `features`. One variant per validation rule, carrying the bad value.
///
/// No function of this crate panics on bad input: shapes, values and parameters are checked and reported here.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FeatureError {
    /// A layout name that [`Layout::from_name`] does not know.
    #[error("unknown joint layout {name:?} (known: cad60, msr-action3d, kinect-v1, kinect-v2, ui-prmd, common13)")]
    UnknownLayout {
        /// The name given.
        name: String,
    },
    /// An array whose shape does not fit what the function expects.
    #[error("{what}: expected shape {expected}, got {got:?}")]
    BadShape {
        /// Which argument.
        what: &'static str,
        /// The expected shape, in words, e.g. `(frames, 15, 3)`.
        expected: String,
        /// The shape received.
        got: Vec<usize>,
    },
    /// An encoding with the feet asked of a layout that has none (the common 13-joint body).
    #[error("layout {layout:?} has no feet (no ankle or foot joints), so it cannot give the 45-value joints with feet")]
    NoFeet {
        /// The layout.
        layout: Layout,
    },
    /// A position array whose joint count is not the layout's.
    #[error("layout {layout:?} has {expected} joints, the positions have {got}")]
    JointCountMismatch {
        /// The layout.
        layout: Layout,
        /// The layout's joint count.
        expected: usize,
        /// The joint count of the array.
        got: usize,
    },
    /// A NaN or infinite coordinate.
    #[error("{what}: non-finite value {value} at frame {frame}, joint {joint}")]
    NonFinite {
        /// Which argument.
        what: &'static str,
        /// Frame (row) index.
        frame: usize,
        /// Joint (column) index.
        joint: usize,
        /// The offending value.
        value: f64,
    },
    /// A confidence outside `[0, 1]` (or NaN).
    #[error("confidence must be in [0, 1], got {value} at frame {frame}, joint {joint}")]
    ConfidenceOutOfRange {
        /// Frame index.
        frame: usize,
        /// Joint index.
        joint: usize,
        /// The offending value.
        value: f64,
    },
    /// A sequence with no frames where at least one is needed.
    #[error("{what}: the sequence has no frames")]
    EmptySequence {
        /// Which function or argument.
        what: &'static str,
    },
    /// A joint whose confidence is below the threshold in every frame, so there is nothing to fill it from.
    #[error("joint {joint} ({name}) is never seen with confidence >= {threshold}")]
    JointNeverSeen {
        /// Joint index in the sequence's layout.
        joint: usize,
        /// Joint name.
        name: &'static str,
        /// The confidence threshold in use.
        threshold: f64,
    },
    /// Torso length (neck to hip centre) too small to scale by.
    #[error("torso length {length} m at frame {frame} is too small to normalise by")]
    DegenerateTorso {
        /// Frame index.
        frame: usize,
        /// The measured neck-to-hip-centre distance.
        length: f64,
    },
    /// A mask with no foreground pixel.
    #[error("the mask has no foreground pixel")]
    EmptyMask,
    /// A third of the mask's bounding box holds no foreground pixel, so it has no centroid.
    #[error("the {band} third of the mask's bounding box has no foreground pixel")]
    EmptyMaskBand {
        /// `"upper"`, `"middle"` or `"lower"`.
        band: &'static str,
    },
    /// A numeric parameter outside its valid range.
    #[error("{name} must be {expected}, got {value}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The valid range, in words.
        expected: &'static str,
    },
    /// A patch larger than the image.
    #[error("patch size {size} does not fit a {height}x{width} image")]
    PatchTooLarge {
        /// Patch side in pixels.
        size: usize,
        /// Image height.
        height: usize,
        /// Image width.
        width: usize,
    },
    /// A list of things (frames, colours) of the wrong length.
    #[error("{what}: expected {expected} entries, got {got}")]
    LengthMismatch {
        /// Which argument.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Length received.
        got: usize,
    },
    /// An action or mistake name the synthetic generator does not know, or a mistake that does not belong to
    /// the action.
    #[error("unknown synthetic {kind} {name:?}")]
    UnknownSynthName {
        /// `"action"` or `"mistake"`.
        kind: &'static str,
        /// The name given.
        name: String,
    },
    /// The image encoder failed (including IO errors of the caller's writer).
    #[error("image encoding failed: {0}")]
    Encoding(#[from] image::ImageError),
    /// A synthetic sequence id that [`crate::synth::parse_synthetic_id`] does not read, with the ids it knows.
    #[error(
        "unknown synthetic sequence '{id}'; {}",
        crate::synth::synthetic_hint()
    )]
    UnknownSyntheticId {
        /// The id given.
        id: String,
    },
    /// A named sequence to draw with no frames.
    #[error("{name}: the sequence has no frames")]
    NoFrames {
        /// The sequence's name.
        name: String,
    },
    /// A sequence to draw in which no joint is ever seen.
    #[error("{name}: no joint has confidence >= {threshold} in any frame: nothing to draw")]
    NothingSeen {
        /// The sequence's name.
        name: String,
        /// The confidence threshold in use.
        threshold: f64,
    },
    /// No frame (or panel) was given to draw.
    #[error("no frames to draw")]
    NothingToDraw,
    /// An image frame whose size does not fit a picture's `u32` sides.
    #[error("{name}: frame of {width} x {height} pixels is too large")]
    FrameTooLarge {
        /// The sequence's name.
        name: String,
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
    },
    /// A strip of panels wider than the widest picture drawn.
    #[error("a strip of {panels} panels {width} pixels wide is too wide")]
    StripTooWide {
        /// The number of panels.
        panels: usize,
        /// The width of one panel.
        width: u32,
    },
    /// What went wrong with a named sequence, and at which step (the cause is the source).
    #[error("{name}: {context}")]
    Named {
        /// The sequence's name.
        name: String,
        /// The step, e.g. `filling missing joints`.
        context: &'static str,
        /// The cause.
        #[source]
        source: Box<FeatureError>,
    },
}

impl FeatureError {
    /// `source`, said of the sequence `name` at step `context`.
    pub fn named(name: &str, context: &'static str, source: FeatureError) -> FeatureError {
        FeatureError::Named {
            name: name.to_string(),
            context,
            source: Box::new(source),
        }
    }
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, FeatureError>;
