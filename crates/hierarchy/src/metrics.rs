//! Classification metrics: confusion matrix, precision, recall and F1 per class and macro-averaged (the
//! measures of the recognition protocols and of [`crate::select`]'s model selection).
//!
//! # Metric names (as written to JSON)
//! - `accuracy`: correct / all counted samples.
//! - per class (`per_class[]`): `class`, `support` (true samples), `predicted` (samples predicted as it),
//!   `precision` = TP / predicted (0 when never predicted), `recall` = TP / support, `f1` = 2PR / (P + R)
//!   (0 when P + R = 0).
//! - `precision_macro`, `recall_macro`, `f1_macro`: means over the classes with support > 0 (a class
//!   absent from the test set is left out of every mean, so a missing recording does not count as 0).
//! - `f_score`: 2 P R / (P + R) of `precision_macro` and `recall_macro`, the F-score the chapter quotes
//!   (its 91.9 / 90.2 / 91 fit this, not the mean of per-class F1).
//! - A sample predicted as nothing (`None`) counts against its class's recall and no class's precision.

use serde::{Deserialize, Serialize};

/// Counts of (true class, predicted class).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConfusionMatrix {
    /// Class names, index = class id.
    pub classes: Vec<String>,
    /// `counts[truth][predicted]`.
    pub counts: Vec<Vec<u64>>,
    /// Per true class: samples predicted as nothing.
    pub unassigned: Vec<u64>,
}

/// The metrics of one class.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassMetrics {
    /// Class name.
    pub class: String,
    /// True samples.
    pub support: u64,
    /// Samples predicted as this class.
    pub predicted: u64,
    /// TP / predicted.
    pub precision: f64,
    /// TP / support.
    pub recall: f64,
    /// Harmonic mean of precision and recall.
    pub f1: f64,
}

/// All metrics of a confusion matrix.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Correct / counted.
    pub accuracy: f64,
    /// Mean precision over classes with support.
    pub precision_macro: f64,
    /// Mean recall over classes with support.
    pub recall_macro: f64,
    /// Mean per-class F1 over classes with support.
    pub f1_macro: f64,
    /// 2PR/(P+R) of the macro precision and recall (the chapter's F-score).
    pub f_score: f64,
    /// Samples counted.
    pub samples: u64,
    /// Per class, in class order.
    pub per_class: Vec<ClassMetrics>,
}

fn harmonic(p: f64, r: f64) -> f64 {
    if p + r > 0.0 {
        2.0 * p * r / (p + r)
    } else {
        0.0
    }
}

impl ConfusionMatrix {
    /// An empty matrix over the classes.
    pub fn new(classes: &[String]) -> Self {
        let n = classes.len();
        ConfusionMatrix {
            classes: classes.to_vec(),
            counts: vec![vec![0; n]; n],
            unassigned: vec![0; n],
        }
    }

    /// Counts one sample (`truth` must be a class id; a prediction outside the classes counts as none).
    pub fn add(&mut self, truth: u32, predicted: Option<u32>) {
        let n = self.classes.len();
        let t = truth as usize;
        if t >= n {
            return;
        }
        match predicted {
            Some(p) if (p as usize) < n => self.counts[t][p as usize] += 1,
            _ => self.unassigned[t] += 1,
        }
    }

    /// Adds another matrix over the same classes.
    pub fn merge(&mut self, other: &ConfusionMatrix) {
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
        for (a, b) in self.unassigned.iter_mut().zip(&other.unassigned) {
            *a += b;
        }
    }

    /// The metrics.
    pub fn metrics(&self) -> Metrics {
        let n = self.classes.len();
        let mut per_class = Vec::with_capacity(n);
        let (mut correct, mut samples) = (0u64, 0u64);
        for c in 0..n {
            let tp = self.counts[c][c];
            let support = self.counts[c].iter().sum::<u64>() + self.unassigned[c];
            let predicted = (0..n).map(|t| self.counts[t][c]).sum::<u64>();
            correct += tp;
            samples += support;
            let precision = if predicted > 0 {
                tp as f64 / predicted as f64
            } else {
                0.0
            };
            let recall = if support > 0 {
                tp as f64 / support as f64
            } else {
                0.0
            };
            per_class.push(ClassMetrics {
                class: self.classes[c].clone(),
                support,
                predicted,
                precision,
                recall,
                f1: harmonic(precision, recall),
            });
        }
        let present: Vec<&ClassMetrics> = per_class.iter().filter(|m| m.support > 0).collect();
        let mean = |f: &dyn Fn(&ClassMetrics) -> f64| {
            if present.is_empty() {
                0.0
            } else {
                present.iter().map(|m| f(m)).sum::<f64>() / present.len() as f64
            }
        };
        let precision_macro = mean(&|m| m.precision);
        let recall_macro = mean(&|m| m.recall);
        let f1_macro = mean(&|m| m.f1);
        Metrics {
            accuracy: if samples > 0 {
                correct as f64 / samples as f64
            } else {
                0.0
            },
            precision_macro,
            recall_macro,
            f1_macro,
            f_score: harmonic(precision_macro, recall_macro),
            samples,
            per_class,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_of_a_known_matrix() {
        let names: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        let mut m = ConfusionMatrix::new(&names);
        // a: 3 right, 1 as b; b: 2 right; c: absent; one a predicted as nothing.
        for _ in 0..3 {
            m.add(0, Some(0));
        }
        m.add(0, Some(1));
        m.add(0, None);
        m.add(1, Some(1));
        m.add(1, Some(1));
        let r = m.metrics();
        assert_eq!(r.samples, 7);
        assert!((r.accuracy - 5.0 / 7.0).abs() < 1e-12);
        let a = &r.per_class[0];
        assert!((a.precision - 1.0).abs() < 1e-12 && (a.recall - 0.6).abs() < 1e-12);
        let b = &r.per_class[1];
        assert!((b.precision - 2.0 / 3.0).abs() < 1e-12 && (b.recall - 1.0).abs() < 1e-12);
        // c has no support: left out of the means.
        assert!((r.precision_macro - (1.0 + 2.0 / 3.0) / 2.0).abs() < 1e-12);
        assert!((r.recall_macro - 0.8).abs() < 1e-12);
        let f = 2.0 * r.precision_macro * r.recall_macro / (r.precision_macro + r.recall_macro);
        assert!((r.f_score - f).abs() < 1e-12);
        let mut twice = m.clone();
        twice.merge(&m);
        assert_eq!(twice.metrics().samples, 14);
    }
}
