//! Enrolment of a new person into an [`AssessmentModel`]: their correct repetitions join the learned
//! trajectories and set their own threshold; and the simulated enrolments that calibrate it.

use super::*;

impl AssessmentModel {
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
        self.trajectory_index = Default::default();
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
        self.trajectory_index = Default::default();
        self.enrolment = Some(Enrolment {
            person: person.to_string(),
            repetitions: k,
            level,
        });
        Ok(())
    }

    /// The normalised observed poses of a repetition as the trajectory score compares them (from its second
    /// frame on, `frames x 39` row-major).
    pub fn observed(&self, seq: &SkeletonSequence) -> Result<Vec<f64>> {
        let poses = features::encode::hip_relative(seq, self.params.scaling)?;
        Ok(self.observed_poses(poses.view()))
    }

    /// The smallest DTW distance from `observed` ([`AssessmentModel::observed`]) to the enrolled person's
    /// repetitions; None without enrolled repetitions. An enrolled model's trajectory score is the smaller
    /// of this and the score against the learned paths alone, so a repetition assessed once by the model
    /// before enrolment is rescored by this without running the networks again.
    pub fn enrolled_distance(&self, observed: &[f64]) -> Option<f64> {
        self.trajectories
            .iter()
            .filter(|t| t.enrolled)
            .map(|t| dtw(observed, &t.pose, POSE_DIM))
            .reduce(f64::min)
    }

    /// Whom the model was enrolled for, if anyone.
    pub fn enrolment(&self) -> Option<&Enrolment> {
        self.enrolment.as_ref()
    }

    /// The stored trajectories (learned and enrolled).
    pub fn trajectories(&self) -> &[Trajectory] {
        &self.trajectories
    }
}

/// The level of k enrolled repetitions `(observed, score f_Omega, score f_b)` (scores against the learned
/// trajectories): the mean over the first k of each one's leave-one-out score, the smaller of its own score
/// and its DTW distance to the other enrolled repetitions.
pub(super) fn enrolment_level(reps: &[Scored], k: usize) -> (f64, f64) {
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
pub(super) fn simulate_enrolment(reps: &[Scored], ratios: &mut [(Vec<f64>, Vec<f64>)]) {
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
