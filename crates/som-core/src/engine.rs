//! The GWR-family engine shared by [`crate::Gwr`] (K = 0) and [`crate::GammaGwr`] (K >= 0).
//!
//! Node storage is struct-of-arrays: one contiguous buffer of (K+1)*d values a node (the weight, then the
//! K context vectors), habituation beside it, adjacency as small sorted lists. A step allocates nothing
//! unless nodes are removed (then it reports the id map).

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::bounds::{Generation, StreamBounds};
use crate::error::{check_matrix, check_row, DataError};
use crate::gamma_gwr::ContextRule;
use crate::graph::Graph;
use crate::gwr::{EdgeAging, GwrParams, Habituation, Init, Pruning};
use crate::kernel;
use crate::labels::LabelStore;
use crate::pivots::PivotBounds;
use crate::step::{Bmu, InferenceState, Removal, Step};
use crate::store::NodeStore;

/// The full state of a GWR-family network (also its serialized form inside a snapshot).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct Engine {
    pub params: GwrParams,
    pub dim: usize,
    pub depth: usize,
    pub alphas: Vec<f64>,
    pub beta: f64,
    pub rule: ContextRule,
    /// N x (K+1) x d, node-major (with the scan's blocked copy beside it).
    pub nodes: NodeStore,
    pub habituation: Vec<f64>,
    /// Accumulated t/tau of the closed-form habituation (unused by the discrete rule).
    pub habituation_time: Vec<f64>,
    pub graph: Graph,
    pub labels: LabelStore,
    /// The training context C_1..C_K (K x d).
    pub context: Vec<f64>,
    pub peak_nodes: usize,
    pub steps: u64,
    #[serde(skip)]
    scratch: Scratch,
    /// Names the nodes' current state (fresh on every change), for the look-up states' bounds.
    #[serde(skip)]
    generation: Generation,
}

#[derive(Debug, Clone, Default)]
struct Scratch {
    query: Vec<f64>,
    next_context: Vec<f64>,
    touched: Vec<usize>,
    neighbors: Vec<usize>,
    /// Lower bounds carried between training steps (`crate::bounds`).
    bounds: StreamBounds,
    /// Lower bounds from fixed pivots, for training data in any order (`crate::pivots`, K = 0).
    pivots: PivotBounds,
    /// The training scan without the bounds (for tests and benchmarks: the same result).
    plain: bool,
}

/// Scratch space and caches: two engines are equal whatever their scratch holds.
impl PartialEq for Scratch {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl Engine {
    /// Creates the two initial nodes from `data` by the configured rule. Params must be checked.
    pub fn init<R: Rng + ?Sized>(
        params: GwrParams,
        depth: usize,
        alphas: Vec<f64>,
        beta: f64,
        rule: ContextRule,
        data: ndarray::ArrayView2<'_, f64>,
        rng: &mut R,
    ) -> Result<Self, DataError> {
        let dim = data.ncols();
        if data.nrows() == 0 {
            return Err(DataError::Empty);
        }
        if dim == 0 {
            return Err(DataError::ZeroDimension);
        }
        check_matrix(data, dim)?;
        let stride = (depth + 1) * dim;
        let mut nodes = vec![0.0; 2 * stride];
        match params.init {
            Init::First | Init::RandomSamples => {
                if data.nrows() < 2 {
                    return Err(DataError::TooFewSamples {
                        needed: 2,
                        got: data.nrows(),
                    });
                }
                let (a, b) = if params.init == Init::First {
                    (0, 1)
                } else {
                    let a = rng.random_range(0..data.nrows());
                    let mut b = rng.random_range(0..data.nrows() - 1);
                    if b >= a {
                        b += 1;
                    }
                    (a, b)
                };
                for (slot, row) in [a, b].into_iter().enumerate() {
                    for (c, v) in data.row(row).iter().enumerate() {
                        nodes[slot * stride + c] = *v;
                    }
                }
            }
            Init::BoundingBox => {
                for c in 0..dim {
                    let col = data.column(c);
                    let lo = col.iter().cloned().fold(f64::INFINITY, f64::min);
                    let hi = col.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                    for slot in 0..2 {
                        let u: f64 = rng.random();
                        nodes[slot * stride + c] = lo + u * (hi - lo);
                    }
                }
            }
        }
        let mut engine = Self {
            params,
            dim,
            depth,
            alphas,
            beta,
            rule,
            nodes: NodeStore::from_rows(nodes),
            habituation: vec![1.0; 2],
            habituation_time: vec![0.0; 2],
            graph: Graph::with_nodes(2),
            labels: LabelStore::with_nodes(2),
            context: vec![0.0; depth * dim],
            peak_nodes: 2,
            steps: 0,
            scratch: Scratch::default(),
            generation: Generation::fresh(),
        };
        engine.ensure_scratch();
        Ok(engine)
    }

    fn ensure_scratch(&mut self) {
        let stride = self.stride();
        if self.scratch.query.len() != stride {
            self.scratch.query = vec![0.0; stride];
            self.scratch.next_context = vec![0.0; self.depth * self.dim];
        }
    }

    /// Values a node: (K+1) * d.
    pub fn stride(&self) -> usize {
        (self.depth + 1) * self.dim
    }

    pub fn node_count(&self) -> usize {
        self.habituation.len()
    }

    /// The weight w_j.
    pub fn weight(&self, j: usize) -> &[f64] {
        let s = self.stride();
        &self.nodes[j * s..j * s + self.dim]
    }

    /// The weight and the K context vectors of node j, level by level.
    pub fn node_vectors(&self, j: usize) -> &[f64] {
        let s = self.stride();
        &self.nodes[j * s..(j + 1) * s]
    }

    /// BMU and second on the query (x followed by the context), in the network's distance.
    fn two_nearest(&self, query: &[f64]) -> ((usize, f64), (usize, f64)) {
        if self.depth == 0 {
            let blocks = self.nodes.blocks(self.stride());
            let ((b, db), (s, ds)) = kernel::scan(blocks, self.dim, query, None);
            ((b, db.sqrt()), (s, ds.sqrt()))
        } else {
            let blocks = self.nodes.blocks(self.stride());
            kernel::scan(blocks, self.dim, query, Some(&self.alphas))
        }
    }

    /// The network's distance between two queries (or a query and a node's vectors): Euclidean for
    /// K = 0, `sum_k alpha_k ||a_k - b_k||` otherwise (what the scan's distances are, up to rounding).
    fn metric(&self, a: &[f64], b: &[f64]) -> f64 {
        if self.depth == 0 {
            kernel::distance(a, b)
        } else {
            a.chunks_exact(self.dim)
                .zip(b.chunks_exact(self.dim))
                .zip(&self.alphas)
                .map(|((x, y), &alpha)| alpha * kernel::distance(x, y))
                .sum()
        }
    }

    /// [`Self::two_nearest`] for a training step, with the stream bounds (the same result).
    fn two_nearest_training(&mut self, query: &[f64]) -> ((usize, f64), (usize, f64)) {
        if self.scratch.plain {
            return self.two_nearest(query);
        }
        if !self.scratch.bounds.begin_rest() {
            self.scratch.bounds.forget();
            if self.depth == 0 {
                if let Some(((b, db), (s, ds))) =
                    self.scratch.pivots.scan(&self.nodes, self.dim, query)
                {
                    return ((b, db.sqrt()), (s, ds.sqrt()));
                }
            }
            return self.two_nearest(query);
        }
        let mut bounds = std::mem::take(&mut self.scratch.bounds);
        let found = self.scan_bounded(query, &mut bounds);
        self.scratch.bounds = bounds;
        found
    }

    /// [`Self::two_nearest`] of a frozen look-up on `state.query`, with the state's bounds when they
    /// were kept for this network's current nodes (the same result).
    fn two_nearest_inference(&self, state: &mut InferenceState) -> ((usize, f64), (usize, f64)) {
        if state.generation != self.generation.get() {
            state.bounds = StreamBounds::default();
            state.generation = self.generation.get();
        }
        if self.scratch.plain || !state.bounds.begin_rest() {
            state.bounds.forget();
            return self.two_nearest(&state.query);
        }
        let mut bounds = std::mem::take(&mut state.bounds);
        let found = self.scan_bounded(&state.query, &mut bounds);
        bounds.set_seeds(Some((found.0 .0, found.1 .0)));
        state.bounds = bounds;
        found
    }

    /// The scan of `query` with `bounds` (started here and ended), distances in the network's metric.
    fn scan_bounded(
        &self,
        query: &[f64],
        bounds: &mut StreamBounds,
    ) -> ((usize, f64), (usize, f64)) {
        let n = self.node_count();
        let stride = self.stride();
        bounds.start(
            n,
            query,
            |a, b| self.metric(a, b),
            |j| self.metric(query, &self.nodes[j * stride..(j + 1) * stride]),
        );
        let blocks = self.nodes.blocks(stride);
        let found = if self.depth == 0 {
            let ((b, db), (s, ds)) = kernel::scan_with(blocks, self.dim, query, None, bounds);
            ((b, db.sqrt()), (s, ds.sqrt()))
        } else {
            kernel::scan_with(blocks, self.dim, query, Some(&self.alphas), bounds)
        };
        bounds.end_scan(n.div_ceil(kernel::LANES));
        found
    }

    /// Trains with the plain scan (`true`) or with the stream bounds (`false`, the default); the
    /// network is the same either way.
    #[cfg(test)]
    pub fn set_plain_scan(&mut self, plain: bool) {
        self.scratch.plain = plain;
    }

    fn habituate(&mut self, j: usize, tau: f64, closed_tau: f64) {
        let kappa = self.params.kappa;
        match self.params.habituation {
            Habituation::Discrete => {
                let h = self.habituation[j];
                self.habituation[j] = h + tau * kappa * (1.0 - h) - tau;
            }
            Habituation::ClosedForm { .. } => {
                self.habituation_time[j] += 1.0 / closed_tau;
                let t = self.habituation_time[j];
                self.habituation[j] = 1.0 - (1.0 / kappa) * (1.0 - (-kappa * t).exp());
            }
        }
    }

    /// Moves node `j` towards the query by `rate`, and keeps the scan's bounds in step (the one place
    /// a node moves).
    fn adapt(&mut self, j: usize, rate: f64) {
        let query = &self.scratch.query;
        let stride = self.stride();
        self.nodes.update_row(j, stride, |node| {
            for (v, q) in node.iter_mut().zip(query) {
                *v += rate * (q - *v);
            }
        });
        self.scratch.bounds.moved(j, rate);
        if self.depth == 0 {
            self.scratch
                .pivots
                .moved(j, &self.nodes[j * stride..(j + 1) * stride]);
        }
    }

    /// One online update. `x` must be checked by the caller.
    pub fn step(&mut self, x: &[f64], label: Option<u32>) -> Step {
        self.ensure_scratch();
        self.generation = Generation::fresh();
        let dim = self.dim;
        let stride = self.stride();
        self.scratch.query[..dim].copy_from_slice(x);
        self.scratch.query[dim..].copy_from_slice(&self.context);
        let query = std::mem::take(&mut self.scratch.query);
        let ((b, d_b), (s, _)) = self.two_nearest_training(&query);
        self.scratch.query = query;
        let h_b = self.habituation[b];
        let quantization_error = if self.depth == 0 {
            d_b
        } else {
            kernel::distance(x, self.weight(b))
        };

        // 1. Label count at the BMU.
        if let Some(l) = label {
            self.labels.count(b, l, self.params.label_decay);
        }
        // 2. Ageing and the b-s edge.
        match self.params.edge_aging {
            EdgeAging::Bmu => self.graph.age_edges_at(b),
            EdgeAging::Global => self.graph.age_all_edges(),
        }
        self.graph.connect(b, s, 0);
        // 3. Activity.
        let activity = (-d_b).exp();
        // Next context from b's vectors as they were before this step's update.
        if self.depth > 0 {
            let base = b * stride;
            for k in 1..=self.depth {
                for i in 0..dim {
                    let prev = self.nodes[base + (k - 1) * dim + i];
                    let own = match self.rule {
                        ContextRule::GammaMemory => self.nodes[base + k * dim + i],
                        ContextRule::ChapterLiteral => self.nodes[base + i],
                    };
                    self.scratch.next_context[(k - 1) * dim + i] =
                        self.beta * own + (1.0 - self.beta) * prev;
                }
            }
        }
        // 4. Insertion or adaptation.
        let mut inserted = None;
        if activity < self.params.activity_threshold
            && h_b < self.params.firing_threshold
            && self.node_count() < self.params.max_nodes
        {
            let r = self.node_count();
            let query = &self.scratch.query;
            self.nodes
                .push_row(stride, |rows, i| (rows[b * stride + i] + query[i]) / 2.0);
            self.habituation.push(1.0);
            self.habituation_time.push(0.0);
            self.graph.add_node();
            self.graph.connect(r, b, 0);
            self.graph.connect(r, s, 0);
            self.graph.disconnect(b, s);
            self.labels.add_node(label);
            self.peak_nodes = self.peak_nodes.max(self.node_count());
            // Halfway between the BMU and the query: half the BMU's distance.
            self.scratch.bounds.inserted(d_b / 2.0);
            if self.depth == 0 {
                self.scratch
                    .pivots
                    .inserted(&self.nodes[r * stride..(r + 1) * stride]);
            }
            inserted = Some(r);
        } else {
            let (tb, tn) = (
                self.params.bmu_habituation_rate,
                self.params.neighbor_habituation_rate,
            );
            let (cb, cn) = match self.params.habituation {
                Habituation::ClosedForm {
                    bmu_tau,
                    neighbor_tau,
                } => (bmu_tau, neighbor_tau),
                Habituation::Discrete => (1.0, 1.0),
            };
            self.adapt(b, self.params.bmu_learning_rate * h_b);
            let mut neighbors = std::mem::take(&mut self.scratch.neighbors);
            neighbors.clear();
            neighbors.extend(self.graph.neighbors(b).iter().map(|e| e.0 as usize));
            for &n in &neighbors {
                self.adapt(n, self.params.neighbor_learning_rate * self.habituation[n]);
            }
            self.habituate(b, tb, cb);
            for &n in &neighbors {
                self.habituate(n, tn, cn);
            }
            self.scratch.neighbors = neighbors;
        }
        if self.depth > 0 {
            self.context.copy_from_slice(&self.scratch.next_context);
        }
        self.steps += 1;
        // 5. Pruning, last.
        let mut removed_edges = 0;
        let mut removed_nodes = 0;
        let mut remap = None;
        if self.params.pruning == Pruning::EveryStep {
            let mut touched = std::mem::take(&mut self.scratch.touched);
            touched.clear();
            removed_edges = match self.params.edge_aging {
                EdgeAging::Bmu => {
                    self.graph
                        .prune_edges_at(b, self.params.max_edge_age, &mut touched)
                }
                EdgeAging::Global => self
                    .graph
                    .prune_all_edges(self.params.max_edge_age, &mut touched),
            };
            if removed_edges > 0 {
                let removal = self.remove_isolated(Some(&touched));
                removed_nodes = removal.nodes;
                remap = removal.remap;
            }
            self.scratch.touched = touched;
        }
        self.scratch
            .bounds
            .set_seeds(if remap.is_none() { Some((b, s)) } else { None });
        Step {
            bmu: b,
            second: s,
            distance: d_b,
            quantization_error,
            activity,
            habituation: Some(h_b),
            inserted,
            removed_edges,
            removed_nodes,
            remap,
        }
    }

    /// Removes nodes without edges (among `candidates`, or all), keeping at least two nodes.
    pub fn remove_isolated(&mut self, candidates: Option<&[usize]>) -> Removal {
        let (remove, count) = self.graph.isolated_mask(candidates);
        if count == 0 {
            return Removal::default();
        }
        let stride = self.stride();
        self.nodes.remove_nodes(stride, &remove);
        self.generation = Generation::fresh();
        self.scratch.bounds.removed(&remove);
        self.scratch.pivots.removed(&remove);
        let keep = |v: &mut Vec<f64>| {
            let old = std::mem::take(v);
            *v = old
                .into_iter()
                .zip(&remove)
                .filter(|(_, &g)| !g)
                .map(|(h, _)| h)
                .collect();
        };
        keep(&mut self.habituation);
        keep(&mut self.habituation_time);
        self.labels.remove_nodes(&remove);
        let map = self.graph.remove_nodes(&remove);
        Removal {
            edges: 0,
            nodes: count,
            remap: Some(map),
        }
    }

    /// End of an epoch: with per-epoch pruning, old edges go.
    pub fn end_epoch(&mut self) -> Removal {
        if self.params.pruning != Pruning::PerEpoch {
            return Removal::default();
        }
        let mut touched = Vec::new();
        let edges = self
            .graph
            .prune_all_edges(self.params.max_edge_age, &mut touched);
        Removal {
            edges,
            nodes: 0,
            remap: None,
        }
    }

    /// End of training: with per-epoch pruning, isolated nodes go.
    pub fn finish_training(&mut self) -> Removal {
        if self.params.pruning != Pruning::PerEpoch {
            return Removal::default();
        }
        self.remove_isolated(None)
    }

    pub fn reset_context(&mut self) {
        self.context.iter_mut().for_each(|c| *c = 0.0);
    }

    pub fn new_state(&self) -> InferenceState {
        InferenceState {
            context: vec![0.0; self.depth * self.dim],
            query: vec![0.0; self.stride()],
            bounds: StreamBounds::default(),
            generation: 0,
        }
    }

    /// Frozen look-up carrying the state's recursive context.
    pub fn infer(&self, state: &mut InferenceState, x: &[f64]) -> Result<Bmu, DataError> {
        check_row(0, x, self.dim)?;
        let dim = self.dim;
        if state.query.len() != self.stride() || state.context.len() != self.depth * dim {
            *state = self.new_state();
        }
        state.query[..dim].copy_from_slice(x);
        state.query[dim..].copy_from_slice(&state.context);
        let ((b, d_b), _) = self.two_nearest_inference(state);
        let quantization_error = if self.depth == 0 {
            d_b
        } else {
            kernel::distance(x, self.weight(b))
        };
        if self.depth > 0 {
            let base = b * self.stride();
            for k in 1..=self.depth {
                for i in 0..dim {
                    let prev = self.nodes[base + (k - 1) * dim + i];
                    let own = match self.rule {
                        ContextRule::GammaMemory => self.nodes[base + k * dim + i],
                        ContextRule::ChapterLiteral => self.nodes[base + i],
                    };
                    state.context[(k - 1) * dim + i] = self.beta * own + (1.0 - self.beta) * prev;
                }
            }
        }
        Ok(Bmu {
            node: b,
            distance: d_b,
            quantization_error,
            activity: (-d_b).exp(),
        })
    }

    /// Validates a deserialized engine: lengths, ids, values.
    pub fn validate(&self) -> Result<(), String> {
        if self.dim == 0 {
            return Err("input dimension 0".into());
        }
        if self.alphas.len() != self.depth + 1 {
            return Err(format!(
                "{} context weights for K = {}",
                self.alphas.len(),
                self.depth
            ));
        }
        let n = self.habituation.len();
        if n < 2 {
            return Err(format!("{n} nodes; a network has at least 2"));
        }
        if self.nodes.len() != n * self.stride() {
            return Err(format!(
                "{} weight values for {n} nodes of {} values",
                self.nodes.len(),
                self.stride()
            ));
        }
        if self.habituation_time.len() != n {
            return Err("habituation time length differs from node count".into());
        }
        if self.context.len() != self.depth * self.dim {
            return Err("context length is not K x d".into());
        }
        if let Some(i) = self.nodes.iter().position(|v| !v.is_finite()) {
            return Err(format!("non-finite weight at value {i}"));
        }
        if let Some(j) = self
            .habituation
            .iter()
            .position(|h| !(h.is_finite() && *h > 0.0 && *h <= 1.0))
        {
            return Err(format!("habituation of node {j} outside (0, 1]"));
        }
        if self.context.iter().any(|v| !v.is_finite()) {
            return Err("non-finite context".into());
        }
        if self.graph.node_count() != n {
            return Err(format!(
                "graph has {} nodes, weights {n}",
                self.graph.node_count()
            ));
        }
        self.graph.check()?;
        self.labels.validate(n)?;
        if n > self.params.max_nodes {
            return Err(format!(
                "{n} nodes exceed max_nodes {}",
                self.params.max_nodes
            ));
        }
        Ok(())
    }

    pub fn check_input(&self, x: &[f64]) -> Result<(), DataError> {
        check_row(0, x, self.dim)
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::gamma_gwr::default_alphas;

    /// Sequences of a slow random walk (the shape of skeleton frames in order), restarting far away at
    /// each sequence's start; or, shuffled, the same rows in random order.
    fn stream(
        dim: usize,
        sequences: usize,
        frames: usize,
        shuffled: bool,
        seed: u64,
    ) -> Vec<Vec<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut rows = Vec::new();
        for _ in 0..sequences {
            let mut x: Vec<f64> = (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut v: Vec<f64> = vec![0.0; dim];
            for _ in 0..frames {
                for (xi, vi) in x.iter_mut().zip(v.iter_mut()) {
                    *vi = 0.9 * *vi + 0.02 * rng.random_range(-1.0..1.0);
                    *xi += *vi;
                }
                rows.push(x.clone());
            }
        }
        if shuffled {
            for i in (1..rows.len()).rev() {
                let j = rng.random_range(0..=i);
                rows.swap(i, j);
            }
        }
        rows
    }

    fn engine(depth: usize, dim: usize, params: GwrParams, rows: &[Vec<f64>]) -> Engine {
        let data = ndarray::Array2::from_shape_vec(
            (rows.len(), dim),
            rows.iter().flatten().copied().collect(),
        )
        .unwrap();
        Engine::init(
            params,
            depth,
            default_alphas(depth),
            0.7,
            ContextRule::GammaMemory,
            data.view(),
            &mut ChaCha8Rng::seed_from_u64(3),
        )
        .unwrap()
    }

    /// Trained step by step with and without the stream bounds, the two networks take the same steps
    /// (ids and bits) and end equal, with insertions, removals, context resets and shuffled data; and on
    /// data in order the bounds do skip most of the scan.
    #[test]
    fn the_stream_bounds_change_no_step() {
        for depth in [0, 2] {
            for shuffled in [false, true] {
                for (max_edge_age, pruning) in [
                    (200, Pruning::EveryStep),
                    (2, Pruning::EveryStep),
                    (3, Pruning::PerEpoch),
                ] {
                    let dim = 11;
                    let rows = stream(
                        dim,
                        12,
                        150,
                        shuffled,
                        depth as u64 * 10 + max_edge_age as u64,
                    );
                    let params = GwrParams::new(120)
                        .activity_threshold(0.6)
                        .max_edge_age(max_edge_age)
                        .pruning(pruning);
                    let mut fast = engine(depth, dim, params.clone(), &rows);
                    let mut plain = engine(depth, dim, params, &rows);
                    plain.set_plain_scan(true);
                    let (mut removed, mut inserted) = (0, 0);
                    for epoch in 0..3 {
                        for (t, x) in rows.iter().enumerate() {
                            if t % 150 == 0 {
                                fast.reset_context();
                                plain.reset_context();
                            }
                            let a = fast.step(x, Some((t / 150) as u32));
                            let b = plain.step(x, Some((t / 150) as u32));
                            let at = format!("K {depth} shuffled {shuffled} age {max_edge_age} epoch {epoch} step {t}");
                            assert_eq!(
                                (a.bmu, a.second, a.inserted, a.removed_nodes),
                                (b.bmu, b.second, b.inserted, b.removed_nodes),
                                "{at}"
                            );
                            assert_eq!(a.distance.to_bits(), b.distance.to_bits(), "{at}");
                            removed += a.removed_nodes;
                            inserted += usize::from(a.inserted.is_some());
                        }
                        assert_eq!(fast.end_epoch(), plain.end_epoch());
                    }
                    assert_eq!(fast.finish_training(), plain.finish_training());
                    assert!(
                        fast == plain,
                        "K {depth} shuffled {shuffled} age {max_edge_age}: the networks differ"
                    );
                    assert!(inserted > 20, "the test grows the network ({inserted})");
                    if max_edge_age == 2 {
                        assert!(
                            removed > 0,
                            "the test removes nodes (K {depth} shuffled {shuffled})"
                        );
                    }
                    let (blocks, computed) = fast.scratch.bounds.lifetime();
                    let share = computed as f64 / blocks.max(1) as f64;
                    if !shuffled {
                        assert!(
                            share < 0.6,
                            "K {depth}: {computed} of {blocks} blocks computed"
                        );
                    } else if depth == 0 {
                        let (seen, read) = fast.scratch.pivots.lifetime();
                        assert!(
                            seen > 0 && read * 2 < seen,
                            "shuffled: the pivots read {read} of {seen} nodes"
                        );
                    }
                }
            }
        }
    }

    /// Frozen look-ups with the state's bounds find what the plain scan finds (ids, bits and the carried
    /// context), on data in order and shuffled, across context resets, and when the state moves to a
    /// network that changed or to another network.
    #[test]
    fn look_ups_with_bounds_find_what_the_plain_scan_finds() {
        for depth in [0, 2] {
            let dim = 9;
            let rows = stream(dim, 8, 120, false, 40 + depth as u64);
            let mut net = engine(
                depth,
                dim,
                GwrParams::new(200).activity_threshold(0.7),
                &rows,
            );
            for (t, x) in rows.iter().enumerate() {
                if t % 120 == 0 {
                    net.reset_context();
                }
                net.step(x, None);
            }
            let mut plain = net.clone();
            plain.set_plain_scan(true);
            // Another network of the same size (grown to the same cap on other data, no pruning).
            let data = stream(dim, 8, 120, true, 90 + depth as u64);
            let cap = net.node_count();
            let params = GwrParams::new(cap)
                .activity_threshold(0.9)
                .pruning(Pruning::PerEpoch);
            let mut other = engine(depth, dim, params, &data);
            for x in data.iter().cycle().take(5000) {
                other.step(x, None);
            }
            assert_eq!(other.node_count(), net.node_count());
            let mut plain_other = other.clone();
            plain_other.set_plain_scan(true);
            for shuffled in [false, true] {
                let queries = stream(dim, 4, 200, shuffled, 7 + depth as u64);
                let (mut s, mut p) = (net.new_state(), plain.new_state());
                for (t, x) in queries.iter().enumerate() {
                    if t % 200 == 0 {
                        s.reset();
                        p.reset();
                    }
                    // Part-way through a sequence the state moves to the other network (the plain one with it).
                    let (a, b) = if t >= 410 {
                        (
                            other.infer(&mut s, x).unwrap(),
                            plain_other.infer(&mut p, x).unwrap(),
                        )
                    } else {
                        (
                            net.infer(&mut s, x).unwrap(),
                            plain.infer(&mut p, x).unwrap(),
                        )
                    };
                    assert_eq!(a.node, b.node, "K {depth} shuffled {shuffled} frame {t}");
                    assert_eq!(a.distance.to_bits(), b.distance.to_bits());
                    assert_eq!(s.context, p.context);
                }
            }
            let mut s = net.new_state();
            for x in &rows[..300] {
                net.infer(&mut s, x).unwrap();
            }
            let (blocks, computed) = s.bounds.lifetime();
            assert!(
                computed * 2 < blocks,
                "K {depth}: {computed} of {blocks} blocks computed"
            );
        }
    }

    /// Shuffled training at 96 values a node (where the pivot bounds engage and pay): the same steps
    /// and the same network as the plain scan, with most nodes left unread.
    #[test]
    fn the_pivot_bounds_change_no_step() {
        let dim = 96;
        let rows = stream(dim, 10, 120, true, 5);
        let params = GwrParams::new(150).activity_threshold(0.5).max_edge_age(40);
        let mut fast = engine(0, dim, params.clone(), &rows);
        let mut plain = engine(0, dim, params, &rows);
        plain.set_plain_scan(true);
        for (t, x) in rows.iter().cycle().take(3 * rows.len()).enumerate() {
            let a = fast.step(x, None);
            let b = plain.step(x, None);
            assert_eq!(
                (a.bmu, a.second, a.inserted, a.removed_nodes),
                (b.bmu, b.second, b.inserted, b.removed_nodes),
                "step {t}"
            );
            assert_eq!(a.distance.to_bits(), b.distance.to_bits(), "step {t}");
        }
        assert!(fast == plain, "the networks differ");
        let (seen, read) = fast.scratch.pivots.lifetime();
        assert!(fast.node_count() > 60, "{} nodes", fast.node_count());
        assert!(
            seen > 0 && read * 3 < seen,
            "the pivots read {read} of {seen} nodes"
        );
    }
}
