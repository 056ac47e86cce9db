//! An opt-in memo of trained hierarchies, shared by the whole process: [`train_memoised`] trains a
//! configuration on some sequences once and hands out copies when the same training is asked for again.
//!
//! The recognition protocols train the same configuration on the same persons more than once: the
//! locations protocol repeats the chapter split's model selection, the per-layer probes repeat the
//! selection's folds of the chosen candidate, a leave-one-person-out fold repeats the test split. Training
//! is deterministic (the configuration's seed), so a remembered model is the model a new training would
//! make, bit for bit; the memo changes only the time.
//!
//! Off by default (capacity 0): a library user training once gains nothing and would keep the models in
//! memory. [`set_capacity`] turns it on (`bench-eval run` does). The key is a SHA-256 digest of the
//! configuration with its readout settings left out (they do not enter training, see
//! [`training_key`]), the class names and every training sequence (labels and the bits of every pose
//! value). At most `capacity` models are kept, the least recently used leaving first; which one leaves
//! changes the time, never a result.
//!
//! Beside the models it keeps their scores: [`evaluations_memoised`] remembers what a training tested on
//! some sequences with some readouts gave ([`crate::select::evaluate_readouts`]), so a protocol that
//! repeats another's model selection (the GWR-against-GNG protocol repeats the chapter split's) neither
//! trains nor reads the validation sequences again. The key adds the whole configuration (readouts and
//! vote included), the readouts asked for and every test sequence (label and pose bits) to the
//! training's; at most [`EVALUATIONS_PER_MODEL`] times the models' capacity are kept, the least recently
//! used leaving first.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use sha2::{Digest, Sha256};

use crate::select::{Evaluation, LabelledSequence};
use crate::{
    ArchitectureConfig, Hierarchy, Result, SequenceVote, TrainingReport, TrainingSequence,
};

/// Remembered evaluations per remembered model: a selection scores a training on one fold, a protocol
/// on its test split too. An entry holds a few confusion matrices a readout (a few hundred kB at most).
pub const EVALUATIONS_PER_MODEL: usize = 8;

/// Values by a 32-byte key, the most recently used last: what the memos here (and the protocols'
/// remembered baselines) keep. Lookups are a linear scan, fine for the few dozen entries kept.
#[derive(Debug)]
pub struct Recent<T> {
    entries: VecDeque<([u8; 32], T)>,
}

impl<T: Clone> Recent<T> {
    /// Nothing remembered (usable in a `static`).
    pub const fn new() -> Self {
        Recent {
            entries: VecDeque::new(),
        }
    }

    /// The value under `key`, which becomes the most recently used.
    pub fn get(&mut self, key: &[u8; 32]) -> Option<T> {
        let i = self.entries.iter().position(|(k, _)| k == key)?;
        let e = self.entries.remove(i).expect("a position of the list");
        let value = e.1.clone();
        self.entries.push_back(e);
        Some(value)
    }

    /// Remembers `value` under `key` (unless a value is there already: equal keys are equal values),
    /// then forgets the least recently used beyond `capacity` (0 keeps nothing).
    pub fn put(&mut self, key: [u8; 32], value: T, capacity: usize) {
        if capacity > 0 && !self.entries.iter().any(|(k, _)| *k == key) {
            self.entries.push_back((key, value));
        }
        self.truncate(capacity);
    }

    /// Forgets the least recently used beyond `capacity`.
    pub fn truncate(&mut self, capacity: usize) {
        while self.entries.len() > capacity {
            self.entries.pop_front();
        }
    }
}

impl<T: Clone> Default for Recent<T> {
    fn default() -> Self {
        Self::new()
    }
}

/// A remembered training: the model, its report, and the seconds the training took.
type Entry = Arc<(Hierarchy, TrainingReport, f64)>;

/// A remembered evaluation: one per readout, in the order asked.
type Scores = Arc<Vec<Evaluation>>;

struct Memo {
    capacity: usize,
    entries: Recent<Entry>,
    evaluations: Recent<Scores>,
    hits: u64,
    misses: u64,
    evaluation_hits: u64,
}

static MEMO: Mutex<Memo> = Mutex::new(Memo {
    capacity: 0,
    entries: Recent::new(),
    evaluations: Recent::new(),
    hits: 0,
    misses: 0,
    evaluation_hits: 0,
});

fn memo() -> std::sync::MutexGuard<'static, Memo> {
    // A panic while holding the lock leaves the list consistent (every change is one push or remove).
    MEMO.lock().unwrap_or_else(|e| e.into_inner())
}

/// Keeps at most `models` trained hierarchies (0 turns the memo off and empties it).
pub fn set_capacity(models: usize) {
    let mut m = memo();
    m.capacity = models;
    m.entries.truncate(models);
    m.evaluations.truncate(models * EVALUATIONS_PER_MODEL);
}

/// Trainings served from the memo and trainings run, since the process started.
pub fn stats() -> (u64, u64) {
    let m = memo();
    (m.hits, m.misses)
}

/// Evaluations served from the memo (neither trained nor tested again), since the process started.
pub fn evaluation_hits() -> u64 {
    memo().evaluation_hits
}

/// The configuration as it enters training: the readout settings (`readout_neighbours`,
/// `frame_window`, `sequence_vote`), which only inference reads, set to their defaults.
pub fn training_key(config: &ArchitectureConfig) -> ArchitectureConfig {
    let mut c = config.clone();
    c.readout_neighbours = 1;
    c.frame_window = 1;
    c.sequence_vote = SequenceVote::Majority;
    c
}

fn digest(
    config: &ArchitectureConfig,
    classes: &[String],
    seqs: &[TrainingSequence<'_>],
) -> [u8; 32] {
    let mut h = Sha256::new();
    h.update(training_key(config).to_toml_string().as_bytes());
    h.update((classes.len() as u64).to_le_bytes());
    for c in classes {
        h.update((c.len() as u64).to_le_bytes());
        h.update(c.as_bytes());
    }
    h.update((seqs.len() as u64).to_le_bytes());
    let label = |l: Option<u32>| l.map_or(u64::MAX, u64::from).to_le_bytes();
    for s in seqs {
        h.update((s.poses.nrows() as u64).to_le_bytes());
        h.update((s.poses.ncols() as u64).to_le_bytes());
        h.update(label(s.label));
        match s.frame_labels {
            None => h.update([0u8]),
            Some(fl) => {
                h.update([1u8]);
                h.update((fl.len() as u64).to_le_bytes());
                for &l in fl {
                    h.update(label(l));
                }
            }
        }
        let mut bytes = Vec::with_capacity(s.poses.len() * 8);
        for &v in s.poses.iter() {
            bytes.extend_from_slice(&v.to_bits().to_le_bytes());
        }
        h.update(&bytes);
    }
    h.finalize().into()
}

/// The SHA-256 digest of labelled sequences, in order: of each its id, subject, label, shape and the bits
/// of every pose value (and of its feet, when it carries them). The key of anything computed from them (an evaluation's test sequences here,
/// the protocols' baselines).
pub fn sequences_digest(seqs: &[&LabelledSequence]) -> [u8; 32] {
    let mut h = Sha256::new();
    h.update((seqs.len() as u64).to_le_bytes());
    for s in seqs {
        h.update((s.id.len() as u64).to_le_bytes());
        h.update(s.id.as_bytes());
        h.update(s.subject.to_le_bytes());
        h.update(s.label.to_le_bytes());
        h.update((s.poses.nrows() as u64).to_le_bytes());
        h.update((s.poses.ncols() as u64).to_le_bytes());
        let mut bytes = Vec::with_capacity(s.poses.len() * 8);
        for &v in s.poses.iter() {
            bytes.extend_from_slice(&v.to_bits().to_le_bytes());
        }
        if let Some(f) = &s.feet {
            bytes.extend_from_slice(b"feet");
            bytes.extend_from_slice(&(f.nrows() as u64).to_le_bytes());
            bytes.extend_from_slice(&(f.ncols() as u64).to_le_bytes());
            for &v in f.iter() {
                bytes.extend_from_slice(&v.to_bits().to_le_bytes());
            }
        }
        h.update(&bytes);
    }
    h.finalize().into()
}

/// [`evaluate`](crate::select::evaluate_readouts)'s scores through the memo: `evaluate` (which trains
/// `config` on `seqs` and tests on `test` with `readouts`) runs only when the same evaluation is not
/// remembered. With the memo off, a plain call.
pub fn evaluations_memoised(
    config: &ArchitectureConfig,
    classes: &[String],
    seqs: &[TrainingSequence<'_>],
    test: &[&LabelledSequence],
    readouts: &[(usize, usize)],
    evaluate: impl FnOnce() -> Result<Vec<Evaluation>>,
) -> Result<Vec<Evaluation>> {
    if memo().capacity == 0 {
        return evaluate();
    }
    let key = {
        let mut h = Sha256::new();
        h.update(digest(config, classes, seqs));
        h.update(config.to_toml_string().as_bytes());
        h.update((readouts.len() as u64).to_le_bytes());
        for &(k, w) in readouts {
            h.update((k as u64).to_le_bytes());
            h.update((w as u64).to_le_bytes());
        }
        h.update(sequences_digest(test));
        <[u8; 32]>::from(h.finalize())
    };
    let found = {
        let mut m = memo();
        let e = m.evaluations.get(&key);
        m.evaluation_hits += u64::from(e.is_some());
        e
    };
    if let Some(e) = found {
        return Ok((*e).clone());
    }
    let e: Scores = Arc::new(evaluate()?);
    let mut m = memo();
    let keep = m.capacity * EVALUATIONS_PER_MODEL;
    m.evaluations.put(key, e.clone(), keep);
    Ok((*e).clone())
}

/// [`Hierarchy::train`] through the memo: the model (with `config`'s own readout settings), its report
/// and the seconds its training took (the first time; a copy from the memo costs almost nothing). With
/// the memo off, a plain training.
pub fn train_memoised(
    config: &ArchitectureConfig,
    classes: &[String],
    seqs: &[TrainingSequence<'_>],
) -> Result<(Hierarchy, TrainingReport, f64)> {
    let train = || -> Result<(Hierarchy, TrainingReport, f64)> {
        let started = std::time::Instant::now();
        let (model, report) = Hierarchy::train(config, classes, seqs, &mut |_| {})?;
        Ok((model, report, started.elapsed().as_secs_f64()))
    };
    if memo().capacity == 0 {
        return train();
    }
    let key = digest(config, classes, seqs);
    let found = {
        let mut m = memo();
        let e = m.entries.get(&key);
        m.hits += u64::from(e.is_some());
        e
    };
    let entry = match found {
        Some(e) => e,
        None => {
            // Trained outside the lock: other folds train meanwhile. Two identical trainings running at
            // once both train (and make the same model).
            let e: Entry = Arc::new(train()?);
            let mut m = memo();
            m.misses += 1;
            let capacity = m.capacity;
            m.entries.put(key, e.clone(), capacity);
            e
        }
    };
    let (model, report, seconds) = &*entry;
    let mut model = model.clone();
    model.config.readout_neighbours = config.readout_neighbours;
    model.config.frame_window = config.frame_window;
    model.config.sequence_vote = config.sequence_vote;
    debug_assert_eq!(&model.config, config);
    Ok((model, report.clone(), *seconds))
}

#[cfg(test)]
mod tests {
    use super::Recent;

    #[test]
    fn recent_forgets_the_least_recently_used_and_keeps_the_first_value_of_a_key() {
        let key = |b: u8| [b; 32];
        let mut r = Recent::new();
        r.put(key(1), "one", 2);
        r.put(key(2), "two", 2);
        assert_eq!(r.get(&key(1)), Some("one"), "1 is now the most recent");
        r.put(key(3), "three", 2);
        assert_eq!(r.get(&key(2)), None, "2 was the least recently used");
        assert_eq!(r.get(&key(1)), Some("one"));
        r.put(key(1), "other", 2);
        assert_eq!(r.get(&key(1)), Some("one"), "an equal key keeps its value");
        r.truncate(0);
        assert_eq!(r.get(&key(1)), None);
        r.put(key(4), "four", 0);
        assert_eq!(r.get(&key(4)), None, "capacity 0 keeps nothing");
    }
}
