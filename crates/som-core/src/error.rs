//! Errors of the growing networks, split by phase: parameters, input data, snapshots.

use thiserror::Error;

/// A parameter that breaks one of the documented rules. One variant per rule, carrying the bad value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamError {
    /// a_T must lie in (0, 1].
    #[error("activity_threshold must be in (0, 1], got {0}")]
    ActivityThreshold(f64),
    /// h_T must lie in (0, 1].
    #[error("firing_threshold must be in (0, 1], got {0}")]
    FiringThreshold(f64),
    /// eps_b must lie in (0, 1].
    #[error("bmu_learning_rate must be in (0, 1], got {0}")]
    BmuLearningRate(f64),
    /// eps_n must lie in [0, eps_b].
    #[error("neighbor_learning_rate must be in [0, bmu_learning_rate = {bmu}], got {value}")]
    NeighborLearningRate {
        /// The offending neighbour rate.
        value: f64,
        /// The BMU rate it must not exceed.
        bmu: f64,
    },
    /// kappa must be finite and greater than 1.
    #[error("habituation kappa must be finite and > 1, got {0}")]
    Kappa(f64),
    /// tau_b must lie in (0, 1/kappa) for the discrete rule to stay in (1 - 1/kappa, 1].
    #[error("bmu_habituation_rate must be in (0, 1/kappa = {limit:.4}), got {value}")]
    BmuHabituationRate {
        /// The offending rate.
        value: f64,
        /// 1/kappa.
        limit: f64,
    },
    /// tau_n must lie in (0, 1/kappa).
    #[error("neighbor_habituation_rate must be in (0, 1/kappa = {limit:.4}), got {value}")]
    NeighborHabituationRate {
        /// The offending rate.
        value: f64,
        /// 1/kappa.
        limit: f64,
    },
    /// The closed-form habituation's time constants must be positive and finite.
    #[error("closed-form habituation time constants must be finite and > 0, got tau_b {bmu}, tau_n {neighbor}")]
    ClosedFormTau {
        /// tau_b.
        bmu: f64,
        /// tau_n.
        neighbor: f64,
    },
    /// max_edge_age must be at least 1.
    #[error("max_edge_age must be >= 1, got {0}")]
    MaxEdgeAge(u32),
    /// max_nodes must be at least 2 (the two initial nodes).
    #[error("max_nodes must be >= 2, got {0}")]
    MaxNodes(usize),
    /// K, the number of context levels, is bounded to keep a node's size sane.
    #[error("context_depth must be in 0..=32, got {0}")]
    ContextDepth(usize),
    /// beta must lie in [0, 1].
    #[error("beta must be in [0, 1], got {0}")]
    Beta(f64),
    /// The context weights alpha_0..alpha_K must be K+1 finite non-negative values with alpha_0 > 0.
    #[error("context_weights must be {expected} finite values >= 0 with alpha_0 > 0, got {got:?}")]
    ContextWeights {
        /// K + 1.
        expected: usize,
        /// What was given.
        got: Vec<f64>,
    },
    /// The label decay a_dec must be finite and non-negative.
    #[error("label_decay must be finite and >= 0, got {0}")]
    LabelDecay(f64),
    /// GNG's lambda must be at least 1.
    #[error("insertion_interval must be >= 1, got {0}")]
    InsertionInterval(usize),
    /// GNG's alpha must lie in [0, 1].
    #[error("error_reduction must be in [0, 1], got {0}")]
    ErrorReduction(f64),
    /// GNG's d must lie in [0, 1].
    #[error("error_decay must be in [0, 1], got {0}")]
    ErrorDecay(f64),
}

/// Input data that cannot be learned from or evaluated.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DataError {
    /// No rows.
    #[error("the data set is empty")]
    Empty,
    /// Fewer rows than the initialisation needs.
    #[error("initialisation needs at least {needed} samples, got {got}")]
    TooFewSamples {
        /// How many are needed.
        needed: usize,
        /// How many were given.
        got: usize,
    },
    /// A row of the wrong length.
    #[error("row {row}: expected {expected} values, got {got}")]
    Dimension {
        /// Row index (0-based) within the data given.
        row: usize,
        /// The network's input dimension.
        expected: usize,
        /// The row's length.
        got: usize,
    },
    /// A NaN or infinite value.
    #[error("row {row}, column {column}: value {value} is not finite")]
    NonFinite {
        /// Row index (0-based).
        row: usize,
        /// Column index (0-based).
        column: usize,
        /// The value.
        value: f64,
    },
    /// A value so large that squared distances could overflow to infinity.
    #[error(
        "row {row}, column {column}: value {value:e} is outside +-{limit:e} (squared distances would \
         overflow; scale the data first)",
        limit = MAX_ABS_INPUT
    )]
    TooLarge {
        /// Row index (0-based).
        row: usize,
        /// Column index (0-based).
        column: usize,
        /// The value.
        value: f64,
    },
    /// Zero-dimensional input.
    #[error("input dimension must be >= 1")]
    ZeroDimension,
    /// Labels and rows disagree in number.
    #[error("{rows} rows but {labels} labels")]
    LabelCount {
        /// Row count.
        rows: usize,
        /// Label count.
        labels: usize,
    },
}

/// A snapshot that cannot be read back.
#[derive(Debug, Error)]
pub enum SnapshotError {
    /// Not MessagePack of the expected shape.
    #[error("not a model snapshot: {0}")]
    Decode(String),
    /// Encoding failed.
    #[error("could not encode the snapshot: {0}")]
    Encode(String),
    /// Written by a newer (or unknown) version of this crate.
    #[error(
        "snapshot format version {found} is not supported (this build reads version {supported})"
    )]
    Version {
        /// The file's version.
        found: u32,
        /// The version this build writes and reads.
        supported: u32,
    },
    /// Decoded, but inconsistent: lengths, ids, values.
    #[error("invalid snapshot: {0}")]
    Invalid(String),
    /// The stored parameters break a rule.
    #[error("invalid parameters in snapshot: {0}")]
    Params(#[from] ParamError),
    /// The checksum does not match the contents.
    #[error(transparent)]
    Damaged(#[from] crate::persist::SealError),
}

impl From<crate::persist::HeaderError> for SnapshotError {
    fn from(error: crate::persist::HeaderError) -> Self {
        match error {
            crate::persist::HeaderError::Version { found, supported } => {
                SnapshotError::Version { found, supported }
            }
            other => SnapshotError::Decode(other.to_string()),
        }
    }
}

/// Any error of this crate.
#[derive(Debug, Error)]
pub enum SomError {
    /// Bad parameters.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// Bad input data.
    #[error(transparent)]
    Data(#[from] DataError),
    /// Bad snapshot.
    #[error(transparent)]
    Snapshot(#[from] SnapshotError),
}

/// The largest magnitude an input value may have: squares of differences of values up to this size, summed
/// over any practical dimension, stay finite (1e150 squared is 1e300; `f64::MAX` is 1.8e308).
pub const MAX_ABS_INPUT: f64 = 1e150;

/// The error for a value outside `[-MAX_ABS_INPUT, MAX_ABS_INPUT]` (or NaN), if it is one.
pub(crate) fn check_value(row: usize, column: usize, value: f64) -> Result<(), DataError> {
    if value.abs() <= MAX_ABS_INPUT {
        Ok(())
    } else if value.is_finite() {
        Err(DataError::TooLarge { row, column, value })
    } else {
        Err(DataError::NonFinite { row, column, value })
    }
}

/// Checks one row: its length and that every value is finite and within [`MAX_ABS_INPUT`].
pub(crate) fn check_row(row: usize, x: &[f64], dim: usize) -> Result<(), DataError> {
    if x.len() != dim {
        return Err(DataError::Dimension {
            row,
            expected: dim,
            got: x.len(),
        });
    }
    if let Some((column, &value)) = x
        .iter()
        .enumerate()
        .find(|(_, v)| check_value(0, 0, **v).is_err())
    {
        return check_value(row, column, value);
    }
    Ok(())
}

/// Checks a whole matrix (rows = samples).
pub(crate) fn check_matrix(
    data: ndarray::ArrayView2<'_, f64>,
    dim: usize,
) -> Result<(), DataError> {
    if data.ncols() != dim {
        return Err(DataError::Dimension {
            row: 0,
            expected: dim,
            got: data.ncols(),
        });
    }
    for (r, row) in data.rows().into_iter().enumerate() {
        for (c, &v) in row.iter().enumerate() {
            check_value(r, c, v)?;
        }
    }
    Ok(())
}
