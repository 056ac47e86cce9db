//! `Recognizer` (a trained `hierarchy::Hierarchy`) and `RecognizerStream` (a `hierarchy::Stream` that
//! owns a share of its model), plus `encode_joints`, the recognition protocols' joint encoding.

use std::path::PathBuf;
use std::sync::Arc;

use features::{Layout, SkeletonSequence};
use hierarchy::{ArchitectureConfig, Hierarchy, Stream, TrainingSequence};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyString, PyTuple};

use crate::{model_error, pending_signal, read_file, rows, value_error, write_file};

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Recognizer>()?;
    m.add_class::<RecognizerStream>()?;
    m.add_function(wrap_pyfunction!(architecture_toml, m)?)?;
    m.add_function(wrap_pyfunction!(encode_joints, m)?)?;
    Ok(())
}

/// The TOML of a preset architecture ("architecture-a" or "architecture-b").
#[pyfunction]
fn architecture_toml(name: &str) -> PyResult<String> {
    Ok(preset(name)?.to_toml_string())
}

fn preset(name: &str) -> PyResult<ArchitectureConfig> {
    match name {
        "architecture-a" | "a" => Ok(ArchitectureConfig::architecture_a()),
        "architecture-b" | "b" => Ok(ArchitectureConfig::architecture_b()),
        other => Err(value_error(format!(
            "unknown architecture '{other}'; expected architecture-a, architecture-b or TOML text"
        ))),
    }
}

/// Merges JSON `overrides` into TOML table `doc`: objects merge key by key, anything else replaces.
fn merge(
    doc: &mut toml::Table,
    overrides: &serde_json::Map<String, serde_json::Value>,
) -> PyResult<()> {
    for (key, value) in overrides {
        match (doc.get_mut(key), value) {
            (Some(toml::Value::Table(inner)), serde_json::Value::Object(o)) => merge(inner, o)?,
            _ => {
                let v: toml::Value = serde_json::from_value(value.clone())
                    .map_err(|e| value_error(format!("override '{key}': {e}")))?;
                doc.insert(key.clone(), v);
            }
        }
    }
    Ok(())
}

/// The architecture from a preset name or TOML text, with JSON overrides (`{"seed": 3, "layers":
/// {"sts": {"max_nodes": 500}}}`) applied before validation.
fn architecture(config: &str, overrides_json: Option<&str>) -> PyResult<ArchitectureConfig> {
    let text = if config.contains('[') || config.contains('=') {
        config.to_string()
    } else {
        preset(config)?.to_toml_string()
    };
    let Some(json) = overrides_json else {
        return ArchitectureConfig::from_toml_str(&text).map_err(value_error);
    };
    let mut doc: toml::Table = text.parse().map_err(value_error)?;
    let overrides: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(json).map_err(value_error)?;
    merge(&mut doc, &overrides)?;
    ArchitectureConfig::from_toml_str(&doc.to_string()).map_err(value_error)
}

fn layout(name: &str) -> PyResult<Layout> {
    name.parse().map_err(value_error)
}

/// The joint encoding of the recognition protocols: joints with confidence below 0.5 held at their last
/// good position, then the 13 common joints relative to the hip centre, `(frames, 39)`; with `feet`,
/// both feet (the ankles where the layout has them) relative to the same centre after them,
/// `(frames, 45)`, what a model chosen with the `feet` candidate reads. `positions` is
/// `(frames, joints, 3)` of `layout` ("cad60", "msr-action3d", "kinect-v1", "kinect-v2", "ui-prmd",
/// "common13", which has no feet); `confidence` optionally `(frames, joints)`.
#[pyfunction]
#[pyo3(signature = (positions, layout, confidence=None, feet=false))]
fn encode_joints<'py>(
    py: Python<'py>,
    positions: PyReadonlyArray3<'py, f64>,
    layout: &str,
    confidence: Option<PyReadonlyArray2<'py, f64>>,
    feet: bool,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let seq = SkeletonSequence::new(
        self::layout(layout)?,
        positions.as_array().to_owned(),
        confidence.map(|c| c.as_array().to_owned()),
    )
    .map_err(value_error)?;
    let poses = if feet {
        features::encode::recognition_joints_with_feet(&seq)
    } else {
        features::encode::recognition_joints(&seq)
    }
    .map_err(value_error)?;
    Ok(poses.into_pyarray(py))
}

/// A trained recognition hierarchy (architecture A, B, or any layered config): poses in, labels out.
///
/// Train with `Recognizer.train(sequences, labels, config)`; read with `Recognizer.load(path)`.
#[pyclass(module = "som_actions._core", frozen)]
pub struct Recognizer {
    model: Arc<Hierarchy>,
}

fn label_name(model: &Hierarchy, label: Option<u32>) -> Option<String> {
    label.map(|l| {
        model
            .class_names()
            .get(l as usize)
            .cloned()
            .unwrap_or_else(|| l.to_string())
    })
}

#[pymethods]
impl Recognizer {
    /// Trains a hierarchy layer by layer on `sequences` (each `(frames, pose_dim)`, raw poses such as
    /// `encode_joints`' output) with one label name per sequence. `config`: "architecture-a",
    /// "architecture-b" or TOML text; `overrides_json`: JSON merged into it (e.g. the seed, a layer's
    /// `max_nodes`); `class_names`: the label names in id order (default: the sorted distinct labels).
    /// Deterministic for a given config and data; runs with the GIL released.
    #[staticmethod]
    #[pyo3(signature = (sequences, labels, config="architecture-a", overrides_json=None, class_names=None))]
    fn train(
        py: Python<'_>,
        sequences: Vec<PyReadonlyArray2<'_, f64>>,
        labels: Vec<String>,
        config: &str,
        overrides_json: Option<&str>,
        class_names: Option<Vec<String>>,
    ) -> PyResult<Self> {
        if sequences.len() != labels.len() {
            return Err(value_error(format!(
                "{} sequences but {} labels",
                sequences.len(),
                labels.len()
            )));
        }
        let config = architecture(config, overrides_json)?;
        let classes = class_names.unwrap_or_else(|| {
            let mut c = labels.clone();
            c.sort();
            c.dedup();
            c
        });
        let mut ids = Vec::with_capacity(labels.len());
        for l in &labels {
            let id = classes
                .iter()
                .position(|c| c == l)
                .ok_or_else(|| value_error(format!("label '{l}' is not in class_names")))?;
            ids.push(id as u32);
        }
        let views = sequences
            .iter()
            .map(|s| rows(s, "sequence"))
            .collect::<PyResult<Vec<_>>>()?;
        let seqs: Vec<TrainingSequence<'_>> = views
            .iter()
            .zip(&ids)
            .map(|(v, &l)| TrainingSequence::labelled(*v, l))
            .collect();
        // Ctrl-C: the training checks for a pending signal every 4,096 rows and stops.
        let mut interrupt = None;
        let trained = py.detach(|| {
            Hierarchy::train_until(&config, &classes, &seqs, &mut |_| match pending_signal() {
                None => std::ops::ControlFlow::Continue(()),
                Some(e) => {
                    interrupt = Some(e);
                    std::ops::ControlFlow::Break(())
                }
            })
        });
        if let Some(e) = interrupt {
            return Err(e);
        }
        let (model, _) = trained.map_err(value_error)?;
        Ok(Recognizer {
            model: Arc::new(model),
        })
    }

    /// Labels a whole sequence `(frames, pose_dim)`: a dict with `label` (the sequence's label),
    /// `frame_labels` (per frame; None during the warm-up), `confidence` (per frame) and `decisions`
    /// (`(frame, label, confidence)` per decision). `among`, a list of class names, restricts every label
    /// to those classes (`hierarchy::Hierarchy::predict_sequence_restricted`: the label given that it is
    /// one of them, a room's activities, say); an unknown name is a ValueError naming it.
    /// `from_first_pose=True` reads the sequence as if its first pose had been held for the warm-up before
    /// it began (`hierarchy::select::padded_for_warm_up`, how the recognition protocols and `fit` score
    /// every frame): every frame is labelled, the first ones from that held context; frame and decision
    /// indices stay the sequence's own.
    #[pyo3(signature = (poses, among=None, from_first_pose=false))]
    fn predict_sequence<'py>(
        &self,
        py: Python<'py>,
        poses: PyReadonlyArray2<'py, f64>,
        among: Option<Vec<String>>,
        from_first_pose: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let view = rows(&poses, "poses")?;
        let model = &self.model;
        let among = among.map(|names| class_ids(model, &names)).transpose()?;
        let padded = if from_first_pose {
            hierarchy::select::padded_for_warm_up(model, view)
        } else {
            None
        };
        // The frames of the held pose before the sequence, dropped from the output below.
        let held = if padded.is_some() { model.warm_up() } else { 0 };
        let view = padded.as_ref().map_or(view, |p| p.view());
        let mut p = py
            .detach(|| match &among {
                None => model.predict_sequence(view),
                Some(ids) => {
                    let c = model.config();
                    model
                        .predict_sequence_restricted(
                            view,
                            &[(c.readout_neighbours, c.frame_window)],
                            &[ids],
                        )
                        .map(|mut r| r.remove(0).remove(0))
                }
            })
            .map_err(value_error)?;
        // The held copies are all inside the warm-up: they carry no label and no decision.
        p.frames.drain(..held);
        p.frames.iter_mut().for_each(|f| f.frame -= held);
        p.decisions.iter_mut().for_each(|d| d.frame -= held);
        let out = PyDict::new(py);
        out.set_item("label", label_name(model, p.label))?;
        let labels: Vec<Option<String>> = p
            .frames
            .iter()
            .map(|f| label_name(model, f.label))
            .collect();
        out.set_item("frame_labels", labels)?;
        let confidence: Vec<f64> = p.frames.iter().map(|f| f.confidence).collect();
        out.set_item("confidence", confidence.into_pyarray(py))?;
        let decisions: Vec<(usize, Option<String>, f64)> = p
            .decisions
            .iter()
            .map(|d| (d.frame, label_name(model, d.label), d.confidence))
            .collect();
        out.set_item("decisions", decisions)?;
        Ok(out)
    }

    /// A new live stream (frame by frame) through this model. `from_first_pose=True` reads each sequence
    /// (from the start and after every `reset`) as if its first pose had been held for the warm-up, as
    /// `predict_sequence(..., from_first_pose=True)` does: the first frame pushed already has a label.
    #[pyo3(signature = (from_first_pose=false))]
    fn stream(&self, py: Python<'_>, from_first_pose: bool) -> RecognizerStream {
        let names = self
            .model
            .class_names()
            .iter()
            .map(|n| PyString::new(py, n).unbind())
            .collect();
        RecognizerStream {
            cell: StreamCell::new(self.model.clone(), |m| {
                let mut stream = m.stream();
                stream.hold_first_pose(from_first_pose);
                stream
            }),
            names,
        }
    }

    /// The label names, in id order.
    #[getter]
    fn class_names(&self) -> Vec<String> {
        self.model.class_names().to_vec()
    }

    /// The pose dimension a frame must have.
    #[getter]
    fn pose_dim(&self) -> usize {
        self.model.pose_dim()
    }

    /// Frames before the first label (the windows' warm-up).
    #[getter]
    fn warm_up(&self) -> usize {
        self.model.warm_up()
    }

    /// `(name, nodes)` of every layer, in training order.
    fn layers(&self) -> Vec<(String, usize)> {
        use som_core::GrowingNetwork;
        self.model
            .layers()
            .iter()
            .map(|l| (l.name().to_string(), l.network().node_count()))
            .collect()
    }

    /// The architecture as TOML.
    fn config_toml(&self) -> String {
        self.model.config().to_toml_string()
    }

    /// The versioned model bytes (`hierarchy::Hierarchy::to_bytes`).
    fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let bytes = self.model.to_bytes().map_err(value_error)?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// Reads model bytes (validated).
    #[staticmethod]
    fn from_bytes(data: &[u8]) -> PyResult<Self> {
        let model = Hierarchy::from_bytes(data).map_err(|e| model_error(None, e))?;
        Ok(Recognizer {
            model: Arc::new(model),
        })
    }

    /// Writes the model file atomically.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        let bytes = self.model.to_bytes().map_err(value_error)?;
        write_file(&path, &bytes)
    }

    /// Reads a model file.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let bytes = read_file(&path)?;
        let model = Hierarchy::from_bytes(&bytes).map_err(|e| model_error(Some(&path), e))?;
        Ok(Recognizer {
            model: Arc::new(model),
        })
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let ctor = py.get_type::<Recognizer>().getattr("from_bytes")?;
        let args = PyTuple::new(py, [self.to_bytes(py)?])?;
        PyTuple::new(py, [ctor.into_any(), args.into_any()])
    }

    fn __repr__(&self) -> String {
        format!(
            "Recognizer({}, {} layers, {} classes)",
            self.model.config().name,
            self.model.layers().len(),
            self.model.class_names().len()
        )
    }
}

self_cell::self_cell!(
    struct StreamCell {
        owner: Arc<Hierarchy>,
        #[covariant]
        dependent: Stream,
    }
);

/// A live stream through a `Recognizer`: push one pose a frame, get its label at once.
#[pyclass(module = "som_actions._core")]
pub struct RecognizerStream {
    cell: StreamCell,
    names: Vec<Py<PyString>>,
}

type Pushed = (Option<Py<PyString>>, f64, Option<Py<PyString>>);

impl RecognizerStream {
    fn push_slice(&mut self, py: Python<'_>, pose: &[f64]) -> PyResult<Pushed> {
        let (label, confidence, smoothed) = self
            .cell
            .with_dependent_mut(|_, stream| {
                stream
                    .push(pose)
                    .map(|o| (o.label, o.confidence, o.smoothed_label))
            })
            .map_err(value_error)?;
        Ok((self.name(py, label), confidence, self.name(py, smoothed)))
    }

    fn name(&self, py: Python<'_>, label: Option<u32>) -> Option<Py<PyString>> {
        label.map(|l| match self.names.get(l as usize) {
            Some(n) => n.clone_ref(py),
            None => PyString::new(py, &l.to_string()).unbind(),
        })
    }
}

#[pymethods]
impl RecognizerStream {
    /// Pushes one frame's raw pose (1-D, the model's pose dimension); returns `(label, confidence,
    /// smoothed_label)`: the top node's label (None during the warm-up), its share in the node's
    /// histogram, and the majority of the recent decisions.
    fn push(&mut self, py: Python<'_>, pose: PyReadonlyArray1<'_, f64>) -> PyResult<Pushed> {
        let pose = pose.as_array();
        match pose.as_slice() {
            Some(s) => self.push_slice(py, s),
            None => self.push_slice(py, &pose.to_vec()),
        }
    }

    /// Pushes one frame of joint positions `(joints, 3)` of `layout`, encoded as `encode_joints` does
    /// (with the feet when the model reads 45 values a frame; without the hold-last fill, which needs
    /// confidences); returns what `push` returns.
    fn push_joints(
        &mut self,
        py: Python<'_>,
        frame: PyReadonlyArray2<'_, f64>,
        layout: &str,
    ) -> PyResult<Pushed> {
        let feet = self.cell.borrow_owner().pose_dim() == features::encode::FEET_POSE_DIM;
        let pose =
            features::encode::recognition_frame(frame.as_array(), self::layout(layout)?, feet)
                .map_err(value_error)?;
        self.push_slice(py, &pose.to_vec())
    }

    /// Restricts the labels from the next frame on to the classes named in `among` (the streaming form
    /// of `Recognizer.predict_sequence(..., among=...)`; the readout's window starts empty). An unknown
    /// name is a ValueError naming it, and the stream stays as it was.
    fn restrict(&mut self, among: Vec<String>) -> PyResult<()> {
        let ids = class_ids(self.cell.borrow_owner(), &among)?;
        self.cell
            .with_dependent_mut(|_, stream| stream.restrict_to(&ids))
            .map_err(value_error)
    }

    /// Lifts `restrict`: every class again (the readout's window starts empty).
    fn unrestrict(&mut self) {
        self.cell
            .with_dependent_mut(|_, stream| stream.unrestricted());
    }

    /// Starts a new sequence (clears the windows, contexts and votes).
    fn reset(&mut self) {
        self.cell.with_dependent_mut(|_, stream| stream.reset());
    }

    /// Frames pushed since the start or the last reset.
    #[getter]
    fn frames(&self) -> usize {
        self.cell.borrow_dependent().frames()
    }

    /// Label ids -> names of this stream's model (for reading `push`'s results).
    #[getter]
    fn class_names(&self) -> Vec<String> {
        self.cell.borrow_owner().class_names().to_vec()
    }

    /// Pushes every row of `poses` in turn; returns the per-frame labels (a convenience over `push`).
    #[allow(clippy::type_complexity)]
    fn push_many<'py>(
        &mut self,
        py: Python<'py>,
        poses: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(Vec<Option<Py<PyString>>>, Bound<'py, PyArray1<f64>>)> {
        let view = rows(&poses, "poses")?;
        let mut labels = Vec::with_capacity(view.nrows());
        let mut confidence = Vec::with_capacity(view.nrows());
        for row in view.rows() {
            let pose = row.to_vec();
            let (label, c) = self
                .cell
                .with_dependent_mut(|_, stream| stream.push(&pose).map(|o| (o.label, o.confidence)))
                .map_err(value_error)?;
            labels.push(self.name(py, label));
            confidence.push(c);
        }
        Ok((labels, confidence.into_pyarray(py)))
    }
}

/// The ids of the class names `names` of `model`; an unknown name is a ValueError naming it and the
/// model's classes, and an empty list one too.
fn class_ids(model: &Hierarchy, names: &[String]) -> PyResult<Vec<u32>> {
    if names.is_empty() {
        return Err(pyo3::exceptions::PyValueError::new_err(
            "among: an empty list of classes",
        ));
    }
    names
        .iter()
        .map(|n| {
            model
                .class_names()
                .iter()
                .position(|c| c == n)
                .map(|i| i as u32)
                .ok_or_else(|| {
                    pyo3::exceptions::PyValueError::new_err(format!(
                        "among: {n:?} is not one of the model's classes {:?}",
                        model.class_names()
                    ))
                })
        })
        .collect()
}
