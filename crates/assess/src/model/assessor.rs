//! The streaming assessor: one frame at a time.

use super::*;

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
            let p = nearest_context(model, false, prev_omega, &[]);
            let pred = GrowingNetwork::weight(&model.integration, p);
            let pb = nearest_context(model, true, prev_omega_b, &[]);
            let pred_b = GrowingNetwork::weight(&model.baseline, pb);
            let mut total = 0.0;
            let mut joints = Vec::with_capacity(JOINTS);
            let scale = model.normaliser.pose.unit(0) * unit_factor;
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
