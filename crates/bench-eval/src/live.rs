//! The per-frame step of live assessment, shared by `bench-eval assess` and `bench-eval serve`: skeleton CSV
//! lines (or already parsed frames) in, one [`FrameStep`] a frame out, with the JSON object that `assess
//! --input -` prints. Both commands go through [`LiveStream`] (the header of `datasets::generic_csv`, then
//! the assessor's [`assess::RepetitionStream`]), so their numbers are the same by construction
//! (`crates/bench-eval/tests/serve.rs` checks it on a recording).

use anyhow::Result;
use assess::{AssessmentModel, FrameFeedback, RepetitionStream};
use datasets::generic_csv::Header;
use features::Layout;
use ndarray::{Array2, ArrayView2};
use serde::Serialize;
use serde_json::json;

/// A frame's step and a repetition's verdict are the assessor's ([`assess::live`]).
pub use assess::{FrameStep, Verdict};

/// What went wrong with one input line.
#[derive(Debug)]
pub enum LineError {
    /// The header line (the first non-empty line) could not be read; the next line is tried as a header.
    Header(anyhow::Error),
    /// A data row could not be read (the error names the input, the line and the column); the stream goes
    /// on with the next row.
    Row(anyhow::Error),
    /// A row was read but the assessor refused the frame (e.g. a degenerate pose); the stream goes on.
    Frame(anyhow::Error),
}

impl std::fmt::Display for LineError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LineError::Header(e) | LineError::Row(e) | LineError::Frame(e) => write!(f, "{e:#}"),
        }
    }
}

/// A stream of frames through one assessment model: the header, and the repetitions
/// ([`assess::RepetitionStream`]).
pub struct LiveStream<'m> {
    stream: RepetitionStream<'m>,
    header: Option<Header>,
}

impl<'m> LiveStream<'m> {
    /// A new stream; `predict` steps of continuation a frame (0 for none).
    pub fn new(model: &'m AssessmentModel, predict: usize) -> Self {
        LiveStream {
            stream: RepetitionStream::new(model, predict),
            header: None,
        }
    }

    /// Ends the current repetition: the next frame starts a new one whatever its `sequence` value (the
    /// header stays).
    pub fn reset(&mut self) {
        self.stream.reset();
    }

    /// The model.
    pub fn model(&self) -> &'m AssessmentModel {
        self.stream.model()
    }

    /// The header read so far.
    pub fn header(&self) -> Option<&Header> {
        self.header.as_ref()
    }

    /// One line of skeleton CSV: `Ok(None)` for a blank line or the header, `Ok(Some(step))` for an
    /// assessed frame. `source` names the input in errors.
    pub fn push_line(
        &mut self,
        line: &str,
        line_number: usize,
        source: &str,
    ) -> std::result::Result<Option<FrameStep>, LineError> {
        if line.trim().is_empty() {
            return Ok(None);
        }
        let Some(h) = &self.header else {
            let h = Header::parse(line, line_number, source, None)
                .map_err(|e| LineError::Header(e.into()))?;
            self.header = Some(h);
            return Ok(None);
        };
        let layout = h.layout;
        let row = h
            .row(line, line_number, source)
            .map_err(|e| LineError::Row(e.into()))?;
        self.push_frame(&row.sequence, row.positions, layout)
            .map(Some)
            .map_err(LineError::Frame)
    }

    /// One parsed frame `(joints, 3)` of `layout` belonging to repetition `sequence`.
    pub fn push_frame(
        &mut self,
        sequence: &str,
        positions: Array2<f64>,
        layout: Layout,
    ) -> Result<FrameStep> {
        Ok(self.stream.push_frame(sequence, positions, layout)?)
    }
}

#[derive(Serialize)]
struct JointLine<'a> {
    joint: &'a str,
    error: f64,
    correction: [f64; 3],
}

/// The JSON object `assess --input -` prints for a frame.
pub fn frame_json(
    sequence: &str,
    f: &FrameFeedback,
    threshold: f64,
    unit: &str,
    latency_us: f64,
    continuation: Option<&[Vec<[f64; 3]>]>,
) -> serde_json::Value {
    let off: Vec<JointLine<'_>> = f
        .joints
        .iter()
        .filter(|j| j.off)
        .map(|j| JointLine {
            joint: &j.joint,
            error: j.error,
            correction: j.correction,
        })
        .collect();
    let worst = f
        .joints
        .iter()
        .max_by(|a, b| a.feedback.total_cmp(&b.feedback))
        .map(|j| json!({"joint": j.joint, "error": j.error, "correction": j.correction}));
    let mut v = json!({
        "sequence": sequence,
        "frame": f.frame,
        "feedback": f.feedback,
        "feedback_baseline": f.feedback_baseline,
        "threshold": threshold,
        "exceeds": f.exceeds,
        "run": f.run,
        "mistake": f.mistake,
        "off_joints": off,
        "worst_joint": worst,
        "unit": unit,
        "latency_us": latency_us,
    });
    if let Some(c) = continuation {
        v["continuation"] = json!(c);
    }
    v
}

/// The verdict on a finished repetition ([`assess::repetition_verdict`]).
pub fn repetition_verdict(
    model: &AssessmentModel,
    frames: &[ArrayView2<'_, f64>],
    layout: Layout,
    mistake_frames: usize,
) -> Result<Verdict> {
    Ok(assess::repetition_verdict(
        model,
        frames,
        layout,
        mistake_frames,
    )?)
}
