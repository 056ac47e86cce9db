//! The assessment architecture (the chapter's Section 4; Parisi, Magg & Wermter 2016, RO-MAN): training,
//! the prediction p (Eq. 12), the feedback f (Eq. 11) overall and per joint, and the baseline f_b.
//!
//! # Architecture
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

use features::encode::{hip_relative_frame, torso_length, PoseScaling, POSE_DIM};
use features::layout::Layout;
use features::SkeletonSequence;
use ndarray::{Array2, Array3, ArrayView2, Axis};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use som_core::{
    train, GammaGwr, GrowingNetwork, Gwr, InferenceState, Network, SequenceRef, TrainOptions,
};

use crate::detect::{mistake_frames, peak_windowed, percentile};
use crate::error::{AssessError, Result};
use crate::normalise::{Normaliser, StreamNormaliser};
use crate::params::{AssessParams, Detection, FeedbackInput, RepetitionScore};
use crate::trajectory::{dtw, Trajectory};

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

fn normalise_rows(rows: ArrayView2<'_, f64>, n: &StreamNormaliser) -> Array2<f64> {
    let mut out = Array2::zeros(rows.dim());
    let mut buf = vec![0.0; rows.ncols()];
    for (r, row) in rows.rows().into_iter().enumerate() {
        let x: Vec<f64> = row.to_vec();
        n.apply(&x, &mut buf);
        out.row_mut(r).assign(&ndarray::ArrayView1::from(&buf[..]));
    }
    out
}

fn stack(parts: &[Array2<f64>], dim: usize) -> Array2<f64> {
    let views: Vec<ArrayView2<'_, f64>> = parts.iter().map(|a| a.view()).collect();
    if views.is_empty() {
        return Array2::zeros((0, dim));
    }
    ndarray::concatenate(Axis(0), &views).unwrap_or_else(|_| Array2::zeros((0, dim)))
}

fn sub_seed(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

fn train_gwr(
    params: &som_core::GwrParams,
    sequences: &[Array2<f64>],
    epochs: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Gwr> {
    let all = stack(sequences, sequences.first().map_or(0, |s| s.ncols()));
    let net = Gwr::new(params.clone(), all.view(), rng)?;
    train_sequences(net, sequences, epochs)
}

fn train_gamma(
    params: &som_core::GammaGwrParams,
    sequences: &[Array2<f64>],
    epochs: usize,
    rng: &mut ChaCha8Rng,
) -> Result<GammaGwr> {
    let all = stack(sequences, sequences.first().map_or(0, |s| s.ncols()));
    let net = GammaGwr::new(params.clone(), all.view(), rng)?;
    train_sequences(net, sequences, epochs)
}

/// Trains an initialised network on unlabelled sequences (the context resets at each sequence start).
fn train_sequences<N: GrowingNetwork>(
    mut net: N,
    sequences: &[Array2<f64>],
    epochs: usize,
) -> Result<N> {
    let refs: Vec<SequenceRef<'_>> = sequences
        .iter()
        .map(|s| SequenceRef::unlabelled(s.view()))
        .collect();
    let options = TrainOptions {
        evaluate: false,
        ..TrainOptions::epochs(epochs)
    };
    train(&mut net, &refs, &options, &mut |_| {})?;
    Ok(net)
}

/// The node whose context c_{j,1} is nearest to `query`, skipping `exclude` (Eq. 12). Ties go to the lowest
/// id. Falls back to the unrestricted nearest when every node is excluded.
fn nearest_context(net: &GammaGwr, query: &[f64], exclude: &[usize]) -> usize {
    let mut best = None;
    let mut best_any = (0, f64::INFINITY);
    for j in 0..GrowingNetwork::node_count(net) {
        let c = net.context_vector(j, 1);
        let d: f64 = c.iter().zip(query).map(|(a, b)| (a - b) * (a - b)).sum();
        if d < best_any.1 {
            best_any = (j, d);
        }
        if exclude.contains(&j) {
            continue;
        }
        match best {
            Some((_, bd)) if bd <= d => {}
            _ => best = Some((j, d)),
        }
    }
    best.map_or(best_any.0, |(j, _)| j)
}

impl AssessmentModel {
    /// Trains the architecture on correct repetitions (any layout; all of one unit, named by `unit`, e.g.
    /// `"cm"`) and calibrates the thresholds on inner folds of them ([`crate::Calibration`]).
    ///
    /// Repetitions with fewer than 3 frames are skipped; at least one must remain.
    pub fn fit(params: &AssessParams, sequences: &[SkeletonSequence], unit: &str) -> Result<Self> {
        let groups: Vec<u32> = (0..sequences.len() as u32).collect();
        Self::fit_grouped(params, sequences, &groups, unit)
    }

    /// As [`AssessmentModel::fit`], with the calibration's inner folds formed by group (e.g. the person of
    /// each repetition), so that the calibrated threshold is that of unseen *people*: group number k (in
    /// sorted order of the distinct groups) goes to inner fold k mod `inner_folds`. `groups` has one entry a
    /// sequence.
    pub fn fit_grouped(
        params: &AssessParams,
        sequences: &[SkeletonSequence],
        groups: &[u32],
        unit: &str,
    ) -> Result<Self> {
        params.check()?;
        if groups.len() != sequences.len() {
            return Err(AssessError::Param {
                name: "groups",
                value: groups.len() as f64,
                expected: "one group per sequence",
            });
        }
        let mut distinct: Vec<u32> = groups.to_vec();
        distinct.sort_unstable();
        distinct.dedup();
        let mut usable = Vec::new();
        let mut usable_groups = Vec::new();
        for (seq, g) in sequences.iter().zip(groups) {
            let e = encode(seq, params.scaling)?;
            if e.poses.nrows() >= 3 {
                usable.push(e);
                usable_groups.push(distinct.binary_search(g).unwrap_or(0));
            }
        }
        if usable.is_empty() {
            return Err(AssessError::NotEnoughData {
                given: sequences.len(),
                usable: 0,
            });
        }
        let fold_of: Vec<usize> = {
            let mut present: Vec<usize> = usable_groups.clone();
            present.sort_unstable();
            present.dedup();
            usable_groups
                .iter()
                .map(|g| present.binary_search(g).unwrap_or(0))
                .collect()
        };
        let group_count = fold_of.iter().max().map_or(0, |m| m + 1);
        let mut model = Self::fit_core(params, &usable, unit)?;
        let folds = params.calibration.inner_folds.min(group_count);
        let mut scores = Vec::new();
        let mut scores_b = Vec::new();
        let mut traj = (Vec::new(), Vec::new());
        let mut ratios: Vec<(Vec<f64>, Vec<f64>)> =
            vec![(Vec::new(), Vec::new()); MAX_ENROL_CALIBRATION];
        let mut joint_values: Vec<Vec<f64>> = vec![Vec::new(); JOINTS];
        let by_trajectory = params.score == RepetitionScore::Trajectory;
        if folds >= 2 {
            for fold in 0..folds {
                let train_part: Vec<&Encoded> = usable
                    .iter()
                    .zip(&fold_of)
                    .filter(|(_, g)| *g % folds != fold)
                    .map(|(e, _)| e)
                    .collect();
                let train_owned: Vec<Encoded> = train_part
                    .iter()
                    .map(|e| Encoded {
                        poses: e.poses.clone(),
                    })
                    .collect();
                let inner = Self::fit_core(params, &train_owned, unit)?;
                let mut held_groups: Vec<(usize, Vec<Scored>)> = Vec::new();
                for (e, g) in usable.iter().zip(&fold_of) {
                    if *g % folds != fold {
                        continue;
                    }
                    let a =
                        inner.collect_scores(e, &mut scores, &mut scores_b, &mut joint_values)?;
                    if let (Some(t), Some(tb)) = (a.trajectory, a.trajectory_baseline) {
                        traj.0.push(t);
                        traj.1.push(tb);
                        let obs = inner.observed_poses(e.poses.view());
                        match held_groups.iter_mut().find(|(h, _)| h == g) {
                            Some((_, v)) => v.push((obs, t, tb)),
                            None => held_groups.push((*g, vec![(obs, t, tb)])),
                        }
                    }
                }
                if by_trajectory {
                    for (_, reps) in &held_groups {
                        simulate_enrolment(reps, &mut ratios);
                    }
                }
            }
        } else {
            for e in &usable {
                let a = model.collect_scores(e, &mut scores, &mut scores_b, &mut joint_values)?;
                if let (Some(t), Some(tb)) = (a.trajectory, a.trajectory_baseline) {
                    traj.0.push(t);
                    traj.1.push(tb);
                }
            }
        }
        let c = params.calibration;
        model.thresholds.calibrated = percentile(&scores, c.percentile).map(|v| v * c.margin);
        model.thresholds.calibrated_baseline =
            percentile(&scores_b, c.percentile).map(|v| v * c.margin);
        let joints: Option<Vec<f64>> = joint_values
            .iter()
            .map(|v| percentile(v, c.joint_percentile).map(|p| p * c.margin))
            .collect();
        model.thresholds.joints = joints;
        model.thresholds.held_out_scores = scores;
        model.thresholds.held_out_scores_baseline = scores_b;
        model.thresholds.trajectory = percentile(&traj.0, c.percentile).map(|v| v * c.margin);
        model.thresholds.trajectory_baseline =
            percentile(&traj.1, c.percentile).map(|v| v * c.margin);
        model.thresholds.held_out_trajectory = traj.0;
        model.thresholds.held_out_trajectory_baseline = traj.1;
        model.thresholds.enrol_factors = ratios
            .iter()
            .map_while(|(r, rb)| {
                Some((
                    percentile(r, c.percentile)? * c.margin,
                    percentile(rb, c.percentile)? * c.margin,
                ))
            })
            .collect();
        Ok(model)
    }

    /// The normalised observed poses of an encoded repetition from its second frame on (the frames that have
    /// a motion, as in training), `frames x 39` row-major.
    fn observed_poses(&self, poses: ArrayView2<'_, f64>) -> Vec<f64> {
        let mut out = Vec::with_capacity(poses.nrows().saturating_sub(1) * POSE_DIM);
        let mut buf = vec![0.0; POSE_DIM];
        for row in poses.rows().into_iter().skip(1) {
            self.normaliser.pose.apply(&row.to_vec(), &mut buf);
            out.extend_from_slice(&buf);
        }
        out
    }

    /// The trajectory scores (f_Omega, f_b) of normalised observed poses: the smallest DTW distance to any
    /// stored trajectory. None without trajectories.
    fn trajectory_scores(&self, observed: &[f64]) -> Option<(f64, f64)> {
        if self.trajectories.is_empty() {
            return None;
        }
        let mut best = (f64::INFINITY, f64::INFINITY);
        for t in &self.trajectories {
            let d = dtw(observed, &t.pose, POSE_DIM);
            let db = if t.enrolled {
                d
            } else {
                dtw(observed, &t.baseline, POSE_DIM)
            };
            best = (best.0.min(d), best.1.min(db));
        }
        Some(best)
    }

    /// Enrols a new person: `sequences` are k >= 1 of their correct repetitions. They join the learned
    /// trajectories (as their observed normalised poses), and the trajectory thresholds become the person's
    /// own: the factor calibrated for k (by simulated enrolment of held-out training people, see
    /// [`Thresholds::enrol_factors`]) times the person's level, the mean leave-one-out trajectory score of
    /// the enrolled repetitions (for k = 1, the repetition's score against the training trajectories).
    /// The networks and the normalisation are not changed. Replaces an earlier enrolment. Needs a model
    /// that scores by trajectory ([`RepetitionScore::Trajectory`]).
    pub fn enrol(&mut self, person: &str, sequences: &[SkeletonSequence]) -> Result<()> {
        if self.params.score != RepetitionScore::Trajectory {
            return Err(AssessError::Param {
                name: "score",
                value: 0.0,
                expected: "trajectory (enrolment adds trajectories)",
            });
        }
        self.trajectories.retain(|t| !t.enrolled);
        let mut reps = Vec::new();
        for seq in sequences {
            let poses = features::encode::hip_relative(seq, self.params.scaling)?;
            if poses.nrows() < 3 {
                continue;
            }
            let obs = self.observed_poses(poses.view());
            let (t, tb) = self.trajectory_scores(&obs).unwrap_or((0.0, 0.0));
            reps.push((obs, t, tb));
        }
        if reps.is_empty() {
            return Err(AssessError::NotEnoughData {
                given: sequences.len(),
                usable: 0,
            });
        }
        let level = enrolment_level(&reps, reps.len());
        let k = reps.len();
        if let Some(&(f, fb)) = self
            .thresholds
            .enrol_factors
            .get(k.min(MAX_ENROL_CALIBRATION) - 1)
            .or(self.thresholds.enrol_factors.last())
        {
            self.thresholds.trajectory = Some(f * level.0);
            self.thresholds.trajectory_baseline = Some(fb * level.1);
        }
        for (obs, _, _) in reps {
            self.trajectories.push(Trajectory {
                frames: obs.len() / POSE_DIM,
                baseline: obs.clone(),
                pose: obs,
                enrolled: true,
            });
        }
        self.enrolment = Some(Enrolment {
            person: person.to_string(),
            repetitions: k,
            level,
        });
        Ok(())
    }

    /// Whom the model was enrolled for, if anyone.
    pub fn enrolment(&self) -> Option<&Enrolment> {
        self.enrolment.as_ref()
    }

    /// The stored trajectories (learned and enrolled).
    pub fn trajectories(&self) -> &[Trajectory] {
        &self.trajectories
    }

    fn collect_scores(
        &self,
        e: &Encoded,
        scores: &mut Vec<f64>,
        scores_b: &mut Vec<f64>,
        joint_values: &mut [Vec<f64>],
    ) -> Result<SequenceAssessment> {
        let a = self.assess_poses(e.poses.view(), None)?;
        scores.push(a.peak);
        scores_b.push(a.peak_baseline);
        for frame in &a.frames {
            for (j, jf) in frame.joints.iter().enumerate() {
                if let Some(v) = joint_values.get_mut(j) {
                    v.push(jf.feedback);
                }
            }
        }
        Ok(a)
    }

    /// Trains the four networks on encoded repetitions, without calibration.
    fn fit_core(params: &AssessParams, usable: &[Encoded], unit: &str) -> Result<Self> {
        let mut pose_rows = Vec::new();
        let mut motion_rows = Vec::new();
        for e in usable {
            let (p, m) = features::encode::pose_and_motion(e.poses.view());
            pose_rows.push(p);
            motion_rows.push(m);
        }
        let normaliser = Normaliser {
            pose: StreamNormaliser::fit(stack(&pose_rows, POSE_DIM).view(), "pose")?,
            motion: StreamNormaliser::fit(stack(&motion_rows, POSE_DIM).view(), "motion")?,
        };
        let pose_n: Vec<Array2<f64>> = pose_rows
            .iter()
            .map(|p| normalise_rows(p.view(), &normaliser.pose))
            .collect();
        let motion_n: Vec<Array2<f64>> = motion_rows
            .iter()
            .map(|m| normalise_rows(m.view(), &normaliser.motion))
            .collect();
        let pose_net = train_gwr(
            &params.pose,
            &pose_n,
            params.layer1_epochs,
            &mut sub_seed(params.seed, 1),
        )?;
        let motion_net = train_gwr(
            &params.motion,
            &motion_n,
            params.layer1_epochs,
            &mut sub_seed(params.seed, 2),
        )?;
        let mut omegas = Vec::with_capacity(pose_n.len());
        let mut pose_only = Vec::with_capacity(pose_n.len());
        let mut ps = GrowingNetwork::new_state(&pose_net);
        let mut ms = GrowingNetwork::new_state(&motion_net);
        for (p, m) in pose_n.iter().zip(&motion_n) {
            let mut omega = Array2::zeros((p.nrows(), OMEGA_DIM));
            let mut wp = Array2::zeros((p.nrows(), POSE_DIM));
            for t in 0..p.nrows() {
                let xp = p.row(t).to_vec();
                let xm = m.row(t).to_vec();
                let bp = GrowingNetwork::infer(&pose_net, &mut ps, &xp)?.node;
                let bm = GrowingNetwork::infer(&motion_net, &mut ms, &xm)?.node;
                let w = GrowingNetwork::weight(&pose_net, bp);
                let v = GrowingNetwork::weight(&motion_net, bm);
                for d in 0..POSE_DIM {
                    omega[[t, d]] = w[d];
                    omega[[t, POSE_DIM + d]] = params.motion_weight * v[d];
                    wp[[t, d]] = w[d];
                }
            }
            omegas.push(omega);
            pose_only.push(wp);
        }
        let integration = train_gamma(
            &params.integration,
            &omegas,
            params.integration_epochs,
            &mut sub_seed(params.seed, 3),
        )?;
        let baseline = train_gamma(
            &params.integration,
            &pose_only,
            params.integration_epochs,
            &mut sub_seed(params.seed, 4),
        )?;
        let mut trajectories = Vec::new();
        if params.score == RepetitionScore::Trajectory {
            for (omega, wp) in omegas.iter().zip(&pose_only) {
                let mut si = GrowingNetwork::new_state(&integration);
                let mut sb = GrowingNetwork::new_state(&baseline);
                let mut pose = Vec::with_capacity(omega.nrows() * POSE_DIM);
                let mut base = Vec::with_capacity(omega.nrows() * POSE_DIM);
                for t in 0..omega.nrows() {
                    let o = omega.row(t).to_vec();
                    let bi = GrowingNetwork::infer(&integration, &mut si, &o)?.node;
                    pose.extend_from_slice(&GrowingNetwork::weight(&integration, bi)[..POSE_DIM]);
                    let w = wp.row(t).to_vec();
                    let bb = GrowingNetwork::infer(&baseline, &mut sb, &w)?.node;
                    base.extend_from_slice(GrowingNetwork::weight(&baseline, bb));
                }
                trajectories.push(Trajectory {
                    frames: omega.nrows(),
                    pose,
                    baseline: base,
                    enrolled: false,
                });
            }
        }
        Ok(AssessmentModel {
            params: params.clone(),
            unit: unit.to_string(),
            normaliser,
            pose_net,
            motion_net,
            integration,
            baseline,
            thresholds: Thresholds {
                fixed: params.detection,
                calibrated: None,
                calibrated_baseline: None,
                joints: None,
                held_out_scores: Vec::new(),
                held_out_scores_baseline: Vec::new(),
                trajectory: None,
                trajectory_baseline: None,
                held_out_trajectory: Vec::new(),
                held_out_trajectory_baseline: Vec::new(),
                enrol_factors: Vec::new(),
            },
            trajectories,
            enrolment: None,
        })
    }

    /// The parameters the model was trained with.
    pub fn params(&self) -> &AssessParams {
        &self.params
    }

    /// The unit of the input positions (as given at training), in which errors and corrections are reported.
    pub fn unit(&self) -> &str {
        &self.unit
    }

    /// The thresholds.
    pub fn thresholds(&self) -> &Thresholds {
        &self.thresholds
    }

    /// Replaces the thresholds (e.g. to use the fixed f_T only: set `calibrated` to None).
    pub fn set_thresholds(&mut self, thresholds: Thresholds) {
        self.thresholds = thresholds;
    }

    /// The normalisation.
    pub fn normaliser(&self) -> &Normaliser {
        &self.normaliser
    }

    /// G^P.
    pub fn pose_network(&self) -> &Gwr {
        &self.pose_net
    }

    /// G^M.
    pub fn motion_network(&self) -> &Gwr {
        &self.motion_net
    }

    /// G^I.
    pub fn integration_network(&self) -> &GammaGwr {
        &self.integration
    }

    /// The baseline's Gamma-GWR over pose BMU weights.
    pub fn baseline_network(&self) -> &GammaGwr {
        &self.baseline
    }

    /// The node counts of G^P, G^M, G^I and the baseline network.
    pub fn node_counts(&self) -> [usize; 4] {
        [
            GrowingNetwork::node_count(&self.pose_net),
            GrowingNetwork::node_count(&self.motion_net),
            GrowingNetwork::node_count(&self.integration),
            GrowingNetwork::node_count(&self.baseline),
        ]
    }

    /// p applied `steps` times from `omega` (78 values, normalised): the predicted Omega of the next `steps`
    /// frames, `(steps, 78)`. The first row is Eq. 12 exactly; later rows skip the nodes of the last `tabu`
    /// steps (see the module docs; 0 is the literal rule).
    pub fn predict(&self, omega: &[f64], steps: usize, tabu: usize) -> Result<Array2<f64>> {
        if omega.len() != OMEGA_DIM || omega.iter().any(|v| !v.is_finite()) {
            return Err(AssessError::BadPose(format!(
                "Omega must be {OMEGA_DIM} finite values, got {}",
                omega.len()
            )));
        }
        let mut out = Array2::zeros((steps, OMEGA_DIM));
        let mut recent: Vec<usize> = Vec::with_capacity(tabu + 1);
        let mut query = omega.to_vec();
        for s in 0..steps {
            let p = nearest_context(&self.integration, &query, &recent);
            let w = GrowingNetwork::weight(&self.integration, p);
            out.row_mut(s).assign(&ndarray::ArrayView1::from(w));
            query.copy_from_slice(w);
            if tabu > 0 {
                if recent.len() == tabu {
                    recent.remove(0);
                }
                recent.push(p);
            }
        }
        Ok(out)
    }

    /// Predicted hip-relative joint positions `(steps, 13, 3)` in input units for the frames after the
    /// stream's current frame (see [`Assessor::continuation`]).
    fn omega_rows_to_positions(&self, rows: ArrayView2<'_, f64>, unit_factor: f64) -> Array3<f64> {
        let mut out = Array3::zeros((rows.nrows(), JOINTS, 3));
        for (s, row) in rows.rows().into_iter().enumerate() {
            for j in 0..JOINTS {
                for c in 0..3 {
                    let d = 3 * j + c;
                    out[[s, j, c]] = self.normaliser.pose.invert(d, row[d]) * unit_factor;
                }
            }
        }
        out
    }

    /// A streaming assessor over this model (state: the previous frame; O(|A|) work a frame).
    pub fn assessor(&self) -> Assessor<'_> {
        Assessor::new(self)
    }

    /// Assesses a whole repetition (any layout).
    pub fn assess(&self, seq: &SkeletonSequence) -> Result<SequenceAssessment> {
        let poses = features::encode::hip_relative(seq, self.params.scaling)?;
        let factors = unit_factors(seq, self.params.scaling)?;
        self.assess_poses(poses.view(), Some(&factors))
    }

    /// Assesses a repetition given as raw hip-relative poses `(frames, 39)` (in the encoding of the model's
    /// scaling) and optional per-frame unit factors (torso lengths when the model scales by torso length).
    pub fn assess_poses(
        &self,
        poses: ArrayView2<'_, f64>,
        unit_factors: Option<&[f64]>,
    ) -> Result<SequenceAssessment> {
        let mut a = self.assessor();
        let mut frames = Vec::with_capacity(poses.nrows());
        for (t, row) in poses.rows().into_iter().enumerate() {
            let factor = unit_factors.and_then(|f| f.get(t).copied()).unwrap_or(1.0);
            frames.push(a.push_pose(&row.to_vec(), factor)?);
        }
        let feedback: Vec<f64> = frames
            .iter()
            .map(|f| f.feedback.unwrap_or(f64::NAN))
            .collect();
        let feedback_baseline: Vec<f64> = frames
            .iter()
            .map(|f| f.feedback_baseline.unwrap_or(f64::NAN))
            .collect();
        let window = self.thresholds.fixed.window;
        let peak = peak_windowed(&feedback, window);
        let peak_baseline = peak_windowed(&feedback_baseline, window);
        let threshold = self.thresholds.threshold();
        let defined: Vec<f64> = feedback
            .iter()
            .map(|v| if v.is_finite() { *v } else { 0.0 })
            .collect();
        let kind = self.params.score;
        let trajectory = match kind {
            RepetitionScore::Trajectory => self.trajectory_scores(&self.observed_poses(poses)),
            RepetitionScore::PeakWindowed => None,
        };
        let (score, score_baseline) = match (kind, trajectory) {
            (RepetitionScore::Trajectory, Some(t)) => t,
            _ => (peak, peak_baseline),
        };
        Ok(SequenceAssessment {
            frames,
            mistake_frames: mistake_frames(&defined, threshold, window),
            flagged: score > self.thresholds.repetition(kind, false),
            flagged_baseline: score_baseline > self.thresholds.repetition(kind, true),
            feedback,
            feedback_baseline,
            score,
            score_baseline,
            peak,
            peak_baseline,
            trajectory: trajectory.map(|t| t.0),
            trajectory_baseline: trajectory.map(|t| t.1),
        })
    }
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

/// Streaming assessment: one frame at a time, as a camera delivers them.
#[derive(Debug, Clone)]
pub struct Assessor<'m> {
    model: &'m AssessmentModel,
    frame: usize,
    prev_pose: Option<Vec<f64>>,
    prev_omega: Option<Vec<f64>>,
    prev_omega_b: Option<Vec<f64>>,
    current_omega: Option<Vec<f64>>,
    unit_factor: f64,
    run: usize,
    run_b: usize,
    pose_state: InferenceState,
    motion_state: InferenceState,
    xp: Vec<f64>,
    xm: Vec<f64>,
    motion_raw: Vec<f64>,
}

impl<'m> Assessor<'m> {
    /// A fresh stream.
    pub fn new(model: &'m AssessmentModel) -> Self {
        Assessor {
            model,
            frame: 0,
            prev_pose: None,
            prev_omega: None,
            prev_omega_b: None,
            current_omega: None,
            unit_factor: 1.0,
            run: 0,
            run_b: 0,
            pose_state: GrowingNetwork::new_state(&model.pose_net),
            motion_state: GrowingNetwork::new_state(&model.motion_net),
            xp: vec![0.0; POSE_DIM],
            xm: vec![0.0; POSE_DIM],
            motion_raw: vec![0.0; POSE_DIM],
        }
    }

    /// Starts a new repetition.
    pub fn reset(&mut self) {
        *self = Assessor::new(self.model);
    }

    /// Assesses one frame of joint positions `(joints, 3)` of `layout`.
    pub fn push_frame(
        &mut self,
        frame: ArrayView2<'_, f64>,
        layout: Layout,
    ) -> Result<FrameFeedback> {
        let scaling = self.model.params.scaling;
        let pose = hip_relative_frame(frame, layout, scaling)?;
        let factor = match scaling {
            PoseScaling::None => 1.0,
            PoseScaling::TorsoLength => torso_length(frame, layout)?,
        };
        self.push_pose(&pose.to_vec(), factor)
    }

    /// Assesses one frame given as a raw hip-relative pose (39 values in the model's encoding) and the factor
    /// that turns it into input units (1 without scaling).
    pub fn push_pose(&mut self, pose: &[f64], unit_factor: f64) -> Result<FrameFeedback> {
        if pose.len() != POSE_DIM {
            return Err(AssessError::BadPose(format!(
                "expected {POSE_DIM} values, got {}",
                pose.len()
            )));
        }
        if let Some(i) = pose.iter().position(|v| !v.is_finite()) {
            return Err(AssessError::BadPose(format!(
                "value {} at index {i} is not finite",
                pose[i]
            )));
        }
        if !(unit_factor.is_finite() && unit_factor > 0.0) {
            return Err(AssessError::BadPose(format!(
                "unit factor must be finite and > 0, got {unit_factor}"
            )));
        }
        let model = self.model;
        let frame = self.frame;
        self.frame += 1;
        self.unit_factor = unit_factor;
        model.normaliser.pose.apply(pose, &mut self.xp);
        let bp = GrowingNetwork::infer(&model.pose_net, &mut self.pose_state, &self.xp)?.node;
        let Some(prev) = self.prev_pose.replace(pose.to_vec()) else {
            return Ok(FrameFeedback {
                frame,
                feedback: None,
                feedback_baseline: None,
                joints: Vec::new(),
                exceeds: false,
                run: 0,
                mistake: false,
                mistake_baseline: false,
                pose_node: bp,
                motion_node: None,
            });
        };
        for ((m, a), b) in self.motion_raw.iter_mut().zip(pose).zip(&prev) {
            *m = a - b;
        }
        model
            .normaliser
            .motion
            .apply(&self.motion_raw, &mut self.xm);
        let bm = GrowingNetwork::infer(&model.motion_net, &mut self.motion_state, &self.xm)?.node;
        let mw = model.params.motion_weight;
        let wp = GrowingNetwork::weight(&model.pose_net, bp);
        let wm = GrowingNetwork::weight(&model.motion_net, bm);
        let mut omega = Vec::with_capacity(OMEGA_DIM);
        omega.extend_from_slice(wp);
        omega.extend(wm.iter().map(|v| mw * v));
        let omega_b = wp.to_vec();
        let (actual, actual_b): (Vec<f64>, &[f64]) = match model.params.feedback_input {
            FeedbackInput::BmuWeights => (omega.clone(), wp),
            FeedbackInput::Observed => {
                let mut v = self.xp.clone();
                v.extend(self.xm.iter().map(|x| mw * x));
                (v, &self.xp)
            }
        };
        let mut out = FrameFeedback {
            frame,
            feedback: None,
            feedback_baseline: None,
            joints: Vec::new(),
            exceeds: false,
            run: 0,
            mistake: false,
            mistake_baseline: false,
            pose_node: bp,
            motion_node: Some(bm),
        };
        if let (Some(prev_omega), Some(prev_omega_b)) = (&self.prev_omega, &self.prev_omega_b) {
            let p = nearest_context(&model.integration, prev_omega, &[]);
            let pred = GrowingNetwork::weight(&model.integration, p);
            let pb = nearest_context(&model.baseline, prev_omega_b, &[]);
            let pred_b = GrowingNetwork::weight(&model.baseline, pb);
            let mut total = 0.0;
            let mut joints = Vec::with_capacity(JOINTS);
            let scale = model.normaliser.pose.scale * unit_factor;
            for j in 0..JOINTS {
                let mut share = 0.0;
                let mut correction = [0.0; 3];
                for (c, corr) in correction.iter_mut().enumerate() {
                    let d = 3 * j + c;
                    let dp = actual[d] - pred[d];
                    let dm = actual[POSE_DIM + d] - pred[POSE_DIM + d];
                    share += dp * dp + dm * dm;
                    // Predicted minus observed position, in input units: the difference of normalised
                    // values times the scale (the means cancel).
                    *corr = (pred[d] - self.xp[d]) * scale;
                }
                total += share;
                let error = correction.iter().map(|v| v * v).sum::<f64>().sqrt();
                let feedback = share.sqrt();
                joints.push(JointFeedback {
                    joint: features::COMMON13[j].to_string(),
                    feedback,
                    error,
                    correction,
                    off: feedback > model.thresholds.joint(j),
                });
            }
            let f = total.sqrt();
            let f_b = actual_b
                .iter()
                .zip(pred_b)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt();
            let threshold = model.thresholds.threshold();
            let window = model.thresholds.fixed.window;
            self.run = if f > threshold { self.run + 1 } else { 0 };
            self.run_b = if f_b > model.thresholds.threshold_baseline() {
                self.run_b + 1
            } else {
                0
            };
            out.feedback = Some(f);
            out.feedback_baseline = Some(f_b);
            out.joints = joints;
            out.exceeds = f > threshold;
            out.run = self.run;
            out.mistake = self.run >= window;
            out.mistake_baseline = self.run_b >= window;
        }
        self.prev_omega = Some(omega.clone());
        self.prev_omega_b = Some(omega_b);
        self.current_omega = Some(omega);
        Ok(out)
    }

    /// The learned continuation from the current frame: predicted hip-relative joint positions
    /// `(steps, 13, 3)` in input units (hip centre at the origin) for the next `steps` frames, recursively
    /// (tabu 1). Empty until the stream has seen two frames.
    pub fn continuation(&self, steps: usize) -> Result<Array3<f64>> {
        match &self.current_omega {
            None => Ok(Array3::zeros((0, JOINTS, 3))),
            Some(omega) => {
                let rows = self.model.predict(omega, steps, 1)?;
                Ok(self
                    .model
                    .omega_rows_to_positions(rows.view(), self.unit_factor))
            }
        }
    }

    /// Frames seen since the start or the last reset.
    pub fn frames_seen(&self) -> usize {
        self.frame
    }
}

/// A repetition's normalised observed poses and its trajectory scores (f_Omega, f_b) against the learned
/// paths.
type Scored = (Vec<f64>, f64, f64);

/// The level of k enrolled repetitions `(observed, score f_Omega, score f_b)` (scores against the learned
/// trajectories): the mean over the first k of each one's leave-one-out score, the smaller of its own score
/// and its DTW distance to the other enrolled repetitions.
fn enrolment_level(reps: &[Scored], k: usize) -> (f64, f64) {
    let k = k.min(reps.len()).max(1);
    let mut sum = (0.0, 0.0);
    for i in 0..k {
        let mut own = (reps[i].1, reps[i].2);
        for j in 0..k {
            if i != j {
                let d = dtw(&reps[i].0, &reps[j].0, POSE_DIM);
                own = (own.0.min(d), own.1.min(d));
            }
        }
        sum = (sum.0 + own.0, sum.1 + own.1);
    }
    (sum.0 / k as f64, sum.1 / k as f64)
}

/// Simulated enrolment of one held-out person `(observed, score, score_b)` per correct repetition, in
/// order: for each k the first k are enrolled and each later repetition's score (the smaller of its own and
/// its distance to the enrolled ones) is divided by the level of the k enrolled; the ratios are pooled per k.
fn simulate_enrolment(reps: &[Scored], ratios: &mut [(Vec<f64>, Vec<f64>)]) {
    let n = reps.len();
    let mut d = vec![0.0; n * n];
    for i in 0..n {
        for j in i + 1..n {
            let v = dtw(&reps[i].0, &reps[j].0, POSE_DIM);
            d[i * n + j] = v;
            d[j * n + i] = v;
        }
    }
    for (k1, (r, rb)) in ratios.iter_mut().enumerate() {
        let k = k1 + 1;
        if n <= k {
            break;
        }
        let mut level = (0.0, 0.0);
        for i in 0..k {
            let mut own = (reps[i].1, reps[i].2);
            for j in 0..k {
                if i != j {
                    own = (own.0.min(d[i * n + j]), own.1.min(d[i * n + j]));
                }
            }
            level = (level.0 + own.0 / k as f64, level.1 + own.1 / k as f64);
        }
        for i in k..n {
            let near = (0..k).map(|j| d[i * n + j]).fold(f64::INFINITY, f64::min);
            let s = (reps[i].1.min(near), reps[i].2.min(near));
            r.push(s.0 / level.0.max(1e-12));
            rb.push(s.1 / level.1.max(1e-12));
        }
    }
}

/// Checks a model's inner consistency (used on load).
pub(crate) fn validate(model: &AssessmentModel) -> std::result::Result<(), String> {
    model.params.check().map_err(|e| e.to_string())?;
    model.normaliser.pose.validate(POSE_DIM, "pose")?;
    model.normaliser.motion.validate(POSE_DIM, "motion")?;
    let dims = [
        (
            "pose network",
            GrowingNetwork::dim(&model.pose_net),
            POSE_DIM,
        ),
        (
            "motion network",
            GrowingNetwork::dim(&model.motion_net),
            POSE_DIM,
        ),
        (
            "integration network",
            GrowingNetwork::dim(&model.integration),
            OMEGA_DIM,
        ),
        (
            "baseline network",
            GrowingNetwork::dim(&model.baseline),
            POSE_DIM,
        ),
    ];
    for (name, got, want) in dims {
        if got != want {
            return Err(format!("{name} has dimension {got}, expected {want}"));
        }
    }
    for (name, net) in [
        ("integration", &model.integration),
        ("baseline", &model.baseline),
    ] {
        if GrowingNetwork::context_depth(net) != 1 {
            return Err(format!("{name} network must have K = 1"));
        }
    }
    for (i, tr) in model.trajectories.iter().enumerate() {
        if tr.pose.len() != tr.frames * POSE_DIM
            || tr.baseline.len() != tr.frames * POSE_DIM
            || tr.pose.iter().chain(&tr.baseline).any(|v| !v.is_finite())
        {
            return Err(format!(
                "trajectory {i} must hold {} x {POSE_DIM} finite values for both networks",
                tr.frames
            ));
        }
    }
    let t = &model.thresholds;
    let finite_positive = |v: f64| v.is_finite() && v >= 0.0;
    if !(finite_positive(t.fixed.threshold) && t.fixed.window >= 1) {
        return Err("fixed threshold or window out of range".into());
    }
    for v in [t.calibrated, t.calibrated_baseline].into_iter().flatten() {
        if !finite_positive(v) {
            return Err(format!("calibrated threshold {v} is not finite and >= 0"));
        }
    }
    if let Some(j) = &t.joints {
        if j.len() != JOINTS || j.iter().any(|v| !finite_positive(*v)) {
            return Err("per-joint thresholds must be 13 finite values >= 0".into());
        }
    }
    Ok(())
}

pub(crate) fn network_gwr(net: Network, what: &str) -> std::result::Result<Gwr, String> {
    match net {
        Network::Gwr(g) => Ok(g),
        other => Err(format!(
            "{what} must be a GWR, found {}",
            GrowingNetwork::kind(&other).name()
        )),
    }
}

pub(crate) fn network_gamma(net: Network, what: &str) -> std::result::Result<GammaGwr, String> {
    match net {
        Network::GammaGwr(g) => Ok(g),
        other => Err(format!(
            "{what} must be a Gamma-GWR, found {}",
            GrowingNetwork::kind(&other).name()
        )),
    }
}
