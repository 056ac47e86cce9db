//! The common interface of the three networks, and a closed enum over them for configs and snapshots.

use ndarray::{ArrayView1, ArrayView2, ShapeBuilder};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::error::{check_row, DataError, SomError};
use crate::gamma_gwr::{GammaGwr, GammaGwrParams};
use crate::gng::{Gng, GngParams};
use crate::graph::Graph;
use crate::gwr::{Gwr, GwrParams};
use crate::labels::LabelStore;
use crate::step::{Bmu, InferenceState, Removal, Step};

/// Which network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum NetworkKind {
    /// Grow When Required.
    Gwr,
    /// Gamma-GWR.
    GammaGwr,
    /// Growing Neural Gas.
    Gng,
}

impl NetworkKind {
    /// The kebab-case name used in configs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            NetworkKind::Gwr => "gwr",
            NetworkKind::GammaGwr => "gamma-gwr",
            NetworkKind::Gng => "gng",
        }
    }
}

impl std::str::FromStr for NetworkKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "gwr" => Ok(NetworkKind::Gwr),
            "gamma-gwr" | "gammagwr" | "gamma_gwr" => Ok(NetworkKind::GammaGwr),
            "gng" => Ok(NetworkKind::Gng),
            other => Err(format!(
                "unknown network '{other}': expected gwr, gamma-gwr or gng"
            )),
        }
    }
}

/// What every growing network offers: online learning, frozen inference, its graph and labels.
pub trait GrowingNetwork {
    /// Which network this is.
    fn kind(&self) -> NetworkKind;
    /// Input dimension d.
    fn dim(&self) -> usize;
    /// Number of nodes N.
    fn node_count(&self) -> usize;
    /// Number of edges.
    fn edge_count(&self) -> usize {
        self.graph().edge_count()
    }
    /// The largest node count reached (taken right after an insertion).
    fn peak_nodes(&self) -> usize;
    /// The weight w_j of a node (d values).
    fn weight(&self, node: usize) -> &[f64];
    /// All weights as an N x d view (rows = nodes).
    fn weights(&self) -> ArrayView2<'_, f64>;
    /// The edge set.
    fn graph(&self) -> &Graph;
    /// The label histograms.
    fn labels(&self) -> &LabelStore;
    /// The label histograms, mutable (to name labels).
    fn labels_mut(&mut self) -> &mut LabelStore;
    /// Habituation h_j of every node (None for GNG).
    fn habituation(&self) -> Option<&[f64]>;
    /// K, the number of context levels (0 for GWR and GNG).
    fn context_depth(&self) -> usize {
        0
    }
    /// One online update with an optionally labelled sample. Checks the input (dimension, finiteness).
    fn partial_fit(&mut self, x: &[f64], label: Option<u32>) -> Result<Step, DataError>;
    /// Zeroes the training context (a sequence start). No effect on GWR and GNG.
    fn reset_context(&mut self) {}
    /// End of an epoch (per-epoch pruning of old edges).
    fn end_epoch(&mut self) -> Removal {
        Removal::default()
    }
    /// End of training (per-epoch pruning of isolated nodes).
    fn finish_training(&mut self) -> Removal {
        Removal::default()
    }
    /// A fresh state for frozen inference (zero context).
    fn new_state(&self) -> InferenceState;
    /// Frozen look-up of the BMU; carries the state's recursive context (Gamma-GWR) and never changes the
    /// network.
    fn infer(&self, state: &mut InferenceState, x: &[f64]) -> Result<Bmu, DataError>;

    /// Frozen BMU of a single sample with a fresh (zero) context.
    fn bmu(&self, x: ArrayView1<'_, f64>) -> Result<Bmu, DataError> {
        let mut state = self.new_state();
        match x.as_slice() {
            Some(s) => self.infer(&mut state, s),
            None => self.infer(&mut state, &x.to_vec()),
        }
    }

    /// Frozen BMUs of the rows of `data`, read as one sequence (the context starts at zero and is carried).
    fn bmu_sequence(&self, data: ArrayView2<'_, f64>) -> Result<Vec<Bmu>, DataError> {
        let mut state = self.new_state();
        let mut row_buf = vec![0.0; data.ncols()];
        let mut out = Vec::with_capacity(data.nrows());
        for (r, row) in data.rows().into_iter().enumerate() {
            let x = contiguous(row, &mut row_buf);
            check_row(r, x, self.dim())?;
            out.push(self.infer(&mut state, x)?);
        }
        Ok(out)
    }

    /// Mean `||x - w_b||` over the rows of `data` (one sequence), network frozen.
    fn quantization_error(&self, data: ArrayView2<'_, f64>) -> Result<f64, DataError> {
        if data.nrows() == 0 {
            return Err(DataError::Empty);
        }
        let bmus = self.bmu_sequence(data)?;
        Ok(bmus.iter().map(|b| b.quantization_error).sum::<f64>() / bmus.len() as f64)
    }

    /// Predicted label of a node (argmax of its histogram).
    fn node_label(&self, node: usize) -> Option<u32> {
        self.labels().predict(node)
    }
}

/// `row` as a slice: itself when its values are contiguous, else copied into `buf` (one row long).
pub(crate) fn contiguous<'a>(row: ArrayView1<'a, f64>, buf: &'a mut [f64]) -> &'a [f64] {
    match row.to_slice() {
        Some(s) => s,
        None => {
            buf.iter_mut().zip(row.iter()).for_each(|(d, s)| *d = *s);
            buf
        }
    }
}

fn strided_view(nodes: &[f64], n: usize, dim: usize, stride: usize) -> ArrayView2<'_, f64> {
    // Rows start every `stride` values; the first `dim` of each are the weight.
    let len = if n == 0 { 0 } else { (n - 1) * stride + dim };
    ArrayView2::from_shape((n, dim).strides((stride, 1)), &nodes[..len])
        .expect("consistent node buffer")
}

macro_rules! engine_common {
    () => {
        fn dim(&self) -> usize {
            self.engine.dim
        }
        fn node_count(&self) -> usize {
            self.engine.node_count()
        }
        fn peak_nodes(&self) -> usize {
            self.engine.peak_nodes
        }
        fn weight(&self, node: usize) -> &[f64] {
            self.engine.weight(node)
        }
        fn weights(&self) -> ArrayView2<'_, f64> {
            strided_view(
                &self.engine.nodes,
                self.engine.node_count(),
                self.engine.dim,
                self.engine.stride(),
            )
        }
        fn graph(&self) -> &Graph {
            &self.engine.graph
        }
        fn labels(&self) -> &LabelStore {
            &self.engine.labels
        }
        fn labels_mut(&mut self) -> &mut LabelStore {
            &mut self.engine.labels
        }
        fn habituation(&self) -> Option<&[f64]> {
            Some(&self.engine.habituation)
        }
        fn partial_fit(&mut self, x: &[f64], label: Option<u32>) -> Result<Step, DataError> {
            self.engine.check_input(x)?;
            Ok(self.engine.step(x, label))
        }
        fn end_epoch(&mut self) -> Removal {
            self.engine.end_epoch()
        }
        fn finish_training(&mut self) -> Removal {
            self.engine.finish_training()
        }
        fn new_state(&self) -> InferenceState {
            self.engine.new_state()
        }
        fn infer(&self, state: &mut InferenceState, x: &[f64]) -> Result<Bmu, DataError> {
            self.engine.infer(state, x)
        }
    };
}

impl GrowingNetwork for Gwr {
    fn kind(&self) -> NetworkKind {
        NetworkKind::Gwr
    }
    engine_common!();
}

impl GrowingNetwork for GammaGwr {
    fn kind(&self) -> NetworkKind {
        NetworkKind::GammaGwr
    }
    fn context_depth(&self) -> usize {
        self.engine.depth
    }
    fn reset_context(&mut self) {
        self.engine.reset_context()
    }
    engine_common!();
}

impl GrowingNetwork for Gng {
    fn kind(&self) -> NetworkKind {
        NetworkKind::Gng
    }
    fn dim(&self) -> usize {
        self.dim
    }
    fn node_count(&self) -> usize {
        Gng::node_count(self)
    }
    fn peak_nodes(&self) -> usize {
        self.peak_nodes
    }
    fn weight(&self, node: usize) -> &[f64] {
        Gng::weight(self, node)
    }
    fn weights(&self) -> ArrayView2<'_, f64> {
        strided_view(&self.nodes, Gng::node_count(self), self.dim, self.dim)
    }
    fn graph(&self) -> &Graph {
        &self.graph
    }
    fn labels(&self) -> &LabelStore {
        &self.labels
    }
    fn labels_mut(&mut self) -> &mut LabelStore {
        &mut self.labels
    }
    fn habituation(&self) -> Option<&[f64]> {
        None
    }
    fn partial_fit(&mut self, x: &[f64], label: Option<u32>) -> Result<Step, DataError> {
        check_row(0, x, self.dim)?;
        Ok(self.step(x, label))
    }
    fn new_state(&self) -> InferenceState {
        Gng::new_state(self)
    }
    fn infer(&self, _state: &mut InferenceState, x: &[f64]) -> Result<Bmu, DataError> {
        Gng::infer(self, x)
    }
}

/// The parameters of any of the three networks: what a config file names. Files (snapshots, model files,
/// architecture files) hold them in the one flat format, [`crate::NetworkConfig`], checked on read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(into = "crate::NetworkConfig", try_from = "crate::NetworkConfig")]
pub enum NetworkParams {
    /// GWR.
    Gwr(GwrParams),
    /// Gamma-GWR.
    GammaGwr(GammaGwrParams),
    /// GNG.
    Gng(GngParams),
}

impl NetworkParams {
    /// Which network.
    pub fn kind(&self) -> NetworkKind {
        match self {
            NetworkParams::Gwr(_) => NetworkKind::Gwr,
            NetworkParams::GammaGwr(_) => NetworkKind::GammaGwr,
            NetworkParams::Gng(_) => NetworkKind::Gng,
        }
    }

    /// Checks the parameters.
    pub fn check(&self) -> Result<(), crate::error::ParamError> {
        match self {
            NetworkParams::Gwr(p) => p.check(),
            NetworkParams::GammaGwr(p) => p.check(),
            NetworkParams::Gng(p) => p.check(),
        }
    }

    /// The node cap.
    pub fn max_nodes(&self) -> usize {
        match self {
            NetworkParams::Gwr(p) => p.max_nodes,
            NetworkParams::GammaGwr(p) => p.gwr.max_nodes,
            NetworkParams::Gng(p) => p.max_nodes,
        }
    }

    /// Creates the network, initialised from `data`.
    pub fn build<R: Rng + ?Sized>(
        &self,
        data: ArrayView2<'_, f64>,
        rng: &mut R,
    ) -> Result<Network, SomError> {
        Ok(match self {
            NetworkParams::Gwr(p) => Network::Gwr(Gwr::new(p.clone(), data, rng)?),
            NetworkParams::GammaGwr(p) => Network::GammaGwr(GammaGwr::new(p.clone(), data, rng)?),
            NetworkParams::Gng(p) => Network::Gng(Gng::new(p.clone(), data, rng)?),
        })
    }
}

/// Any of the three networks. It deserializes only through the checked snapshot form
/// (`snapshot::NetworkFile`): decoding validates the parameters, the ids, the lengths and the values, so no
/// deserializer (a snapshot, or any serde format a caller uses) can produce an unchecked network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(
    tag = "network",
    rename_all = "kebab-case",
    try_from = "crate::snapshot::NetworkFile"
)]
pub enum Network {
    /// GWR.
    Gwr(Gwr),
    /// Gamma-GWR.
    GammaGwr(GammaGwr),
    /// GNG.
    Gng(Gng),
}

impl Network {
    /// The parameters in force.
    pub fn params(&self) -> NetworkParams {
        match self {
            Network::Gwr(n) => NetworkParams::Gwr(n.parameters().clone()),
            Network::GammaGwr(n) => NetworkParams::GammaGwr(n.parameters().clone()),
            Network::Gng(n) => NetworkParams::Gng(n.parameters().clone()),
        }
    }

    /// The Gamma-GWR inside, if it is one.
    pub fn as_gamma_gwr(&self) -> Option<&GammaGwr> {
        match self {
            Network::GammaGwr(g) => Some(g),
            _ => None,
        }
    }

    /// The weight and K context vectors of a node ((K+1) x d values; just the weight for GWR and GNG).
    pub fn node_vectors(&self, node: usize) -> &[f64] {
        match self {
            Network::GammaGwr(g) => g.node_vectors(node),
            other => other.weight(node),
        }
    }

    pub(crate) fn validate(&self) -> Result<(), String> {
        match self {
            Network::Gwr(n) => {
                if n.engine.depth != 0 {
                    return Err("a GWR has no context levels".into());
                }
                n.engine.validate()
            }
            Network::GammaGwr(n) => {
                if n.engine.depth != n.params.context_depth {
                    return Err("context depth differs from the parameters".into());
                }
                n.engine.validate()
            }
            Network::Gng(n) => n.validate(),
        }
    }
}

macro_rules! delegate {
    ($self:ident, $n:ident => $e:expr) => {
        match $self {
            Network::Gwr($n) => $e,
            Network::GammaGwr($n) => $e,
            Network::Gng($n) => $e,
        }
    };
}

impl GrowingNetwork for Network {
    fn kind(&self) -> NetworkKind {
        delegate!(self, n => n.kind())
    }
    fn dim(&self) -> usize {
        delegate!(self, n => n.dim())
    }
    fn node_count(&self) -> usize {
        delegate!(self, n => GrowingNetwork::node_count(n))
    }
    fn peak_nodes(&self) -> usize {
        delegate!(self, n => n.peak_nodes())
    }
    fn weight(&self, node: usize) -> &[f64] {
        delegate!(self, n => GrowingNetwork::weight(n, node))
    }
    fn weights(&self) -> ArrayView2<'_, f64> {
        delegate!(self, n => n.weights())
    }
    fn graph(&self) -> &Graph {
        delegate!(self, n => n.graph())
    }
    fn labels(&self) -> &LabelStore {
        delegate!(self, n => n.labels())
    }
    fn labels_mut(&mut self) -> &mut LabelStore {
        delegate!(self, n => n.labels_mut())
    }
    fn habituation(&self) -> Option<&[f64]> {
        delegate!(self, n => n.habituation())
    }
    fn context_depth(&self) -> usize {
        delegate!(self, n => n.context_depth())
    }
    fn partial_fit(&mut self, x: &[f64], label: Option<u32>) -> Result<Step, DataError> {
        delegate!(self, n => n.partial_fit(x, label))
    }
    fn reset_context(&mut self) {
        delegate!(self, n => n.reset_context())
    }
    fn end_epoch(&mut self) -> Removal {
        delegate!(self, n => n.end_epoch())
    }
    fn finish_training(&mut self) -> Removal {
        delegate!(self, n => n.finish_training())
    }
    fn new_state(&self) -> InferenceState {
        delegate!(self, n => GrowingNetwork::new_state(n))
    }
    fn infer(&self, state: &mut InferenceState, x: &[f64]) -> Result<Bmu, DataError> {
        delegate!(self, n => GrowingNetwork::infer(n, state, x))
    }
}
