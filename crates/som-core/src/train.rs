//! Epoch training over a data set or a set of sequences, with per-epoch metrics and a progress callback.

use std::ops::ControlFlow;

use ndarray::ArrayView2;
use serde::{Deserialize, Serialize};

use crate::error::{check_row, DataError};
use crate::network::{contiguous, GrowingNetwork};

/// One training sequence: rows = consecutive samples, with optional per-row labels.
#[derive(Debug, Clone, Copy)]
pub struct SequenceRef<'a> {
    /// Samples, one a row.
    pub data: ArrayView2<'a, f64>,
    /// A label per row (None = unlabelled), or None for no labels at all.
    pub labels: Option<&'a [Option<u32>]>,
}

impl<'a> SequenceRef<'a> {
    /// An unlabelled sequence.
    pub fn unlabelled(data: ArrayView2<'a, f64>) -> Self {
        Self { data, labels: None }
    }
    /// A labelled sequence.
    pub fn labelled(data: ArrayView2<'a, f64>, labels: &'a [Option<u32>]) -> Self {
        Self {
            data,
            labels: Some(labels),
        }
    }
}

/// When the Gamma-GWR's training context returns to zero.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ContextReset {
    /// At the start of every sequence (a plain data set is one sequence: at each epoch start). Default.
    #[default]
    EachSequence,
    /// Never (the author's code).
    Never,
}

/// Options of [`train`].
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrainOptions {
    /// Number of epochs (passes over all sequences). Default 1.
    pub epochs: usize,
    /// Context reset policy. Default [`ContextReset::EachSequence`].
    pub reset: ContextReset,
    /// Compute the frozen quantization error over the training data after each epoch. Default true.
    pub evaluate: bool,
    /// Call [`TrainOptions::finish`]-time pruning (isolated nodes, per-epoch pruning) after the last epoch.
    /// Default true; false lets a caller continue training later as if uninterrupted.
    pub finish: bool,
}

impl Default for TrainOptions {
    fn default() -> Self {
        Self {
            epochs: 1,
            reset: ContextReset::EachSequence,
            evaluate: true,
            finish: true,
        }
    }
}

impl TrainOptions {
    /// `epochs` epochs, other options default.
    pub fn epochs(epochs: usize) -> Self {
        Self {
            epochs,
            ..Self::default()
        }
    }
}

/// The metrics of one epoch (algorithms.md section 5), taken after the epoch's end-of-epoch pruning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochMetrics {
    /// 1-based epoch number.
    pub epoch: usize,
    /// Nodes at the end of the epoch.
    pub nodes: usize,
    /// Edges at the end of the epoch.
    pub edges: usize,
    /// The peak node count so far.
    pub peak_nodes: usize,
    /// Mean `||x - w_b||` over the training data with the network frozen (NaN when not evaluated).
    pub quantization_error: f64,
    /// Mean `||x - w_b||` measured before each update during the epoch.
    pub online_quantization_error: f64,
    /// Mean BMU activity exp(-d_b) during the epoch.
    pub mean_activity: f64,
    /// Mean h_b at the start of each step (None for GNG).
    pub mean_habituation: Option<f64>,
    /// Nodes inserted during the epoch.
    pub insertions: usize,
    /// Nodes removed during the epoch (including end-of-epoch pruning).
    pub removals: usize,
    /// Edges removed during the epoch.
    pub edge_removals: usize,
}

/// Progress of a training run, handed to the callback.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    /// 1-based epoch.
    pub epoch: usize,
    /// Total epochs.
    pub epochs: usize,
    /// Samples processed in this epoch.
    pub samples: usize,
    /// Samples per epoch.
    pub samples_per_epoch: usize,
    /// Current node count.
    pub nodes: usize,
    /// `Some(n)` while the end-of-epoch frozen evaluation runs (`n` samples evaluated so far, called every
    /// [`PROGRESS_EVERY`] of them, so a stop is honoured there too); `None` while training.
    pub evaluated: Option<usize>,
}

/// The result of [`train`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// One entry per epoch.
    pub epochs: Vec<EpochMetrics>,
    /// Nodes removed by the end-of-training pruning.
    pub final_removals: usize,
    /// Samples processed in all.
    pub samples: u64,
}

/// How often (in samples) the progress callback is called.
pub const PROGRESS_EVERY: usize = 1024;

fn check_sequences(dim: usize, sequences: &[SequenceRef<'_>]) -> Result<usize, DataError> {
    let mut total = 0;
    let mut offset = 0;
    for seq in sequences {
        if let Some(l) = seq.labels {
            if l.len() != seq.data.nrows() {
                return Err(DataError::LabelCount {
                    rows: seq.data.nrows(),
                    labels: l.len(),
                });
            }
        }
        if seq.data.ncols() != dim {
            return Err(DataError::Dimension {
                row: offset,
                expected: dim,
                got: seq.data.ncols(),
            });
        }
        for (r, row) in seq.data.rows().into_iter().enumerate() {
            for (c, &v) in row.iter().enumerate() {
                crate::error::check_value(offset + r, c, v)?;
            }
        }
        offset += seq.data.nrows();
        total += seq.data.nrows();
    }
    if total == 0 {
        return Err(DataError::Empty);
    }
    Ok(total)
}

/// Trains `net` for `options.epochs` epochs over `sequences` in the given order, resetting the context
/// at each sequence start (unless told never to), and returns the per-epoch metrics. All data is checked
/// first, so a bad row leaves the network untouched.
pub fn train<N: GrowingNetwork + ?Sized>(
    net: &mut N,
    sequences: &[SequenceRef<'_>],
    options: &TrainOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<TrainReport, DataError> {
    train_until(net, sequences, options, &mut |p| {
        progress(p);
        ControlFlow::Continue(())
    })
}

/// [`train`] with a callback that can stop it (a user's interrupt): on `Break` training stops after the
/// current sample and returns the epochs completed so far (the epoch in progress is not reported, and
/// the end-of-training pruning is skipped), so the network holds every update made until then.
pub fn train_until<N: GrowingNetwork + ?Sized>(
    net: &mut N,
    sequences: &[SequenceRef<'_>],
    options: &TrainOptions,
    progress: &mut dyn FnMut(Progress) -> ControlFlow<()>,
) -> Result<TrainReport, DataError> {
    let per_epoch = check_sequences(net.dim(), sequences)?;
    let mut report = TrainReport::default();
    let mut row_buf = vec![0.0; net.dim()];
    let at = |epoch, samples, nodes| Progress {
        epoch,
        epochs: options.epochs,
        samples,
        samples_per_epoch: per_epoch,
        nodes,
        evaluated: None,
    };
    for epoch in 1..=options.epochs {
        let (mut qe, mut act, mut hab, mut hab_n) = (0.0, 0.0, 0.0, 0usize);
        let (mut ins, mut rem, mut erem, mut done) = (0, 0, 0, 0);
        for seq in sequences {
            if options.reset == ContextReset::EachSequence {
                net.reset_context();
            }
            for (r, row) in seq.data.rows().into_iter().enumerate() {
                let x = contiguous(row, &mut row_buf);
                let label = seq.labels.and_then(|l| l[r]);
                let step = net.partial_fit(x, label)?;
                qe += step.quantization_error;
                act += step.activity;
                if let Some(h) = step.habituation {
                    hab += h;
                    hab_n += 1;
                }
                ins += step.inserted.is_some() as usize;
                rem += step.removed_nodes;
                erem += step.removed_edges;
                done += 1;
                if done % PROGRESS_EVERY == 0
                    && progress(at(epoch, done, net.node_count())).is_break()
                {
                    return Ok(report);
                }
            }
        }
        let end = net.end_epoch();
        erem += end.edges;
        rem += end.nodes;
        let quantization_error = if options.evaluate {
            let here = at(epoch, done, net.node_count());
            match frozen_error_until(net, sequences, &mut |n| {
                progress(Progress {
                    evaluated: Some(n),
                    ..here
                })
            })? {
                Some(e) => e,
                None => return Ok(report),
            }
        } else {
            f64::NAN
        };
        report.epochs.push(EpochMetrics {
            epoch,
            nodes: net.node_count(),
            edges: net.edge_count(),
            peak_nodes: net.peak_nodes(),
            quantization_error,
            online_quantization_error: qe / done as f64,
            mean_activity: act / done as f64,
            mean_habituation: (hab_n > 0).then(|| hab / hab_n as f64),
            insertions: ins,
            removals: rem,
            edge_removals: erem,
        });
        report.samples += done as u64;
        if progress(at(epoch, done, net.node_count())).is_break() {
            return Ok(report);
        }
    }
    if options.finish {
        report.final_removals = net.finish_training().nodes;
    }
    Ok(report)
}

/// Mean frozen `||x - w_b||` over all sequences, each read from a zero context.
pub fn frozen_error<N: GrowingNetwork + ?Sized>(
    net: &N,
    sequences: &[SequenceRef<'_>],
) -> Result<f64, DataError> {
    frozen_error_until(net, sequences, &mut |_| ControlFlow::Continue(()))
        .map(|e| e.expect("never stopped"))
}

/// [`frozen_error`] that calls `poll` with the samples evaluated so far every [`PROGRESS_EVERY`] samples
/// and returns `Ok(None)` when it answers `Break` (the same sums, so the same value when it never does).
fn frozen_error_until<N: GrowingNetwork + ?Sized>(
    net: &N,
    sequences: &[SequenceRef<'_>],
    poll: &mut dyn FnMut(usize) -> ControlFlow<()>,
) -> Result<Option<f64>, DataError> {
    let mut total = 0.0;
    let mut count = 0usize;
    let mut row_buf = vec![0.0; net.dim()];
    for seq in sequences {
        let mut state = net.new_state();
        for (r, row) in seq.data.rows().into_iter().enumerate() {
            let x = contiguous(row, &mut row_buf);
            check_row(r, x, net.dim())?;
            total += net.infer(&mut state, x)?.quantization_error;
            count += 1;
            if count % PROGRESS_EVERY == 0 && poll(count).is_break() {
                return Ok(None);
            }
        }
    }
    if count == 0 {
        return Err(DataError::Empty);
    }
    Ok(Some(total / count as f64))
}

/// Checks one row against a network's dimension (for callers that feed rows themselves).
pub fn check_sample<N: GrowingNetwork + ?Sized>(
    net: &N,
    row: usize,
    x: &[f64],
) -> Result<(), DataError> {
    check_row(row, x, net.dim())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{GwrParams, NetworkParams};
    use rand::SeedableRng;

    #[test]
    fn train_until_stops_at_a_break_and_keeps_the_updates() {
        let data = ndarray::Array2::from_shape_fn((3000, 2), |(r, c)| {
            ((r * 7 + c * 3) % 101) as f64 / 100.0
        });
        let build = || {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
            NetworkParams::Gwr(GwrParams::new(50))
                .build(data.view(), &mut rng)
                .unwrap()
        };
        let seq = [SequenceRef::unlabelled(data.view())];
        let options = TrainOptions::epochs(3);
        let mut whole = build();
        let full = train(&mut whole, &seq, &options, &mut |_| {}).unwrap();
        assert_eq!(full.epochs.len(), 3);
        let mut stopped = build();
        let mut calls = 0;
        let part = train_until(&mut stopped, &seq, &options, &mut |p| {
            calls += 1;
            if p.epoch == 2 && p.evaluated.is_none() && p.samples >= 2048 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap();
        // Epoch 1 reports twice (1024, 2048), twice in its evaluation and once at its end; epoch 2 breaks
        // at 2048.
        assert_eq!(calls, 7);
        assert_eq!(part.epochs, full.epochs[..1]);
        assert_eq!(part.samples, 3000);
        assert!(stopped.node_count() > 0);
    }

    #[test]
    fn a_stop_during_the_frozen_evaluation_ends_training_there() {
        let data = ndarray::Array2::from_shape_fn((3000, 2), |(r, c)| {
            ((r * 7 + c * 3) % 101) as f64 / 100.0
        });
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut net = NetworkParams::Gwr(GwrParams::new(50))
            .build(data.view(), &mut rng)
            .unwrap();
        let seq = [SequenceRef::unlabelled(data.view())];
        let mut seen = Vec::new();
        let report = train_until(&mut net, &seq, &TrainOptions::epochs(3), &mut |p| {
            seen.push(p.evaluated);
            if p.evaluated == Some(1024) {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap();
        assert_eq!(seen, [None, None, Some(1024)]);
        assert!(report.epochs.is_empty());
        // Uninterrupted, the same evaluation gives the plain frozen error.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut net = NetworkParams::Gwr(GwrParams::new(50))
            .build(data.view(), &mut rng)
            .unwrap();
        let report = train(&mut net, &seq, &TrainOptions::epochs(1), &mut |_| {}).unwrap();
        let again = frozen_error(&net, &seq).unwrap();
        assert_eq!(report.epochs[0].quantization_error, again);
    }
}
