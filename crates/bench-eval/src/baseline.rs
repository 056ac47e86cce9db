//! A baseline known to forget: multinomial logistic regression (a softmax classifier) trained by plain
//! stochastic gradient descent, one sample at a time, as the continual-learning protocols train the growing
//! networks. Its class set grows when a new label appears (a new row of zero weights), so it can be trained
//! class by class; with nothing that protects old weights, learning a new class pulls every input towards
//! the newest class (catastrophic forgetting, French 1999).

use serde::{Deserialize, Serialize};

/// Softmax regression with SGD: `p = softmax(W x + b)`, loss `-log p_y`, step `W -= eta (p - e_y) x^T`,
/// optional L2 weight decay `lambda`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Softmax {
    dim: usize,
    /// Rows = classes, each `dim` weights then the bias.
    weights: Vec<f64>,
    classes: usize,
    learning_rate: f64,
    weight_decay: f64,
    scratch: Vec<f64>,
}

impl Softmax {
    /// An untrained classifier for `dim`-dimensional inputs (no classes yet).
    pub fn new(dim: usize, learning_rate: f64, weight_decay: f64) -> Self {
        Self {
            dim,
            weights: Vec::new(),
            classes: 0,
            learning_rate,
            weight_decay,
            scratch: Vec::new(),
        }
    }

    /// Classes seen so far.
    pub fn classes(&self) -> usize {
        self.classes
    }

    fn scores(&self, x: &[f64], out: &mut Vec<f64>) {
        out.clear();
        let stride = self.dim + 1;
        for c in 0..self.classes {
            let row = &self.weights[c * stride..(c + 1) * stride];
            let s: f64 = row[..self.dim]
                .iter()
                .zip(x)
                .map(|(w, v)| w * v)
                .sum::<f64>()
                + row[self.dim];
            out.push(s);
        }
        let max = out.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut total = 0.0;
        for s in out.iter_mut() {
            *s = (*s - max).exp();
            total += *s;
        }
        for s in out.iter_mut() {
            *s /= total;
        }
    }

    /// Class probabilities of `x` (empty before any training).
    pub fn probabilities(&self, x: &[f64]) -> Vec<f64> {
        let mut out = Vec::new();
        if x.len() == self.dim {
            self.scores(x, &mut out);
        }
        out
    }

    /// The most probable class (ties to the lowest id); None before any training or for a wrong length.
    pub fn predict(&self, x: &[f64]) -> Option<u32> {
        let p = self.probabilities(x);
        let mut best: Option<(usize, f64)> = None;
        for (c, &v) in p.iter().enumerate() {
            if best.is_none_or(|(_, b)| v > b) {
                best = Some((c, v));
            }
        }
        best.map(|(c, _)| c as u32)
    }

    /// One SGD step on `(x, label)`. Inputs of the wrong length are ignored (returns false).
    pub fn partial_fit(&mut self, x: &[f64], label: u32) -> bool {
        if x.len() != self.dim {
            return false;
        }
        let stride = self.dim + 1;
        if label as usize >= self.classes {
            self.classes = label as usize + 1;
            self.weights.resize(self.classes * stride, 0.0);
        }
        let mut p = std::mem::take(&mut self.scratch);
        self.scores(x, &mut p);
        for (c, pc) in p.iter().enumerate() {
            let g = pc - if c == label as usize { 1.0 } else { 0.0 };
            let row = &mut self.weights[c * stride..(c + 1) * stride];
            for (w, v) in row[..self.dim].iter_mut().zip(x) {
                *w -= self.learning_rate * (g * v + self.weight_decay * *w);
            }
            row[self.dim] -= self.learning_rate * g;
        }
        self.scratch = p;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn learns_separable_classes_jointly_and_forgets_sequentially() {
        let data = [
            ([1.0, 0.0], 0u32),
            ([0.0, 1.0], 1),
            ([0.9, 0.1], 0),
            ([0.1, 0.9], 1),
        ];
        let mut joint = Softmax::new(2, 0.5, 0.0);
        for _ in 0..50 {
            for (x, y) in &data {
                joint.partial_fit(x, *y);
            }
        }
        assert!(data.iter().all(|(x, y)| joint.predict(x) == Some(*y)));
        let mut sequential = Softmax::new(2, 0.5, 0.0);
        for class in 0..2 {
            for _ in 0..50 {
                for (x, y) in data.iter().filter(|(_, y)| *y == class) {
                    sequential.partial_fit(x, *y);
                }
            }
        }
        // After class 1 alone, class 0 is predicted as class 1.
        assert_eq!(sequential.predict(&[1.0, 0.0]), Some(1));
        assert!(!sequential.partial_fit(&[1.0], 0));
    }
}
