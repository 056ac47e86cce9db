//! The predictive two-stream stack of the motion assessment (the chapter's Section 4; Parisi, Magg &
//! Wermter 2016): the layers `assess` reads its next-step predictions from.
//!
//! 1. Pose and motion (the difference of consecutive poses, from a sequence's second frame on), each
//!    normalised by its total spread ([`crate::config::Normalization::TotalSpread`]): one scale per stream, so the
//!    geometry inside a stream is kept and the assessor's feedback splits by joint.
//! 2. Layer 1: a GWR G^P on poses and a GWR G^M on motion.
//! 3. Omega_t = [w_P(b_P(t)), motion_weight * w_M(b_M(t))], the concatenated layer-1 BMU weights.
//! 4. Layer 2: a Gamma-GWR G^I on the Omega sequences (its context reset at each sequence's start); its
//!    contexts are what the next step is predicted from.
//! 5. Beside it, the pose-only Gamma-GWR of the IJCNN 2015 baseline, on the w_P sequences.
//!
//! Unlike [`crate::Hierarchy`], nothing here is labelled: the stack is trained on correct executions
//! only. Each network is initialised from all of its training rows and trained epoch by epoch over the
//! sequences in their order ([`train_unlabelled`]), with an optional convergence rule; every random
//! choice comes from the settings' seed, one `ChaCha8Rng` stream a network (1 G^P, 2 G^M, 3 G^I, 4 the
//! baseline).
//!
//! ```
//! use hierarchy::predictive::{PredictiveSettings, PredictiveStack};
//! use ndarray::Array2;
//!
//! // Two repetitions of a 2-D "movement" along a half circle.
//! let rep = |phase: f64| {
//!     Array2::from_shape_fn((30, 2), |(t, k)| {
//!         let a = t as f64 * 0.1 + phase;
//!         if k == 0 { a.cos() } else { a.sin() }
//!     })
//! };
//! let reps = [rep(0.0), rep(0.05)];
//! let views: Vec<_> = reps.iter().map(|r| r.view()).collect();
//! let trained = PredictiveStack::train(&PredictiveSettings::new(2, 7), &views, None)?;
//! assert_eq!(trained.omegas.len(), 2);
//! assert_eq!(trained.omegas[0].ncols(), 4); // pose and motion BMU weights
//! assert_eq!(trained.omegas[0].nrows(), 29); // from the second frame on
//! # Ok::<(), hierarchy::HierarchyError>(())
//! ```

use ndarray::{Array2, ArrayView2, Axis};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use som_core::{
    train_until, GammaGwr, GammaGwrParams, GrowingNetwork, Gwr, GwrParams, SequenceRef,
    TrainOptions,
};

use crate::error::{DataError, HierarchyError, Result};
use crate::normalize::Scaler;

/// A caller's request to stop a long training: asked between training steps; `true` stops it with
/// [`HierarchyError::Interrupted`].
pub type Stop<'a> = Option<&'a dyn Fn() -> bool>;

/// The settings of a [`PredictiveStack`].
#[derive(Debug, Clone, PartialEq)]
pub struct PredictiveSettings {
    /// G^P.
    pub pose: GwrParams,
    /// G^M.
    pub motion: GwrParams,
    /// G^I and the baseline network.
    pub integration: GammaGwrParams,
    /// The factor on the motion half of Omega.
    pub motion_weight: f64,
    /// Epochs of G^P and G^M.
    pub layer1_epochs: usize,
    /// Epochs of G^I and the baseline network.
    pub integration_epochs: usize,
    /// Stop a network's training early when an epoch lowers its online quantization error by less than
    /// this fraction of the previous epoch's ([`train_unlabelled`]); None: every epoch.
    pub convergence: Option<f64>,
    /// Seeds every network.
    pub seed: u64,
}

impl PredictiveSettings {
    /// The documented defaults of som-core's networks (G^I with K = 1), motion weight 1, 10 epochs of each
    /// layer, no convergence rule, for vectors of `dim` values.
    pub fn new(dim: usize, seed: u64) -> Self {
        let cap = 200.max(dim);
        PredictiveSettings {
            pose: GwrParams::new(cap),
            motion: GwrParams::new(cap),
            integration: GammaGwrParams::new(cap).context_depth(1),
            motion_weight: 1.0,
            layer1_epochs: 10,
            integration_epochs: 10,
            convergence: None,
            seed,
        }
    }
}

/// A trained stack: the two scalers and the four networks.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictiveStack {
    /// The pose stream's [`crate::config::Normalization::TotalSpread`] scaler.
    pub pose_scaler: Scaler,
    /// The motion stream's.
    pub motion_scaler: Scaler,
    /// G^P.
    pub pose: Gwr,
    /// G^M.
    pub motion: Gwr,
    /// G^I, on Omega.
    pub integration: GammaGwr,
    /// The baseline's Gamma-GWR, on w_P.
    pub baseline: GammaGwr,
}

/// What [`PredictiveStack::train`] returns: the stack, and the layer-2 inputs of the training sequences
/// (which the caller may want again, e.g. to store learned trajectories).
#[derive(Debug, Clone)]
pub struct TrainedStack {
    /// The stack.
    pub stack: PredictiveStack,
    /// Each training sequence's Omega rows (its frames from the second on).
    pub omegas: Vec<Array2<f64>>,
    /// Each training sequence's w_P rows (the same frames).
    pub pose_weights: Vec<Array2<f64>>,
}

impl PredictiveStack {
    /// Trains the stack on sequences of pose vectors (frames x dim, all of one dim): the scalers, then G^P
    /// and G^M, then G^I and the baseline network on the frozen layer 1. A sequence needs 2 frames to have
    /// a motion: shorter ones are left out (so [`TrainedStack::omegas`] has one entry per sequence of 2 or
    /// more frames, in order), and none of 2 frames is [`DataError::Empty`].
    pub fn train(
        settings: &PredictiveSettings,
        sequences: &[ArrayView2<'_, f64>],
        stop: Stop<'_>,
    ) -> Result<TrainedStack> {
        let dim = sequences.first().map_or(0, |s| s.ncols());
        if dim == 0 || sequences.iter().all(|s| s.nrows() < 2) {
            return Err(DataError::Empty.into());
        }
        for (i, s) in sequences.iter().enumerate() {
            if s.ncols() != dim {
                return Err(DataError::PoseDimension {
                    sequence: i,
                    expected: dim,
                    got: s.ncols(),
                }
                .into());
            }
        }
        let (pose_rows, motion_rows): (Vec<Array2<f64>>, Vec<Array2<f64>>) = sequences
            .iter()
            .filter(|s| s.nrows() >= 2)
            .map(|s| features::encode::pose_and_motion(*s))
            .unzip();
        let fit = |rows: &[Array2<f64>], stream: &'static str| {
            let all = stack(rows, dim);
            Scaler::fit_total_spread(
                dim,
                all.rows()
                    .into_iter()
                    .map(|r| r.to_slice().expect("standard layout")),
            )
            .map_err(|spread| HierarchyError::from(DataError::Degenerate { stream, spread }))
        };
        let pose_scaler = fit(&pose_rows, "pose")?;
        let motion_scaler = fit(&motion_rows, "motion")?;
        let pose_n: Vec<Array2<f64>> = pose_rows
            .iter()
            .map(|p| scale_rows(p.view(), &pose_scaler))
            .collect();
        let motion_n: Vec<Array2<f64>> = motion_rows
            .iter()
            .map(|m| scale_rows(m.view(), &motion_scaler))
            .collect();
        let layer1 = (settings.layer1_epochs, settings.convergence);
        let layer2 = (settings.integration_epochs, settings.convergence);
        let pose = train_gwr(&settings.pose, &pose_n, layer1, settings.seed, 1, stop)?;
        let motion = train_gwr(&settings.motion, &motion_n, layer1, settings.seed, 2, stop)?;
        let mut omegas = Vec::with_capacity(pose_n.len());
        let mut pose_weights = Vec::with_capacity(pose_n.len());
        let mut ps = GrowingNetwork::new_state(&pose);
        let mut ms = GrowingNetwork::new_state(&motion);
        for (p, m) in pose_n.iter().zip(&motion_n) {
            let mut omega = Array2::zeros((p.nrows(), 2 * dim));
            let mut wp = Array2::zeros((p.nrows(), dim));
            for t in 0..p.nrows() {
                let xp = p.row(t).to_vec();
                let xm = m.row(t).to_vec();
                let bp = GrowingNetwork::infer(&pose, &mut ps, &xp)
                    .map_err(|e| HierarchyError::network("pose", e))?
                    .node;
                let bm = GrowingNetwork::infer(&motion, &mut ms, &xm)
                    .map_err(|e| HierarchyError::network("motion", e))?
                    .node;
                let w = GrowingNetwork::weight(&pose, bp);
                let v = GrowingNetwork::weight(&motion, bm);
                for d in 0..dim {
                    omega[[t, d]] = w[d];
                    omega[[t, dim + d]] = settings.motion_weight * v[d];
                    wp[[t, d]] = w[d];
                }
            }
            omegas.push(omega);
            pose_weights.push(wp);
        }
        let integration = train_gamma(
            &settings.integration,
            &omegas,
            layer2,
            (settings.seed, 3, "integration"),
            stop,
        )?;
        let baseline = train_gamma(
            &settings.integration,
            &pose_weights,
            layer2,
            (settings.seed, 4, "baseline"),
            stop,
        )?;
        Ok(TrainedStack {
            stack: PredictiveStack {
                pose_scaler,
                motion_scaler,
                pose,
                motion,
                integration,
                baseline,
            },
            omegas,
            pose_weights,
        })
    }
}

/// Trains an initialised network on unlabelled sequences (the context resets at each sequence start):
/// `epochs` epochs, or fewer when `convergence` is a tolerance and an epoch lowers the online
/// quantization error (measured before each update, on the training rows) by less than that fraction of
/// the previous epoch's. Epoch by epoch, the same network as one run of all the epochs. `layer` names the
/// network in errors.
pub fn train_unlabelled<N: GrowingNetwork>(
    mut net: N,
    sequences: &[Array2<f64>],
    (epochs, convergence): (usize, Option<f64>),
    layer: &str,
    stop: Stop<'_>,
) -> Result<N> {
    let refs: Vec<SequenceRef<'_>> = sequences
        .iter()
        .map(|s| SequenceRef::unlabelled(s.view()))
        .collect();
    let options = TrainOptions {
        evaluate: false,
        finish: false,
        ..TrainOptions::epochs(1)
    };
    let mut interrupted = false;
    let mut previous: Option<f64> = None;
    for epoch in 1..=epochs {
        let report = train_until(&mut net, &refs, &options, &mut |_| {
            if stop.is_some_and(|f| f()) {
                interrupted = true;
                std::ops::ControlFlow::Break(())
            } else {
                std::ops::ControlFlow::Continue(())
            }
        })
        .map_err(|e| HierarchyError::network(layer, e))?;
        if interrupted {
            return Err(HierarchyError::Interrupted {
                layer: layer.to_string(),
                epoch,
            });
        }
        let qe = report.epochs.last().map(|e| e.online_quantization_error);
        if let (Some(tolerance), Some(before), Some(now)) = (convergence, previous, qe) {
            if before - now < tolerance * before {
                break;
            }
        }
        previous = qe;
    }
    net.finish_training();
    Ok(net)
}

/// `rows` scaled row by row.
pub fn scale_rows(rows: ArrayView2<'_, f64>, scaler: &Scaler) -> Array2<f64> {
    let mut out = Array2::zeros(rows.dim());
    let mut buf = vec![0.0; rows.ncols()];
    for (r, row) in rows.rows().into_iter().enumerate() {
        let x: Vec<f64> = row.to_vec();
        scaler.apply(&x, &mut buf);
        out.row_mut(r).assign(&ndarray::ArrayView1::from(&buf[..]));
    }
    out
}

fn stack(parts: &[Array2<f64>], dim: usize) -> Array2<f64> {
    let views: Vec<ArrayView2<'_, f64>> = parts.iter().map(|a| a.view()).collect();
    if views.is_empty() {
        return Array2::zeros((0, dim));
    }
    ndarray::concatenate(Axis(0), &views).unwrap_or_else(|_| Array2::zeros((0, dim)))
}

fn seeded(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

fn train_gwr(
    params: &GwrParams,
    sequences: &[Array2<f64>],
    epochs: (usize, Option<f64>),
    seed: u64,
    stream: u64,
    stop: Stop<'_>,
) -> Result<Gwr> {
    let layer = if stream == 1 { "pose" } else { "motion" };
    let all = stack(sequences, sequences.first().map_or(0, |s| s.ncols()));
    let net = Gwr::new(params.clone(), all.view(), &mut seeded(seed, stream))
        .map_err(|e| HierarchyError::network(layer, e))?;
    train_unlabelled(net, sequences, epochs, layer, stop)
}

fn train_gamma(
    params: &GammaGwrParams,
    sequences: &[Array2<f64>],
    epochs: (usize, Option<f64>),
    (seed, stream, layer): (u64, u64, &str),
    stop: Stop<'_>,
) -> Result<GammaGwr> {
    let all = stack(sequences, sequences.first().map_or(0, |s| s.ncols()));
    let net = GammaGwr::new(params.clone(), all.view(), &mut seeded(seed, stream))
        .map_err(|e| HierarchyError::network(layer, e))?;
    train_unlabelled(net, sequences, epochs, layer, stop)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Normalization;

    fn reps() -> Vec<Array2<f64>> {
        (0..3)
            .map(|r| {
                Array2::from_shape_fn((25, 3), |(t, k)| {
                    let a = t as f64 * 0.12 + r as f64 * 0.03;
                    [a.cos(), a.sin(), 0.2 * a][k]
                })
            })
            .collect()
    }

    #[test]
    fn training_is_deterministic_and_layer_two_sees_weighted_layer_one_weights() {
        let data = reps();
        let views: Vec<_> = data.iter().map(|r| r.view()).collect();
        let mut settings = PredictiveSettings::new(3, 11);
        settings.motion_weight = 0.5;
        let a = PredictiveStack::train(&settings, &views, None).unwrap();
        let b = PredictiveStack::train(&settings, &views, None).unwrap();
        assert_eq!(a.stack, b.stack);
        assert_eq!(a.stack.pose_scaler.method, Normalization::TotalSpread);
        // Every Omega row is a G^P weight beside half a G^M weight; w_P is its first half.
        let (omega, wp) = (&a.omegas[1], &a.pose_weights[1]);
        assert_eq!(omega.nrows(), 24);
        for t in 0..omega.nrows() {
            let o = omega.row(t).to_vec();
            assert_eq!(&o[..3], wp.row(t).to_vec().as_slice());
            let motion: Vec<f64> = o[3..].iter().map(|v| v / 0.5).collect();
            let found = (0..GrowingNetwork::node_count(&a.stack.motion)).any(|n| {
                GrowingNetwork::weight(&a.stack.motion, n)
                    .iter()
                    .zip(&motion)
                    .all(|(w, m)| (w - m).abs() < 1e-12)
            });
            assert!(found, "frame {t}: the motion half is not a G^M weight");
        }
    }

    #[test]
    fn still_data_short_data_and_a_stop_are_errors() {
        let still = vec![Array2::<f64>::ones((10, 3)); 2];
        let views: Vec<_> = still.iter().map(|r| r.view()).collect();
        let e = PredictiveStack::train(&PredictiveSettings::new(3, 1), &views, None).unwrap_err();
        assert!(matches!(
            e,
            HierarchyError::Data(DataError::Degenerate { stream: "pose", .. })
        ));
        let short = [Array2::<f64>::zeros((1, 3))];
        let views: Vec<_> = short.iter().map(|r| r.view()).collect();
        assert!(PredictiveStack::train(&PredictiveSettings::new(3, 1), &views, None).is_err());
        let data = reps();
        let views: Vec<_> = data.iter().map(|r| r.view()).collect();
        let stop: &dyn Fn() -> bool = &|| true;
        let e =
            PredictiveStack::train(&PredictiveSettings::new(3, 1), &views, Some(stop)).unwrap_err();
        assert!(matches!(e, HierarchyError::Interrupted { .. }), "{e}");
    }
}
