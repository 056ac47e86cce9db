//! Mistake detection over a repetition's feedback curve, percentiles, and ROC analysis.
//!
//! The chapter flags a mistake where f(t) exceeds f_T for i consecutive frames. That is the same as
//! "the repetition's *peak windowed feedback* exceeds f_T", where the windowed feedback at t is the smallest
//! f over the i frames ending at t, and the peak is its largest value over the repetition:
//! `score = max_t min_{t-i < s <= t} f(s)`. A repetition is flagged iff `score > f_T`, so one number per
//! repetition decides it for every threshold at once, which gives the ROC curve over the threshold.

use serde::{Deserialize, Serialize};

/// The peak windowed feedback of a curve: `max_t min` of f over the `window` frames ending at t. A curve
/// shorter than the window uses its minimum over all frames; an empty curve (or one of NaN only) scores 0.
/// NaN values (frames without feedback) are skipped.
pub fn peak_windowed(f: &[f64], window: usize) -> f64 {
    let values: Vec<f64> = f.iter().copied().filter(|v| v.is_finite()).collect();
    if values.is_empty() {
        return 0.0;
    }
    let w = window.clamp(1, values.len());
    values
        .windows(w)
        .map(|win| win.iter().copied().fold(f64::INFINITY, f64::min))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The frames of a curve that lie in a run of at least `window` consecutive frames above `threshold`
/// (the frames where a mistake is detected). Shorter curves need all their frames above.
pub fn mistake_frames(f: &[f64], threshold: f64, window: usize) -> Vec<bool> {
    let n = f.len();
    let w = window.clamp(1, n.max(1));
    let mut out = vec![false; n];
    let mut start = 0;
    while start < n {
        if f[start] > threshold {
            let mut end = start;
            while end < n && f[end] > threshold {
                end += 1;
            }
            if end - start >= w {
                out[start..end].iter_mut().for_each(|v| *v = true);
            }
            start = end;
        } else {
            start += 1;
        }
    }
    out
}

/// The `p`-th percentile (0-100) of `values`, by linear interpolation between order statistics; None when
/// there is no finite value.
pub fn percentile(values: &[f64], p: f64) -> Option<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let rank = (p.clamp(0.0, 100.0) / 100.0) * (v.len() - 1) as f64;
    let lo = rank.floor() as usize;
    let hi = rank.ceil() as usize;
    Some(v[lo] + (v[hi] - v[lo]) * (rank - lo as f64))
}

/// Counts of a binary decision: positive = incorrect repetition (a mistake to find).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Confusion {
    /// Incorrect repetitions flagged.
    pub tp: usize,
    /// Incorrect repetitions not flagged.
    pub fn_: usize,
    /// Correct repetitions not flagged.
    pub tn: usize,
    /// Correct repetitions flagged.
    pub fp: usize,
}

impl Confusion {
    /// Counts the decisions `score > threshold` over scores of correct and incorrect repetitions.
    pub fn at(threshold: f64, correct: &[f64], incorrect: &[f64]) -> Confusion {
        let fp = correct.iter().filter(|&&s| s > threshold).count();
        let tp = incorrect.iter().filter(|&&s| s > threshold).count();
        Confusion {
            tp,
            fn_: incorrect.len() - tp,
            tn: correct.len() - fp,
            fp,
        }
    }

    /// Adds another table.
    pub fn add(&mut self, other: Confusion) {
        self.tp += other.tp;
        self.fn_ += other.fn_;
        self.tn += other.tn;
        self.fp += other.fp;
    }

    /// Adds one decision.
    pub fn record(&mut self, incorrect: bool, flagged: bool) {
        match (incorrect, flagged) {
            (true, true) => self.tp += 1,
            (true, false) => self.fn_ += 1,
            (false, false) => self.tn += 1,
            (false, true) => self.fp += 1,
        }
    }

    /// TP / (TP + FN), the sensitivity; None without incorrect repetitions.
    pub fn tpr(&self) -> Option<f64> {
        ratio(self.tp, self.tp + self.fn_)
    }

    /// TN / (TN + FP), the specificity; None without correct repetitions.
    pub fn tnr(&self) -> Option<f64> {
        ratio(self.tn, self.tn + self.fp)
    }

    /// TP / (TP + FP), the precision; None when nothing was flagged.
    pub fn ppv(&self) -> Option<f64> {
        ratio(self.tp, self.tp + self.fp)
    }
}

fn ratio(a: usize, b: usize) -> Option<f64> {
    (b > 0).then(|| a as f64 / b as f64)
}

/// One point of a ROC curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RocPoint {
    /// The threshold (a repetition is flagged when its score is above it).
    pub threshold: f64,
    /// 1 - TNR.
    pub false_positive_rate: f64,
    /// TPR.
    pub true_positive_rate: f64,
}

/// The ROC curve of the rule `score > threshold` over every distinct threshold, from (0, 0) to (1, 1).
/// Empty when either class is empty.
pub fn roc_curve(correct: &[f64], incorrect: &[f64]) -> Vec<RocPoint> {
    if correct.is_empty() || incorrect.is_empty() {
        return Vec::new();
    }
    let mut thresholds: Vec<f64> = correct
        .iter()
        .chain(incorrect)
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    thresholds.sort_by(|a, b| b.total_cmp(a));
    thresholds.dedup();
    let mut out = vec![RocPoint {
        threshold: f64::INFINITY,
        false_positive_rate: 0.0,
        true_positive_rate: 0.0,
    }];
    for &t in &thresholds {
        // Flag scores >= t: a threshold just below t.
        let fp = correct.iter().filter(|&&s| s >= t).count();
        let tp = incorrect.iter().filter(|&&s| s >= t).count();
        out.push(RocPoint {
            threshold: t,
            false_positive_rate: fp as f64 / correct.len() as f64,
            true_positive_rate: tp as f64 / incorrect.len() as f64,
        });
    }
    if let Some(last) = out.last() {
        if last.false_positive_rate < 1.0 || last.true_positive_rate < 1.0 {
            out.push(RocPoint {
                threshold: f64::NEG_INFINITY,
                false_positive_rate: 1.0,
                true_positive_rate: 1.0,
            });
        }
    }
    out
}

/// The area under the ROC curve: the probability that an incorrect repetition scores above a correct one
/// (ties count one half; the Mann-Whitney statistic). None when either class is empty.
pub fn auc(correct: &[f64], incorrect: &[f64]) -> Option<f64> {
    if correct.is_empty() || incorrect.is_empty() {
        return None;
    }
    let mut wins = 0.0;
    for &i in incorrect {
        for &c in correct {
            if i > c {
                wins += 1.0;
            } else if i == c {
                wins += 0.5;
            }
        }
    }
    Some(wins / (correct.len() * incorrect.len()) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peak_windowed_matches_the_consecutive_frames_rule() {
        let f = [0.1, 0.9, 0.9, 0.2, 0.8, 0.8, 0.8, 0.1];
        assert_eq!(peak_windowed(&f, 1), 0.9);
        assert_eq!(peak_windowed(&f, 2), 0.9);
        assert_eq!(peak_windowed(&f, 3), 0.8);
        assert_eq!(peak_windowed(&f, 4), 0.2);
        assert_eq!(peak_windowed(&f, 100), 0.1);
        assert_eq!(peak_windowed(&[], 3), 0.0);
        // The rule "score > t" equals "some run of >= window frames above t".
        for window in 1..5 {
            for t in [0.05, 0.15, 0.5, 0.85, 0.95] {
                let by_score = peak_windowed(&f, window) > t;
                let by_runs = mistake_frames(&f, t, window).iter().any(|&m| m);
                assert_eq!(by_score, by_runs, "window {window}, threshold {t}");
            }
        }
    }

    #[test]
    fn percentile_interpolates() {
        let v = [3.0, 1.0, 2.0, 5.0];
        assert_eq!(percentile(&v, 0.0), Some(1.0));
        assert_eq!(percentile(&v, 100.0), Some(5.0));
        assert_eq!(percentile(&v, 50.0), Some(2.5));
        assert_eq!(percentile(&[], 50.0), None);
    }

    #[test]
    fn confusion_and_auc() {
        let correct = [0.1, 0.2, 0.3];
        let incorrect = [0.25, 0.4, 0.5];
        let c = Confusion::at(0.22, &correct, &incorrect);
        assert_eq!((c.tp, c.fn_, c.tn, c.fp), (3, 0, 2, 1));
        assert_eq!(c.tpr(), Some(1.0));
        assert!((c.tnr().unwrap() - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(c.ppv(), Some(0.75));
        assert!((auc(&correct, &incorrect).unwrap() - 8.0 / 9.0).abs() < 1e-12);
        let roc = roc_curve(&correct, &incorrect);
        assert_eq!(roc.first().unwrap().true_positive_rate, 0.0);
        assert_eq!(roc.last().unwrap().false_positive_rate, 1.0);
        // Trapezoid area of the curve equals the rank statistic.
        let area: f64 = roc
            .windows(2)
            .map(|w| {
                (w[1].false_positive_rate - w[0].false_positive_rate)
                    * (w[1].true_positive_rate + w[0].true_positive_rate)
                    / 2.0
            })
            .sum();
        assert!((area - 8.0 / 9.0).abs() < 1e-12);
    }
}
