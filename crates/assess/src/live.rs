//! Live assessment, one repetition after another: frames of a stream go through a [`RepetitionStream`],
//! which starts a new [`Assessor`] whenever the repetition (`sequence` value) changes and gives one
//! [`FrameStep`] a frame (the feedback, and the predicted continuation when asked); a finished repetition
//! gets its [`Verdict`] ([`repetition_verdict`]). `bench-eval assess --input -` and `bench-eval serve` both
//! go through it, so their numbers are the same by construction.

use features::{Layout, SkeletonSequence};
use ndarray::{Array2, ArrayView2};
use serde::Serialize;

use crate::error::{AssessError, Result};
use crate::model::{AssessmentModel, Assessor, FrameFeedback, JOINTS};
use crate::params::RepetitionScore;

/// One assessed frame.
#[derive(Debug, Clone)]
pub struct FrameStep {
    /// The row's `sequence` value.
    pub sequence: String,
    /// The frame is the first one of its repetition assessed without error (a new `sequence` value, or the
    /// stream's first frame).
    pub new_sequence: bool,
    /// The frame as read, `(joints, 3)` of `layout`.
    pub positions: Array2<f64>,
    /// Its layout.
    pub layout: Layout,
    /// The assessor's feedback.
    pub feedback: FrameFeedback,
    /// The predicted continuation, `steps` poses of the 13 common joints, hip-relative, in input units
    /// (empty without `predict` or during warm-up).
    pub continuation: Option<Vec<Vec<[f64; 3]>>>,
}

/// The repetitions of one stream through one assessment model: the current repetition and its assessor.
pub struct RepetitionStream<'m> {
    model: &'m AssessmentModel,
    predict: usize,
    assessor: Option<Assessor<'m>>,
    current: String,
    /// The sequence of the last frame assessed without error.
    last_ok: Option<String>,
}

impl<'m> RepetitionStream<'m> {
    /// A new stream; `predict` steps of continuation a frame (0 for none).
    pub fn new(model: &'m AssessmentModel, predict: usize) -> Self {
        RepetitionStream {
            model,
            predict,
            assessor: None,
            current: String::new(),
            last_ok: None,
        }
    }

    /// Ends the current repetition: the next frame starts a new one whatever its `sequence` value.
    pub fn reset(&mut self) {
        self.assessor = None;
        self.last_ok = None;
    }

    /// The model.
    pub fn model(&self) -> &'m AssessmentModel {
        self.model
    }

    /// One parsed frame `(joints, 3)` of `layout` belonging to repetition `sequence`.
    pub fn push_frame(
        &mut self,
        sequence: &str,
        positions: Array2<f64>,
        layout: Layout,
    ) -> Result<FrameStep> {
        if sequence != self.current || self.assessor.is_none() {
            self.current = sequence.to_string();
            self.assessor = Some(self.model.assessor());
        }
        let model = self.model;
        let a = self.assessor.get_or_insert_with(|| model.assessor());
        let feedback = a.push_frame(positions.view(), layout)?;
        let new_sequence = self.last_ok.as_deref() != Some(sequence);
        let continuation = if self.predict > 0 {
            let c = a.continuation(self.predict)?;
            Some(
                (0..c.shape()[0])
                    .map(|s| {
                        (0..JOINTS)
                            .map(|j| [c[[s, j, 0]], c[[s, j, 1]], c[[s, j, 2]]])
                            .collect()
                    })
                    .collect(),
            )
        } else {
            None
        };
        if new_sequence {
            self.last_ok = Some(sequence.to_string());
        }
        Ok(FrameStep {
            sequence: sequence.to_string(),
            new_sequence,
            positions,
            layout,
            feedback,
            continuation,
        })
    }
}

/// The verdict on a finished repetition.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// Frames at which a mistake was detected.
    pub mistake_frames: usize,
    /// A mistake was detected (by the frame rule, or by the trajectory score when the model scores so).
    pub incorrect: bool,
    /// With a trajectory-scoring model: the repetition's score, its threshold, and whether it is flagged.
    pub score: Option<(f64, f64, bool)>,
    /// The enrolled person whose threshold is used, if any.
    pub person: Option<String>,
}

impl Verdict {
    /// The readable line `assess` prints after a repetition (without the sequence name).
    pub fn text(&self) -> String {
        let mut s = if self.mistake_frames > 0 {
            format!("mistake detected ({} frames)", self.mistake_frames)
        } else {
            "no mistake detected".to_string()
        };
        if let Some((score, threshold, flagged)) = self.score {
            s.push_str(&format!(
                "; repetition score {score:.3} {} {threshold:.3}{}: {}",
                if flagged { ">" } else { "<=" },
                self.person
                    .as_ref()
                    .map_or(String::new(), |p| format!(" (threshold of {p})")),
                if flagged { "incorrect" } else { "correct" }
            ));
        }
        s
    }
}

/// The verdict on a repetition of `frames` (`(joints, 3)` each, of `layout`) in which `mistake_frames`
/// frames detected a mistake: with a trajectory-scoring model also the whole repetition's score.
pub fn repetition_verdict(
    model: &AssessmentModel,
    frames: &[ArrayView2<'_, f64>],
    layout: Layout,
    mistake_frames: usize,
) -> Result<Verdict> {
    let score = match model.params().score {
        RepetitionScore::Trajectory if frames.len() >= 3 => {
            let positions =
                ndarray::stack(ndarray::Axis(0), frames).map_err(AssessError::Frames)?;
            let seq = SkeletonSequence::new(layout, positions, None)?;
            let a = model.assess(&seq)?;
            let t = model.thresholds().repetition(model.params().score, false);
            Some((a.score, t, a.flagged))
        }
        _ => None,
    };
    let incorrect = mistake_frames > 0 || score.is_some_and(|(_, _, flagged)| flagged);
    Ok(Verdict {
        mistake_frames,
        incorrect,
        score,
        person: model.enrolment().map(|e| e.person.clone()),
    })
}
