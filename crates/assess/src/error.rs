//! The crate's error type, split by phase: parameters, input data, model files, and the errors of the
//! crates underneath.

/// Everything that can go wrong in `assess`. No function of the crate panics on bad input.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AssessError {
    /// A parameter outside its range; carries the parameter's name, the bad value and the range.
    #[error("{name} must be {expected}, got {value}")]
    Param {
        /// The parameter's name as in [`crate::AssessParams`].
        name: &'static str,
        /// The bad value.
        value: f64,
        /// The range, in words.
        expected: &'static str,
    },
    /// No training repetition has the three frames a repetition needs (a pose, a motion, a transition).
    #[error("need at least one training repetition with 3 or more frames, got {usable} usable of {given}")]
    NotEnoughData {
        /// Repetitions given.
        given: usize,
        /// Repetitions with 3 or more frames.
        usable: usize,
    },
    /// Training data without any variation: the normalisation would divide by zero.
    #[error("the training {stream} values do not vary (total standard deviation {spread}); cannot normalise")]
    Degenerate {
        /// `pose` or `motion`.
        stream: &'static str,
        /// The total standard deviation found.
        spread: f64,
    },
    /// The caller stopped the fit ([`crate::FitOptions::stop`]); no model is made.
    #[error("training interrupted")]
    Interrupted,
    /// A pose vector of the wrong length or with a non-finite value.
    #[error("pose vector: {0}")]
    BadPose(String),
    /// A model file that cannot be decoded.
    #[error("model file: cannot decode: {0}")]
    Decode(String),
    /// A model that cannot be encoded.
    #[error("model file: cannot encode: {0}")]
    Encode(String),
    /// A model file of another format version.
    #[error("model file: format version {found} is not supported (this build reads version {supported})")]
    Version {
        /// The version in the file.
        found: u32,
        /// The version this build reads.
        supported: u32,
    },
    /// A model file whose contents are inconsistent.
    #[error("model file: invalid: {0}")]
    Invalid(String),
    /// From `features` (encodings, drawing).
    #[error(transparent)]
    Feature(#[from] features::FeatureError),
    /// The frames of a repetition do not stack into one sequence (their shapes differ).
    #[error("{0}")]
    Frames(ndarray::ShapeError),
    /// From `som-core` (network parameters, data, snapshots).
    #[error(transparent)]
    Som(#[from] som_core::SomError),
    /// From `som-core` input checks.
    #[error(transparent)]
    Data(#[from] som_core::DataError),
    /// From `som-core` network snapshots inside a model file.
    #[error(transparent)]
    Snapshot(#[from] som_core::SnapshotError),
    /// From the layers ([`hierarchy::predictive`]), other than a stop, still data or a network's refusal.
    #[error(transparent)]
    Layers(hierarchy::HierarchyError),
    /// The file's checksum does not match its contents.
    #[error(transparent)]
    Damaged(#[from] som_core::persist::SealError),
}

impl From<som_core::persist::HeaderError> for AssessError {
    fn from(error: som_core::persist::HeaderError) -> Self {
        match error {
            som_core::persist::HeaderError::Version { found, supported } => {
                AssessError::Version { found, supported }
            }
            other => AssessError::Decode(other.to_string()),
        }
    }
}

impl From<hierarchy::HierarchyError> for AssessError {
    /// The layers' errors ([`hierarchy::predictive`]) in this crate's terms: a stop is
    /// [`AssessError::Interrupted`], still data [`AssessError::Degenerate`], a network's refusal
    /// [`AssessError::Som`].
    fn from(error: hierarchy::HierarchyError) -> Self {
        use hierarchy::{DataError, HierarchyError};
        match error {
            HierarchyError::Interrupted { .. } => AssessError::Interrupted,
            HierarchyError::Data(DataError::Degenerate { stream, spread }) => {
                AssessError::Degenerate { stream, spread }
            }
            HierarchyError::Network { source, .. } => AssessError::Som(source),
            other => AssessError::Layers(other),
        }
    }
}

/// `Result` with [`AssessError`].
pub type Result<T> = std::result::Result<T, AssessError>;
