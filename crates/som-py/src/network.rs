//! `Network`: any trained or training GWR, Gamma-GWR or GNG (`som_core::Network`), with its label names.
//!
//! The Python estimators (`som_actions.Gwr`, ...) hold one of these; its bytes are the versioned,
//! checksummed snapshot that `bench-eval train --out` writes, so pickles, `save` files and CLI models are
//! the same thing.

use std::ops::ControlFlow;
use std::path::PathBuf;

use ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use som_core::{
    train_until, ContextReset, GrowingNetwork, Network as CoreNetwork, NetworkConfig, NetworkKind,
    SequenceRef, TrainOptions,
};

use crate::{model_error, pending_signal, read_file, rows, value_error, write_file};

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Network>()?;
    m.add_function(wrap_pyfunction!(network_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(network_fields, m)?)?;
    Ok(())
}

/// The default parameters of `kind` ("gwr", "gamma-gwr" or "gng") as JSON, from the Rust builders
/// (`max_nodes`, which has no default, is returned as 2, the smallest valid value).
#[pyfunction]
fn network_defaults(kind: &str) -> PyResult<String> {
    let kind: NetworkKind = kind.parse().map_err(value_error)?;
    let config = NetworkConfig {
        network: Some(kind),
        max_nodes: Some(2),
        ..NetworkConfig::default()
    };
    let params = config.to_params().map_err(value_error)?;
    serde_json::to_string(&NetworkConfig::from_params(&params)).map_err(value_error)
}

/// The parameter names that apply to `kind`, in the order of `som_core::NetworkConfig` (without
/// `network`): the keyword arguments the estimators pass on.
#[pyfunction]
fn network_fields(kind: &str) -> PyResult<Vec<&'static str>> {
    let kind: NetworkKind = kind.parse().map_err(value_error)?;
    Ok(NetworkConfig::field_names_for(kind)
        .into_iter()
        .filter(|n| *n != "network")
        .collect())
}

/// Reads the flat parameter set, an error naming the parameter whose value does not fit it.
fn parse_config(json: &str) -> PyResult<NetworkConfig> {
    let map: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(json).map_err(value_error)?;
    for (key, value) in &map {
        let one = serde_json::Value::Object([(key.clone(), value.clone())].into_iter().collect());
        if let Err(e) = serde_json::from_value::<NetworkConfig>(one) {
            return Err(value_error(format!("{key} = {value}: {e}")));
        }
    }
    serde_json::from_value(serde_json::Value::Object(map)).map_err(value_error)
}

/// A GWR, Gamma-GWR or GNG network (the Rust `som_core::Network`).
///
/// Build one with `Network.build(config_json, data, seed)`; read one with `Network.load(path)` or
/// `Network.from_bytes(data)`. Pickles through its snapshot bytes.
#[pyclass(module = "som_actions._core")]
pub struct Network {
    pub(crate) net: CoreNetwork,
}

impl Network {
    fn intern(&mut self, labels: Option<Vec<Option<String>>>) -> Option<Vec<Option<u32>>> {
        labels.map(|names| {
            names
                .iter()
                .map(|n| n.as_deref().map(|n| self.net.labels_mut().intern(n)))
                .collect()
        })
    }

    fn check_dim(&self, data: &ndarray::ArrayView2<'_, f64>) -> PyResult<()> {
        if data.ncols() != self.net.dim() {
            return Err(value_error(format!(
                "X has {} columns; the network was trained on {}",
                data.ncols(),
                self.net.dim()
            )));
        }
        Ok(())
    }
}

#[pymethods]
impl Network {
    /// A new, untrained network: `config_json` is the flat parameter set (the CLI's TOML names, as a
    /// JSON object with `network`), `data` the samples the initialisation draws from, `seed` its seed.
    #[staticmethod]
    fn build(config_json: &str, data: PyReadonlyArray2<'_, f64>, seed: u64) -> PyResult<Self> {
        let config = parse_config(config_json)?;
        let params = config.to_params().map_err(value_error)?;
        let view = rows(&data, "X")?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let net = params.build(view, &mut rng).map_err(value_error)?;
        Ok(Network { net })
    }

    /// Trains for `epochs` epochs over `data` (one sequence) with optional per-row label names; returns
    /// the per-epoch metrics as a dict of numpy arrays. `evaluate`: compute the frozen quantization error
    /// after each epoch; `reset_context`: zero the Gamma-GWR context at each epoch start; `finish`: the
    /// end-of-training pruning. Runs with the GIL released; Ctrl-C raises `KeyboardInterrupt` (the network
    /// keeps the updates made until then).
    #[pyo3(signature = (data, labels, epochs, evaluate=true, reset_context=true, finish=true))]
    #[allow(clippy::too_many_arguments)]
    fn train<'py>(
        &mut self,
        py: Python<'py>,
        data: PyReadonlyArray2<'py, f64>,
        labels: Option<Vec<Option<String>>>,
        epochs: usize,
        evaluate: bool,
        reset_context: bool,
        finish: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let view = rows(&data, "X")?;
        if epochs == 0 {
            return Err(value_error("epochs must be at least 1"));
        }
        if let Some(l) = &labels {
            if l.len() != view.nrows() {
                return Err(value_error(format!(
                    "y has {} labels for {} rows of X",
                    l.len(),
                    view.nrows()
                )));
            }
        }
        if labels.is_some() {
            // Bad rows are refused before the label names are added, so a failed call changes nothing.
            for (r, row) in view.rows().into_iter().enumerate() {
                let row = row.to_vec();
                som_core::train::check_sample(&self.net, r, &row).map_err(value_error)?;
            }
        }
        let ids = self.intern(labels);
        let options = TrainOptions {
            epochs,
            reset: if reset_context {
                ContextReset::EachSequence
            } else {
                ContextReset::Never
            },
            evaluate,
            finish,
        };
        let net = &mut self.net;
        let mut interrupt = None;
        let report = py.detach(|| {
            let seq = match &ids {
                Some(l) => SequenceRef::labelled(view, l),
                None => SequenceRef::unlabelled(view),
            };
            train_until(net, &[seq], &options, &mut |_| match pending_signal() {
                None => ControlFlow::Continue(()),
                Some(e) => {
                    interrupt = Some(e);
                    ControlFlow::Break(())
                }
            })
        });
        if let Some(e) = interrupt {
            return Err(e);
        }
        let report = report.map_err(value_error)?;
        let history = PyDict::new(py);
        let e = &report.epochs;
        let ints = |f: &dyn Fn(&som_core::EpochMetrics) -> usize| {
            e.iter().map(|m| f(m) as i64).collect::<Vec<_>>()
        };
        let floats =
            |f: &dyn Fn(&som_core::EpochMetrics) -> f64| e.iter().map(f).collect::<Vec<_>>();
        history.set_item("epoch", ints(&|m| m.epoch).into_pyarray(py))?;
        history.set_item("nodes", ints(&|m| m.nodes).into_pyarray(py))?;
        history.set_item("edges", ints(&|m| m.edges).into_pyarray(py))?;
        history.set_item("peak_nodes", ints(&|m| m.peak_nodes).into_pyarray(py))?;
        history.set_item("insertions", ints(&|m| m.insertions).into_pyarray(py))?;
        history.set_item("removals", ints(&|m| m.removals).into_pyarray(py))?;
        history.set_item("edge_removals", ints(&|m| m.edge_removals).into_pyarray(py))?;
        history.set_item(
            "quantization_error",
            floats(&|m| m.quantization_error).into_pyarray(py),
        )?;
        history.set_item(
            "online_quantization_error",
            floats(&|m| m.online_quantization_error).into_pyarray(py),
        )?;
        history.set_item(
            "mean_activity",
            floats(&|m| m.mean_activity).into_pyarray(py),
        )?;
        history.set_item(
            "mean_habituation",
            floats(&|m| m.mean_habituation.unwrap_or(f64::NAN)).into_pyarray(py),
        )?;
        Ok(history)
    }

    /// Frozen best-matching units of the rows of `data` (one sequence: a Gamma-GWR carries its context
    /// from row to row): `(node ids, distances d_b, ||x - w_b||)`.
    #[allow(clippy::type_complexity)]
    fn bmus<'py>(
        &self,
        py: Python<'py>,
        data: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
    )> {
        let view = rows(&data, "X")?;
        self.check_dim(&view)?;
        let net = &self.net;
        let bmus = py.detach(|| net.bmu_sequence(view)).map_err(value_error)?;
        let ids: Vec<i64> = bmus.iter().map(|b| b.node as i64).collect();
        let dist: Vec<f64> = bmus.iter().map(|b| b.distance).collect();
        let qe: Vec<f64> = bmus.iter().map(|b| b.quantization_error).collect();
        Ok((
            ids.into_pyarray(py),
            dist.into_pyarray(py),
            qe.into_pyarray(py),
        ))
    }

    /// The mean frozen `||x - w_b||` over the rows of `data` (the CLI's `quantization_error`).
    fn quantization_error(&self, py: Python<'_>, data: PyReadonlyArray2<'_, f64>) -> PyResult<f64> {
        let view = rows(&data, "X")?;
        self.check_dim(&view)?;
        let net = &self.net;
        py.detach(|| net.quantization_error(view))
            .map_err(value_error)
    }

    /// The label name each node carries (its histogram's majority; None for a node without labels).
    fn node_labels(&self) -> Vec<Option<String>> {
        let labels = self.net.labels();
        (0..self.net.node_count())
            .map(|j| {
                labels
                    .predict(j)
                    .map(|l| labels.name(l).map_or_else(|| l.to_string(), str::to_string))
            })
            .collect()
    }

    /// The label names, in the order they were first seen.
    fn label_names(&self) -> Vec<String> {
        self.net.labels().names().to_vec()
    }

    /// Node weights, N x d (a copy).
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.net.weights().to_owned().into_pyarray(py)
    }

    /// Edges as an E x 3 array of `(a, b, age)` with a < b, sorted.
    fn edges<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        let edges = self.net.graph().edges();
        let mut out = Array2::<i64>::zeros((edges.len(), 3));
        for (i, (a, b, age)) in edges.into_iter().enumerate() {
            out[[i, 0]] = a as i64;
            out[[i, 1]] = b as i64;
            out[[i, 2]] = age as i64;
        }
        out.into_pyarray(py)
    }

    /// Habituation counters h_j (None for GNG, which has none).
    fn habituation<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.net
            .habituation()
            .map(|h| Array1::from(h.to_vec()).into_pyarray(py))
    }

    /// Nodes.
    #[getter]
    fn n_nodes(&self) -> usize {
        self.net.node_count()
    }

    /// The most nodes the network has had.
    #[getter]
    fn peak_nodes(&self) -> usize {
        self.net.peak_nodes()
    }

    /// Input dimension d.
    #[getter]
    fn dim(&self) -> usize {
        self.net.dim()
    }

    /// "gwr", "gamma-gwr" or "gng".
    #[getter]
    fn kind(&self) -> &'static str {
        self.net.kind().name()
    }

    /// The parameters as JSON (the CLI's names).
    fn params_json(&self) -> PyResult<String> {
        serde_json::to_string(&NetworkConfig::from_params(&self.net.params())).map_err(value_error)
    }

    /// The versioned, checksummed snapshot (what `bench-eval train --out` writes).
    fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let bytes = self.net.to_snapshot().map_err(value_error)?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// Reads a snapshot (validated: checksum, version, ids, values, parameters).
    #[staticmethod]
    fn from_bytes(data: &[u8]) -> PyResult<Self> {
        let net = CoreNetwork::from_snapshot(data).map_err(|e| model_error(None, e))?;
        Ok(Network { net })
    }

    /// Writes the snapshot to `path` atomically.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        let bytes = self.net.to_snapshot().map_err(value_error)?;
        write_file(&path, &bytes)
    }

    /// Reads a model file (e.g. from `bench-eval train --out`).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let bytes = read_file(&path)?;
        let net = CoreNetwork::from_snapshot(&bytes).map_err(|e| model_error(Some(&path), e))?;
        Ok(Network { net })
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let ctor = py.get_type::<Network>().getattr("from_bytes")?;
        let args = PyTuple::new(py, [self.to_bytes(py)?])?;
        PyTuple::new(py, [ctor.into_any(), args.into_any()])
    }

    fn __repr__(&self) -> String {
        format!(
            "Network({}, {} inputs, {} nodes, {} edges)",
            self.net.kind().name(),
            self.net.dim(),
            self.net.node_count(),
            self.net.edge_count()
        )
    }
}
