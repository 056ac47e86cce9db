//! Label association at the top layer: a histogram over the class ids per node.

use ndarray::ArrayView2;
use serde::{Deserialize, Serialize};
use som_core::LabelStore;

/// Label histograms of the top layer's nodes, with each node's predicted label and confidence cached.
///
/// A node's label is the argmax of its histogram (ties to the lowest id); its confidence is the winner's
/// share of the histogram. Nodes that no labelled frame reached take a copy of the histogram of the nearest
/// labelled node (Euclidean distance between weights, ties to the lowest id), so every node answers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabelTable {
    classes: usize,
    /// nodes x classes counts, row-major.
    counts: Vec<f64>,
    #[serde(skip)]
    predicted: Vec<Option<u32>>,
    #[serde(skip)]
    confidence: Vec<f64>,
}

impl LabelTable {
    pub(crate) fn empty(classes: usize) -> Self {
        Self::zeros(0, classes)
    }

    pub(crate) fn zeros(nodes: usize, classes: usize) -> Self {
        LabelTable {
            classes,
            counts: vec![0.0; nodes * classes],
            predicted: Vec::new(),
            confidence: Vec::new(),
        }
    }

    pub(crate) fn from_store(store: &LabelStore, nodes: usize, classes: usize) -> Self {
        let mut t = Self::zeros(nodes, classes);
        for n in 0..nodes {
            for (l, &c) in store.histogram(n).iter().enumerate().take(classes) {
                t.counts[n * classes + l] = c;
            }
        }
        t
    }

    pub(crate) fn count(&mut self, node: usize, label: u32) {
        self.counts[node * self.classes + label as usize] += 1.0;
    }

    /// Number of classes.
    pub fn classes(&self) -> usize {
        self.classes
    }

    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.counts.len().checked_div(self.classes).unwrap_or(0)
    }

    /// True when no node has a count.
    pub fn is_empty(&self) -> bool {
        self.counts.iter().all(|&c| c == 0.0)
    }

    /// The histogram of a node (`classes` values; empty for an unknown node).
    pub fn histogram(&self, node: usize) -> &[f64] {
        let c = self.classes;
        self.counts.get(node * c..(node + 1) * c).unwrap_or(&[])
    }

    /// The label of a node (None for an unknown node or an empty table).
    #[inline]
    pub fn predict(&self, node: usize) -> Option<u32> {
        self.predicted.get(node).copied().flatten()
    }

    /// The winner's share of the node's histogram (0 when unknown).
    #[inline]
    pub fn confidence(&self, node: usize) -> f64 {
        self.confidence.get(node).copied().unwrap_or(0.0)
    }

    pub(crate) fn fill_unlabelled(&mut self, weights: ArrayView2<'_, f64>) {
        let nodes = self.nodes();
        let c = self.classes;
        let total = |t: &Self, n: usize| t.counts[n * c..(n + 1) * c].iter().sum::<f64>();
        let labelled: Vec<usize> = (0..nodes).filter(|&n| total(self, n) > 0.0).collect();
        if labelled.is_empty() {
            return;
        }
        for n in 0..nodes {
            if total(self, n) > 0.0 {
                continue;
            }
            let w = weights.row(n);
            let mut best = (labelled[0], f64::INFINITY);
            for &m in &labelled {
                let d: f64 = w
                    .iter()
                    .zip(weights.row(m).iter())
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum();
                if d < best.1 {
                    best = (m, d);
                }
            }
            let src = best.0 * c;
            for l in 0..c {
                self.counts[n * c + l] = self.counts[src + l];
            }
        }
    }

    /// Caches every node's label and confidence.
    pub(crate) fn finish(mut self) -> Self {
        let nodes = self.nodes();
        let c = self.classes;
        self.predicted = Vec::with_capacity(nodes);
        self.confidence = Vec::with_capacity(nodes);
        for n in 0..nodes {
            let h = &self.counts[n * c..(n + 1) * c];
            let total: f64 = h.iter().sum();
            let mut best: Option<(u32, f64)> = None;
            for (l, &v) in h.iter().enumerate() {
                if v > 0.0 && best.is_none_or(|(_, b)| v > b) {
                    best = Some((l as u32, v));
                }
            }
            self.predicted.push(best.map(|(l, _)| l));
            self.confidence
                .push(best.map_or(0.0, |(_, v)| if total > 0.0 { v / total } else { 0.0 }));
        }
        self
    }

    pub(crate) fn validate(&self, nodes: usize, classes: usize) -> Result<(), String> {
        if self.classes != classes {
            return Err(format!(
                "label table has {} classes, the model {classes}",
                self.classes
            ));
        }
        if self.counts.len() != nodes * classes {
            return Err(format!(
                "label table has {} counts for {nodes} nodes x {classes} classes",
                self.counts.len()
            ));
        }
        if self.counts.iter().any(|c| !c.is_finite() || *c < 0.0) {
            return Err("label table has a negative or non-finite count".into());
        }
        Ok(())
    }
}
