//! `continual`: class-incremental learning without revisiting old data (the chapter's Section 5).
//!
//! Classes arrive one at a time; a model sees the training clips of class i (several passes) and never
//! sees them again. After each step every class seen so far is tested: `R[i][j]` is the accuracy on the
//! test clips of class j after step i. Reported: the average accuracy after the last step
//! `ACC = mean_j R[T-1][j]`, backward transfer `BWT = mean_{j<T-1} (R[T-1][j] - R[j][j])` (Lopez-Paz &
//! Ranzato 2017) and forgetting `F = mean_{j<T-1} max_{l<T-1} (R[l][j] - R[T-1][j])` (Chaudhry et al. 2018).
//!
//! Models:
//! - **Skeletons, growing**: a two-layer GWR model written here (the hierarchy crate's architectures A and
//!   B train in batch only, with no call that learns one sequence at a time): layer 1 a GWR on each frame's
//!   pose-motion vector, layer 2 a Gamma-GWR (K = 2) on the sequence of layer-1 BMU weights that counts the
//!   labels. A clip's label is the majority of its frames' layer-2 BMU labels.
//! - **Images, growing**: `hierarchy::deep::DeepModel::learn_sequence` on the rendered silhouettes.
//! - **Baseline**: `crate::baseline::Softmax` (multinomial logistic regression, SGD) on the same per-frame
//!   features (for images: the deep model's pooled STS inputs as its patch layers give them at that
//!   step), trained the same sequential way; a clip's label is the majority of its frames'.
//!
//! Labels: 0%, 25% or 50% of the training clips have their label missing (the growing model learns from
//! them without counting; the softmax cannot use them) or wrong (replaced by another class drawn
//! uniformly).

use std::time::Instant;

use anyhow::Result;
use features::encode::{hip_relative, PoseScaling};
use hierarchy::deep::{DeepConfig, DeepModel};
use ndarray::{Array2, Array3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::json;
use som_core::{GammaGwr, GammaGwrParams, GrowingNetwork, Gwr, GwrParams, Network};

use super::deep::{clip_sets, protocol_config, render_all, ClipSet};
use super::{markdown_table, Context, Outcome, SummaryRow};
use crate::baseline::Softmax;
use crate::plot::{line_panels, Panel, Series, PALETTE};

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

/// The two-layer GWR model for skeleton features, learning one sequence at a time.
#[derive(Debug, Clone)]
pub struct TwoLayerGwr {
    layer1: Option<Network>,
    layer2: Option<Network>,
    params1: GwrParams,
    params2: GammaGwrParams,
    passes: usize,
    seed: u64,
    learned: u64,
}

impl TwoLayerGwr {
    /// Layer 1: GWR, a_T 0.9 on RMS distance, 300 nodes; layer 2: Gamma-GWR K = 2, a_T 0.92, 1500 nodes;
    /// `passes` over each sequence.
    pub fn new(seed: u64, passes: usize) -> Self {
        Self {
            layer1: None,
            layer2: None,
            params1: GwrParams::new(300).activity_threshold(0.9),
            params2: GammaGwrParams::from_gwr(GwrParams::new(1500).activity_threshold(0.92), 2),
            passes,
            seed,
            learned: 0,
        }
    }

    fn layer1_weights(net: &Network, x: &Array2<f64>) -> Result<Array2<f64>> {
        let bmus = som_core::bmu_batch(net, x.view())?;
        let d = net.dim();
        let mut out = Array2::zeros((x.nrows(), d));
        for (r, (node, _)) in bmus.into_iter().enumerate() {
            out.row_mut(r)
                .iter_mut()
                .zip(net.weight(node))
                .for_each(|(o, w)| *o = *w);
        }
        Ok(out)
    }

    /// Learns one clip's per-frame features.
    pub fn learn(&mut self, x: &Array2<f64>, label: Option<u32>) -> Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(self.learned);
        self.learned += 1;
        if self.layer1.is_none() {
            self.layer1 = Some(Network::Gwr(Gwr::new(
                self.params1.clone(),
                x.view(),
                &mut rng,
            )?));
        }
        if let Some(l1) = self.layer1.as_mut() {
            for _ in 0..self.passes {
                for row in x.rows() {
                    l1.partial_fit(&row.to_vec(), None)?;
                }
            }
        }
        let Some(l1) = self.layer1.as_ref() else {
            return Ok(());
        };
        let h = Self::layer1_weights(l1, x)?;
        if self.layer2.is_none() {
            self.layer2 = Some(Network::GammaGwr(GammaGwr::new(
                self.params2.clone(),
                h.view(),
                &mut rng,
            )?));
        }
        if let Some(l2) = self.layer2.as_mut() {
            for _ in 0..self.passes {
                l2.reset_context();
                for row in h.rows() {
                    l2.partial_fit(&row.to_vec(), label)?;
                }
            }
        }
        Ok(())
    }

    /// The majority of the frames' layer-2 labels.
    pub fn predict(&self, x: &Array2<f64>) -> Result<Option<u32>> {
        let (Some(l1), Some(l2)) = (self.layer1.as_ref(), self.layer2.as_ref()) else {
            return Ok(None);
        };
        let h = Self::layer1_weights(l1, x)?;
        let bmus = l2.bmu_sequence(h.view())?;
        Ok(majority(
            bmus.iter().filter_map(|b| l2.labels().predict(b.node)),
        ))
    }

    /// Node counts of both layers.
    pub fn nodes(&self) -> (usize, usize) {
        (
            self.layer1.as_ref().map_or(0, GrowingNetwork::node_count),
            self.layer2.as_ref().map_or(0, GrowingNetwork::node_count),
        )
    }
}

fn majority(labels: impl Iterator<Item = u32>) -> Option<u32> {
    let mut counts: Vec<usize> = Vec::new();
    for l in labels {
        if counts.len() <= l as usize {
            counts.resize(l as usize + 1, 0);
        }
        counts[l as usize] += 1;
    }
    let mut best: Option<(usize, usize)> = None;
    for (l, &c) in counts.iter().enumerate() {
        if c > 0 && best.is_none_or(|(_, b)| c > b) {
            best = Some((l, c));
        }
    }
    best.map(|(l, _)| l as u32)
}

fn softmax_predict(model: &Softmax, x: &Array2<f64>) -> Option<u32> {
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
    fn name(self) -> String {
        match self {
            Noise::Clean => "labels clean".into(),
            Noise::Missing(p) => format!("{:.0}% labels missing", 100.0 * p),
            Noise::Wrong(p) => format!("{:.0}% labels wrong", 100.0 * p),
        }
    }

    /// The training labels: `None` = missing.
    fn apply(self, labels: &[u32], classes: usize, seed: u64) -> Vec<Option<u32>> {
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

/// A model under the protocol: learns a clip, predicts a clip (by index into the set's clips).
trait Learner {
    fn learn(&mut self, clip: usize, label: Option<u32>) -> Result<()>;
    fn predict(&self, clip: usize) -> Result<Option<u32>>;
}

struct SkeletonGrowing<'a> {
    features: &'a [Array2<f64>],
    model: TwoLayerGwr,
}

impl Learner for SkeletonGrowing<'_> {
    fn learn(&mut self, clip: usize, label: Option<u32>) -> Result<()> {
        self.model.learn(&self.features[clip], label)
    }
    fn predict(&self, clip: usize) -> Result<Option<u32>> {
        self.model.predict(&self.features[clip])
    }
}

struct SoftmaxOn<'a> {
    features: &'a [Array2<f64>],
    model: Softmax,
    epochs: usize,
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

/// The deep model and, beside it, a softmax on the deep model's current features.
struct DeepLearner<'a> {
    frames: &'a [Array3<f64>],
    model: DeepModel,
}

impl Learner for DeepLearner<'_> {
    fn learn(&mut self, clip: usize, label: Option<u32>) -> Result<()> {
        self.model.learn_sequence(self.frames[clip].view(), label)?;
        Ok(())
    }
    fn predict(&self, clip: usize) -> Result<Option<u32>> {
        Ok(self.model.predict_sequence(self.frames[clip].view())?.label)
    }
}

/// A softmax on the features of a deep model that itself learns in the same order (the features are
/// taken from the deep model as it is when the clip is learned or tested).
struct DeepSoftmax<'a> {
    frames: &'a [Array3<f64>],
    features: DeepModel,
    model: Softmax,
    epochs: usize,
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
}

/// Runs the protocol for one learner: classes in id order; each class's training clips shuffled and
/// learned `passes` times over (the learner's own passes come on top); tests after each step.
fn run_incremental(
    learner: &mut dyn Learner,
    train: &[(usize, u32, Option<u32>)],
    test: &[(usize, u32)],
    classes: usize,
    passes: usize,
    seed: u64,
) -> Result<Run> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut matrix = Vec::new();
    let mut seen_accuracy = Vec::new();
    let mut learn_seconds = 0.0;
    let mut clips_learned = 0;
    for class in 0..classes as u32 {
        let mut mine: Vec<&(usize, u32, Option<u32>)> =
            train.iter().filter(|(_, l, _)| *l == class).collect();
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
    }
    let metrics = metrics(&matrix);
    Ok(Run {
        matrix,
        seen_accuracy,
        metrics,
        learn_seconds,
        clips_learned,
    })
}

fn matrix_table(run: &Run, classes: &[String]) -> String {
    let header: Vec<String> = std::iter::once("after step".to_string())
        .chain((0..classes.len()).map(|j| format!("c{j}")))
        .collect();
    let rows: Vec<Vec<String>> = run
        .matrix
        .iter()
        .enumerate()
        .map(|(i, row)| {
            std::iter::once(format!("{i} (+{})", classes[i]))
                .chain(
                    (0..classes.len())
                        .map(|j| row.get(j).map_or(String::new(), |v| format!("{:.2}", v))),
                )
                .collect()
        })
        .collect();
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    markdown_table(&h, &rows)
}

const NOISES: [Noise; 5] = [
    Noise::Clean,
    Noise::Missing(0.25),
    Noise::Missing(0.5),
    Noise::Wrong(0.25),
    Noise::Wrong(0.5),
];

struct Track {
    data: String,
    model: String,
    noise: Noise,
    run: Run,
}

/// Runs the protocol.
pub fn run(ctx: &Context) -> Result<Outcome> {
    let passes = 2;
    let mut tracks: Vec<Track> = Vec::new();
    let mut md_data = String::new();
    let deep_config: DeepConfig = protocol_config(ctx);
    let mut sets: Vec<ClipSet> = clip_sets(ctx)?;
    if ctx.quick {
        // A smoke test: the first data set, its first 6 classes, three label conditions, the deep model
        // with clean labels only.
        sets.truncate(1);
        for set in &mut sets {
            set.classes.truncate(6);
            set.clips.retain(|c| c.label < 6);
            set.source.push_str(" (quick: the first 6 classes)");
        }
    }
    let noises: Vec<Noise> = if ctx.quick {
        vec![Noise::Clean, Noise::Missing(0.5), Noise::Wrong(0.5)]
    } else {
        NOISES.to_vec()
    };
    for set in &sets {
        md_data.push_str(&format!(
            "- {}: {}. Split: {}.\n",
            set.name, set.source, set.split
        ));
        let labels: Vec<u32> = set.clips.iter().map(|c| c.label).collect();
        let train_idx: Vec<usize> = (0..set.clips.len())
            .filter(|&i| !set.clips[i].test)
            .collect();
        let test: Vec<(usize, u32)> = (0..set.clips.len())
            .filter(|&i| set.clips[i].test)
            .map(|i| (i, labels[i]))
            .collect();
        let classes = set.classes.len();
        let features: Vec<Array2<f64>> = set
            .clips
            .iter()
            .map(|c| pose_motion(&c.skeleton))
            .collect::<Result<_>>()?;
        let frames = render_all(set, deep_config.width, deep_config.height)?;
        for &noise in &noises {
            let given = noise.apply(
                &train_idx.iter().map(|&i| labels[i]).collect::<Vec<_>>(),
                classes,
                ctx.seed,
            );
            let train: Vec<(usize, u32, Option<u32>)> = train_idx
                .iter()
                .zip(&given)
                .map(|(&i, g)| (i, labels[i], *g))
                .collect();
            ctx.say(format!("{} {}", set.name, noise.name()));
            let mut growing = SkeletonGrowing {
                features: &features,
                model: TwoLayerGwr::new(ctx.seed, 2),
            };
            let run = run_incremental(&mut growing, &train, &test, classes, passes, ctx.seed)?;
            tracks.push(Track {
                data: format!("{} skeletons", set.name),
                model: "two-layer GWR".into(),
                noise,
                run,
            });
            let mut soft = SoftmaxOn {
                features: &features,
                model: Softmax::new(features[0].ncols(), 0.5, 0.0),
                epochs: 2,
            };
            let run = run_incremental(&mut soft, &train, &test, classes, passes, ctx.seed)?;
            tracks.push(Track {
                data: format!("{} skeletons", set.name),
                model: "softmax (SGD)".into(),
                noise,
                run,
            });
            if ctx.quick && noise != Noise::Clean {
                continue;
            }
            let mut deep = DeepLearner {
                frames: &frames,
                model: DeepModel::new(deep_config.clone())?,
            };
            let run = run_incremental(&mut deep, &train, &test, classes, passes, ctx.seed)?;
            tracks.push(Track {
                data: format!("{} silhouettes", set.name),
                model: "deep GWR hierarchy".into(),
                noise,
                run,
            });
            if noise == Noise::Clean {
                let mut ds = DeepSoftmax {
                    frames: &frames,
                    features: DeepModel::new(deep_config.clone())?,
                    model: Softmax::new(1, 0.5, 0.0),
                    epochs: 2,
                };
                let run = run_incremental(&mut ds, &train, &test, classes, passes, ctx.seed)?;
                tracks.push(Track {
                    data: format!("{} silhouettes", set.name),
                    model: "softmax (SGD) on deep features".into(),
                    noise,
                    run,
                });
            }
        }
    }
    write_results(ctx, &sets, &tracks, &md_data, &deep_config, passes)
}

fn write_results(
    ctx: &Context,
    sets: &[ClipSet],
    tracks: &[Track],
    md_data: &str,
    deep_config: &DeepConfig,
    passes: usize,
) -> Result<Outcome> {
    let real = sets.iter().all(|s| s.real);
    let mut summary = Vec::new();
    let mut table = Vec::new();
    for t in tracks {
        let m = t.run.metrics;
        table.push(vec![
            t.data.clone(),
            t.model.clone(),
            t.noise.name(),
            format!("{:.1}%", 100.0 * m.accuracy),
            format!("{:+.3}", m.backward_transfer),
            format!("{:.3}", m.forgetting),
            format!(
                "{:.0}",
                t.run.clips_learned as f64 / (t.run.learn_seconds / 60.0).max(1e-9)
            ),
        ]);
        if t.noise == Noise::Clean {
            let data = if real && t.data.ends_with("silhouettes") {
                format!("{} rendered from real skeletons", t.data)
            } else if real {
                format!("{} (real)", t.data)
            } else {
                format!("synthetic {}", t.data)
            };
            summary.push(SummaryRow {
                protocol: "continual".into(),
                measure: format!("{}, {}: ACC / BWT / forgetting", t.data, t.model),
                chapter: "deep self-organization mitigates catastrophic forgetting (no numbers)"
                    .into(),
                ours: format!(
                    "{:.1}% / {:+.3} / {:.3}",
                    100.0 * m.accuracy,
                    m.backward_transfer,
                    m.forgetting
                ),
                data,
            });
        }
    }
    let mut panels = Vec::new();
    let data_names: Vec<String> = {
        let mut unique: Vec<String> = Vec::new();
        for t in tracks {
            if !unique.contains(&t.data) {
                unique.push(t.data.clone());
            }
        }
        unique
    };
    for d in &data_names {
        let series: Vec<Series> = tracks
            .iter()
            .filter(|t| &t.data == d && (t.noise == Noise::Clean || t.noise == Noise::Missing(0.5)))
            .enumerate()
            .map(|(k, t)| Series {
                name: format!("{}, {}", t.model, t.noise.name()),
                points: t
                    .run
                    .seen_accuracy
                    .iter()
                    .enumerate()
                    .map(|(i, a)| ((i + 1) as f64, *a))
                    .collect(),
                color: PALETTE[k % PALETTE.len()],
            })
            .collect();
        panels.push(Panel {
            title: d.clone(),
            x_label: "classes learned".into(),
            y_label: "mean accuracy on seen classes".into(),
            series,
        });
    }
    let png = "continual.png";
    line_panels(
        &ctx.out_dir.join(png),
        "Class-incremental learning: accuracy on the classes seen so far",
        &panels,
        (520 * panels.len().max(1)) as u32,
        480,
    )?;
    let mut matrices = String::new();
    for t in tracks.iter().filter(|t| t.noise == Noise::Clean) {
        let set = sets
            .iter()
            .find(|s| t.data.starts_with(&s.name))
            .map(|s| s.classes.clone())
            .unwrap_or_default();
        matrices.push_str(&format!(
            "### {}, {}\n\nClasses: {}.\n\n{}\n",
            t.data,
            t.model,
            set.iter()
                .enumerate()
                .map(|(j, c)| format!("c{j} {c}"))
                .collect::<Vec<_>>()
                .join(", "),
            matrix_table(&t.run, &set)
        ));
    }
    let md = format!(
        "# continual: learning one class at a time without revisiting old data\n\n\
         Command: `{cmd}` (also run by `cargo xtask reproduce-paper`). Seed {seed}.\n\n\
         Data{synthetic}:\n{md_data}\n\
         Silhouettes are **rendered from the real skeleton recordings** (front view, 180 x 144, downscaled to \
         {w} x {h}), not filmed.\n\n\
         Protocol: the classes arrive in id order; each class's training clips are shuffled and learned \
         {passes} times over, then never seen again. After each step every seen class is tested. R[i][j] is \
         the accuracy on class j after learning class i; ACC the mean over all classes after the last step; \
         BWT = mean over j < T-1 of R[T-1][j] - R[j][j] (Lopez-Paz & Ranzato 2017); forgetting = mean over \
         j < T-1 of the best earlier R[l][j] minus R[T-1][j] (Chaudhry et al. 2018).\n\n\
         Models:\n\
         - two-layer GWR (skeletons; written in this protocol because the hierarchy crate's architectures A \
         and B train in batch only): layer 1 GWR (a_T 0.9 on RMS distance, 300 nodes) on each frame's \
         hip-relative pose (torso-length units) and {gain} x its motion; layer 2 Gamma-GWR (K = 2, a_T 0.92, \
         1500 nodes) on the layer-1 BMU weights, counting labels. 2 passes of each network over each clip.\n\
         - deep GWR hierarchy (silhouettes): `hierarchy::deep::DeepModel::learn_sequence`, architecture below.\n\
         - softmax (SGD): multinomial logistic regression, learning rate 0.5, no weight decay, 2 epochs over \
         each clip's frames, on the same per-frame vectors (skeletons), or on the pooled STS inputs of a \
         deep hierarchy learning the same clips in the same order without labels (silhouettes). It cannot \
         use unlabelled clips.\n\
         - A clip's label is the majority of its frames' labels, for every model.\n\n\
         Labels missing: the growing networks learn from the clip without counting its label. Labels wrong: \
         replaced by another class drawn uniformly. Parameters were chosen on training data of the \
         synthetic generator, not on the test clips.\n\n\
         ![accuracy over steps]({png})\n\n\
         ## Summary\n\n{table}\n\
         Clips/min: training clips learned per minute of learning wall time (release, one thread).\n\n\
         ## Accuracy matrices (labels clean)\n\n{matrices}\n\
         ## Deep architecture\n\n```toml\n{config}```\n",
        cmd = ctx.command("continual"),
        seed = ctx.seed,
        synthetic = if real { "" } else { " (SYNTHETIC: SOM_DATASETS has no cad60 or ui-prmd)" },
        w = deep_config.width,
        h = deep_config.height,
        gain = MOTION_GAIN,
        table = markdown_table(
            &["data", "model", "labels", "ACC", "BWT", "forgetting", "clips/min"],
            &table
        ),
        config = deep_config.to_toml_string().unwrap_or_default(),
    );
    std::fs::write(ctx.out_dir.join("continual.md"), md)?;
    let metrics: Vec<_> = tracks
        .iter()
        .map(|t| json!({"data": t.data, "model": t.model, "labels": t.noise.name(), "run": t.run}))
        .collect();
    Ok(Outcome {
        rows: summary,
        files: vec!["continual.md".into(), png.into()],
        metrics: json!(metrics),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_follow_the_definitions() {
        let r = vec![vec![1.0], vec![0.5, 0.8], vec![0.25, 0.6, 0.9]];
        let m = metrics(&r);
        assert!((m.accuracy - (0.25 + 0.6 + 0.9) / 3.0).abs() < 1e-12);
        assert!((m.backward_transfer - ((0.25 - 1.0) + (0.6 - 0.8)) / 2.0).abs() < 1e-12);
        assert!((m.forgetting - ((1.0 - 0.25) + (0.8 - 0.6)) / 2.0).abs() < 1e-12);
    }

    /// Easy synthetic features: 4 classes, each a cluster of 6-dimensional frames with its own centre.
    fn easy() -> (Vec<Array2<f64>>, Vec<u32>) {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut xs = Vec::new();
        let mut ys = Vec::new();
        for i in 0..32 {
            let class = (i % 4) as u32;
            xs.push(Array2::from_shape_fn((12, 6), |(t, d)| {
                let centre = if d == class as usize { 0.8 } else { 0.1 };
                centre + 0.02 * (t as f64 * 0.3).sin() + 0.03 * rng.random::<f64>()
            }));
            ys.push(class);
        }
        (xs, ys)
    }

    #[test]
    fn the_growing_model_keeps_old_classes_and_the_softmax_forgets() {
        let (xs, ys) = easy();
        let train: Vec<(usize, u32, Option<u32>)> =
            (0..24).map(|i| (i, ys[i], Some(ys[i]))).collect();
        let test: Vec<(usize, u32)> = (24..32).map(|i| (i, ys[i])).collect();
        let mut growing = SkeletonGrowing {
            features: &xs,
            model: TwoLayerGwr::new(1, 2),
        };
        let g = run_incremental(&mut growing, &train, &test, 4, 2, 1).unwrap();
        let mut soft = SoftmaxOn {
            features: &xs,
            model: Softmax::new(6, 0.5, 0.0),
            epochs: 2,
        };
        let s = run_incremental(&mut soft, &train, &test, 4, 2, 1).unwrap();
        assert!(g.metrics.accuracy > 0.9, "growing ACC {:?}", g.metrics);
        assert!(
            g.metrics.backward_transfer > -0.1,
            "growing {:?}",
            g.metrics
        );
        assert!(
            s.metrics.backward_transfer < -0.5,
            "softmax {:?}",
            s.metrics
        );
        // Each class is learned when it arrives.
        assert!(s.matrix.iter().enumerate().all(|(i, row)| row[i] > 0.9));
    }

    #[test]
    fn label_noise_hits_the_requested_share() {
        let labels: Vec<u32> = (0..400).map(|i| i % 4).collect();
        let missing = Noise::Missing(0.25).apply(&labels, 4, 1);
        let share = missing.iter().filter(|l| l.is_none()).count() as f64 / 400.0;
        assert!((share - 0.25).abs() < 0.06, "{share}");
        let wrong = Noise::Wrong(0.5).apply(&labels, 4, 1);
        let share = wrong
            .iter()
            .zip(&labels)
            .filter(|(g, l)| **g != Some(**l))
            .count() as f64
            / 400.0;
        assert!((share - 0.5).abs() < 0.07, "{share}");
        assert!(wrong.iter().all(|g| g.is_some_and(|l| l < 4)));
        assert_eq!(Noise::Clean.apply(&labels, 4, 1)[5], Some(1));
    }
}
