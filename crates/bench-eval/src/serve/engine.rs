//! One input stream's pipeline: frames through [`LiveStream`] (the step `assess --input -` runs) and the
//! optional recogniser, out as the JSON messages the page reads. Every message is serialised once, here,
//! and then shared by every viewer.

use std::time::Instant;

use assess::{AssessmentModel, JOINTS};
use features::{Layout, COMMON13};
use hierarchy::{Hierarchy, Stream};
use ndarray::Array2;
use serde_json::{json, Value};

use crate::live::{frame_json, repetition_verdict, LineError, LiveStream};

/// The most frames of one repetition kept for its trajectory score (10 minutes at 30 frames a second);
/// past it the verdict uses the frame rule only.
pub const MAX_REPETITION_FRAMES: usize = 18_000;

/// What a message is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A frame's assessment.
    Frame,
    /// A repetition's verdict.
    Repetition,
    /// Bad input (also written to the server log).
    Error,
}

/// One message for the viewers, serialised.
#[derive(Debug, Clone)]
pub struct Msg {
    /// What it is.
    pub kind: Kind,
    /// The JSON text.
    pub text: String,
}

/// The models every stream shares.
#[derive(Debug)]
pub struct Models {
    /// The assessment model.
    pub assessor: AssessmentModel,
    /// The action recogniser (a hierarchy over 39 hip-relative joint values), if any.
    pub recogniser: Option<Hierarchy>,
    /// Steps of predicted continuation in each frame message.
    pub predict: usize,
    /// Read each repetition as if its first pose had been held for the recogniser's warm-up
    /// ([`hierarchy::Stream::hold_first_pose`]): its first frame already names an action.
    pub recognise_from_first_pose: bool,
    /// Where the models came from, for the page.
    pub description: String,
}

impl Models {
    /// The hint threshold: corrections smaller than 2 cm (in the model's unit) get no words.
    pub fn hint_min(&self) -> f64 {
        match self.assessor.unit() {
            "m" => 0.02,
            "mm" => 20.0,
            _ => 2.0,
        }
    }

    /// The `hello` message every viewer gets first.
    pub fn hello(&self, replay: &Value, queue: usize) -> Value {
        let t = self.assessor.thresholds();
        json!({
            "type": "hello",
            "version": 1,
            "joints": COMMON13,
            "bones": Layout::Common13.bones(),
            "threshold": t.threshold(),
            "joint_thresholds": (0..JOINTS).map(|j| t.joint(j)).collect::<Vec<_>>(),
            "window": t.fixed.window,
            "unit": self.assessor.unit(),
            "classes": self.recogniser.as_ref().map(|r| r.class_names().to_vec()),
            "from_first_pose": self.recognise_from_first_pose,
            "predict": self.predict,
            "models": self.description,
            "replay": replay,
            "queue": queue,
        })
    }
}

/// A repetition in progress.
struct Repetition {
    sequence: String,
    number: usize,
    frames: usize,
    mistake_frames: usize,
    kept: Vec<Array2<f64>>,
    layout: Layout,
}

/// One stream: its assessor state, its recogniser state, its repetition count.
pub struct Engine<'m> {
    id: String,
    models: &'m Models,
    live: LiveStream<'m>,
    recognise: Option<Stream<'m>>,
    repetition: Option<Repetition>,
    repetitions: usize,
    messages: u64,
}

impl<'m> Engine<'m> {
    /// A new stream named `id`.
    pub fn new(id: &str, models: &'m Models) -> Self {
        Engine {
            id: id.to_string(),
            models,
            live: LiveStream::new(&models.assessor, models.predict),
            recognise: models.recogniser.as_ref().map(|m| {
                let mut s = m.stream();
                s.hold_first_pose(models.recognise_from_first_pose);
                s
            }),
            repetition: None,
            repetitions: 0,
            messages: 0,
        }
    }

    /// The stream's name.
    pub fn id(&self) -> &str {
        &self.id
    }

    fn stamp(&mut self, kind: Kind, mut v: Value) -> Msg {
        self.messages += 1;
        v["stream"] = json!(self.id);
        v["n"] = json!(self.messages);
        Msg {
            kind,
            text: v.to_string(),
        }
    }

    /// An error message for `line` (0 when it concerns no line), also written to the server log.
    pub fn error(&mut self, line: usize, error: &str) -> Msg {
        eprintln!("serve: {}: line {line}: {error}", self.id);
        self.stamp(
            Kind::Error,
            json!({"type": "error", "line": line, "error": error}),
        )
    }

    /// A line of skeleton CSV (the format `assess --input -` reads): the messages it gives (none for a
    /// header or a blank line; an `error` message for a bad line).
    pub fn push_line(&mut self, line: &str, line_number: usize, source: &str) -> Vec<Msg> {
        let start = Instant::now();
        match self.live.push_line(line, line_number, source) {
            Ok(None) => Vec::new(),
            Ok(Some(step)) => self.frame(step, start),
            Err(e) => {
                let text = match &e {
                    LineError::Header(e) => format!("header: {e:#}"),
                    LineError::Row(e) | LineError::Frame(e) => e.to_string(),
                };
                vec![self.error(line_number, &text)]
            }
        }
    }

    /// A parsed frame `(joints, 3)` of `layout` of repetition `sequence`.
    pub fn push_frame(
        &mut self,
        sequence: &str,
        positions: Array2<f64>,
        layout: Layout,
    ) -> Vec<Msg> {
        let start = Instant::now();
        match self.live.push_frame(sequence, positions, layout) {
            Ok(step) => self.frame(step, start),
            Err(e) => vec![self.error(0, &format!("{sequence}: {e:#}"))],
        }
    }

    /// Ends the repetition in progress (at the end of the input): its verdict, if it had frames.
    pub fn finish(&mut self) -> Vec<Msg> {
        let Some(r) = self.repetition.take() else {
            return Vec::new();
        };
        let views: Vec<_> = r.kept.iter().map(|f| f.view()).collect();
        let kept_all = r.kept.len() == r.frames;
        let verdict = if kept_all {
            repetition_verdict(&self.models.assessor, &views, r.layout, r.mistake_frames)
        } else {
            repetition_verdict(&self.models.assessor, &[], r.layout, r.mistake_frames)
        };
        let message = match verdict {
            Ok(v) => self.stamp(Kind::Repetition, json!({
                "type": "repetition",
                "sequence": r.sequence,
                "number": r.number,
                "frames": r.frames,
                "incorrect": v.incorrect,
                "mistake_frames": v.mistake_frames,
                "score": v.score.map(|(s, t, f)| json!({"score": s, "threshold": t, "flagged": f})),
                "text": v.text(),
            })),
            Err(e) => self.error(0, &format!("{}: verdict: {e:#}", r.sequence)),
        };
        vec![message]
    }

    /// Ends the repetition in progress (its verdict) and starts the next frame on a new one, even with the
    /// same `sequence` value (a replay starting over).
    pub fn restart(&mut self) -> Vec<Msg> {
        self.live.reset();
        self.finish()
    }

    fn frame(&mut self, step: crate::live::FrameStep, start: Instant) -> Vec<Msg> {
        let mut out = Vec::new();
        if step.new_sequence {
            out.extend(self.finish());
            self.repetitions += 1;
            if let Some(r) = self.recognise.as_mut() {
                r.reset();
            }
            self.repetition = Some(Repetition {
                sequence: step.sequence.clone(),
                number: self.repetitions,
                frames: 0,
                mistake_frames: 0,
                kept: Vec::new(),
                layout: step.layout,
            });
        }
        // A recogniser that reads the feet (45 values a frame) gets them; the assessor's pose stays
        // the 39 values.
        let feet = self
            .models
            .recogniser
            .as_ref()
            .is_some_and(|m| m.pose_dim() == features::encode::FEET_POSE_DIM);
        let pose =
            match features::encode::recognition_frame(step.positions.view(), step.layout, feet) {
                Ok(p) => p.to_vec(),
                Err(e) => {
                    out.push(self.error(0, &format!("{}: {e}", step.sequence)));
                    return out;
                }
            };
        let action = match self.recognise.as_mut() {
            None => Value::Null,
            Some(r) => match r.push(&pose) {
                Ok(o) => {
                    let names = self.models.recogniser.as_ref().map(|m| m.class_names());
                    let name = |l: Option<u32>| {
                        l.and_then(|l| names.and_then(|n| n.get(l as usize)).cloned())
                    };
                    json!({"label": name(o.smoothed_label.or(o.label)), "frame_label": name(o.label),
                        "confidence": o.confidence})
                }
                Err(e) => json!({"error": e.to_string()}),
            },
        };
        let models = self.models;
        if let Some(r) = self.repetition.as_mut() {
            r.frames += 1;
            r.mistake_frames += step.feedback.mistake as usize;
            let scores = models.assessor.params().score == assess::RepetitionScore::Trajectory;
            if scores && r.kept.len() < MAX_REPETITION_FRAMES && r.kept.len() + 1 == r.frames {
                r.kept.push(step.positions.clone());
            }
        }
        let points: Vec<[f64; 3]> = pose.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        let hints: Vec<_> = assess::joint_hints(
            &points,
            &step
                .feedback
                .joints
                .iter()
                .filter(|j| j.off)
                .cloned()
                .collect::<Vec<_>>(),
            models.hint_min(),
        );
        let threshold = models.assessor.thresholds().threshold();
        let us = start.elapsed().as_secs_f64() * 1e6;
        let assess = frame_json(
            &step.sequence,
            &step.feedback,
            threshold,
            models.assessor.unit(),
            us,
            step.continuation.as_deref(),
        );
        let shares: Vec<f64> = step.feedback.joints.iter().map(|j| j.feedback).collect();
        let off: Vec<bool> = step.feedback.joints.iter().map(|j| j.off).collect();
        let repetition = self.repetition.as_ref().map_or(0, |r| r.number);
        out.push(self.stamp(
            Kind::Frame,
            json!({
                "type": "frame",
                "repetition": repetition,
                "pose": points,
                "shares": shares,
                "off": off,
                "hints": hints,
                "action": action,
                "assess": assess,
            }),
        ));
        out
    }
}
