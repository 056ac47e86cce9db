//! Body motion assessment with growing self-organizing networks: the chapter's Section 4 (Parisi, Magg &
//! Wermter 2016, RO-MAN, doi 10.1109/ROMAN.2016.7745152; Parisi et al. 2015, IJCNN, doi
//! 10.1109/IJCNN.2015.7280434).
//!
//! A two-layer architecture learns correct executions of an exercise: GWR networks G^P (poses) and G^M
//! (motion) in layer 1, a Gamma-GWR G^I with K = 1 over their concatenated BMU weights Omega_t in layer 2.
//! From the learned temporal context it predicts the next step (Eq. 12), recursively as far as wanted, and
//! measures how far the current execution is from the prediction (Eq. 11), overall and per joint; runs of
//! frames above a threshold are mistakes. The baseline f_b is the same with pose frames only.
//!
//! # How the crate works
//! - **Params**: [`AssessParams::default`] holds the documented defaults (module [`params`]);
//!   [`AssessmentModel::fit`] checks them first. Network parameters are `som-core`'s.
//! - **Data**: repetitions are [`features::SkeletonSequence`]s of any layout (the 13 common joints are used);
//!   live frames are `(joints, 3)` `ndarray` views ([`Assessor::push_frame`]). Outputs that a person reads
//!   (errors, corrections) are in the input's unit; the networks work on normalised values ([`normalise`]).
//! - **Thresholds**: the chapter's fixed f_T over a window, and one calibrated on held-out correct
//!   repetitions of the training data ([`Calibration`], [`detect`]).
//! - **RNG**: the only randomness is the networks' initialisation, from ChaCha8 seeded by
//!   [`AssessParams::seed`]; a model is a deterministic function of its data and parameters.
//! - **Errors**: [`AssessError`]; no function panics on bad input.
//! - **Files**: [`AssessmentModel::to_bytes`] / [`AssessmentModel::from_bytes`], versioned MessagePack,
//!   validated on load ([`persist`]).
//! - **Pictures**: [`render::render_repetition`] (red joints in error, fading predicted continuation).
//! - **Hints**: [`hint::joint_hints`] puts a joint's correction into words in the person's body axes
//!   ("left knee: move outward"); [`localise::localise`] names the joint group, the frames and the way
//!   to move for a whole repetition ("left knee: move outward, frames 40-62").
//!
//! The crate builds directly on `som-core` (the `hierarchy` crate's public API did not exist when it was
//! written); the architecture is small enough that its two layers are spelled out in [`model`].
//!
//! ```
//! use assess::{AssessParams, AssessmentModel};
//! use features::synth::{generate_sequence, Action, Mistake, SynthConfig};
//! let config = SynthConfig { layout: features::Layout::UiPrmd, ..SynthConfig::default() };
//! let train: Vec<_> = (0..4)
//!     .map(|r| generate_sequence(&config, 0, Action::Squat, None, r).unwrap().skeleton)
//!     .collect();
//! let mut params = AssessParams::default();
//! params.calibration.inner_folds = 2;
//! params.layer1_epochs = 3;
//! params.integration_epochs = 3;
//! let model = AssessmentModel::fit(&params, &train, "m").unwrap();
//! let wrong = generate_sequence(&config, 0, Action::Squat, Some(Mistake::TooShallow), 0).unwrap();
//! let result = model.assess(&wrong.skeleton).unwrap();
//! assert_eq!(result.frames.len(), wrong.skeleton.frames());
//! let bytes = model.to_bytes().unwrap();
//! assert_eq!(AssessmentModel::from_bytes(&bytes).unwrap().to_bytes().unwrap(), bytes);
//! ```
#![warn(missing_docs)]

pub mod detect;
pub mod error;
pub mod hint;
pub mod live;
pub mod localise;
pub mod model;
pub mod normalise;
pub mod params;
pub mod persist;
pub mod render;
pub mod trajectory;

pub use detect::{auc, peak_windowed, percentile, roc_curve, Confusion, RocPoint};
pub use error::{AssessError, Result};
pub use hint::{joint_hints, Direction, JointHint};
pub use live::{repetition_verdict, FrameStep, RepetitionStream, Verdict};
pub use localise::{localise, localise_scaled, Localisation};
pub use model::{
    separating_threshold, AssessmentModel, Assessor, Enrolment, FitOptions, FrameFeedback,
    Incorrect, JointFeedback, SequenceAssessment, SharedFits, Thresholds, JOINTS, OMEGA_DIM,
};
pub use normalise::Normaliser;
pub use params::{AssessParams, Calibration, Detection, FeedbackInput, RepetitionScore};
pub use trajectory::{dtw, Trajectory};
