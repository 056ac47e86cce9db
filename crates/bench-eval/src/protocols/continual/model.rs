use super::*;

/// One line on the protocol.
pub const TITLE: &str =
    "Continual learning, one class at a time: accuracy matrix, BWT, forgetting (Section 5)";

/// Motion is multiplied by this before it joins the pose (frame-to-frame motion is about a tenth of a
/// torso length or less; the gain makes both halves count in the distance).
pub const MOTION_GAIN: f64 = 5.0;

/// The per-frame pose-motion vectors of a skeleton clip: `[pose_t, MOTION_GAIN (pose_t - pose_{t-1})]` for
/// t >= 1, hip-relative poses divided by the torso length (units and body size cancel), divided by the
/// square root of the dimension so that distances are root-mean-square.
pub fn pose_motion(skeleton: &features::SkeletonSequence) -> Result<Array2<f64>> {
    let poses = hip_relative(skeleton, PoseScaling::TorsoLength)?;
    let (n, d) = poses.dim();
    let scale = 1.0 / ((2 * d) as f64).sqrt();
    Ok(Array2::from_shape_fn(
        (n.saturating_sub(1), 2 * d),
        |(r, c)| {
            let t = r + 1;
            if c < d {
                poses[[t, c]] * scale
            } else {
                MOTION_GAIN * (poses[[t, c - d]] - poses[[t - 1, c - d]]) * scale
            }
        },
    ))
}

/// Settings of the two-layer GWR model.
#[derive(Debug, Clone, PartialEq)]
pub struct TwoLayerSettings {
    /// Layer 1 (a GWR on the per-frame vectors).
    pub layer1: GwrParams,
    /// Layer 2's GWR part (a Gamma-GWR on the layer-1 BMU weights; it counts the labels).
    pub layer2: GwrParams,
    /// Layer 2's K.
    pub context_depth: usize,
    /// Passes of each network over each sequence.
    pub passes: usize,
}

impl TwoLayerSettings {
    /// The setting used before the forgetting was diagnosed: layer 1 a_T 0.9 on RMS distance, 300 nodes;
    /// layer 2 K = 2, a_T 0.92, 1500 nodes; the documented defaults otherwise.
    pub fn previous(passes: usize) -> Self {
        Self {
            layer1: GwrParams::new(300).activity_threshold(0.9),
            layer2: GwrParams::new(1500).activity_threshold(0.92),
            context_depth: 2,
            passes,
        }
    }

    /// One line on the setting.
    pub fn describe(&self) -> String {
        let net = |p: &GwrParams| {
            let d = GwrParams::new(p.max_nodes);
            let mut s = format!("a_T {}, {} nodes", p.activity_threshold, p.max_nodes);
            if p.bmu_learning_rate != d.bmu_learning_rate
                || p.neighbor_learning_rate != d.neighbor_learning_rate
            {
                s.push_str(&format!(
                    ", eps_b {} / eps_n {}",
                    p.bmu_learning_rate, p.neighbor_learning_rate
                ));
            }
            if p.kappa != d.kappa {
                s.push_str(&format!(
                    ", kappa {} (habituation floor {:.4})",
                    p.kappa,
                    1.0 - 1.0 / p.kappa
                ));
            }
            if p.label_decay > 0.0 {
                s.push_str(&format!(", label decay {}", p.label_decay));
            }
            if p.max_edge_age != d.max_edge_age {
                s.push_str(&format!(", max edge age {}", p.max_edge_age));
            }
            s
        };
        format!(
            "layer 1 GWR {}; layer 2 Gamma-GWR K = {}, {}",
            net(&self.layer1),
            self.context_depth,
            net(&self.layer2)
        )
    }
}

/// Stable identities of a network's nodes across removals (ids compact when nodes go), the step at which
/// each was born, and insertion / removal counts since the last [`NodeIds::take_growth`].
#[derive(Debug, Clone, Default)]
pub(super) struct NodeIds {
    /// Current node id -> stable id.
    pub(super) uid: Vec<u64>,
    /// Stable id -> the step (class) during which the node was created.
    pub(super) born: Vec<u32>,
    pub(super) inserted: usize,
    pub(super) removed: usize,
}

impl NodeIds {
    pub(super) fn push(&mut self, step: u32) {
        self.uid.push(self.born.len() as u64);
        self.born.push(step);
    }

    pub(super) fn start(&mut self, nodes: usize, step: u32) {
        for _ in 0..nodes {
            self.push(step);
        }
    }

    /// Follows one update: an inserted node is appended, removals compact the ids.
    pub(super) fn follow(&mut self, s: &som_core::Step, step: u32) {
        if s.inserted.is_some() {
            self.push(step);
            self.inserted += 1;
        }
        if let Some(map) = &s.remap {
            let old = std::mem::take(&mut self.uid);
            self.uid = old
                .into_iter()
                .zip(map)
                .filter_map(|(u, m)| m.map(|_| u))
                .collect();
            self.removed += s.removed_nodes;
        }
    }

    pub(super) fn take_growth(&mut self) -> (usize, usize) {
        let g = (self.inserted, self.removed);
        self.inserted = 0;
        self.removed = 0;
        g
    }

    pub(super) fn alive(&self, uid: u64) -> bool {
        self.uid.contains(&uid)
    }
}

/// The two-layer GWR model for skeleton features, learning one sequence at a time.
#[derive(Debug, Clone)]
pub struct TwoLayerGwr {
    pub(super) layer1: Option<Network>,
    pub(super) layer2: Option<Network>,
    pub(super) settings: TwoLayerSettings,
    pub(super) seed: u64,
    pub(super) learned: u64,
    pub(super) step: u32,
    pub(super) ids1: NodeIds,
    pub(super) ids2: NodeIds,
}

impl TwoLayerGwr {
    /// The previous setting ([`TwoLayerSettings::previous`]) with `passes` over each sequence.
    pub fn new(seed: u64, passes: usize) -> Self {
        Self::with_settings(seed, TwoLayerSettings::previous(passes))
    }

    /// A model with the given settings.
    pub fn with_settings(seed: u64, settings: TwoLayerSettings) -> Self {
        Self {
            layer1: None,
            layer2: None,
            settings,
            seed,
            learned: 0,
            step: 0,
            ids1: NodeIds::default(),
            ids2: NodeIds::default(),
        }
    }

    /// The step (class) now being learned: nodes created from here on are born in it.
    pub fn set_step(&mut self, step: u32) {
        self.step = step;
    }

    pub(super) fn layer1_bmus(net: &Network, x: &Array2<f64>) -> Result<(Vec<usize>, Array2<f64>)> {
        let bmus = som_core::bmu_batch(net, x.view())?;
        let d = net.dim();
        let mut out = Array2::zeros((x.nrows(), d));
        let mut nodes = Vec::with_capacity(x.nrows());
        for (r, (node, _)) in bmus.into_iter().enumerate() {
            nodes.push(node);
            out.row_mut(r)
                .iter_mut()
                .zip(net.weight(node))
                .for_each(|(o, w)| *o = *w);
        }
        Ok((nodes, out))
    }

    pub(super) fn layer1_weights(net: &Network, x: &Array2<f64>) -> Result<Array2<f64>> {
        Ok(Self::layer1_bmus(net, x)?.1)
    }

    /// Learns one clip's per-frame features.
    pub fn learn(&mut self, x: &Array2<f64>, label: Option<u32>) -> Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(self.learned);
        self.learned += 1;
        let passes = self.settings.passes;
        if self.layer1.is_none() {
            let net = Network::Gwr(Gwr::new(self.settings.layer1.clone(), x.view(), &mut rng)?);
            self.ids1.start(net.node_count(), self.step);
            self.layer1 = Some(net);
        }
        if let Some(l1) = self.layer1.as_mut() {
            for _ in 0..passes {
                for row in x.rows() {
                    let s = l1.partial_fit(&row.to_vec(), None)?;
                    self.ids1.follow(&s, self.step);
                }
            }
        }
        let Some(l1) = self.layer1.as_ref() else {
            return Ok(());
        };
        let h = Self::layer1_weights(l1, x)?;
        if self.layer2.is_none() {
            let params =
                GammaGwrParams::from_gwr(self.settings.layer2.clone(), self.settings.context_depth);
            let net = Network::GammaGwr(GammaGwr::new(params, h.view(), &mut rng)?);
            self.ids2.start(net.node_count(), self.step);
            self.layer2 = Some(net);
        }
        if let Some(l2) = self.layer2.as_mut() {
            for _ in 0..passes {
                l2.reset_context();
                for row in h.rows() {
                    let s = l2.partial_fit(&row.to_vec(), label)?;
                    self.ids2.follow(&s, self.step);
                }
            }
        }
        Ok(())
    }

    /// The majority of the frames' layer-2 labels.
    pub fn predict(&self, x: &Array2<f64>) -> Result<Option<u32>> {
        let Some(l1) = self.layer1.as_ref() else {
            return Ok(None);
        };
        let h = Self::layer1_weights(l1, x)?;
        self.predict_from_inputs(&h)
    }

    /// The majority of the layer-2 labels of a sequence of layer-2 inputs.
    pub fn predict_from_inputs(&self, h: &Array2<f64>) -> Result<Option<u32>> {
        let Some(l2) = self.layer2.as_ref() else {
            return Ok(None);
        };
        let bmus = l2.bmu_sequence(h.view())?;
        Ok(majority(
            bmus.iter().filter_map(|b| l2.labels().predict(b.node)),
        ))
    }

    /// What each frame of a clip meets in both layers now.
    pub(super) fn trace(&self, x: &Array2<f64>) -> Result<Option<ClipTrace>> {
        let (Some(l1), Some(l2)) = (self.layer1.as_ref(), self.layer2.as_ref()) else {
            return Ok(None);
        };
        let (lower, h) = Self::layer1_bmus(l1, x)?;
        let bmus = l2.bmu_sequence(h.view())?;
        let frames = bmus
            .iter()
            .zip(&lower)
            .map(|(b, &n1)| {
                let uid = self.ids2.uid[b.node];
                FrameTrace {
                    node: uid,
                    born: self.ids2.born[uid as usize],
                    label: l2.labels().predict(b.node),
                    histogram: l2.labels().histogram(b.node).to_vec(),
                    quantization_error: b.quantization_error,
                    lower: Some(self.ids1.uid[n1]),
                }
            })
            .collect();
        Ok(Some(ClipTrace { frames, inputs: h }))
    }

    pub(super) fn growth(&mut self) -> Vec<Growth> {
        let (i1, r1) = self.ids1.take_growth();
        let (i2, r2) = self.ids2.take_growth();
        let (n1, n2) = self.nodes();
        vec![
            Growth {
                network: "layer 1".into(),
                inserted: Some(i1),
                removed: Some(r1),
                nodes: n1,
                cap: self.settings.layer1.max_nodes,
            },
            Growth {
                network: "layer 2".into(),
                inserted: Some(i2),
                removed: Some(r2),
                nodes: n2,
                cap: self.settings.layer2.max_nodes,
            },
        ]
    }

    /// Node counts of both layers.
    pub fn nodes(&self) -> (usize, usize) {
        (
            self.layer1.as_ref().map_or(0, GrowingNetwork::node_count),
            self.layer2.as_ref().map_or(0, GrowingNetwork::node_count),
        )
    }
}
