//! The assessment architecture (the chapter's Section 4; Parisi, Magg & Wermter 2016, RO-MAN): training,
//! the prediction p (Eq. 12), the feedback f (Eq. 11) overall and per joint, and the baseline f_b.
//!
//! # Architecture
//! The layers (steps 1 to 5) are [`hierarchy::predictive::PredictiveStack`], trained from
//! [`AssessParams::stack`]; this crate reads predictions and feedback from them.
//! 1. Each frame's pose is the 39-value hip-relative encoding of the 13 common joints
//!    ([`features::encode::hip_relative_frame`]); its motion is the difference from the previous frame's pose.
//!    Both are normalised ([`crate::normalise`]).
//! 2. Layer 1: a GWR G^P on poses and a GWR G^M on motion.
//! 3. Omega_t = [w_P(b_P(t)), motion_weight * w_M(b_M(t))], the concatenated layer-1 BMU weights (78 values).
//! 4. Layer 2: a Gamma-GWR G^I with K = 1 on the Omega sequences of correct repetitions only (context reset
//!    at each repetition's start).
//! 5. Baseline (the IJCNN 2015 model): a second Gamma-GWR with K = 1 on the pose BMU weights w_P alone.
//!
//! # Prediction and feedback
//! `p(Omega_{t-1}) = w_p` with `p = argmin_j ||c_{j,1} - Omega_{t-1}||` (Eq. 12), one O(|A|) scan. The
//! feedback is `f(t) = ||Omega_t - p(Omega_{t-1})||` (Eq. 11) on the normalised values. Since weights and
//! contexts live in the input space, the difference splits by joint: both the pose half and the motion half
//! of Omega are 13 joints x (x, y, z) (motion is a difference of poses), so joint j's share is
//! `f_j = sqrt(||d_pose_j||^2 + ||d_motion_j||^2)` over its 3 pose and 3 motion values, and
//! `sum_j f_j^2 = f^2` exactly. What the person is told is in input units (cm for UI-PRMD): the distance
//! between the predicted and the observed position of each joint, and the correction vector
//! `predicted - observed` (the direction in which the learned execution goes).
//!
//! The prediction applied recursively gives the learned continuation for any number of steps
//! ([`AssessmentModel::predict`]). Read literally, a node whose context is closest to its own weight
//! predicts itself forever (nodes of slow phases win several frames in a row, so their context learns their
//! own weight); the recursion therefore skips the nodes of the last `tabu` steps (1 by default; 0 is the
//! literal rule), which makes each predicted step move on along the learned trajectory.

use std::sync::OnceLock;

use features::encode::{hip_relative_frame, torso_length, PoseScaling, POSE_DIM};
use features::layout::Layout;
use features::SkeletonSequence;
use ndarray::{Array2, Array3, ArrayView2, Axis};
use serde::{Deserialize, Serialize};
use som_core::{GammaGwr, GrowingNetwork, Gwr, InferenceState, Network};

use crate::detect::{mistake_frames, peak_windowed, percentile};
use crate::error::{AssessError, Result};
use crate::normalise::Normaliser;
use crate::params::{AssessParams, Detection, FeedbackInput, RepetitionScore};
use crate::trajectory::{dtw, RowIndex, Trajectory};

/// The number of joints of the common body.
pub const JOINTS: usize = 13;
/// The length of Omega_t: pose BMU weight and motion BMU weight.
pub const OMEGA_DIM: usize = 2 * POSE_DIM;

/// The thresholds of a model: the fixed rule and the calibrated ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// The chapter's rule (f_T and the window i), from the parameters.
    pub fixed: Detection,
    /// The calibrated f_Omega threshold, if calibrated.
    pub calibrated: Option<f64>,
    /// The calibrated f_b threshold, if calibrated.
    pub calibrated_baseline: Option<f64>,
    /// Per-joint thresholds on f_j (13), if calibrated.
    pub joints: Option<Vec<f64>>,
    /// The scores (peak windowed f) of the held-out correct repetitions the calibration used.
    pub held_out_scores: Vec<f64>,
    /// The same for f_b.
    pub held_out_scores_baseline: Vec<f64>,
    /// The calibrated threshold on the trajectory score ([`RepetitionScore::Trajectory`]) for f_Omega, if
    /// calibrated. After [`AssessmentModel::enrol`], the enrolled person's threshold.
    #[serde(default)]
    pub trajectory: Option<f64>,
    /// The same for f_b.
    #[serde(default)]
    pub trajectory_baseline: Option<f64>,
    /// The trajectory scores of the held-out correct repetitions the calibration used (f_Omega, f_b).
    #[serde(default)]
    pub held_out_trajectory: Vec<f64>,
    /// The same for f_b.
    #[serde(default)]
    pub held_out_trajectory_baseline: Vec<f64>,
    /// Enrolment thresholds: for k = 1, 2, ... enrolled repetitions, the factor on the person's own level
    /// (see [`AssessmentModel::enrol`]) for f_Omega and f_b, calibrated by simulated enrolment of held-out
    /// training people. Empty when the calibration had no group with two or more repetitions.
    #[serde(default)]
    pub enrol_factors: Vec<(f64, f64)>,
    /// The number of held-out incorrect repetitions the calibration used
    /// ([`AssessmentModel::fit_with`]); 0: every threshold is the correct-only rule.
    #[serde(default)]
    pub held_out_incorrect: usize,
}

impl Thresholds {
    /// The f_Omega threshold in force: the calibrated one if any, else the fixed f_T.
    pub fn threshold(&self) -> f64 {
        self.calibrated.unwrap_or(self.fixed.threshold)
    }

    /// The f_b threshold in force.
    pub fn threshold_baseline(&self) -> f64 {
        self.calibrated_baseline.unwrap_or(self.fixed.threshold)
    }

    /// The threshold on the repetition score of `kind` (f_Omega, or f_b when `baseline`): the calibrated
    /// one, else the fixed f_T.
    pub fn repetition(&self, kind: RepetitionScore, baseline: bool) -> f64 {
        match (kind, baseline) {
            (RepetitionScore::PeakWindowed, false) => self.threshold(),
            (RepetitionScore::PeakWindowed, true) => self.threshold_baseline(),
            (RepetitionScore::Trajectory, false) => self.trajectory.unwrap_or(self.fixed.threshold),
            (RepetitionScore::Trajectory, true) => {
                self.trajectory_baseline.unwrap_or(self.fixed.threshold)
            }
        }
    }

    /// The per-joint threshold of joint j: calibrated, else an equal share `threshold / sqrt(13)`.
    pub fn joint(&self, j: usize) -> f64 {
        self.joints
            .as_ref()
            .and_then(|v| v.get(j).copied())
            .unwrap_or(self.threshold() / (JOINTS as f64).sqrt())
    }
}

/// The feedback on one joint in one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointFeedback {
    /// The joint's name (common body order).
    pub joint: String,
    /// f_j, the joint's share of f in normalised units (`sum_j f_j^2 = f^2`).
    pub feedback: f64,
    /// The distance between the predicted and the observed position of the joint, in input units.
    pub error: f64,
    /// `predicted - observed` position (x, y, z), in input units: the way to move.
    pub correction: [f64; 3],
    /// f_j is above the joint's threshold.
    pub off: bool,
}

/// The feedback on one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameFeedback {
    /// Frame index from the repetition's start (or from the stream's last reset).
    pub frame: usize,
    /// f_Omega(t); None for the first two frames (no motion yet, then no previous Omega).
    pub feedback: Option<f64>,
    /// f_b(t), the pose-only baseline.
    pub feedback_baseline: Option<f64>,
    /// Per-joint feedback (13, common order); empty when `feedback` is None.
    pub joints: Vec<JointFeedback>,
    /// f is above the threshold in force.
    pub exceeds: bool,
    /// Consecutive frames so far with f above the threshold.
    pub run: usize,
    /// The run has reached the window: a mistake is detected at this frame (as a live stream can tell).
    pub mistake: bool,
    /// The same for f_b.
    pub mistake_baseline: bool,
    /// The G^P, G^M BMUs of the frame (None on the first frame for G^M).
    pub pose_node: usize,
    /// G^M's BMU, when the frame has a motion.
    pub motion_node: Option<usize>,
}

/// The assessment of a whole repetition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SequenceAssessment {
    /// Per frame.
    pub frames: Vec<FrameFeedback>,
    /// f_Omega per frame (NaN where undefined).
    pub feedback: Vec<f64>,
    /// f_b per frame (NaN where undefined).
    pub feedback_baseline: Vec<f64>,
    /// The repetition score in force ([`AssessParams::score`]): peak windowed f_Omega or the trajectory score.
    pub score: f64,
    /// The same for f_b.
    pub score_baseline: f64,
    /// Peak windowed f_Omega (see [`crate::detect`]).
    pub peak: f64,
    /// Peak windowed f_b.
    pub peak_baseline: f64,
    /// The trajectory score of f_Omega's model (see [`crate::trajectory`]), when the model scores by
    /// trajectory.
    pub trajectory: Option<f64>,
    /// The same for f_b.
    pub trajectory_baseline: Option<f64>,
    /// Flagged by the f_Omega threshold in force.
    pub flagged: bool,
    /// Flagged by the f_b threshold in force.
    pub flagged_baseline: bool,
    /// Frames in a run of at least `window` frames above the threshold (the frames of the mistake).
    pub mistake_frames: Vec<bool>,
}

/// A trained assessment model: normalisation, G^P, G^M, G^I, the baseline network and the thresholds.
#[derive(Debug, Clone, PartialEq)]
pub struct AssessmentModel {
    pub(crate) params: AssessParams,
    pub(crate) unit: String,
    pub(crate) normaliser: Normaliser,
    pub(crate) pose_net: Gwr,
    pub(crate) motion_net: Gwr,
    pub(crate) integration: GammaGwr,
    pub(crate) baseline: GammaGwr,
    pub(crate) thresholds: Thresholds,
    pub(crate) trajectories: Vec<Trajectory>,
    pub(crate) enrolment: Option<Enrolment>,
    /// The networks' contexts laid out for the scan of Eq. 12, built on first use.
    pub(crate) contexts: contexts::ContextIndex,
    /// The trajectories' distinct rows, built on first use (reset when the trajectories change).
    pub(crate) trajectory_index: TrajectoryIndex,
}

/// The [`RowIndex`] of the trajectories' poses (f_Omega) and of their baseline rows (f_b), built on first
/// use. Equal whatever it holds, so that it never makes two models unequal.
#[derive(Debug, Clone, Default)]
pub(crate) struct TrajectoryIndex(OnceLock<[RowIndex; 2]>);

impl PartialEq for TrajectoryIndex {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl TrajectoryIndex {
    /// The indexes of (pose, baseline) rows, path `i` being trajectory `i`.
    pub(crate) fn get(&self, trajectories: &[Trajectory]) -> &[RowIndex; 2] {
        self.0.get_or_init(|| {
            [
                RowIndex::build(POSE_DIM, trajectories.iter().map(|t| &t.pose[..])),
                RowIndex::build(POSE_DIM, trajectories.iter().map(|t| &t.baseline[..])),
            ]
        })
    }
}

/// Whom a model was enrolled for ([`AssessmentModel::enrol`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Enrolment {
    /// The person's name or id, as given.
    pub person: String,
    /// The number of correct repetitions enrolled.
    pub repetitions: usize,
    /// The person's own level: the mean leave-one-out trajectory score of the enrolled repetitions
    /// (f_Omega, f_b); the thresholds are factors times these.
    pub level: (f64, f64),
}

/// The largest k the enrolment thresholds are calibrated for; more repetitions use k's factor.
pub const MAX_ENROL_CALIBRATION: usize = 5;

/// A repetition encoded for training: raw hip-relative poses (frames, 39), and per-frame unit factors.
struct Encoded {
    poses: Array2<f64>,
}

fn encode(seq: &SkeletonSequence, scaling: PoseScaling) -> Result<Encoded> {
    Ok(Encoded {
        poses: features::encode::hip_relative(seq, scaling)?,
    })
}

/// A caller's request to stop a long fit: asked between training steps; `true` stops it with
/// [`AssessError::Interrupted`].
pub(crate) type Stop<'a> = Option<&'a dyn Fn() -> bool>;

fn stopped(stop: Stop<'_>) -> Result<()> {
    match stop {
        Some(f) if f() => Err(AssessError::Interrupted),
        _ => Ok(()),
    }
}

/// The node whose context c_{j,1} is nearest to `query` in G^I (or, with `baseline`, in the baseline
/// network), skipping `exclude` (Eq. 12). Ties go to the lowest id. Falls back to the unrestricted nearest
/// when every node is excluded. Several nodes at a time ([`contexts::ContextBlocks`]), the same node as the
/// node-by-node loop.
fn nearest_context(
    model: &AssessmentModel,
    baseline: bool,
    query: &[f64],
    exclude: &[usize],
) -> usize {
    let blocks = model.contexts.get(&model.integration, &model.baseline);
    blocks[usize::from(baseline)].nearest(query, exclude)
}

/// Per-frame factors that turn encoded pose values into input units: 1 without scaling, the torso length
/// with [`PoseScaling::TorsoLength`].
pub fn unit_factors(seq: &SkeletonSequence, scaling: PoseScaling) -> Result<Vec<f64>> {
    match scaling {
        PoseScaling::None => Ok(vec![1.0; seq.frames()]),
        PoseScaling::TorsoLength => (0..seq.frames())
            .map(|t| {
                Ok(torso_length(
                    seq.positions().index_axis(Axis(0), t),
                    seq.layout(),
                )?)
            })
            .collect(),
    }
}

/// A repetition's normalised observed poses and its trajectory scores (f_Omega, f_b) against the learned
/// paths.
type Scored = (Vec<f64>, f64, f64);

mod assessor;
mod calibrate;
mod checks;
mod contexts;
mod enrol;
mod fit;

use calibrate::simulate_enrolment_incorrect;
pub use calibrate::{separating_threshold, FitOptions, Incorrect};
use enrol::{enrolment_level, simulate_enrolment};

pub use assessor::Assessor;
pub(crate) use checks::{network_gamma, network_gwr, validate};
pub use fit::SharedFits;
