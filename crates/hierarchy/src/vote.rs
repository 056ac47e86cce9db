//! Decisions and majorities: one decision per `decision_interval` ready frames, the sequence label as the
//! majority of the decisions, and the streaming sliding-window majority. Ties go to the lowest label id.

use serde::{Deserialize, Serialize};

/// One decision of the hierarchy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// The last frame of the block it covers.
    pub frame: usize,
    /// The majority of the block's frame labels (None when no frame had a label).
    pub label: Option<u32>,
    /// Sum of the confidences of the frames that voted for the winner, over the block length (for one frame
    /// a block: that frame's confidence).
    pub confidence: f64,
}

/// Accumulates frame labels into blocks of `interval` frames. Allocates only when created.
#[derive(Debug, Clone)]
pub(crate) struct DecisionBlock {
    votes: Vec<u32>,
    confidence: Vec<f64>,
    filled: usize,
    interval: usize,
}

impl DecisionBlock {
    pub(crate) fn new(classes: usize, interval: usize) -> Self {
        DecisionBlock {
            votes: vec![0; classes],
            confidence: vec![0.0; classes],
            filled: 0,
            interval: interval.max(1),
        }
    }

    pub(crate) fn reset(&mut self) {
        self.votes.iter_mut().for_each(|v| *v = 0);
        self.confidence.iter_mut().for_each(|v| *v = 0.0);
        self.filled = 0;
    }

    /// Adds frame `t`; returns the decision when the block is complete.
    #[inline]
    pub(crate) fn push(
        &mut self,
        t: usize,
        label: Option<u32>,
        confidence: f64,
    ) -> Option<Decision> {
        if let Some(l) = label {
            if let Some(v) = self.votes.get_mut(l as usize) {
                *v += 1;
                self.confidence[l as usize] += confidence;
            }
        }
        self.filled += 1;
        if self.filled < self.interval {
            return None;
        }
        let mut best: Option<(usize, u32)> = None;
        for (l, &v) in self.votes.iter().enumerate() {
            if v > 0 && best.is_none_or(|(_, b)| v > b) {
                best = Some((l, v));
            }
        }
        let d = Decision {
            frame: t,
            label: best.map(|(l, _)| l as u32),
            confidence: best.map_or(0.0, |(l, _)| self.confidence[l] / self.interval as f64),
        };
        self.reset();
        Some(d)
    }
}

/// The majority of labels (None entries are ignored; ties to the lowest id; None when there is no label).
pub fn majority(labels: impl IntoIterator<Item = Option<u32>>, classes: usize) -> Option<u32> {
    let mut votes = vec![0usize; classes];
    for l in labels.into_iter().flatten() {
        if let Some(v) = votes.get_mut(l as usize) {
            *v += 1;
        }
    }
    let mut best: Option<(usize, usize)> = None;
    for (l, &v) in votes.iter().enumerate() {
        if v > 0 && best.is_none_or(|(_, b)| v > b) {
            best = Some((l, v));
        }
    }
    best.map(|(l, _)| l as u32)
}

/// The majority over the last `window` decisions, kept with a ring buffer and running counts.
#[derive(Debug, Clone)]
pub struct SlidingVote {
    ring: Vec<Option<u32>>,
    counts: Vec<u32>,
    next: usize,
    filled: usize,
}

impl SlidingVote {
    /// A window of `window` (>= 1) decisions over `classes` labels.
    pub fn new(window: usize, classes: usize) -> Self {
        SlidingVote {
            ring: vec![None; window.max(1)],
            counts: vec![0; classes],
            next: 0,
            filled: 0,
        }
    }

    /// Forgets every decision.
    pub fn reset(&mut self) {
        self.ring.iter_mut().for_each(|r| *r = None);
        self.counts.iter_mut().for_each(|c| *c = 0);
        self.next = 0;
        self.filled = 0;
    }

    /// Adds a decision; returns the majority of the window.
    #[inline]
    pub fn push(&mut self, label: Option<u32>) -> Option<u32> {
        if self.filled == self.ring.len() {
            if let Some(old) = self.ring[self.next] {
                self.counts[old as usize] -= 1;
            }
        } else {
            self.filled += 1;
        }
        let label = label.filter(|&l| (l as usize) < self.counts.len());
        if let Some(l) = label {
            self.counts[l as usize] += 1;
        }
        self.ring[self.next] = label;
        self.next = (self.next + 1) % self.ring.len();
        self.current()
    }

    /// The current majority (ties to the lowest id).
    pub fn current(&self) -> Option<u32> {
        let mut best: Option<(usize, u32)> = None;
        for (l, &v) in self.counts.iter().enumerate() {
            if v > 0 && best.is_none_or(|(_, b)| v > b) {
                best = Some((l, v));
            }
        }
        best.map(|(l, _)| l as u32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn majority_ignores_none_and_ties_to_lowest() {
        assert_eq!(
            majority([Some(2), None, Some(1), Some(2), Some(1)], 3),
            Some(1)
        );
        assert_eq!(majority([Some(2), Some(2), Some(1)], 3), Some(2));
        assert_eq!(majority([None, None], 3), None);
    }

    #[test]
    fn sliding_vote_forgets_old_decisions() {
        let mut v = SlidingVote::new(3, 2);
        assert_eq!(v.push(Some(0)), Some(0));
        assert_eq!(v.push(Some(1)), Some(0));
        assert_eq!(v.push(Some(1)), Some(1));
        assert_eq!(v.push(Some(0)), Some(1));
        assert_eq!(v.push(Some(0)), Some(0));
    }

    #[test]
    fn decision_blocks_cover_interval_frames() {
        let mut b = DecisionBlock::new(3, 3);
        assert!(b.push(0, Some(2), 1.0).is_none());
        assert!(b.push(1, Some(1), 0.5).is_none());
        let d = b.push(2, Some(2), 0.5).unwrap();
        assert_eq!(d.label, Some(2));
        assert!((d.confidence - 0.5).abs() < 1e-12);
        assert_eq!(d.frame, 2);
    }
}
