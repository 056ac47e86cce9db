use super::*;

/// What one test frame met in the label-carrying layer.
#[derive(Debug, Clone)]
pub(super) struct FrameTrace {
    /// The BMU's stable id.
    pub(super) node: u64,
    /// The step the BMU was created in.
    pub(super) born: u32,
    /// The BMU's label.
    pub(super) label: Option<u32>,
    /// The BMU's label histogram.
    pub(super) histogram: Vec<f64>,
    /// `||x - w_b||` of the label layer.
    pub(super) quantization_error: f64,
    /// The stable id of the lower layer's BMU (two-layer GWR only).
    pub(super) lower: Option<u64>,
}

/// A test clip as the model sees it at one moment: each frame's trace and the label layer's inputs.
#[derive(Debug, Clone)]
pub(super) struct ClipTrace {
    pub(super) frames: Vec<FrameTrace>,
    pub(super) inputs: Array2<f64>,
}

/// How one network grew during a step.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Growth {
    /// Which network.
    pub network: String,
    /// Nodes inserted during the step (None: not visible from outside the model).
    pub inserted: Option<usize>,
    /// Nodes removed by pruning during the step.
    pub removed: Option<usize>,
    /// Nodes after the step.
    pub nodes: usize,
    /// The node cap.
    pub cap: usize,
}

/// The majority of `labels`, ties to the lowest id: the hierarchy's vote ([`hierarchy::majority`]).
pub(super) fn majority(labels: impl Iterator<Item = u32>) -> Option<u32> {
    let labels: Vec<u32> = labels.collect();
    let classes = labels.iter().max().map_or(0, |&l| l as usize + 1);
    hierarchy::majority(labels.into_iter().map(Some), classes)
}

pub(super) fn softmax_predict(model: &Softmax, x: &Array2<f64>) -> Option<u32> {
    majority(
        x.rows()
            .into_iter()
            .filter_map(|r| model.predict(&r.to_vec())),
    )
}

/// The continual-learning metrics of an accuracy matrix (`r[i][j]`, j <= i).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// Mean accuracy over all classes after the last step.
    pub accuracy: f64,
    /// Backward transfer (Lopez-Paz & Ranzato 2017): negative = forgetting.
    pub backward_transfer: f64,
    /// Forgetting (Chaudhry et al. 2018): mean drop from the best earlier accuracy.
    pub forgetting: f64,
}

/// ACC, BWT and forgetting of `r` (T x T, lower triangle used).
pub fn metrics(r: &[Vec<f64>]) -> Metrics {
    let t = r.len();
    if t == 0 {
        return Metrics {
            accuracy: 0.0,
            backward_transfer: 0.0,
            forgetting: 0.0,
        };
    }
    let last = &r[t - 1];
    let accuracy = last.iter().take(t).sum::<f64>() / t as f64;
    if t == 1 {
        return Metrics {
            accuracy,
            backward_transfer: 0.0,
            forgetting: 0.0,
        };
    }
    let bwt = (0..t - 1).map(|j| last[j] - r[j][j]).sum::<f64>() / (t - 1) as f64;
    let forgetting = (0..t - 1)
        .map(|j| {
            (j..t - 1)
                .map(|l| r[l][j])
                .fold(f64::NEG_INFINITY, f64::max)
                - last[j]
        })
        .sum::<f64>()
        / (t - 1) as f64;
    Metrics {
        accuracy,
        backward_transfer: bwt,
        forgetting,
    }
}

/// How the training labels are corrupted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Noise {
    /// Every label right.
    Clean,
    /// This share of the training clips unlabelled.
    Missing(f64),
    /// This share of the training clips labelled with another class.
    Wrong(f64),
}

impl Noise {
    pub(super) fn name(self) -> String {
        match self {
            Noise::Clean => "labels clean".into(),
            Noise::Missing(p) => format!("{:.0}% labels missing", 100.0 * p),
            Noise::Wrong(p) => format!("{:.0}% labels wrong", 100.0 * p),
        }
    }

    /// The training labels: `None` = missing.
    pub(super) fn apply(self, labels: &[u32], classes: usize, seed: u64) -> Vec<Option<u32>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x006e_6f69_7365);
        labels
            .iter()
            .map(|&l| match self {
                Noise::Clean => Some(l),
                Noise::Missing(p) => (rng.random::<f64>() >= p).then_some(l),
                Noise::Wrong(p) => {
                    if rng.random::<f64>() < p && classes > 1 {
                        let other = rng.random_range(0..classes as u32 - 1);
                        Some(if other >= l { other + 1 } else { other })
                    } else {
                        Some(l)
                    }
                }
            })
            .collect()
    }
}

/// A model under the protocol: learns a clip, predicts a clip (by index into the set's clips); the growing
/// models also report their growth and what each test frame meets, for the diagnosis.
pub(super) trait Learner {
    fn learn(&mut self, clip: usize, label: Option<u32>) -> Result<()>;
    fn predict(&self, clip: usize) -> Result<Option<u32>>;
    /// A step (class) begins.
    fn begin_step(&mut self, _step: u32) {}
    /// How each network grew since the last call.
    fn growth(&mut self) -> Vec<Growth> {
        Vec::new()
    }
    /// What the frames of a test clip meet now (None: no diagnosis for this model).
    fn trace(&self, _clip: usize) -> Result<Option<ClipTrace>> {
        Ok(None)
    }
    /// The clip label the label layer gives these label-layer inputs as they are now.
    fn predict_from_inputs(&self, _inputs: &Array2<f64>) -> Result<Option<u32>> {
        Ok(None)
    }
    /// Whether the label-layer node with this stable id still exists.
    fn alive(&self, _node: u64) -> bool {
        true
    }
    /// Whether node identities are exact (false when nodes were removed and ids could not be followed).
    fn identity_exact(&self) -> bool {
        true
    }
    /// -ln a_T of the label layer: a frame farther than this from its BMU (in the label layer's distance)
    /// may make a new node.
    fn insertion_distance(&self) -> Option<f64> {
        None
    }
}

pub(super) struct SkeletonGrowing<'a> {
    pub(super) features: &'a [Array2<f64>],
    pub(super) model: TwoLayerGwr,
}

impl Learner for SkeletonGrowing<'_> {
    fn learn(&mut self, clip: usize, label: Option<u32>) -> Result<()> {
        Ok(self.model.learn(&self.features[clip], label)?)
    }
    fn predict(&self, clip: usize) -> Result<Option<u32>> {
        Ok(self.model.predict(&self.features[clip])?)
    }
    fn begin_step(&mut self, step: u32) {
        self.model.set_step(step);
    }
    fn growth(&mut self) -> Vec<Growth> {
        let [(i1, r1), (i2, r2)] = self.model.take_growth();
        let (n1, n2) = self.model.nodes();
        let settings = self.model.settings();
        vec![
            Growth {
                network: "layer 1".into(),
                inserted: Some(i1),
                removed: Some(r1),
                nodes: n1,
                cap: settings.layer1.max_nodes,
            },
            Growth {
                network: "layer 2".into(),
                inserted: Some(i2),
                removed: Some(r2),
                nodes: n2,
                cap: settings.layer2.max_nodes,
            },
        ]
    }
    fn trace(&self, clip: usize) -> Result<Option<ClipTrace>> {
        let Some((visits, inputs)) = self.model.trace(&self.features[clip])? else {
            return Ok(None);
        };
        let frames = visits
            .into_iter()
            .map(|v| FrameTrace {
                node: v.node,
                born: v.born,
                label: v.label,
                histogram: v.histogram,
                quantization_error: v.quantization_error,
                lower: Some(v.lower),
            })
            .collect();
        Ok(Some(ClipTrace { frames, inputs }))
    }
    fn predict_from_inputs(&self, inputs: &Array2<f64>) -> Result<Option<u32>> {
        Ok(self.model.predict_from_inputs(inputs)?)
    }
    fn alive(&self, node: u64) -> bool {
        self.model.node_ids().1.alive(node)
    }
    fn insertion_distance(&self) -> Option<f64> {
        Some(-self.model.settings().layer2.activity_threshold.ln())
    }
}

pub(super) struct SoftmaxOn<'a> {
    pub(super) features: &'a [Array2<f64>],
    pub(super) model: Softmax,
    pub(super) epochs: usize,
}

impl Learner for SoftmaxOn<'_> {
    fn learn(&mut self, clip: usize, label: Option<u32>) -> Result<()> {
        if let Some(l) = label {
            for _ in 0..self.epochs {
                for r in self.features[clip].rows() {
                    self.model.partial_fit(&r.to_vec(), l);
                }
            }
        }
        Ok(())
    }
    fn predict(&self, clip: usize) -> Result<Option<u32>> {
        Ok(softmax_predict(&self.model, &self.features[clip]))
    }
}

/// Settings of the deep hierarchy under the protocol.
#[derive(Debug, Clone, PartialEq)]
pub struct DeepSettings {
    /// The architecture.
    pub config: DeepConfig,
    /// Patch layers frozen after this step (None: they learn at every step). Frozen layers give the STS
    /// layer the same features for a clip at every later step (`DeepModel::learn_sequence_sts_only`).
    pub freeze_patches_after: Option<u32>,
}

impl DeepSettings {
    /// One line on how the setting differs from the architecture file's defaults.
    pub fn describe(&self) -> String {
        let d = DeepConfig::default();
        let mut parts = Vec::new();
        let first = self.config.pose_layers.first();
        let dfirst = d.pose_layers.first();
        if let (Some(a), Some(b)) = (first, dfirst) {
            let (a, b) = (&a.network.gwr, &b.network.gwr);
            if a.bmu_learning_rate != b.bmu_learning_rate
                || a.neighbor_learning_rate != b.neighbor_learning_rate
            {
                parts.push(format!(
                    "patch layers eps_b {} / eps_n {}",
                    a.bmu_learning_rate, a.neighbor_learning_rate
                ));
            }
        }
        let (sts, dsts) = (&self.config.sts.network.gwr, &d.sts.network.gwr);
        if sts.activity_threshold != dsts.activity_threshold {
            parts.push(format!("STS a_T {}", sts.activity_threshold));
        }
        if sts.max_nodes != dsts.max_nodes {
            parts.push(format!("STS {} nodes", sts.max_nodes));
        }
        if let Some(f) = self.freeze_patches_after {
            parts.push(format!(
                "patch layers frozen after step {f} (they learn only from the first {} class{})",
                f + 1,
                if f == 0 { "" } else { "es" }
            ));
        }
        if parts.is_empty() {
            "the architecture below, every layer learning at every step".into()
        } else {
            parts.join("; ")
        }
    }
}

/// The deep model under the protocol.
pub(super) struct DeepLearner<'a> {
    pub(super) frames: &'a [Array3<f64>],
    pub(super) model: DeepModel,
    pub(super) freeze_patches_after: Option<u32>,
    pub(super) step: u32,
    /// STS node id -> the step it was created in (ids are indices: exact while nothing is removed).
    pub(super) born: Vec<u32>,
    pub(super) sts_inserted: usize,
    pub(super) sts_removed: usize,
    pub(super) any_removed: bool,
}

impl<'a> DeepLearner<'a> {
    pub(super) fn new(frames: &'a [Array3<f64>], settings: &DeepSettings) -> Result<Self> {
        Ok(Self {
            frames,
            model: DeepModel::new(settings.config.clone())?,
            freeze_patches_after: settings.freeze_patches_after,
            step: 0,
            born: Vec::new(),
            sts_inserted: 0,
            sts_removed: 0,
            any_removed: false,
        })
    }
}

impl Learner for DeepLearner<'_> {
    fn learn(&mut self, clip: usize, label: Option<u32>) -> Result<()> {
        let frozen = self.freeze_patches_after.is_some_and(|f| self.step > f);
        let frames = self.frames[clip].view();
        let step = if frozen {
            self.model.learn_sequence_sts_only(frames, label)?
        } else {
            self.model.learn_sequence(frames, label)?
        };
        self.sts_inserted += step.sts_inserted;
        self.sts_removed += step.sts_removed;
        if step.sts_removed > 0 {
            self.any_removed = true;
            self.born.truncate(step.sts_nodes);
        }
        while self.born.len() < step.sts_nodes {
            self.born.push(self.step);
        }
        Ok(())
    }
    fn predict(&self, clip: usize) -> Result<Option<u32>> {
        Ok(self.model.predict_sequence(self.frames[clip].view())?.label)
    }
    fn begin_step(&mut self, step: u32) {
        self.step = step;
    }
    fn growth(&mut self) -> Vec<Growth> {
        let counts = self.model.node_counts();
        let config = self.model.config();
        let mut out = Vec::new();
        for (motion, nodes) in [(false, &counts.pose), (true, &counts.motion)] {
            for (l, &n) in nodes.iter().enumerate() {
                out.push(Growth {
                    network: format!("{} {l}", if motion { "motion" } else { "pose" }),
                    inserted: None,
                    removed: None,
                    nodes: n,
                    cap: config.pathway(motion)[l].network.gwr.max_nodes,
                });
            }
        }
        out.push(Growth {
            network: "STS".into(),
            inserted: Some(std::mem::take(&mut self.sts_inserted)),
            removed: Some(std::mem::take(&mut self.sts_removed)),
            nodes: counts.sts,
            cap: config.sts.network.gwr.max_nodes,
        });
        out
    }
    fn trace(&self, clip: usize) -> Result<Option<ClipTrace>> {
        let Some(sts) = self.model.sts() else {
            return Ok(None);
        };
        let frames = self.frames[clip].view();
        let inputs = self.model.features(frames)?;
        let bmus = sts.bmu_sequence(inputs.view())?;
        let frames = bmus
            .iter()
            .map(|b| FrameTrace {
                node: b.node as u64,
                born: self.born.get(b.node).copied().unwrap_or(self.step),
                label: sts.labels().predict(b.node),
                histogram: sts.labels().histogram(b.node).to_vec(),
                quantization_error: b.quantization_error,
                lower: None,
            })
            .collect();
        Ok(Some(ClipTrace { frames, inputs }))
    }
    fn predict_from_inputs(&self, inputs: &Array2<f64>) -> Result<Option<u32>> {
        let Some(sts) = self.model.sts() else {
            return Ok(None);
        };
        let bmus = sts.bmu_sequence(inputs.view())?;
        Ok(majority(
            bmus.iter().filter_map(|b| sts.labels().predict(b.node)),
        ))
    }
    fn alive(&self, node: u64) -> bool {
        (node as usize) < self.model.sts().map_or(0, GrowingNetwork::node_count)
    }
    fn identity_exact(&self) -> bool {
        !self.any_removed
    }
    fn insertion_distance(&self) -> Option<f64> {
        Some(-self.model.config().sts.network.gwr.activity_threshold.ln())
    }
}

/// A softmax on the features of a deep model that itself learns in the same order (the features are
/// taken from the deep model as it is when the clip is learned or tested).
pub(super) struct DeepSoftmax<'a> {
    pub(super) frames: &'a [Array3<f64>],
    pub(super) features: DeepModel,
    pub(super) model: Softmax,
    pub(super) epochs: usize,
}

impl Learner for DeepSoftmax<'_> {
    fn learn(&mut self, clip: usize, label: Option<u32>) -> Result<()> {
        // The feature extractor learns unsupervised (no label counted matters to the softmax).
        self.features
            .learn_sequence(self.frames[clip].view(), None)?;
        if let Some(l) = label {
            let x = self.features.features(self.frames[clip].view())?;
            for _ in 0..self.epochs {
                for r in x.rows() {
                    if self.model.classes() == 0 {
                        self.model = Softmax::new(r.len(), 0.5, 0.0);
                    }
                    self.model.partial_fit(&r.to_vec(), l);
                }
            }
        }
        Ok(())
    }
    fn predict(&self, clip: usize) -> Result<Option<u32>> {
        if self.model.classes() == 0 {
            return Ok(None);
        }
        let x = self.features.features(self.frames[clip].view())?;
        Ok(softmax_predict(&self.model, &x))
    }
}

/// One step of a growing model: how its networks grew and how the new class's test frames landed.
#[derive(Debug, Clone, serde::Serialize)]
pub struct StepRecord {
    /// The class learned.
    pub class: u32,
    /// Training frames of the class presented to the label layer (one pass of the protocol).
    pub train_frames: usize,
    /// Growth of every network.
    pub growth: Vec<Growth>,
    /// Test frames of the new class.
    pub new_test_frames: usize,
    /// Of these, frames whose label-layer BMU was created in an earlier step.
    pub new_at_older_nodes: usize,
    /// Of these, frames whose BMU is labelled with another class (or nothing).
    pub new_labelled_other: usize,
}

/// Where the forgetting comes from: the old classes' test frames at their own step against the end.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Diagnosis {
    /// Per step.
    pub steps: Vec<StepRecord>,
    /// Old-class (j < T-1) test frames whose label was right at step j.
    pub old_frames_right: usize,
    /// Of these, frames wrong after the last step.
    pub old_frames_lost: usize,
    /// Lost with the same BMU: its label flipped.
    pub lost_label_flip_same_bmu: usize,
    /// Lost to a different BMU created after step j.
    pub lost_to_newer_node: usize,
    /// Lost to a different BMU that existed at step j.
    pub lost_to_older_node: usize,
    /// Lost frames whose step-j BMU was pruned since.
    pub lost_bmu_pruned: usize,
    /// Lost frames whose lower-layer BMU changed (two-layer GWR only).
    pub lost_lower_bmu_changed: Option<usize>,
    /// Over the label flips: the mean count of the frame's own class at the BMU, at step j and at the end,
    /// and of the winning label at the end.
    pub flip_own_count_then: f64,
    /// See `flip_own_count_then`.
    pub flip_own_count_end: f64,
    /// See `flip_own_count_then`.
    pub flip_winner_count_end: f64,
    /// Mean clip accuracy over j < T-1: at step j (R[j][j]), at the end (R[T-1][j]), and at the end with
    /// the final label layer fed the label-layer inputs the clip had at step j (no representation drift).
    pub old_accuracy_own: f64,
    /// See `old_accuracy_own`.
    pub old_accuracy_end: f64,
    /// See `old_accuracy_own`.
    pub old_accuracy_end_no_drift: f64,
    /// Mean per old-class test frame of `||x_end - x_j||` of the label layer's input (RMS-scaled).
    pub input_drift: f64,
    /// Mean per old-class test frame of `||x_j - w_b||` at step j.
    pub own_quantization_error: f64,
    /// -ln a_T of the label layer.
    pub insertion_distance: f64,
    /// Node identities exact (no removal the model could not follow).
    pub identity_exact: bool,
}

/// Result of one class-incremental run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Run {
    /// `r[i][j]`, j <= i (entries for unseen classes are left out).
    pub matrix: Vec<Vec<f64>>,
    /// Mean accuracy on the seen classes after each step.
    pub seen_accuracy: Vec<f64>,
    /// The metrics.
    pub metrics: Metrics,
    /// Wall seconds of learning (testing excluded).
    pub learn_seconds: f64,
    /// Training clips learned.
    pub clips_learned: usize,
    /// The diagnosis (growing models).
    pub diagnosis: Option<Diagnosis>,
}

pub(super) fn distance(a: ndarray::ArrayView1<'_, f64>, b: ndarray::ArrayView1<'_, f64>) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// Per old class: test clips, right at their step, right at the end, right at the end with no drift.
pub(super) type ClassCounts = (usize, usize, usize, usize);

/// Compares the old classes' test clips at their own step (`own`) with the end.
pub(super) fn diagnose(
    learner: &dyn Learner,
    test: &[(usize, u32)],
    own: &[Option<ClipTrace>],
    classes: usize,
    steps: Vec<StepRecord>,
) -> Result<Diagnosis> {
    let mut d = Diagnosis {
        steps,
        identity_exact: learner.identity_exact(),
        insertion_distance: learner.insertion_distance().unwrap_or(f64::NAN),
        ..Diagnosis::default()
    };
    let old = classes.saturating_sub(1);
    let mut per_class: Vec<ClassCounts> = vec![(0, 0, 0, 0); old];
    let mut lower_changed = 0;
    let mut any_lower = false;
    let (mut drift, mut qe, mut frames) = (0.0, 0.0, 0usize);
    for (k, &(clip, l)) in test.iter().enumerate() {
        if l as usize >= old {
            continue;
        }
        let Some(then) = &own[k] else { continue };
        let Some(now) = learner.trace(clip)? else {
            continue;
        };
        let c = &mut per_class[l as usize];
        c.0 += 1;
        let label_then = majority(then.frames.iter().filter_map(|f| f.label));
        let label_now = majority(now.frames.iter().filter_map(|f| f.label));
        c.1 += usize::from(label_then == Some(l));
        c.2 += usize::from(label_now == Some(l));
        c.3 += usize::from(learner.predict_from_inputs(&then.inputs)? == Some(l));
        for (r, (a, b)) in then.frames.iter().zip(&now.frames).enumerate() {
            frames += 1;
            drift += distance(then.inputs.row(r), now.inputs.row(r));
            qe += a.quantization_error;
            if a.label != Some(l) {
                continue;
            }
            d.old_frames_right += 1;
            if b.label == Some(l) {
                continue;
            }
            d.old_frames_lost += 1;
            if let (Some(x), Some(y)) = (a.lower, b.lower) {
                any_lower = true;
                lower_changed += usize::from(x != y);
            }
            if a.node == b.node {
                d.lost_label_flip_same_bmu += 1;
                let count = |h: &[f64], i: usize| h.get(i).copied().unwrap_or(0.0);
                d.flip_own_count_then += count(&a.histogram, l as usize);
                d.flip_own_count_end += count(&b.histogram, l as usize);
                d.flip_winner_count_end += b.label.map_or(0.0, |w| count(&b.histogram, w as usize));
            } else {
                if b.born > l {
                    d.lost_to_newer_node += 1;
                } else {
                    d.lost_to_older_node += 1;
                }
                if !learner.alive(a.node) {
                    d.lost_bmu_pruned += 1;
                }
            }
        }
    }
    if d.lost_label_flip_same_bmu > 0 {
        let n = d.lost_label_flip_same_bmu as f64;
        d.flip_own_count_then /= n;
        d.flip_own_count_end /= n;
        d.flip_winner_count_end /= n;
    }
    d.lost_lower_bmu_changed = any_lower.then_some(lower_changed);
    if frames > 0 {
        d.input_drift = drift / frames as f64;
        d.own_quantization_error = qe / frames as f64;
    }
    let seen: Vec<_> = per_class.iter().filter(|c| c.0 > 0).collect();
    if !seen.is_empty() {
        let mean = |f: &dyn Fn(&ClassCounts) -> usize| {
            seen.iter().map(|c| f(c) as f64 / c.0 as f64).sum::<f64>() / seen.len() as f64
        };
        d.old_accuracy_own = mean(&|c| c.1);
        d.old_accuracy_end = mean(&|c| c.2);
        d.old_accuracy_end_no_drift = mean(&|c| c.3);
    }
    Ok(d)
}

/// Runs the protocol for one learner: classes in id order; each class's training clips shuffled and
/// learned `passes` times over (the learner's own passes come on top); tests after each step.
pub(super) fn run_incremental(
    learner: &mut dyn Learner,
    train: &[(usize, u32, Option<u32>)],
    test: &[(usize, u32)],
    classes: usize,
    passes: usize,
    seed: u64,
    frame_counts: &[usize],
) -> Result<Run> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut matrix = Vec::new();
    let mut seen_accuracy = Vec::new();
    let mut learn_seconds = 0.0;
    let mut clips_learned = 0;
    let mut own: Vec<Option<ClipTrace>> = vec![None; test.len()];
    let mut steps = Vec::new();
    let mut traced = false;
    for class in 0..classes as u32 {
        let mut mine: Vec<&(usize, u32, Option<u32>)> =
            train.iter().filter(|(_, l, _)| *l == class).collect();
        learner.begin_step(class);
        let start = Instant::now();
        for _ in 0..passes {
            for i in (1..mine.len()).rev() {
                let j = rng.random_range(0..=i);
                mine.swap(i, j);
            }
            for &&(clip, _, given) in &mine {
                learner.learn(clip, given)?;
                clips_learned += 1;
            }
        }
        learn_seconds += start.elapsed().as_secs_f64();
        let growth = learner.growth();
        let mut row = Vec::new();
        for c in 0..=class {
            let mut right = 0;
            let mut total = 0;
            for &(clip, l) in test.iter().filter(|(_, l)| *l == c) {
                total += 1;
                if learner.predict(clip)? == Some(l) {
                    right += 1;
                }
            }
            row.push(if total == 0 {
                0.0
            } else {
                right as f64 / total as f64
            });
        }
        seen_accuracy.push(row.iter().sum::<f64>() / row.len() as f64);
        matrix.push(row);
        let mut record = StepRecord {
            class,
            train_frames: mine
                .iter()
                .map(|(clip, _, _)| frame_counts.get(*clip).copied().unwrap_or(0))
                .sum(),
            growth,
            new_test_frames: 0,
            new_at_older_nodes: 0,
            new_labelled_other: 0,
        };
        for (k, &(clip, l)) in test.iter().enumerate() {
            if l != class {
                continue;
            }
            if let Some(t) = learner.trace(clip)? {
                traced = true;
                for f in &t.frames {
                    record.new_test_frames += 1;
                    record.new_at_older_nodes += usize::from(f.born < class);
                    record.new_labelled_other += usize::from(f.label != Some(class));
                }
                own[k] = Some(t);
            }
        }
        steps.push(record);
    }
    let diagnosis = if traced {
        Some(diagnose(&*learner, test, &own, classes, steps)?)
    } else {
        None
    };
    let metrics = metrics(&matrix);
    Ok(Run {
        matrix,
        seen_accuracy,
        metrics,
        learn_seconds,
        clips_learned,
        diagnosis,
    })
}
