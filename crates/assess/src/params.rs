//! Parameters of the assessment architecture, with documented defaults, checked before any training.

use features::encode::PoseScaling;
use serde::{Deserialize, Serialize};
use som_core::{ContextRule, GammaGwrParams, GwrParams};

use crate::error::{AssessError, Result};

/// What the feedback f(t) compares with the prediction p(Omega_{t-1}).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FeedbackInput {
    /// Omega_t as the chapter defines it: the concatenated layer-1 BMU weights of frame t. A pose that
    /// layer 1 never saw is replaced by its nearest learned (correct) prototype, which hides part of a mistake.
    BmuWeights,
    /// The observed, normalised pose and motion of frame t (default). The prediction is still formed from the
    /// BMU weights (the space the contexts live in); only the comparison uses what the person did, so a
    /// mistake is measured at its full size and the per-joint numbers are the person's own joints.
    #[default]
    Observed,
}

/// How one number per repetition is formed from what the model says about it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RepetitionScore {
    /// The chapter's rule: the peak windowed f (f above the threshold for `window` consecutive frames).
    /// Depends on execution speed: the prediction is one frame ahead, so a slower or faster correct
    /// repetition leaves the learned step size.
    #[default]
    PeakWindowed,
    /// Time-normalised comparison with the learned trajectories: the repetition's observed normalised poses
    /// are aligned by dynamic time warping to each stored trajectory (the pose half of the G^I BMU weights
    /// along every training repetition, for f_b the baseline network's BMU weights; plus the enrolled
    /// person's own repetitions), and the score is the smallest mean distance along the warping path. Any
    /// execution speed gives the same score for the same path through pose space.
    Trajectory,
}

/// The chapter's mistake rule: f above `threshold` for `window` consecutive frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// f_T in normalised units. The chapter's value is 0.7 (in its own, unstated, units).
    pub threshold: f64,
    /// i, the number of consecutive frames. The chapter uses 100 frames on recordings of several repetitions;
    /// a UI-PRMD repetition has 28 to 179 frames (median 72), so the default is 8 frames (0.27 s at 30 Hz):
    /// a deviation must persist for about a quarter of a second, which rejects single-frame sensor glitches
    /// and still fits a quarter of the shortest repetition. Repetitions shorter than the window use all of
    /// their frames.
    pub window: usize,
}

impl Default for Detection {
    fn default() -> Self {
        Detection {
            threshold: 0.7,
            window: 8,
        }
    }
}

/// How the calibrated threshold is found from correct training repetitions only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Number of inner folds: the training repetitions are split into this many folds, a model is trained on
    /// all but one and scores the held-out fold, so the scores are those of unseen correct repetitions.
    /// 0 scores the training repetitions with the final model itself (optimistic: too low a threshold).
    /// Default 3.
    pub inner_folds: usize,
    /// The percentile (0-100) of the held-out repetitions' scores (peak windowed f) taken as the threshold.
    /// Default 100 (the largest held-out score: with 6 to 9 held-out correct repetitions, lower percentiles
    /// are the same few numbers).
    pub percentile: f64,
    /// The threshold is the percentile times this factor (> 1 tolerates more variation). Default 1: the
    /// held-out scores come from inner models trained on fewer repetitions than the final model, so they are
    /// already on the high side.
    pub margin: f64,
    /// The percentile (0-100) of the held-out frames' per-joint feedback taken as each joint's threshold
    /// (which joints are drawn red). Default 99.
    pub joint_percentile: f64,
}

impl Default for Calibration {
    fn default() -> Self {
        Calibration {
            inner_folds: 3,
            percentile: 100.0,
            margin: 1.0,
            joint_percentile: 99.0,
        }
    }
}

/// Every parameter of [`crate::AssessmentModel::fit`]. `Default` gives the documented defaults; the network
/// parameters are those of `som-core` and are checked by it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssessParams {
    /// G^P, the pose GWR (on normalised 39-value hip-relative poses). Default: a_T 0.9, max 400 nodes,
    /// eps 0.1 / 0.01.
    pub pose: GwrParams,
    /// G^M, the motion GWR (on normalised frame-to-frame differences of the poses). Default: a_T 0.85,
    /// max 400 nodes.
    pub motion: GwrParams,
    /// G^I, the Gamma-GWR with K = 1 over Omega_t. Default: a_T 0.92, max 2,000 nodes, K = 1, and the
    /// chapter's context rule as printed ([`ContextRule::ChapterLiteral`]), which makes the global context
    /// C_1(t) = w_b(t-1), so a node's context c_j learns the Omega that preceded its weight: exactly what
    /// the prediction p (Eq. 12) reads.
    pub integration: GammaGwrParams,
    /// Training epochs of each layer-1 network. Default 10.
    pub layer1_epochs: usize,
    /// Training epochs of G^I (and of the baseline's Gamma-GWR). Default 20.
    pub integration_epochs: usize,
    /// Stop a network's training before its epochs above when an epoch lowers its online quantization
    /// error (the mean distance to the BMU before each update, on the training rows) by less than this
    /// fraction of the previous epoch's: a rule on the training data only; the epochs are then the most
    /// it trains. Default None (every epoch, the chapter's setting).
    #[serde(default)]
    pub convergence: Option<f64>,
    /// Scale normalisation of the hip-relative poses. Default [`PoseScaling::None`] (the chapter's encoding).
    pub scaling: PoseScaling,
    /// The factor of the motion half of Omega_t relative to the pose half (after each stream is scaled to
    /// total standard deviation 1). Default 0.5: per-frame differences of a 30 Hz sensor are mostly noise
    /// (on the synthetic squats the motion stream's spread is several times the movement per frame), and a
    /// lower weight keeps that noise from drowning the pose half.
    pub motion_weight: f64,
    /// What f compares with the prediction. Default [`FeedbackInput::Observed`].
    pub feedback_input: FeedbackInput,
    /// The fixed threshold rule (the chapter's f_T, with a window adapted to short repetitions).
    pub detection: Detection,
    /// The repetition score that is thresholded. Default [`RepetitionScore::PeakWindowed`] (the chapter's).
    #[serde(default)]
    pub score: RepetitionScore,
    /// The calibration of the data-driven threshold.
    pub calibration: Calibration,
    /// Seed of the networks' initialisation (ChaCha8).
    pub seed: u64,
}

impl Default for AssessParams {
    fn default() -> Self {
        AssessParams {
            pose: GwrParams::new(400).activity_threshold(0.9),
            motion: GwrParams::new(400).activity_threshold(0.85),
            integration: GammaGwrParams::from_gwr(GwrParams::new(2000).activity_threshold(0.92), 1)
                .context_rule(ContextRule::ChapterLiteral),
            layer1_epochs: 10,
            integration_epochs: 20,
            convergence: None,
            scaling: PoseScaling::None,
            motion_weight: 0.5,
            feedback_input: FeedbackInput::Observed,
            detection: Detection::default(),
            score: RepetitionScore::PeakWindowed,
            calibration: Calibration::default(),
            seed: 0,
        }
    }
}

impl AssessParams {
    /// The parameters of the assessment protocol and of `bench-eval assess-train` (chosen before looking
    /// at any test repetition; see the results file), seeded by `seed`; `quick` halves the epochs.
    pub fn protocol(seed: u64, quick: bool) -> AssessParams {
        let mut p = AssessParams {
            seed,
            ..AssessParams::default()
        };
        p.integration.gwr.activity_threshold = 0.85;
        p.integration.gwr.max_nodes = 1000;
        // Issue 11, measured per movement on the single-subject folds: the time-normalised trajectory
        // score (relative AUC 0.982 against 0.944 for the peak windowed f over 8 frames) and, for the
        // per-frame rule, a window of 24 frames (0.8 s; AUC 0.964 against 0.948 with 8).
        p.score = RepetitionScore::Trajectory;
        p.detection.window = 24;
        if quick {
            p.layer1_epochs = 4;
            p.integration_epochs = 4;
        } else {
            p.layer1_epochs = 8;
            p.integration_epochs = 10;
        }
        // Issue 11, the 5-minute goal: the epochs above are the most a network trains; it stops when an
        // epoch lowers its online quantization error by less than 1 % (fixed before measuring; on movement
        // 1 it cut the protocol's CPU time by 28 % with every rate within 0.02).
        p.convergence = Some(0.01);
        p
    }

    /// The settings of the layers these parameters describe ([`hierarchy::predictive`]).
    pub fn stack(&self) -> hierarchy::predictive::PredictiveSettings {
        hierarchy::predictive::PredictiveSettings {
            pose: self.pose.clone(),
            motion: self.motion.clone(),
            integration: self.integration.clone(),
            motion_weight: self.motion_weight,
            layer1_epochs: self.layer1_epochs,
            integration_epochs: self.integration_epochs,
            convergence: self.convergence,
            seed: self.seed,
        }
    }

    /// Checks every rule (the networks' own rules through `som-core`).
    pub fn check(&self) -> Result<()> {
        self.pose.check().map_err(som_core::SomError::from)?;
        self.motion.check().map_err(som_core::SomError::from)?;
        self.integration.check().map_err(som_core::SomError::from)?;
        if self.integration.context_depth != 1 {
            return Err(AssessError::Param {
                name: "integration.context_depth",
                value: self.integration.context_depth as f64,
                expected: "1 (the chapter's G^I has K = 1)",
            });
        }
        let positive_count = |name: &'static str, v: usize| {
            if v == 0 {
                Err(AssessError::Param {
                    name,
                    value: 0.0,
                    expected: ">= 1",
                })
            } else {
                Ok(())
            }
        };
        positive_count("layer1_epochs", self.layer1_epochs)?;
        positive_count("integration_epochs", self.integration_epochs)?;
        positive_count("detection.window", self.detection.window)?;
        if !(self.motion_weight.is_finite() && self.motion_weight >= 0.0) {
            return Err(AssessError::Param {
                name: "motion_weight",
                value: self.motion_weight,
                expected: "finite and >= 0",
            });
        }
        if let Some(t) = self.convergence {
            if !(0.0..1.0).contains(&t) {
                return Err(AssessError::Param {
                    name: "convergence",
                    value: t,
                    expected: "a fraction in [0, 1)",
                });
            }
        }
        if !(self.detection.threshold.is_finite() && self.detection.threshold > 0.0) {
            return Err(AssessError::Param {
                name: "detection.threshold",
                value: self.detection.threshold,
                expected: "finite and > 0",
            });
        }
        let c = &self.calibration;
        if c.inner_folds == 1 {
            return Err(AssessError::Param {
                name: "calibration.inner_folds",
                value: 1.0,
                expected: "0 (no inner folds) or >= 2",
            });
        }
        for (name, v) in [
            ("calibration.percentile", c.percentile),
            ("calibration.joint_percentile", c.joint_percentile),
        ] {
            if !(0.0..=100.0).contains(&v) {
                return Err(AssessError::Param {
                    name,
                    value: v,
                    expected: "in [0, 100]",
                });
            }
        }
        if !(c.margin.is_finite() && c.margin > 0.0) {
            return Err(AssessError::Param {
                name: "calibration.margin",
                value: c.margin,
                expected: "finite and > 0",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_each_rule_fires() {
        let ok = AssessParams::default();
        ok.check().unwrap();
        let mut cases: Vec<(AssessParams, &str)> = Vec::new();
        let mut p = ok.clone();
        p.integration.context_depth = 2;
        cases.push((p, "integration.context_depth"));
        let mut p = ok.clone();
        p.layer1_epochs = 0;
        cases.push((p, "layer1_epochs"));
        let mut p = ok.clone();
        p.integration_epochs = 0;
        cases.push((p, "integration_epochs"));
        for bad in [1.5, -0.1, f64::NAN] {
            let p = AssessParams {
                convergence: Some(bad),
                ..ok.clone()
            };
            cases.push((p, "convergence"));
        }
        let mut p = ok.clone();
        p.detection.window = 0;
        cases.push((p, "detection.window"));
        let mut p = ok.clone();
        p.motion_weight = f64::NAN;
        cases.push((p, "motion_weight"));
        let mut p = ok.clone();
        p.detection.threshold = -1.0;
        cases.push((p, "detection.threshold"));
        let mut p = ok.clone();
        p.calibration.inner_folds = 1;
        cases.push((p, "calibration.inner_folds"));
        let mut p = ok.clone();
        p.calibration.percentile = 101.0;
        cases.push((p, "calibration.percentile"));
        let mut p = ok.clone();
        p.calibration.joint_percentile = -1.0;
        cases.push((p, "calibration.joint_percentile"));
        let mut p = ok.clone();
        p.calibration.margin = 0.0;
        cases.push((p, "calibration.margin"));
        let mut p = ok.clone();
        p.pose.activity_threshold = 2.0;
        cases.push((p, "activity_threshold"));
        for (p, name) in cases {
            let err = p.check().expect_err(name).to_string();
            assert!(err.contains(name), "{err} should name {name}");
        }
    }
}
