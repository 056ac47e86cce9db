//! Training and inference of a [`Hierarchy`].

use super::*;

impl Hierarchy {
    /// Trains a hierarchy layer by layer: fits the pose and motion scalers on all training frames, then
    /// trains each layer (in [`ArchitectureConfig::order`]) fully on the frozen outputs of the layers below,
    /// then counts the labels at the top. `class_names[i]` names label id `i`; every label must be
    /// `< class_names.len()`. Deterministic for a given config (its seed) and data.
    pub fn train(
        config: &ArchitectureConfig,
        class_names: &[String],
        sequences: &[TrainingSequence<'_>],
        progress: &mut dyn FnMut(TrainProgress<'_>),
    ) -> Result<(Hierarchy, TrainingReport)> {
        Self::train_until(config, class_names, sequences, &mut |p| {
            progress(p);
            std::ops::ControlFlow::Continue(())
        })
    }

    /// As [`Hierarchy::train`], stopping when `progress` (called every 4,096 training rows) returns
    /// `Break`: then the result is [`HierarchyError::Interrupted`] and no model is made. The way a caller
    /// lets a user cancel a long training (Ctrl-C in the Python package).
    pub fn train_until(
        config: &ArchitectureConfig,
        class_names: &[String],
        sequences: &[TrainingSequence<'_>],
        progress: &mut dyn FnMut(TrainProgress<'_>) -> std::ops::ControlFlow<()>,
    ) -> Result<(Hierarchy, TrainingReport)> {
        let hands_key = if config.head_relative_hands {
            Some("head_relative_hands")
        } else if config.hand_spread > 0 {
            Some("hand_spread")
        } else {
            None
        };
        if let Some(key) = hands_key {
            if let Some((i, s)) = sequences
                .iter()
                .enumerate()
                .find(|(_, s)| !crate::scaling::is_body_width(s.poses.ncols()))
            {
                return Err(crate::ConfigError::BadValue {
                    table: "top level".into(),
                    key: key.into(),
                    message: format!(
                        "needs frames of 39 hip-relative joint values (13 joints x 3), or 45 with the feet; sequence {i} has {}",
                        s.poses.ncols()
                    ),
                }
                .into());
            }
        }
        // Every entry prepares the raw frames (crate::scaling); training on prepared copies.
        let prepared: Vec<Option<Array2<f64>>> = sequences
            .iter()
            .map(|s| crate::scaling::prepared(config, s.poses))
            .collect();
        if prepared.iter().any(Option::is_some) {
            let views: Vec<TrainingSequence<'_>> = sequences
                .iter()
                .zip(&prepared)
                .map(|(s, p)| TrainingSequence {
                    poses: p.as_ref().expect("all or none prepared").view(),
                    label: s.label,
                    frame_labels: s.frame_labels,
                })
                .collect();
            return Self::train_scaled(config, class_names, &views, progress);
        }
        Self::train_scaled(config, class_names, sequences, progress)
    }

    /// Training on poses already scaled as the config asks.
    fn train_scaled(
        config: &ArchitectureConfig,
        class_names: &[String],
        sequences: &[TrainingSequence<'_>],
        progress: &mut dyn FnMut(TrainProgress<'_>) -> std::ops::ControlFlow<()>,
    ) -> Result<(Hierarchy, TrainingReport)> {
        let started = Instant::now();
        config.validate()?;
        // The width the layers read; the raw frames have `pose_dim - (6 if head-relative hands)`.
        let pose_dim = check_sequences(sequences, class_names.len())?;
        let input_dim = pose_dim - crate::scaling::feature_dim(config, 0);
        let motion_dim = config
            .motion
            .dim(pose_dim)
            .ok_or_else(|| crate::ConfigError::BadValue {
                table: "top level".into(),
                key: "motion".into(),
                message: format!(
                    "\"speed\" needs poses of (x, y, z) joints, a multiple of 3 values; these have {pose_dim}"
                ),
            })?;
        let resolved = resolve(config, pose_dim)?;
        let order = config.order()?;

        // Scalers: pose over every frame, motion over every consecutive pair.
        let pose_scaler = Scaler::fit(
            config.normalization,
            pose_dim,
            sequences
                .iter()
                .flat_map(|s| s.poses.rows().into_iter())
                .map(|r| {
                    r.to_slice()
                        .map(<[f64]>::to_vec)
                        .unwrap_or_else(|| r.to_vec())
                })
                .collect::<Vec<_>>()
                .iter()
                .map(Vec::as_slice),
        );
        let mut motion_rows = Vec::new();
        let lag = config.motion_lag.max(1);
        for s in sequences {
            for t in 1..s.poses.nrows() {
                let row = |i: usize| {
                    let r = s.poses.row(i);
                    r.to_slice()
                        .map_or_else(|| r.to_vec().into(), std::borrow::Cow::Borrowed)
                };
                let mut d = vec![0.0; motion_dim];
                config
                    .motion
                    .encode(&row(t), &row(t.saturating_sub(lag)), &mut d);
                motion_rows.push(d);
            }
        }
        let motion_scaler = Scaler::fit(
            config.normalization,
            motion_dim,
            motion_rows.iter().map(Vec::as_slice),
        );
        drop(motion_rows);

        let mut model = Hierarchy {
            config: config.clone(),
            pose_dim: input_dim,
            pose_scaler,
            motion_scaler,
            layers: Vec::new(),
            labels: LabelTable::empty(class_names.len()),
            class_names: class_names.to_vec(),
        };
        let mut traces: Vec<Trace> = sequences.iter().map(|s| model.normalise(s.poses)).collect();
        let mut report = TrainingReport {
            layers: Vec::new(),
            sequences: sequences.len(),
            frames: sequences.iter().map(|s| s.poses.nrows()).sum(),
            labelled_top_frames: 0,
            seconds: 0.0,
        };
        let top_index = order.len() - 1;
        // A layer without the two inputs its initialisation needs fails before any layer trains (the
        // rows a layer gets depend on the sequences' lengths only, so this is the error the training
        // loop would reach, without training the layers below it first).
        for (pos, &ci) in order.iter().enumerate() {
            let (_, _, _, start) = resolved[pos];
            let subsample = config.layers[ci].subsample.max(1);
            let rows: usize = traces
                .iter()
                .map(|tr| tr.frames().saturating_sub(start).div_ceil(subsample))
                .sum();
            if rows < 2 {
                return Err(DataError::TooFewInputs {
                    layer: config.layers[ci].name.clone(),
                    rows,
                }
                .into());
            }
        }
        for (pos, &ci) in order.iter().enumerate() {
            let layer_started = Instant::now();
            let lc = &config.layers[ci];
            let (sources, frame_dim, input_dim, start) = resolved[pos].clone();
            let is_top = pos == top_index;
            let online_labels = is_top && config.labelling == Labelling::Online;
            // The training rows: (sequence, frame), subsampled, shuffled when asked.
            let mut rows: Vec<(u32, u32)> = Vec::new();
            for (s, tr) in traces.iter().enumerate() {
                for t in (start..tr.frames()).step_by(lc.subsample) {
                    rows.push((s as u32, t as u32));
                }
            }
            if rows.len() < 2 {
                return Err(DataError::TooFewInputs {
                    layer: lc.name.clone(),
                    rows: rows.len(),
                }
                .into());
            }
            let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
            rng.set_stream(pos as u64 + 1);
            if lc.shuffle {
                rows.shuffle(&mut rng);
            }
            // A placeholder network to assemble with; replaced right after initialisation.
            let mut layer = Layer {
                name: lc.name.clone(),
                weights: layer_weights(lc),
                sources,
                window: lc.window,
                stride: lc.stride,
                pool: lc.pool,
                network: placeholder_network(),
                frame_dim,
                input_dim,
                start,
            };
            // Initialisation sample: the first rows in training order (Init::First takes the first two).
            let init_rows = rows.len().min(1024);
            let mut init = Array2::zeros((init_rows, input_dim));
            for (r, &(s, t)) in rows[..init_rows].iter().enumerate() {
                let out = init.row_mut(r).into_slice().expect("standard layout");
                model.assemble_trace(&layer, &traces[s as usize], t as usize, out);
            }
            layer.network = lc
                .network
                .build(init.view(), &mut rng)
                .map_err(|e| HierarchyError::network(&lc.name, e))?;
            drop(init);
            let mut scratch = vec![0.0; input_dim];
            let (mut insertions, mut activity_sum) = (0usize, 0.0);
            for epoch in 1..=lc.epochs {
                activity_sum = 0.0;
                let mut last_seq = u32::MAX;
                for (done, &(s, t)) in rows.iter().enumerate() {
                    if s != last_seq {
                        layer.network.reset_context();
                        last_seq = s;
                    }
                    model.assemble_trace(&layer, &traces[s as usize], t as usize, &mut scratch);
                    let label = if online_labels {
                        sequences[s as usize].label_at(t as usize)
                    } else {
                        None
                    };
                    let step = layer
                        .network
                        .partial_fit(&scratch, label)
                        .map_err(|e| HierarchyError::network(&lc.name, e))?;
                    insertions += step.inserted.is_some() as usize;
                    activity_sum += step.activity;
                    if (done + 1) % 4096 == 0 {
                        let flow = progress(TrainProgress {
                            layer: &lc.name,
                            layer_index: pos,
                            layers: order.len(),
                            epoch,
                            rows: done + 1,
                            rows_per_epoch: rows.len(),
                            nodes: layer.network.node_count(),
                        });
                        if flow.is_break() {
                            return Err(HierarchyError::Interrupted {
                                layer: lc.name.clone(),
                                epoch,
                            });
                        }
                    }
                }
                layer.network.end_epoch();
            }
            layer.network.finish_training();
            // The frozen pass: this layer's BMUs over every frame of every sequence.
            let (mut qe, mut n) = (0.0, 0usize);
            for tr in traces.iter_mut() {
                let bmus = model.layer_bmus(&layer, tr)?;
                qe += bmus.iter().map(|b| b.quantization_error).sum::<f64>();
                n += bmus.len();
                tr.bmus.push(bmus);
            }
            report.layers.push(LayerReport {
                name: lc.name.clone(),
                network: layer.network.kind(),
                input_dim,
                rows: rows.len(),
                epochs: lc.epochs,
                nodes: layer.network.node_count(),
                edges: layer.network.edge_count(),
                peak_nodes: layer.network.peak_nodes(),
                insertions,
                mean_activity: activity_sum / rows.len() as f64,
                quantization_error: if n > 0 { qe / n as f64 } else { f64::NAN },
                seconds: layer_started.elapsed().as_secs_f64(),
            });
            model.layers.push(layer);
        }
        // Label association at the top.
        let top = model.layers.last().expect("at least one layer");
        let labels = match config.labelling {
            Labelling::Online => {
                let mut table = LabelTable::from_store(
                    top.network.labels(),
                    top.network.node_count(),
                    class_names.len(),
                );
                table.fill_unlabelled(top.network.weights());
                table
            }
            Labelling::Frozen => {
                let mut table = LabelTable::zeros(top.network.node_count(), class_names.len());
                for (s, tr) in traces.iter().enumerate() {
                    let bmus = tr.bmus.last().expect("top BMUs");
                    for (k, b) in bmus.iter().enumerate() {
                        if let Some(l) = sequences[s].label_at(top.start + k) {
                            table.count(b.node, l);
                        }
                    }
                }
                table.fill_unlabelled(top.network.weights());
                table
            }
        };
        report.labelled_top_frames = traces
            .iter()
            .enumerate()
            .map(|(s, tr)| {
                (top.start..tr.frames())
                    .filter(|&t| sequences[s].label_at(t).is_some())
                    .count()
            })
            .sum();
        if report.labelled_top_frames == 0 || labels.is_empty() {
            return Err(DataError::NoLabels.into());
        }
        model.labels = labels.finish();
        report.seconds = started.elapsed().as_secs_f64();
        Ok((model, report))
    }

    /// Normalised pose and motion of a sequence (no BMUs yet).
    pub(crate) fn normalise(&self, poses: ArrayView2<'_, f64>) -> Trace {
        let frames = poses.nrows();
        let d = self.feature_dim();
        let md = self.motion_dim();
        let mut pose = Array2::zeros((frames, d));
        let mut motion = Array2::zeros((frames, md));
        let lag = self.config.motion_lag.max(1);
        let mut raw = vec![0.0; d];
        let mut prev = vec![0.0; d];
        let mut encoded = vec![0.0; md];
        for t in 0..frames {
            raw.iter_mut()
                .zip(poses.row(t).iter())
                .for_each(|(r, v)| *r = *v);
            self.pose_scaler
                .apply(&raw, pose.row_mut(t).into_slice().expect("standard layout"));
            if t > 0 {
                prev.iter_mut()
                    .zip(poses.row(t.saturating_sub(lag)).iter())
                    .for_each(|(r, v)| *r = *v);
                self.config.motion.encode(&raw, &prev, &mut encoded);
                self.motion_scaler.apply(
                    &encoded,
                    motion.row_mut(t).into_slice().expect("standard layout"),
                );
            }
        }
        Trace {
            pose,
            motion,
            bmus: Vec::new(),
        }
    }

    fn assemble_trace(&self, layer: &Layer, trace: &Trace, t: usize, out: &mut [f64]) {
        let layers = &self.layers;
        assemble(
            layer,
            t,
            |s, f| match s {
                Source::Pose => trace.pose.row(f).to_slice().expect("standard layout"),
                Source::Motion => trace.motion.row(f).to_slice().expect("standard layout"),
                Source::Layer(i) => {
                    let l = &layers[i];
                    l.network.weight(trace.bmus[i][f - l.start].node)
                }
            },
            out,
        );
    }

    /// The inputs of `layer` over every frame of a trace from the layer's start on, one row a frame.
    fn layer_inputs(&self, layer: &Layer, trace: &Trace) -> Array2<f64> {
        let rows = trace.frames().saturating_sub(layer.start);
        let mut input = Array2::zeros((rows, layer.input_dim));
        for r in 0..rows {
            let out = input.row_mut(r).into_slice().expect("standard layout");
            self.assemble_trace(layer, trace, layer.start + r, out);
        }
        input
    }

    /// The BMUs of `layer` over every frame of a trace from the layer's start on (batched for networks
    /// without context).
    fn layer_bmus(&self, layer: &Layer, trace: &Trace) -> Result<Vec<Bmu>> {
        if trace.frames() <= layer.start {
            return Ok(Vec::new());
        }
        let input = self.layer_inputs(layer, trace);
        let net = &layer.network;
        if net.context_depth() > 0 {
            net.bmu_sequence(input.view())
                .map_err(|e| HierarchyError::network(&layer.name, e))
        } else {
            Ok(bmu_batch(net, input.view())
                .map_err(|e| HierarchyError::network(&layer.name, e))?
                .into_iter()
                .map(|(node, d)| Bmu {
                    node,
                    distance: d,
                    quantization_error: d,
                    activity: (-d).exp(),
                })
                .collect())
        }
    }

    fn check_poses(&self, poses: ArrayView2<'_, f64>) -> Result<()> {
        if poses.ncols() != self.pose_dim {
            return Err(DataError::PoseDimension {
                sequence: 0,
                expected: self.pose_dim,
                got: poses.ncols(),
            }
            .into());
        }
        if let Some(((frame, column), &value)) = poses.indexed_iter().find(|(_, v)| !v.is_finite())
        {
            return Err(DataError::NonFinite {
                sequence: 0,
                frame,
                column,
                value,
            }
            .into());
        }
        Ok(())
    }

    /// Batch inference over one whole sequence (rows = frames of raw poses): every layer's BMUs, the top's
    /// label per frame (through the configured readout), the decisions and the sequence's label. Equal to
    /// pushing the frames through a fresh [`crate::Stream`].
    pub fn predict_sequence(&self, poses: ArrayView2<'_, f64>) -> Result<SequencePrediction> {
        let readout = (self.config.readout_neighbours, self.config.frame_window);
        Ok(self
            .predict_sequence_readouts(poses, &[readout])?
            .pop()
            .expect("one readout"))
    }

    /// [`Hierarchy::predict_sequence`] once for each readout `(readout_neighbours, frame_window)` instead
    /// of the configured one (the layers run once; what
    /// [`crate::ArchitectureConfig::readout_neighbours`] and [`crate::ArchitectureConfig::frame_window`]
    /// would give, so a model selection can score readouts without retraining). A readout with more than
    /// one neighbour needs a top network without context.
    pub fn predict_sequence_readouts(
        &self,
        poses: ArrayView2<'_, f64>,
        readouts: &[(usize, usize)],
    ) -> Result<Vec<SequencePrediction>> {
        let mut out = self.predict_inner(poses, readouts, &[None])?;
        Ok(out.pop().expect("one restriction"))
    }

    /// [`Hierarchy::predict_sequence_readouts`] with the labels restricted to a subset of the classes,
    /// once for each subset of `restrictions` (class ids; the layers run once): every frame's label
    /// histogram keeps only the subset's classes and is normalised over them, so the frame labels, the
    /// decisions and the sequence's label are all among them (the label given that it is one of the
    /// subset's: the context a deployment knows, a room's activities, say). Labels keep the model's
    /// class ids. Result `[restriction][readout]`. A subset with every class gives what
    /// [`Hierarchy::predict_sequence_readouts`] gives, apart from the plain readout's ties (it reads the
    /// BMU's histogram, not its stored label). An empty subset, or an id that is not a class, is an error.
    pub fn predict_sequence_restricted(
        &self,
        poses: ArrayView2<'_, f64>,
        readouts: &[(usize, usize)],
        restrictions: &[&[u32]],
    ) -> Result<Vec<Vec<SequencePrediction>>> {
        let classes = self.labels.classes();
        for r in restrictions {
            if r.is_empty() {
                return Err(DataError::EmptyClassSubset.into());
            }
            if let Some(&bad) = r.iter().find(|&&c| c as usize >= classes) {
                return Err(DataError::UnknownClass {
                    class: bad,
                    classes,
                }
                .into());
            }
        }
        let restrictions: Vec<Option<&[u32]>> = restrictions.iter().map(|r| Some(*r)).collect();
        self.predict_inner(poses, readouts, &restrictions)
    }

    fn predict_inner(
        &self,
        poses: ArrayView2<'_, f64>,
        readouts: &[(usize, usize)],
        restrictions: &[Option<&[u32]>],
    ) -> Result<Vec<Vec<SequencePrediction>>> {
        // Each readout under the config's own rules (ranges; k > 1 only over a top without context).
        for &(k, w) in readouts {
            let mut c = self.config.clone();
            c.readout_neighbours = k;
            c.frame_window = w;
            c.validate()?;
        }
        self.check_poses(poses)?;
        let prepared = crate::scaling::prepared(&self.config, poses);
        let poses = prepared.as_ref().map_or(poses, |p| p.view());
        let mut trace = self.normalise(poses);
        for l in &self.layers {
            let bmus = self.layer_bmus(l, &trace)?;
            trace.bmus.push(bmus);
        }
        let top = self.layers.last().expect("a model has layers");
        let classes = self.labels.classes();
        let k_max = readouts.iter().map(|r| r.0).max().unwrap_or(1);
        if k_max > 1 && top.network.context_depth() > 0 {
            return Err(crate::ConfigError::BadValue {
                table: "top level".into(),
                key: "readout_neighbours".into(),
                message: format!("the top layer '{}' has a temporal context", top.name),
            }
            .into());
        }
        let top_bmus = trace.bmus.last().expect("top BMUs");
        // Per ready frame, the nearest top nodes (the BMU alone when every readout reads one).
        let near: Vec<Vec<(usize, f64)>> = if k_max > 1 {
            let inputs = self.layer_inputs(top, &trace);
            let net = &top.network;
            // One blocked copy of the top's weights for all the frames (the scan's result is the plain
            // scan's, `readout::nearest`, to the bit).
            let blocks = NodeBlocks::build(net.node_count(), net.dim(), |n| net.weight(n));
            inputs
                .rows()
                .into_iter()
                .map(|r| {
                    let mut out = Vec::with_capacity(k_max);
                    let x = r.as_slice().expect("standard layout");
                    nearest_blocked(&blocks, x, k_max, &mut out);
                    out
                })
                .collect()
        } else {
            top_bmus
                .iter()
                .map(|b| vec![(b.node, b.distance)])
                .collect()
        };
        let mut all = Vec::with_capacity(restrictions.len());
        for restriction in restrictions {
            let mut out = Vec::with_capacity(readouts.len());
            for &(k, w) in readouts {
                let mut readout = Readout::new(k, w, classes);
                if let Some(r) = restriction {
                    readout = readout.restricted_to(r);
                }
                let mut frames = Vec::with_capacity(poses.nrows());
                let mut block = DecisionBlock::new(classes, self.config.decision_interval);
                let mut decisions = Vec::new();
                let mut sequence_sum = vec![0.0; classes];
                for t in 0..poses.nrows() {
                    let fp = if t >= top.start {
                        let b = top_bmus[t - top.start];
                        let (label, confidence) = readout.push(&self.labels, &near[t - top.start]);
                        if let Some(d) = block.push(t, label, confidence) {
                            decisions.push(d);
                        }
                        // Both votes are formed (the summed histograms cost one pass over the classes);
                        // the configuration's gives `label`.
                        if readout.neighbours() > 1 || readout.is_restricted() {
                            let h = readout.last_frame();
                            sequence_sum.iter_mut().zip(h).for_each(|(s, &v)| *s += v);
                        } else {
                            // The BMU's histogram, as before the readout options.
                            let h = self.labels.histogram(b.node);
                            let total: f64 = h.iter().sum();
                            if total > 0.0 {
                                sequence_sum
                                    .iter_mut()
                                    .zip(h)
                                    .for_each(|(s, &v)| *s += v / total);
                            }
                        }
                        FramePrediction {
                            frame: t,
                            label,
                            confidence,
                            node: Some(b.node),
                            activity: b.activity,
                        }
                    } else {
                        FramePrediction {
                            frame: t,
                            label: None,
                            confidence: 0.0,
                            node: None,
                            activity: 0.0,
                        }
                    };
                    frames.push(fp);
                }
                let votes = SequenceVotes {
                    majority: majority(decisions.iter().map(|d| d.label), classes),
                    histograms: argmax(&sequence_sum).0,
                };
                out.push(SequencePrediction {
                    frames,
                    decisions,
                    label: votes.get(self.config.sequence_vote),
                    votes,
                    layers: trace.bmus.clone(),
                });
            }
            all.push(out);
        }
        Ok(all)
    }

    /// The configuration it was trained with.
    pub fn config(&self) -> &ArchitectureConfig {
        &self.config
    }
    /// The layers in training order (the top last).
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }
    /// A layer by name.
    pub fn layer(&self, name: &str) -> Option<&Layer> {
        self.layers.iter().find(|l| l.name == name)
    }
    /// The top layer.
    pub fn top(&self) -> &Layer {
        self.layers.last().expect("a model has layers")
    }
    /// The pose dimension it expects.
    pub fn pose_dim(&self) -> usize {
        self.pose_dim
    }
    /// The class names (label id = index).
    pub fn class_names(&self) -> &[String] {
        &self.class_names
    }
    /// The top layer's label table.
    pub fn labels(&self) -> &LabelTable {
        &self.labels
    }
    /// The pose scaler.
    pub fn pose_scaler(&self) -> &Scaler {
        &self.pose_scaler
    }
    /// The motion stream's width: the pose width, or one value per joint with
    /// [`crate::MotionEncoding::Speed`].
    pub fn motion_dim(&self) -> usize {
        self.config
            .motion
            .dim(self.feature_dim())
            .expect("checked in training and on load")
    }

    /// The width of the frames its layers read: the raw pose width plus the 6 values of
    /// [`crate::ArchitectureConfig::head_relative_hands`] when set ([`crate::scaling::frame_features`]).
    pub fn feature_dim(&self) -> usize {
        crate::scaling::feature_dim(&self.config, self.pose_dim)
    }

    /// The motion scaler.
    pub fn motion_scaler(&self) -> &Scaler {
        &self.motion_scaler
    }
    /// The frames a stream needs before its first label: the top layer's start.
    pub fn warm_up(&self) -> usize {
        self.top().start
    }
}

/// The per-source factors of a layer (all 1 when the config gives none).
pub(crate) fn layer_weights(lc: &crate::config::LayerConfig) -> Vec<f64> {
    if lc.input_weights.is_empty() {
        vec![1.0; lc.inputs.len()]
    } else {
        lc.input_weights.clone()
    }
}

/// A tiny valid network standing in for a layer's network while its training input is assembled (the
/// input of a layer never reads the layer's own network).
fn placeholder_network() -> Network {
    let data = ndarray::array![[0.0], [1.0]];
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    som_core::NetworkParams::Gwr(som_core::GwrParams::new(2).init(som_core::Init::First))
        .build(data.view(), &mut rng)
        .expect("a two-node GWR on two points builds")
}
