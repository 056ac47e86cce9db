//! Label association (the chapter, Section 3.1): a histogram over labels per node.
//!
//! The label set grows when a new label appears; no class count is fixed up front. Unlabelled samples
//! train the network and leave the histograms alone. The predicted label of a node is the argmax of its
//! histogram, ties to the lowest label id; an empty histogram predicts nothing.

use serde::{Deserialize, Serialize};

/// Label histograms of every node, and the optional names of the label ids.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LabelStore {
    /// One histogram per node; each may be shorter than `label_count` (missing entries are 0).
    histograms: Vec<Vec<f64>>,
    /// Number of label ids seen so far (ids are `0..label_count`).
    label_count: u32,
    /// Optional human-readable names, indexed by label id.
    names: Vec<String>,
}

impl LabelStore {
    pub(crate) fn with_nodes(nodes: usize) -> Self {
        Self {
            histograms: vec![Vec::new(); nodes],
            label_count: 0,
            names: Vec::new(),
        }
    }

    /// Number of distinct label ids seen.
    pub fn label_count(&self) -> usize {
        self.label_count as usize
    }

    /// The histogram of `node` (may be shorter than [`Self::label_count`]).
    pub fn histogram(&self, node: usize) -> &[f64] {
        &self.histograms[node]
    }

    /// The predicted label of `node`: argmax of its histogram, ties to the lowest id; None when empty.
    pub fn predict(&self, node: usize) -> Option<u32> {
        let mut best: Option<(u32, f64)> = None;
        for (label, &count) in self.histograms[node].iter().enumerate() {
            if count > 0.0 && best.is_none_or(|(_, c)| count > c) {
                best = Some((label as u32, count));
            }
        }
        best.map(|(l, _)| l)
    }

    /// The share of the winning label in the node's histogram (0 when empty).
    pub fn confidence(&self, node: usize) -> f64 {
        let total: f64 = self.histograms[node].iter().sum();
        match self.predict(node) {
            Some(l) if total > 0.0 => self.histograms[node][l as usize] / total,
            _ => 0.0,
        }
    }

    /// Returns the id of `name`, adding it when new.
    pub fn intern(&mut self, name: &str) -> u32 {
        if let Some(i) = self.names.iter().position(|n| n == name) {
            return i as u32;
        }
        // Ids used before names were given stay nameless placeholders with their number as name.
        while self.names.len() < self.label_count as usize {
            self.names.push(self.names.len().to_string());
        }
        self.names.push(name.to_string());
        self.label_count = self.label_count.max(self.names.len() as u32);
        (self.names.len() - 1) as u32
    }

    /// The name of a label id, when names were given.
    pub fn name(&self, label: u32) -> Option<&str> {
        self.names.get(label as usize).map(String::as_str)
    }

    /// All label names, indexed by id.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Counts one sample of `label` at `node`; with `decay` > 0 also subtracts it from the node's other
    /// labels, floored at 0 (the author's variant).
    pub(crate) fn count(&mut self, node: usize, label: u32, decay: f64) {
        self.label_count = self.label_count.max(label + 1);
        let hist = &mut self.histograms[node];
        if hist.len() <= label as usize {
            hist.resize(label as usize + 1, 0.0);
        }
        if decay > 0.0 {
            for (l, c) in hist.iter_mut().enumerate() {
                if l != label as usize {
                    *c = (*c - decay).max(0.0);
                }
            }
        }
        hist[label as usize] += 1.0;
    }

    pub(crate) fn add_node(&mut self, label: Option<u32>) {
        self.histograms.push(Vec::new());
        if let Some(l) = label {
            let n = self.histograms.len() - 1;
            self.count(n, l, 0.0);
        }
    }

    pub(crate) fn remove_nodes(&mut self, remove: &[bool]) {
        let old = std::mem::take(&mut self.histograms);
        self.histograms = old
            .into_iter()
            .zip(remove)
            .filter(|(_, &g)| !g)
            .map(|(h, _)| h)
            .collect();
    }

    pub(crate) fn validate(&self, nodes: usize) -> Result<(), String> {
        if self.histograms.len() != nodes {
            return Err(format!(
                "{} label histograms for {nodes} nodes",
                self.histograms.len()
            ));
        }
        for (n, h) in self.histograms.iter().enumerate() {
            if h.len() > self.label_count as usize {
                return Err(format!("node {n} histogram longer than the label count"));
            }
            if h.iter().any(|c| !c.is_finite() || *c < 0.0) {
                return Err(format!(
                    "node {n} histogram has a negative or non-finite count"
                ));
            }
        }
        if self.names.len() > self.label_count as usize {
            return Err("more label names than labels".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn argmax_ties_to_lowest_and_empty_predicts_nothing() {
        let mut s = LabelStore::with_nodes(2);
        s.count(0, 2, 0.0);
        s.count(0, 1, 0.0);
        assert_eq!(s.predict(0), Some(1));
        assert_eq!(s.predict(1), None);
        assert_eq!(s.label_count(), 3);
    }

    #[test]
    fn decay_floors_at_zero() {
        let mut s = LabelStore::with_nodes(1);
        s.count(0, 0, 0.0);
        s.count(0, 1, 0.6);
        s.count(0, 1, 0.6);
        assert_eq!(s.histogram(0), &[0.0, 2.0]);
    }
}
