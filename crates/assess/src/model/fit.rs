//! Training, calibration, enrolment and whole-sequence assessment of an [`AssessmentModel`].

use super::*;
use hierarchy::predictive::{PredictiveStack, TrainedStack};

/// Inner-fold models of the calibration, shared between fits on overlapping data (e.g. the
/// leave-one-person-out models of an evaluation, whose inner folds often leave out the same people):
/// [`AssessmentModel::fit_grouped_shared`]. Thread-safe; a fit another thread is training is waited for,
/// not trained twice. Holds at most `capacity` models (the oldest go first), which bounds the memory and
/// never changes a result, only whether a model is trained again.
///
/// With each model it keeps what the model said about the held-out repetitions it scored (by their ids),
/// so that another fit that holds out the same repetition with the same inner model takes the scores
/// instead of assessing it again (in the multi-subject evaluation of UI-PRMD 70 of the 90 inner-model
/// and held-out-person pairs of a movement are distinct): the same numbers, computed once.
#[derive(Debug)]
pub struct SharedFits {
    params: AssessParams,
    unit: String,
    capacity: usize,
    slots: std::sync::Mutex<Vec<(Vec<u64>, SharedSlot)>>,
    /// Held-out scores taken from the store instead of assessed again.
    scores_reused: std::sync::atomic::AtomicU64,
}

type SharedSlot = std::sync::Arc<std::sync::Mutex<Option<SharedModel>>>;

/// A shared inner-fold model and the held-out scores it gave, by repetition id.
type SharedModel = (
    std::sync::Arc<AssessmentModel>,
    std::sync::Arc<HeldOutScores>,
);

/// What an inner-fold model said about held-out repetitions, by repetition id (looked up, never iterated).
#[derive(Debug, Default)]
struct HeldOutScores(std::sync::Mutex<std::collections::BTreeMap<u64, std::sync::Arc<HeldOut>>>);

/// The part of a [`SequenceAssessment`] the calibration uses.
#[derive(Debug)]
struct HeldOut {
    peak: f64,
    peak_baseline: f64,
    trajectory: Option<(f64, f64)>,
    /// The joint feedback f_j of every frame, by joint (`joints[j]`: joint j's, frame by frame).
    joints: Vec<Vec<f64>>,
}

impl HeldOut {
    fn of(a: &SequenceAssessment) -> HeldOut {
        HeldOut {
            peak: a.peak,
            peak_baseline: a.peak_baseline,
            trajectory: a.trajectory.zip(a.trajectory_baseline),
            joints: {
                let mut by_joint: Vec<Vec<f64>> = Vec::new();
                for frame in &a.frames {
                    for (j, jf) in frame.joints.iter().enumerate() {
                        if by_joint.len() <= j {
                            by_joint.resize_with(j + 1, Vec::new);
                        }
                        by_joint[j].push(jf.feedback);
                    }
                }
                by_joint
            },
        }
    }
}

impl HeldOutScores {
    /// The scores of repetition `id` (computed by `assess` the first time; without an id, every time).
    fn get_or(
        &self,
        id: Option<(u64, &SharedFits)>,
        assess: impl FnOnce() -> Result<SequenceAssessment>,
    ) -> Result<std::sync::Arc<HeldOut>> {
        let Some((id, store)) = id else {
            return Ok(std::sync::Arc::new(HeldOut::of(&assess()?)));
        };
        if let Some(h) = self.0.lock().unwrap_or_else(|e| e.into_inner()).get(&id) {
            store
                .scores_reused
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            return Ok(h.clone());
        }
        // Assessed outside the lock: two threads may both assess it, to the same values.
        let h = std::sync::Arc::new(HeldOut::of(&assess()?));
        self.0
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(id, h.clone());
        Ok(h)
    }
}

impl SharedFits {
    /// An empty store for fits with `params` on data in `unit`, holding up to `capacity` models.
    pub fn new(params: &AssessParams, unit: &str, capacity: usize) -> Self {
        SharedFits {
            params: params.clone(),
            unit: unit.to_string(),
            capacity,
            slots: std::sync::Mutex::new(Vec::new()),
            scores_reused: std::sync::atomic::AtomicU64::new(0),
        }
    }

    /// Held-out repetitions whose scores were taken from the store rather than assessed again, so far.
    pub fn scores_reused(&self) -> u64 {
        self.scores_reused
            .load(std::sync::atomic::Ordering::Relaxed)
    }

    /// The model stored under `key`, or the one `fit` trains (then stored).
    fn get_or_fit(
        &self,
        key: Vec<u64>,
        fit: impl FnOnce() -> Result<AssessmentModel>,
    ) -> Result<SharedModel> {
        if self.capacity == 0 {
            return Ok((std::sync::Arc::new(fit()?), Default::default()));
        }
        let slot: SharedSlot = {
            let mut slots = self.slots.lock().unwrap_or_else(|e| e.into_inner());
            match slots.iter().find(|(k, _)| *k == key) {
                Some((_, slot)) => slot.clone(),
                None => {
                    if slots.len() >= self.capacity {
                        slots.remove(0);
                    }
                    let slot = SharedSlot::default();
                    slots.push((key, slot.clone()));
                    slot
                }
            }
        };
        let mut model = slot.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(m) = model.as_ref() {
            return Ok(m.clone());
        }
        let m: SharedModel = (std::sync::Arc::new(fit()?), Default::default());
        *model = Some(m.clone());
        Ok(m)
    }

    /// Models held now.
    pub fn len(&self) -> usize {
        self.slots.lock().map_or(0, |s| s.len())
    }

    /// No model held.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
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
        Self::fit_with(params, sequences, groups, unit, FitOptions::default())
    }

    /// As [`AssessmentModel::fit_grouped`], with the options of [`FitOptions`]: labelled incorrect
    /// repetitions in the calibration (the networks still learn the correct repetitions only, but every
    /// threshold, the repetition thresholds and the enrolment factors, becomes the one that best separates
    /// the held-out correct scores from the held-out incorrect ones, [`separating_threshold`], instead of
    /// the largest held-out correct score; where the two do not separate, or one side is empty, the
    /// correct-only rule stays), shared inner-fold models (as [`AssessmentModel::fit_grouped_shared`]) and
    /// a stop request.
    pub fn fit_with(
        params: &AssessParams,
        sequences: &[SkeletonSequence],
        groups: &[u32],
        unit: &str,
        options: FitOptions<'_>,
    ) -> Result<Self> {
        let incorrect = options.incorrect;
        if incorrect.groups.len() != incorrect.sequences.len() {
            return Err(AssessError::Param {
                name: "incorrect groups",
                value: incorrect.groups.len() as f64,
                expected: "one group per incorrect sequence",
            });
        }
        let shared = match options.shared {
            Some((cache, ids)) => {
                if ids.len() != sequences.len() {
                    return Err(AssessError::Param {
                        name: "ids",
                        value: ids.len() as f64,
                        expected: "one id per sequence",
                    });
                }
                (cache.params == *params && cache.unit == unit).then_some((cache, ids))
            }
            None => None,
        };
        Self::fit_grouped_inner(
            params,
            sequences,
            groups,
            unit,
            shared,
            incorrect,
            options.stop,
        )
    }

    /// As [`AssessmentModel::fit_grouped`], taking the calibration's inner-fold models from `shared` when
    /// another fit already trained one on the same repetitions in the same order (and putting its own
    /// there). `ids` names each sequence (one entry a sequence): equal ids must mean equal sequences. The
    /// model is the one [`AssessmentModel::fit_grouped`] returns, whatever was shared, because training is
    /// deterministic in the parameters and the data; `shared` is used only with the parameters and unit it
    /// was made for.
    pub fn fit_grouped_shared(
        params: &AssessParams,
        sequences: &[SkeletonSequence],
        groups: &[u32],
        unit: &str,
        shared: &SharedFits,
        ids: &[u64],
    ) -> Result<Self> {
        Self::fit_with(
            params,
            sequences,
            groups,
            unit,
            FitOptions {
                shared: Some((shared, ids)),
                ..FitOptions::default()
            },
        )
    }

    fn fit_grouped_inner(
        params: &AssessParams,
        sequences: &[SkeletonSequence],
        groups: &[u32],
        unit: &str,
        shared: Option<(&SharedFits, &[u64])>,
        incorrect: Incorrect<'_>,
        stop: Stop<'_>,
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
        let mut usable_ids = Vec::new();
        for (i, (seq, g)) in sequences.iter().zip(groups).enumerate() {
            let e = encode(seq, params.scaling)?;
            if e.poses.nrows() >= 3 {
                usable.push(e);
                usable_groups.push(distinct.binary_search(g).unwrap_or(0));
                usable_ids.push(shared.and_then(|(_, ids)| ids.get(i).copied()).unwrap_or(0));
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
        // The incorrect repetitions' positions in the same group numbering (see [`Incorrect`]).
        let mut present: Vec<usize> = usable_groups.clone();
        present.sort_unstable();
        present.dedup();
        let mut bad = Vec::new();
        for (i, (seq, g)) in incorrect.sequences.iter().zip(incorrect.groups).enumerate() {
            let e = encode(seq, params.scaling)?;
            if e.poses.nrows() < 3 {
                continue;
            }
            let at = distinct
                .binary_search(g)
                .ok()
                .and_then(|d| present.binary_search(&d).ok())
                .unwrap_or(*g as usize);
            // Held-out scores are shared only for repetitions that have an id.
            let id = shared.and_then(|(store, _)| Some((*incorrect.ids.get(i)?, store)));
            bad.push((e, at, id));
        }
        let mut bad_scores = (Vec::new(), Vec::new());
        let mut bad_traj = (Vec::new(), Vec::new());
        let mut bad_ratios: Vec<(Vec<f64>, Vec<f64>)> =
            vec![(Vec::new(), Vec::new()); MAX_ENROL_CALIBRATION];
        let mut model = Self::fit_core(params, &usable, unit, stop)?;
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
                let in_train = |g: &usize| *g % folds != fold;
                let fit_inner = || -> Result<AssessmentModel> {
                    let train_owned: Vec<Encoded> = usable
                        .iter()
                        .zip(&fold_of)
                        .filter(|(_, g)| in_train(g))
                        .map(|(e, _)| Encoded {
                            poses: e.poses.clone(),
                        })
                        .collect();
                    Self::fit_core(params, &train_owned, unit, stop)
                };
                let (inner, held_out) = match shared {
                    Some((cache, _)) => {
                        let key: Vec<u64> = usable_ids
                            .iter()
                            .zip(&fold_of)
                            .filter(|(_, g)| in_train(g))
                            .map(|(id, _)| *id)
                            .collect();
                        cache.get_or_fit(key, fit_inner)?
                    }
                    None => (std::sync::Arc::new(fit_inner()?), Default::default()),
                };
                let mut held_groups: Vec<(usize, Vec<Scored>)> = Vec::new();
                for ((e, g), id) in usable.iter().zip(&fold_of).zip(&usable_ids) {
                    if *g % folds != fold {
                        continue;
                    }
                    stopped(stop)?;
                    let id = shared.map(|(store, _)| (*id, store));
                    let a = held_out.get_or(id, || inner.assess_poses(e.poses.view(), None))?;
                    scores.push(a.peak);
                    scores_b.push(a.peak_baseline);
                    for (v, f) in joint_values.iter_mut().zip(&a.joints) {
                        v.extend_from_slice(f);
                    }
                    if let Some((t, tb)) = a.trajectory {
                        traj.0.push(t);
                        traj.1.push(tb);
                        let obs = inner.observed_poses(e.poses.view());
                        match held_groups.iter_mut().find(|(h, _)| h == g) {
                            Some((_, v)) => v.push((obs, t, tb)),
                            None => held_groups.push((*g, vec![(obs, t, tb)])),
                        }
                    }
                }
                let mut held_bad: Vec<(usize, Vec<Scored>)> = Vec::new();
                for (e, g, id) in &bad {
                    if *g % folds != fold {
                        continue;
                    }
                    stopped(stop)?;
                    let a = held_out.get_or(*id, || inner.assess_poses(e.poses.view(), None))?;
                    bad_scores.0.push(a.peak);
                    bad_scores.1.push(a.peak_baseline);
                    if let Some((t, tb)) = a.trajectory {
                        bad_traj.0.push(t);
                        bad_traj.1.push(tb);
                        let obs = inner.observed_poses(e.poses.view());
                        match held_bad.iter_mut().find(|(h, _)| h == g) {
                            Some((_, v)) => v.push((obs, t, tb)),
                            None => held_bad.push((*g, vec![(obs, t, tb)])),
                        }
                    }
                }
                if by_trajectory {
                    for (g, reps) in &held_groups {
                        simulate_enrolment(reps, &mut ratios);
                        if let Some((_, b)) = held_bad.iter().find(|(h, _)| h == g) {
                            simulate_enrolment_incorrect(reps, b, &mut bad_ratios);
                        }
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
        // The correct-only rule (a percentile of the held-out correct scores times the margin), or the cut
        // that best separates them from the held-out incorrect ones.
        let rule = |good: &[f64], worse: &[f64]| {
            separating_threshold(good, worse)
                .or(percentile(good, c.percentile).map(|v| v * c.margin))
        };
        model.thresholds.calibrated = rule(&scores, &bad_scores.0);
        model.thresholds.calibrated_baseline = rule(&scores_b, &bad_scores.1);
        let joints: Option<Vec<f64>> = joint_values
            .iter()
            .map(|v| percentile(v, c.joint_percentile).map(|p| p * c.margin))
            .collect();
        model.thresholds.joints = joints;
        model.thresholds.held_out_scores = scores;
        model.thresholds.held_out_scores_baseline = scores_b;
        model.thresholds.trajectory = rule(&traj.0, &bad_traj.0);
        model.thresholds.trajectory_baseline = rule(&traj.1, &bad_traj.1);
        model.thresholds.held_out_trajectory = traj.0;
        model.thresholds.held_out_trajectory_baseline = traj.1;
        model.thresholds.held_out_incorrect = bad_traj.0.len().max(bad_scores.0.len());
        model.thresholds.enrol_factors = ratios
            .iter()
            .zip(&bad_ratios)
            .map_while(|((r, rb), (b, bb))| Some((rule(r, b)?, rule(rb, bb)?)))
            .collect();
        Ok(model)
    }

    /// The normalised observed poses of an encoded repetition from its second frame on (the frames that have
    /// a motion, as in training), `frames x 39` row-major.
    pub(super) fn observed_poses(&self, poses: ArrayView2<'_, f64>) -> Vec<f64> {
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
    pub(super) fn trajectory_scores(&self, observed: &[f64]) -> Option<(f64, f64)> {
        if self.trajectories.is_empty() {
            return None;
        }
        // A trajectory that cannot beat the best so far is left early (`dtw_within`: the smallest is the
        // same, bit for bit); those of a length near the repetition's are tried first, as the likely best.
        // The frame distances to the trajectories' distinct rows are computed once for all of them
        // (`RowIndex`: the same values).
        let frames = observed.len() / POSE_DIM;
        let mut order: Vec<usize> = (0..self.trajectories.len()).collect();
        order.sort_by_key(|&i| self.trajectories[i].frames.abs_diff(frames));
        let [pose, baseline] = self.trajectory_index.get(&self.trajectories);
        let (mut pose, mut baseline) = (pose.query(observed), baseline.query(observed));
        let mut best = (f64::INFINITY, f64::INFINITY);
        for i in order {
            let (d, db) = if self.trajectories[i].enrolled {
                let d = pose.dtw_within(i, best.0.max(best.1));
                (d, d)
            } else {
                (pose.dtw_within(i, best.0), baseline.dtw_within(i, best.1))
            };
            best = (best.0.min(d), best.1.min(db));
        }
        Some(best)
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
    fn fit_core(
        params: &AssessParams,
        usable: &[Encoded],
        unit: &str,
        stop: Stop<'_>,
    ) -> Result<Self> {
        let views: Vec<ArrayView2<'_, f64>> = usable.iter().map(|e| e.poses.view()).collect();
        let trained = PredictiveStack::train(&params.stack(), &views, stop)?;
        let TrainedStack {
            stack,
            omegas,
            pose_weights: pose_only,
        } = trained;
        let PredictiveStack {
            pose_scaler,
            motion_scaler,
            pose: pose_net,
            motion: motion_net,
            integration,
            baseline,
        } = stack;
        let normaliser = Normaliser {
            pose: pose_scaler,
            motion: motion_scaler,
        };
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
                held_out_incorrect: 0,
            },
            trajectories,
            enrolment: None,
            contexts: Default::default(),
            trajectory_index: Default::default(),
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
            let p = nearest_context(self, false, &query, &recent);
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
    pub(super) fn omega_rows_to_positions(
        &self,
        rows: ArrayView2<'_, f64>,
        unit_factor: f64,
    ) -> Array3<f64> {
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
