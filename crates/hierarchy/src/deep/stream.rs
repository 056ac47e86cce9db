//! Frame-by-frame inference over a frozen deep model.

use ndarray::{ArrayView2, Axis};
use serde::{Deserialize, Serialize};
use som_core::{GrowingNetwork, InferenceState};

use super::error::{DeepDataError, DeepError, DeepResult};
use super::model::{vote, DeepModel, FrameOutput};

impl DeepModel {
    /// A frame-by-frame stream over this (frozen) model.
    pub fn stream(&self) -> DeepStream<'_> {
        DeepStream {
            model: self,
            previous: None,
            state: self.sts.as_ref().map(GrowingNetwork::new_state),
            votes: Vec::new(),
            frame: 0,
        }
    }
}

/// What one pushed frame gave.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StreamOutput {
    /// This frame's STS look-up and label.
    pub frame: FrameOutput,
    /// The majority of the labels since the stream started (or was reset).
    pub sequence_label: Option<u32>,
    /// Its share of the labelled frames.
    pub sequence_confidence: f64,
}

/// Frame-by-frame inference: push a frame, get its label and confidence. Gives the same labels as
/// [`DeepModel::predict_sequence`] on the same frames.
#[derive(Debug, Clone)]
pub struct DeepStream<'m> {
    model: &'m DeepModel,
    previous: Option<Vec<f64>>,
    state: Option<InferenceState>,
    votes: Vec<u32>,
    frame: usize,
}

impl DeepStream<'_> {
    /// Starts a new sequence: forgets the previous frame, the STS context and the votes.
    pub fn reset(&mut self) {
        self.previous = None;
        if let Some(s) = self.state.as_mut() {
            s.reset();
        }
        self.votes.clear();
        self.frame = 0;
    }

    /// Pushes one frame `(height, width)`. The first frame of a sequence has no motion and gives None.
    pub fn push(&mut self, frame: ArrayView2<'_, f64>) -> DeepResult<Option<StreamOutput>> {
        let model = self.model;
        let pair = match &self.previous {
            Some(previous) => {
                let prev = ArrayView2::from_shape(frame.dim(), previous.as_slice())
                    .map_err(|_| DeepDataError::TooFewFrames(1))?;
                ndarray::stack(Axis(0), &[prev, frame]).map_err(|_| DeepDataError::FrameSize {
                    height: frame.nrows(),
                    width: frame.ncols(),
                    expected_height: model.config.height,
                    expected_width: model.config.width,
                })?
            }
            None => {
                // Check the first frame on its own (twice, to satisfy the two-frame rule).
                let alone = ndarray::stack(Axis(0), &[frame, frame]).map_err(|_| {
                    DeepDataError::FrameSize {
                        height: frame.nrows(),
                        width: frame.ncols(),
                        expected_height: model.config.height,
                        expected_width: model.config.width,
                    }
                })?;
                model.check_frames(alone.view())?;
                self.previous = Some(frame.iter().copied().collect());
                self.frame = 1;
                return Ok(None);
            }
        };
        model.check_frames(pair.view())?;
        let sts = model.sts.as_ref().ok_or(DeepDataError::Untrained)?;
        let state = self.state.get_or_insert_with(|| sts.new_state());
        let input = model.sts_inputs(pair.view())?;
        let x = input.row(0).to_vec();
        let bmu = sts.infer(state, &x).map_err(|source| DeepError::Network {
            what: "sts".into(),
            source,
        })?;
        let out = DeepModel::frame_output(sts, self.frame, bmu);
        if let Some(l) = out.label {
            self.votes.push(l);
        }
        let (sequence_label, sequence_confidence) = vote(self.votes.iter().copied());
        self.previous = Some(frame.iter().copied().collect());
        self.frame += 1;
        Ok(Some(StreamOutput {
            frame: out,
            sequence_label,
            sequence_confidence,
        }))
    }
}
