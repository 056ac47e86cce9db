//! Model selection for the hierarchies: train on some labelled sequences and test on others
//! ([`evaluate`], [`evaluate_readouts`]), a grid of architecture variants ([`candidates`], [`variant`])
//! with their readouts ([`readout_grid`]), and the choice among them by leave-one-subject-out over
//! training sequences only ([`select`]). The recognition protocols of `bench-eval` and its `fit` command
//! use it; so can anyone with labelled skeleton sequences of several people.
//!
//! Folds and candidates train in parallel on rayon's pool (`RAYON_NUM_THREADS`), the costliest first
//! ([`longest_first`]); training is
//! deterministic and the results are gathered in order, so the choice does not depend on the thread
//! count.

use features::encode::mirrored;
use ndarray::Array2;
use serde_json::json;

use crate::config::variant::{variant, with_subsample};
use crate::metrics::ConfusionMatrix;
use crate::{
    ArchitectureConfig, ConfigError, DataError, Hierarchy, Result, SequenceVote, SlidingVote,
    TrainingSequence,
};

/// One labelled sequence of one person, as the model selection uses it.
#[derive(Debug, Clone)]
pub struct LabelledSequence {
    /// Sequence id.
    pub id: String,
    /// Person.
    pub subject: u32,
    /// Class id.
    pub label: u32,
    /// Raw poses, one frame a row.
    pub poses: Array2<f64>,
    /// Both feet, one frame a row (6 values: the left and the right foot relative to the same hip
    /// centre as `poses`; `features::encode::recognition_joints_with_feet`), when the data has them and
    /// `poses` are the 39 values of the common 13 joints. Candidates that read the feet
    /// ([`Candidate::feet`]) train on `poses` with these appended ([`LabelledSequence::input`]); the
    /// others, and the baselines, never see them.
    pub feet: Option<Array2<f64>>,
}

impl LabelledSequence {
    /// The frames a model of `pose_dim` values a frame reads: `poses`, or `poses` with the feet
    /// appended when the model reads 6 values more than `poses` has and the sequence has its feet.
    /// Anything else is `poses` as it is (a model of another width then says so when it reads them).
    pub fn input(&self, pose_dim: usize) -> std::borrow::Cow<'_, Array2<f64>> {
        match &self.feet {
            Some(f)
                if pose_dim == self.poses.ncols() + f.ncols()
                    && f.nrows() == self.poses.nrows() =>
            {
                std::borrow::Cow::Owned(
                    ndarray::concatenate(ndarray::Axis(1), &[self.poses.view(), f.view()])
                        .expect("same rows"),
                )
            }
            _ => std::borrow::Cow::Borrowed(&self.poses),
        }
    }

    /// Whether the sequence carries its feet (see [`LabelledSequence::feet`]).
    pub fn has_feet(&self) -> bool {
        self.feet
            .as_ref()
            .is_some_and(|f| f.nrows() == self.poses.nrows() && f.ncols() == FEET_VALUES)
    }
}

/// The values [`LabelledSequence::feet`] holds a frame: both feet, (x, y, z) each.
pub const FEET_VALUES: usize = 6;

/// Where [`select`] reports its progress (every method may be called from worker threads); `()` reports
/// nothing.
pub trait SelectionProgress: Sync {
    /// The step under way and its number of units.
    fn stage(&self, _what: &str, _total: usize) {}
    /// A line of progress text.
    fn say(&self, _line: String) {}
    /// One unit of the current stage is done.
    fn advance(&self) {}
}

impl SelectionProgress for () {}

/// Frames of the sliding-window majority reported beside the per-frame and per-sequence measures: 45
/// frames, 3 s of CAD-60 at 15 fps (fixed in advance, not tuned). For a decision interval of n frames the
/// window holds `WINDOW_FRAMES / n` decisions.
pub const WINDOW_FRAMES: usize = 45;

/// The result of training on some sequences and testing on others.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Per decision (architecture A: per frame).
    pub confusion: ConfusionMatrix,
    /// Per decision, the majority of the last [`WINDOW_FRAMES`] frames' decisions (a live stream's
    /// smoothed label; fewer at the start of a sequence).
    pub window_confusion: ConfusionMatrix,
    /// Per sequence, by the configuration's vote ([`ArchitectureConfig::sequence_vote`]).
    pub sequence_confusion: ConfusionMatrix,
    /// Per sequence, by the majority of its decisions ([`SequenceVote::Majority`]).
    pub sequence_confusion_majority: ConfusionMatrix,
    /// Per sequence, by its summed label histograms ([`SequenceVote::Histograms`]).
    pub sequence_confusion_histograms: ConfusionMatrix,
    /// Seconds training.
    pub train_seconds: f64,
    /// Frames trained on.
    pub train_frames: usize,
    /// Node counts per layer.
    pub nodes: Vec<(String, usize)>,
}

/// `readouts` evaluations of a model that labels nothing: every frame and every sequence of `test` counts
/// as unlabelled (F 0, accuracy 0); no training, no nodes.
pub fn unlabelled_evaluations(
    classes: &[String],
    test: &[&LabelledSequence],
    readouts: usize,
) -> Vec<Evaluation> {
    let mut e = Evaluation {
        confusion: ConfusionMatrix::new(classes),
        window_confusion: ConfusionMatrix::new(classes),
        sequence_confusion: ConfusionMatrix::new(classes),
        sequence_confusion_majority: ConfusionMatrix::new(classes),
        sequence_confusion_histograms: ConfusionMatrix::new(classes),
        train_seconds: 0.0,
        train_frames: 0,
        nodes: Vec::new(),
    };
    for s in test {
        for _ in 0..s.poses.nrows() {
            e.confusion.add(s.label, None);
            e.window_confusion.add(s.label, None);
        }
        e.sequence_confusion.add(s.label, None);
        e.sequence_confusion_majority.add(s.label, None);
        e.sequence_confusion_histograms.add(s.label, None);
    }
    vec![e; readouts]
}

/// At every decision, the majority of the last `w` decisions (ties to the lowest id; None entries do not
/// vote): the streaming vote of the hierarchy ([`SlidingVote`]) over a whole list.
pub fn sliding_majority(labels: &[Option<u32>], w: usize, classes: usize) -> Vec<Option<u32>> {
    let mut vote = SlidingVote::new(w, classes);
    labels.iter().map(|&l| vote.push(l)).collect()
}

/// The training and test sequences a candidate sees: with the feet appended to every frame when it
/// reads them ([`Candidate::feet`], [`LabelledSequence::input`]), and mirrored training copies added
/// when it asks ([`Candidate::mirror`]; the mirror swaps the feet in the 45-value frames too). (Its torso scaling is the
/// architecture's own, [`ArchitectureConfig::torso_scaling`], applied by the hierarchy.)
pub fn candidate_sets(
    candidate: &Candidate,
    train: &[&LabelledSequence],
    test: &[&LabelledSequence],
) -> (Vec<LabelledSequence>, Vec<LabelledSequence>) {
    let own = |s: &LabelledSequence| {
        if candidate.feet && s.has_feet() {
            LabelledSequence {
                poses: s.input(s.poses.ncols() + FEET_VALUES).into_owned(),
                feet: None,
                ..s.clone()
            }
        } else {
            s.clone()
        }
    };
    let mut tr: Vec<LabelledSequence> = train.iter().map(|s| own(s)).collect();
    if candidate.mirror {
        let copies: Vec<LabelledSequence> = tr
            .iter()
            .map(|s| LabelledSequence {
                id: format!("{}-mirrored", s.id),
                subject: s.subject,
                label: s.label,
                poses: mirrored(&s.poses),
                // A candidate reading the feet has them in `poses` already (mirrored with them);
                // the others never read them.
                feet: None,
            })
            .collect();
        tr.extend(copies);
    }
    let te: Vec<LabelledSequence> = test.iter().map(|s| own(s)).collect();
    (tr, te)
}

/// Whether every sequence of `seqs` carries its feet, so that candidates reading them
/// ([`Candidate::feet`]) can train on them.
pub fn all_have_feet(seqs: &[&LabelledSequence]) -> bool {
    !seqs.is_empty() && seqs.iter().all(|s| s.has_feet())
}

/// [`evaluate`] with the candidate's pose scaling and training augmentation.
pub fn evaluate_candidate(
    candidate: &Candidate,
    classes: &[String],
    train: &[&LabelledSequence],
    test: &[&LabelledSequence],
) -> Result<Evaluation> {
    let readout = (
        candidate.config.readout_neighbours,
        candidate.config.frame_window,
    );
    let mut e = evaluate_candidate_readouts(candidate, classes, train, test, &[readout])?;
    Ok(e.pop().expect("one readout"))
}

/// [`evaluate_readouts`] with the candidate's pose scaling and training augmentation.
pub fn evaluate_candidate_readouts(
    candidate: &Candidate,
    classes: &[String],
    train: &[&LabelledSequence],
    test: &[&LabelledSequence],
    readouts: &[(usize, usize)],
) -> Result<Vec<Evaluation>> {
    if !candidate.mirror && !candidate.feet {
        return evaluate_readouts(&candidate.config, classes, train, test, readouts);
    }
    let (tr, te) = candidate_sets(candidate, train, test);
    evaluate_readouts(
        &candidate.config,
        classes,
        &tr.iter().collect::<Vec<_>>(),
        &te.iter().collect::<Vec<_>>(),
        readouts,
    )
}

/// The candidate trained on `train` (with its mirrored training copies when it asks for them,
/// [`Candidate::mirror`]) through [`crate::memo`]: the model [`evaluate_candidate`] tests, its report and
/// the seconds its training took. For protocols that read a model in their own way (restricted to some of
/// its classes, say, [`crate::Hierarchy::predict_sequence_restricted`]).
pub fn train_candidate(
    candidate: &Candidate,
    classes: &[String],
    train: &[&LabelledSequence],
) -> Result<(Hierarchy, crate::TrainingReport, f64)> {
    let (tr, _) = candidate_sets(candidate, train, &[]);
    let seqs: Vec<TrainingSequence> = tr
        .iter()
        .map(|s| TrainingSequence::labelled(s.poses.view(), s.label))
        .collect();
    crate::memo::train_memoised(&candidate.config, classes, &seqs)
}

/// Trains `config` on `train` and tests on `test` (with the config's own readout).
pub fn evaluate(
    config: &ArchitectureConfig,
    classes: &[String],
    train: &[&LabelledSequence],
    test: &[&LabelledSequence],
) -> Result<Evaluation> {
    let readout = (config.readout_neighbours, config.frame_window);
    let mut e = evaluate_readouts(config, classes, train, test, &[readout])?;
    Ok(e.pop().expect("one readout"))
}

/// Trains `config` on `train` once and tests on `test` with each readout `(readout_neighbours,
/// frame_window)` ([`crate::Hierarchy::predict_sequence_readouts`]: the layers run once a sequence), one
/// evaluation a readout, in order. The training and the whole evaluation go through [`crate::memo`] (a
/// repeated training, or a repeated evaluation, is served from it when the memo is on).
pub fn evaluate_readouts(
    config: &ArchitectureConfig,
    classes: &[String],
    train: &[&LabelledSequence],
    test: &[&LabelledSequence],
    readouts: &[(usize, usize)],
) -> Result<Vec<Evaluation>> {
    let seqs: Vec<TrainingSequence> = train
        .iter()
        .map(|s| TrainingSequence::labelled(s.poses.view(), s.label))
        .collect();
    crate::memo::evaluations_memoised(config, classes, &seqs, test, readouts, || {
        evaluate_trained(config, classes, &seqs, test, readouts)
    })
}

/// [`evaluate_readouts`] without the evaluation memo (the training still goes through it).
fn evaluate_trained(
    config: &ArchitectureConfig,
    classes: &[String],
    seqs: &[TrainingSequence<'_>],
    test: &[&LabelledSequence],
    readouts: &[(usize, usize)],
) -> Result<Vec<Evaluation>> {
    let (model, report, train_seconds) = crate::memo::train_memoised(config, classes, seqs)?;
    let nodes: Vec<(String, usize)> = report
        .layers
        .iter()
        .map(|l| (l.name.clone(), l.nodes))
        .collect();
    let mut out: Vec<Evaluation> = readouts
        .iter()
        .map(|_| Evaluation {
            confusion: ConfusionMatrix::new(classes),
            window_confusion: ConfusionMatrix::new(classes),
            sequence_confusion: ConfusionMatrix::new(classes),
            sequence_confusion_majority: ConfusionMatrix::new(classes),
            sequence_confusion_histograms: ConfusionMatrix::new(classes),
            train_seconds,
            train_frames: report.frames,
            nodes: nodes.clone(),
        })
        .collect();
    let w = (WINDOW_FRAMES / config.decision_interval.max(1)).max(1);
    for s in test {
        // Every sequence is read with copies of its first frame before it ([`padded_for_warm_up`]),
        // so that each of its own frames is labelled, whatever the candidate's warm-up: candidates
        // are scored on the same frames, and a clip shorter than the warm-up gets labels too.
        let input = s.input(model.pose_dim());
        let padded = padded_for_warm_up(&model, input.view());
        let poses = padded.as_ref().map_or(input.view(), |p| p.view());
        let predictions = model.predict_sequence_readouts(poses, readouts)?;
        for (e, p) in out.iter_mut().zip(predictions) {
            let labels: Vec<Option<u32>> = p.decisions.iter().map(|d| d.label).collect();
            for &l in &labels {
                e.confusion.add(s.label, l);
            }
            for l in sliding_majority(&labels, w, classes.len()) {
                e.window_confusion.add(s.label, l);
            }
            e.sequence_confusion.add(s.label, p.label);
            e.sequence_confusion_majority.add(s.label, p.votes.majority);
            e.sequence_confusion_histograms
                .add(s.label, p.votes.histograms);
        }
    }
    Ok(out)
}

/// The sequence with [`Hierarchy::warm_up`] copies of its first frame before it (the frames the layers'
/// windows and the motion lag need before the top layer has an input), so that every frame of its own
/// is labelled: the copies, standing still, are all inside the warm-up and give no label, and the
/// sequence's first frames are read as if the person had held the first pose before it began. None for
/// an empty sequence or a model without warm-up (read as it is). Without it a sequence's first
/// `warm_up` frames would go unlabelled: how many depends on the architecture (a top layer with a long
/// stride waits seconds), so candidates would be scored on different frames, and a clip shorter than
/// the warm-up (UTKinect's shortest are a few frames) would get no label at all.
pub fn padded_for_warm_up(
    model: &Hierarchy,
    poses: ndarray::ArrayView2<'_, f64>,
) -> Option<Array2<f64>> {
    let (n, d) = poses.dim();
    let warm = model.warm_up();
    if n == 0 || warm == 0 {
        return None;
    }
    let mut out = Array2::zeros((warm + n, d));
    for t in 0..warm {
        out.row_mut(t).assign(&poses.row(0));
    }
    out.slice_mut(ndarray::s![warm.., ..]).assign(&poses);
    Some(out)
}

/// The distinct subjects of `seqs`, in increasing order.
pub fn subjects(seqs: &[&LabelledSequence]) -> Vec<u32> {
    let mut s: Vec<u32> = seqs.iter().map(|p| p.subject).collect();
    s.sort();
    s.dedup();
    s
}

/// A named architecture variant of a grid.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// The spec it was built from (see [`variant`]).
    pub name: String,
    /// The architecture.
    pub config: ArchitectureConfig,
    /// Train also on left-right mirrored copies of the training sequences (see [`mirrored`]).
    pub mirror: bool,
    /// Read both feet beside the 13 joints (45 values a frame, [`LabelledSequence::feet`]): the
    /// variant token `feet`, the overlay key `feet = true`. A departure from the chapter, which drops
    /// the feet; the selection keeps it only where the training subjects' validation says so (the
    /// feet of some sensors are noisy, CAD-60's among them).
    pub feet: bool,
    /// The readouts `(readout_neighbours, frame_window)` scored with it ([`readout_grid`]; the chapter's
    /// (1, 1) first). They need no retraining: one training a fold scores them all.
    pub readouts: Vec<(usize, usize)>,
}

impl Candidate {
    /// A candidate given as an overlay file (`text`, [`crate::config::overlay`]) over `base` (with the
    /// grid's subsampling, [`candidates`], and `seed`): the overlay's keys, plus one key of its own,
    /// `mirror = true` for mirrored training copies ([`mirrored`]).
    pub fn from_overlay(
        base: &ArchitectureConfig,
        name: &str,
        text: &str,
        quick: bool,
        seed: u64,
    ) -> std::result::Result<Candidate, ConfigError> {
        let mut doc: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| ConfigError::Toml(e.to_string().trim().to_string()))?;
        let mut flag = |key: &str| match doc.remove(key) {
            None => Ok(false),
            Some(toml::Value::Boolean(b)) => Ok(b),
            Some(v) => Err(ConfigError::BadValue {
                table: "top level".into(),
                key: key.into(),
                message: format!("expected true or false, got {v}"),
            }),
        };
        let mirror = flag("mirror")?;
        let feet = flag("feet")?;
        let mut base = with_subsample(base, 4, 2);
        base.seed = seed;
        let config = base.with_overlay(&toml::to_string(&doc).expect("a TOML table serializes"))?;
        Ok(Candidate {
            readouts: readout_grid(&config, quick),
            config,
            name: name.to_string(),
            mirror,
            feet,
        })
    }

    /// The candidate as an overlay over `base` (the grid's subsampling and `seed` applied as in
    /// [`candidates`]), `mirror = true` included: the file [`Candidate::from_overlay`] reads back to the
    /// same candidate. None when no overlay gives its config exactly.
    pub fn overlay(&self, base: &ArchitectureConfig, seed: u64) -> Option<String> {
        let mut base = with_subsample(base, 4, 2);
        base.seed = seed;
        let text = base.overlay_to(&self.config)?;
        let feet = if self.feet { "feet = true\n" } else { "" };
        let mirror = if self.mirror { "mirror = true\n" } else { "" };
        Some(format!("{feet}{mirror}{text}"))
    }

    /// The candidate with readout `(k, w)` in its architecture (and its name).
    pub fn with_readout(&self, (k, w): (usize, usize)) -> Candidate {
        let mut c = self.clone();
        c.config.readout_neighbours = k;
        c.config.frame_window = w;
        c.readouts = vec![(k, w)];
        c
    }
}

/// The nearest top nodes k of the readout grid ([`ArchitectureConfig::readout_neighbours`]).
pub const READOUT_NEIGHBOURS: [usize; 4] = [1, 3, 5, 9];

/// The frame windows w of the readout grid ([`ArchitectureConfig::frame_window`]): 1 frame,
/// and about 1/3, 1, 2, 4 and 8 s at CAD-60's 15 fps. A longer window steadies the label over a long
/// activity and makes it slower to follow a change of activity (the new label wins after about w/2
/// frames); the model selection weighs the two on the training persons. The grid stops at 121 by design:
/// on recordings of one activity each the validation F per frame keeps rising with the window (it would
/// up to the whole recording), while a live label must follow a change of activity, which 121 frames do
/// within about 4 s (measured in `docs/notes/cad60-new-person-exploration.md`, session 13).
pub const FRAME_WINDOWS: [usize; 6] = [1, 5, 15, 31, 61, 121];

/// The readouts scored for `config`: [`READOUT_NEIGHBOURS`] x [`FRAME_WINDOWS`] (quick: {1, 3} x {1, 5}),
/// (1, 1) first, w varying fastest; k > 1 only over a top network without temporal context (the config's
/// own rule: a Gamma-GWR top keeps k = 1).
pub fn readout_grid(config: &ArchitectureConfig, quick: bool) -> Vec<(usize, usize)> {
    let (ks, ws): (&[usize], &[usize]) = if quick {
        (&[1, 3], &[1, 5])
    } else {
        (&READOUT_NEIGHBOURS, &FRAME_WINDOWS)
    };
    let mut out = Vec::new();
    for &k in ks {
        for &w in ws {
            let mut c = config.clone();
            c.readout_neighbours = k;
            c.frame_window = w;
            if c.validate().is_ok() {
                out.push((k, w));
            }
        }
    }
    out
}

/// Validation scores of one candidate: means over the leave-one-training-person-out folds.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Validation {
    /// Macro F per decision (the selection criterion).
    pub f_frame: f64,
    /// Macro F of the sliding-window majority.
    pub f_window: f64,
    /// Sequence accuracy by the candidate's own vote ([`ArchitectureConfig::sequence_vote`]).
    pub sequence_accuracy: f64,
    /// Sequence accuracy by the majority of the decisions.
    pub sequence_accuracy_majority: f64,
    /// Sequence accuracy by the summed label histograms.
    pub sequence_accuracy_histograms: f64,
}

impl Validation {
    /// The sequence vote of the higher validation sequence accuracy, `own` on a tie (how a selection
    /// chooses the vote of its chosen candidate and readout).
    pub fn better_vote(&self, own: SequenceVote) -> SequenceVote {
        let other = match own {
            SequenceVote::Majority => SequenceVote::Histograms,
            SequenceVote::Histograms => SequenceVote::Majority,
        };
        if self.sequence_accuracy_by(other) > self.sequence_accuracy_by(own) {
            other
        } else {
            own
        }
    }

    /// Sequence accuracy by `vote`.
    pub fn sequence_accuracy_by(&self, vote: SequenceVote) -> f64 {
        match vote {
            SequenceVote::Majority => self.sequence_accuracy_majority,
            SequenceVote::Histograms => self.sequence_accuracy_histograms,
        }
    }
}

/// What [`select`] chose and measured.
#[derive(Debug, Clone)]
pub struct Selection {
    /// The chosen candidate's index in the grid.
    pub candidate: usize,
    /// The chosen readout `(readout_neighbours, frame_window)`.
    pub readout: (usize, usize),
    /// The chosen sequence vote: of the chosen candidate and readout, the vote with the higher mean
    /// validation sequence accuracy (ties to the candidate's own).
    pub sequence_vote: SequenceVote,
    /// Per candidate, per readout of its [`Candidate::readouts`] (in order), the validation scores: means
    /// over the folds the candidate ran ([`Selection::folds`]).
    pub scores: Vec<Vec<Validation>>,
    /// Per candidate, the validation folds it was trained on: all of them, or only the first when
    /// [`Schedule::Halving`] stopped it there. Only candidates that ran every fold can be chosen.
    pub folds: Vec<usize>,
}

impl Selection {
    /// The chosen candidate with the chosen readout and sequence vote in its architecture.
    pub fn chosen(&self, grid: &[Candidate]) -> Candidate {
        let mut c = grid[self.candidate].with_readout(self.readout);
        c.config.sequence_vote = self.sequence_vote;
        c
    }

    /// The validation scores of the chosen candidate and readout.
    pub fn chosen_scores(&self, grid: &[Candidate]) -> Validation {
        let r = grid[self.candidate]
            .readouts
            .iter()
            .position(|&r| r == self.readout)
            .expect("the chosen readout is one of the candidate's");
        self.scores[self.candidate][r]
    }

    /// Whether candidate `c` ran fewer folds than the chosen one ([`Schedule::Halving`] stopped it after
    /// the first).
    pub fn stopped_early(&self, c: usize) -> bool {
        self.folds[c] < self.folds[self.candidate]
    }

    /// The scores as JSON: per candidate its name, the folds it ran and, per readout, k, w and the scores.
    pub fn to_json(&self, grid: &[Candidate]) -> serde_json::Value {
        serde_json::Value::Array(
            grid.iter()
                .zip(&self.scores)
                .zip(&self.folds)
                .map(|((c, sc), folds)| {
                    json!({"candidate": c.name, "folds": folds, "readouts": c.readouts.iter().zip(sc).map(|(&(k, w), v)| {
                        json!({"readout_neighbours": k, "frame_window": w, "f_frame": v.f_frame,
                            "f_window": v.f_window, "sequence_accuracy": v.sequence_accuracy,
                            "sequence_accuracy_majority": v.sequence_accuracy_majority,
                            "sequence_accuracy_histograms": v.sequence_accuracy_histograms})
                    }).collect::<Vec<_>>()})
                })
                .collect(),
        )
    }
}

/// Scores each candidate with each of its readouts by leave-one-person-out over the training sequences
/// (mean macro F per decision; one training a candidate and fold scores all its readouts); the choice is
/// the best (candidate, readout) pair, ties to the first candidate, then the first readout (the chapter's
/// (1, 1)). The sequence vote is then chosen for that pair by mean validation sequence accuracy
/// ([`Selection::sequence_vote`]): the same trainings score both votes.
pub fn select(
    progress: &dyn SelectionProgress,
    grid: &[Candidate],
    classes: &[String],
    train: &[&LabelledSequence],
) -> Result<Selection> {
    select_folds(progress, grid, classes, train, usize::MAX)
}

/// The validation folds of [`select_folds`]: with more `persons` than `max_folds`, person number `i` (in
/// the order given) goes to fold `i mod max_folds`; otherwise one fold a person. Each fold lists the
/// persons it leaves out.
pub fn validation_folds(persons: &[u32], max_folds: usize) -> Vec<Vec<u32>> {
    let count = persons.len().min(max_folds.max(1));
    (0..count)
        .map(|f| persons.iter().copied().skip(f).step_by(count).collect())
        .collect()
}

/// As [`select`], with at most `max_folds` validation folds: with more training persons than that, the
/// persons (in increasing order) go to fold `i mod max_folds` by their position `i`, and each fold leaves
/// all of its persons out at once; with as many or fewer, every fold is one person ([`select`]). The way
/// to bound the selection's cost on data sets with many subjects.
pub fn select_folds(
    progress: &dyn SelectionProgress,
    grid: &[Candidate],
    classes: &[String],
    train: &[&LabelledSequence],
    max_folds: usize,
) -> Result<Selection> {
    select_scheduled(progress, grid, classes, train, max_folds, Schedule::Full)
}

/// [`select_folds`] on a [`Schedule`]: [`select_many`] of one grid.
pub fn select_scheduled(
    progress: &dyn SelectionProgress,
    grid: &[Candidate],
    classes: &[String],
    train: &[&LabelledSequence],
    max_folds: usize,
    schedule: Schedule,
) -> Result<Selection> {
    let mut s = select_many(progress, &[("", grid)], classes, train, max_folds, schedule)?;
    Ok(s.pop().expect("one selection a grid"))
}

/// How [`select_many`] spends its trainings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Schedule {
    /// Every candidate on every fold.
    Full,
    /// Successive halving with one cut (Jamieson and Talwalkar 2016, with its usual factor 2): every
    /// candidate is trained on the first fold, and the better half of them (rounded up) by their best F per
    /// frame there (over their readouts; ties to the earlier candidate) go on to the other folds; the
    /// choice is among those. With four candidates it saves a third of the trainings, with three (or two)
    /// two of nine (two of six: one of them chosen on one fold). With one fold it is [`Schedule::Full`].
    Halving,
}

/// [`select_folds`] for several grids on the same training sequences at once (architectures A and B of a
/// protocol, say), on a [`Schedule`]: every (grid, candidate, fold) training of a round joins one pool,
/// the costliest first, so that no core waits for the last fold of one grid before the next grid starts.
/// With [`Schedule::Full`] each grid's selection is the one [`select_folds`] makes of it alone (the
/// trainings are deterministic and gathered by job). A non-empty label prefixes the grid's progress
/// lines.
pub fn select_many(
    progress: &dyn SelectionProgress,
    grids: &[(&str, &[Candidate])],
    classes: &[String],
    train: &[&LabelledSequence],
    max_folds: usize,
    schedule: Schedule,
) -> Result<Vec<Selection>> {
    if grids.is_empty() {
        return Ok(Vec::new());
    }
    let groups = validation_folds(&subjects(train), max_folds);
    let prefix = |g: usize| match grids[g].0 {
        "" => String::new(),
        label => format!("{label}: "),
    };
    // Longest first (an estimate from the training frames, the mirrored copies and the layers' sizes), so
    // that the last fold to finish is a short one; the results are gathered by job, so the order changes
    // the wall time only.
    let cost = |&(g, c, f): &(usize, usize, usize)| -> f64 {
        let frames: usize = train
            .iter()
            .filter(|s| !groups[f].contains(&s.subject))
            .map(|s| s.poses.nrows())
            .sum();
        let candidate = &grids[g].1[c];
        let copies = if candidate.mirror { 2.0 } else { 1.0 };
        frames as f64 * copies * training_weight(&candidate.config)
    };
    let work = |&(g, c, f): &(usize, usize, usize)| -> Result<Vec<Evaluation>> {
        let candidate = &grids[g].1[c];
        let left_out = &groups[f];
        let inner_train: Vec<&LabelledSequence> = train
            .iter()
            .copied()
            .filter(|s| !left_out.contains(&s.subject))
            .collect();
        let inner_test: Vec<&LabelledSequence> = train
            .iter()
            .copied()
            .filter(|s| left_out.contains(&s.subject))
            .collect();
        let p = match left_out.as_slice() {
            [one] => format!("person {one}"),
            many => format!("persons {many:?}"),
        };
        let e = match evaluate_candidate_readouts(
            candidate,
            classes,
            &inner_train,
            &inner_test,
            &candidate.readouts,
        ) {
            // A candidate whose windows the training sequences are too short to fill (a long top
            // stride on short clips) cannot be trained here: it labels nothing, scores 0 and is not
            // chosen, and the others go on (if every candidate fails, so does the final training).
            Err(crate::HierarchyError::Data(reason @ DataError::TooFewInputs { .. })) => {
                progress.say(format!(
                    "  {}{} without {p}: cannot be trained ({reason}); it labels nothing",
                    prefix(g),
                    candidate.name,
                ));
                progress.advance();
                return Ok(unlabelled_evaluations(
                    classes,
                    &inner_test,
                    candidate.readouts.len(),
                ));
            }
            other => other?,
        };
        progress.say(format!(
            "  {}{} without {p}: F {:.3} (readout {:?}), best readout F {:.3}",
            prefix(g),
            candidate.name,
            e[0].confusion.metrics().f_score,
            candidate.readouts[0],
            best_f(&e),
        ));
        progress.advance();
        Ok(e)
    };
    let every = |folds: std::ops::Range<usize>, keep: &dyn Fn(usize, usize) -> bool| {
        let mut jobs = Vec::new();
        for (g, (_, grid)) in grids.iter().enumerate() {
            for c in (0..grid.len()).filter(|&c| keep(g, c)) {
                jobs.extend(folds.clone().map(|f| (g, c, f)));
            }
        }
        jobs
    };
    // A candidate that is the same model as an earlier one of its grid (the same architecture, copies,
    // input and readouts: a variant token with nothing to change, such as a top layer's stride where the top
    // has no window) is trained and scored once; its results are the earlier one's, bit for bit.
    let twin: Vec<Vec<usize>> = grids
        .iter()
        .enumerate()
        .map(|(g, (_, grid))| {
            (0..grid.len())
                .map(|c| {
                    let same = |o: &Candidate| {
                        (&o.config, o.mirror, o.feet, &o.readouts)
                            == (
                                &grid[c].config,
                                grid[c].mirror,
                                grid[c].feet,
                                &grid[c].readouts,
                            )
                    };
                    let first = grid.iter().position(same).expect("itself");
                    if first != c {
                        progress.say(format!(
                            "  {}{} is the same model as {} here: scored once",
                            prefix(g),
                            grid[c].name,
                            grid[first].name
                        ));
                    }
                    first
                })
                .collect()
        })
        .collect();
    // The distinct jobs of `jobs` (each twin mapped to its first), and where each job's result is.
    let distinct = |jobs: &[(usize, usize, usize)]| {
        let mut unique: Vec<(usize, usize, usize)> = Vec::new();
        let at: Vec<usize> = jobs
            .iter()
            .map(|&(g, c, f)| {
                let key = (g, twin[g][c], f);
                unique.iter().position(|u| *u == key).unwrap_or_else(|| {
                    unique.push(key);
                    unique.len() - 1
                })
            })
            .collect();
        (unique, at)
    };
    let run = |stage: &str, jobs: &[(usize, usize, usize)]| -> Result<Vec<Vec<Evaluation>>> {
        let (unique, at) = distinct(jobs);
        progress.stage(stage, unique.len());
        let done = longest_first(&unique, cost, work)?;
        Ok(at.iter().map(|&i| done[i].clone()).collect())
    };
    let mut jobs: Vec<(usize, usize, usize)>;
    let mut folds: Vec<Vec<Evaluation>>;
    match schedule {
        Schedule::Halving if groups.len() > 1 => {
            jobs = every(0..1, &|_, _| true);
            folds = run(
                "validation, first fold (every candidate; the better half goes on)",
                &jobs,
            )?;
            // Per grid, its candidates by their first fold's best F (over their readouts), best first,
            // ties to the earlier candidate; the first half (rounded up) goes on.
            let mut ahead: Vec<(usize, usize)> = Vec::new();
            for (g, (_, grid)) in grids.iter().enumerate() {
                let mut ranked: Vec<(usize, f64)> = jobs
                    .iter()
                    .zip(&folds)
                    .filter(|((jg, _, _), _)| *jg == g)
                    .map(|(&(_, c, _), e)| (c, best_f(e)))
                    .collect();
                ranked.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
                let keep = grid.len().div_ceil(2);
                for (i, &(c, f)) in ranked.iter().enumerate() {
                    if i < keep {
                        ahead.push((g, c));
                    } else {
                        progress.say(format!(
                            "{}{} stops after the first fold: F {f:.3}, not in the better {keep} of {}",
                            prefix(g),
                            grid[c].name,
                            grid.len()
                        ));
                    }
                }
            }
            let rest = every(1..groups.len(), &|g, c| ahead.contains(&(g, c)));
            folds.extend(run(
                "validation, other folds (the better half of the candidates)",
                &rest,
            )?);
            jobs.extend(rest);
        }
        _ => {
            jobs = every(0..groups.len(), &|_, _| true);
            folds = run(
                "validation folds (candidates x training persons left out)",
                &jobs,
            )?;
        }
    }
    let all_folds = groups.len().max(1);
    let mut selections = Vec::with_capacity(grids.len());
    for (g, (_, grid)) in grids.iter().enumerate() {
        let mut scores = Vec::new();
        let mut ran = Vec::new();
        let mut best: Option<(usize, usize, f64)> = None;
        for (c, Candidate { name, readouts, .. }) in grid.iter().enumerate() {
            let evals: Vec<&Vec<Evaluation>> = jobs
                .iter()
                .zip(&folds)
                .filter(|((jg, jc, _), _)| (*jg, *jc) == (g, c))
                .map(|(_, e)| e)
                .collect();
            let n = evals.len().max(1) as f64;
            let mut per_readout = Vec::with_capacity(readouts.len());
            for (r, &(k, w)) in readouts.iter().enumerate() {
                let mut v = Validation {
                    f_frame: 0.0,
                    f_window: 0.0,
                    sequence_accuracy: 0.0,
                    sequence_accuracy_majority: 0.0,
                    sequence_accuracy_histograms: 0.0,
                };
                for e in &evals {
                    let e = &e[r];
                    v.f_frame += e.confusion.metrics().f_score / n;
                    v.f_window += e.window_confusion.metrics().f_score / n;
                    v.sequence_accuracy += e.sequence_confusion.metrics().accuracy / n;
                    v.sequence_accuracy_majority +=
                        e.sequence_confusion_majority.metrics().accuracy / n;
                    v.sequence_accuracy_histograms +=
                        e.sequence_confusion_histograms.metrics().accuracy / n;
                }
                progress.say(format!(
                    "validation {}{name}, readout k {k} w {w}: mean F per frame {:.3}, per window {:.3}, \
                     sequence accuracy {:.3} (majority {:.3}, histograms {:.3}; {} of {all_folds} folds)",
                    prefix(g),
                    v.f_frame,
                    v.f_window,
                    v.sequence_accuracy,
                    v.sequence_accuracy_majority,
                    v.sequence_accuracy_histograms,
                    evals.len(),
                ));
                if evals.len() == all_folds && best.is_none_or(|(_, _, f)| v.f_frame > f) {
                    best = Some((c, r, v.f_frame));
                }
                per_readout.push(v);
            }
            scores.push(per_readout);
            ran.push(evals.len());
        }
        let (candidate, r, _) = best.ok_or(DataError::NoCandidates)?;
        let sequence_vote = scores[candidate][r].better_vote(grid[candidate].config.sequence_vote);
        selections.push(Selection {
            candidate,
            readout: grid[candidate].readouts[r],
            sequence_vote,
            scores,
            folds: ran,
        });
    }
    Ok(selections)
}

/// The best macro F per decision of one training's readouts.
fn best_f(e: &[Evaluation]) -> f64 {
    e.iter()
        .map(|e| e.confusion.metrics().f_score)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// A training's relative cost per frame: over the layers, node cap x inputs x window x epochs /
/// subsampling (the scan's work grows with the nodes and the input's length). Only orders the folds.
fn training_weight(config: &ArchitectureConfig) -> f64 {
    config
        .layers
        .iter()
        .map(|l| {
            (l.network.max_nodes() * l.inputs.len().max(1) * l.window.max(1) * l.epochs.max(1))
                as f64
                / l.subsample.max(1) as f64
        })
        .sum()
}

/// Runs `work` on every job on rayon's pool, the costliest first by `cost` (ties in job order): each
/// worker takes the next job of that order when it is free. The results come back in job order (the
/// first error in job order, if any), so they do not depend on the order run or the thread count.
pub fn longest_first<J: Sync, T: Send>(
    jobs: &[J],
    cost: impl Fn(&J) -> f64,
    work: impl Fn(&J) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    let costs: Vec<f64> = jobs.iter().map(cost).collect();
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by(|&a, &b| costs[b].total_cmp(&costs[a]).then(a.cmp(&b)));
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<Result<T>>>> = jobs.iter().map(|_| Mutex::new(None)).collect();
    let workers = rayon::current_num_threads().clamp(1, jobs.len().max(1));
    rayon::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|_| {
                while let Some(&j) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let r = work(&jobs[j]);
                    *slots[j].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
                }
            });
        }
    });
    slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .expect("every job is taken by a worker")
        })
        .collect()
}

/// The default candidates of the model selection (bench-eval's `SOM_RECOG_GRID`, `;`-separated specs,
/// replaces them for exploration).
///
/// Exploration (all by leave-one-training-person-out, mean macro F per frame, seed 7; the history is in
/// `docs/notes/cad60-new-person-exploration.md`) found torso scaling, mirrored training copies, online
/// labelling, higher node caps and lower distance thresholds (more nodes) to help together (rounds 1-5);
/// the per-layer probes then showed the motion stream carrying almost nothing (min-max scaling let
/// tracking glitches set its range; one-frame differences are mostly jitter), so rounds 6-7 added
/// percentile scaling (`robust`), motion over 5 frames (`lag5`), summed histograms for the sequence label
/// (`hist`) and a lower STS weight on the motion inputs (`mw=0.5`). Round 8 (session 15) replaced the
/// motion's differences by one speed per joint (`speed`: a frame 5-NN on the training persons gains 3-4
/// points of F from joint speeds beside the pose, while the raw differences cost it; the hierarchy
/// gains 1.8 points of validation F and 4 of sequence accuracy), tried strided windows (`strideX`, no
/// gain), and appended both hands relative to the head to every frame (`hands`: with `speed` another
/// 2.4 points of F and 4 of sequence accuracy; hands near the face tell drinking, a phone at the ear and
/// brushing teeth apart). The default grid is a ladder, each rung one idea more: the choice of rounds
/// 6-7, `+speed`, `+speed+hands`; the protocol chose among them itself. The round-5 candidate (stopped
/// after the first fold in every protocol) and `mw=0.5` (never chosen) left it. Round 9 (session 17):
/// every protocol had chosen `+speed+hands`, so the two rungs below it left the grid for two variants of
/// it whose top layer looks further back at the same cost (`ststrideX`: the STS window's 3 vectors X
/// frames apart; with layer 2's windows of 3 the top then sees 23 or 123 input frames, about 0.75 or
/// 4 s at 30 Hz, instead of 5): an activity that a single pose leaves ambiguous (a hand held still at
/// the face for a phone call, raised and lowered again for drinking) is told apart by what the body did
/// seconds before. On CAD-60's training persons the 123-frame span gained 3.7 points of F per frame
/// (`docs/notes/long-context.md`); a data set of short clips keeps the short span by its own validation.
/// Round 10 (session 19): every rung's distance thresholds at 0.4 of the preset's instead of 0.8
/// (`d0.4`: finer quantisation at the same node caps, and no slower). On the training subjects only:
/// CAD-60 (leave one of persons 1-3 out, the `ststride60` rung) validation F per frame 81.8 -> 82.9 and
/// sequence accuracy 91.4 -> 93.6; UI-PRMD (subjects 2, 3, 5, 6 train, 1, 4, 7 validate, the first
/// rung) 89.0 -> 90.0 and 92.7 -> 92.8, its training 37 -> 32 s. Doubling the caps as well (`cap4`) gave
/// CAD-60 another point (83.9) but UI-PRMD 90.2 / 92.2 for 1.7 times the training
/// (`docs/notes/seeds-and-capacity.md`). Round 11 (session 21): a rung that reads both feet beside the
/// 13 joints (`feet`; the chapter drops them): the common body has no ankles, so a straight-leg raise
/// and sitting, or a kick and a step, differ only below the knee. On UI-PRMD's validation split the
/// first rung with the feet gained 1.0 and 2.9 points of F per frame and 2.0 and 1.1 of sequence
/// accuracy (seeds 7 and 8); on CAD-60's training persons the `ststride60` rung with the feet lost 3.6
/// points of F (OpenNI's feet, often behind furniture, are noisy). So it is a rung of its own, one
/// idea more than the first, and each data set's selection keeps it or not
/// (`docs/notes/feet.md`); data without feet leave it out.
pub const DEFAULT_GRID: &[&str] = &[
    "torso+online+mirror+cap2+d0.4+robust+lag5+hist+speed+hands",
    "torso+online+mirror+cap2+d0.4+robust+lag5+hist+speed+hands+feet",
    "torso+online+mirror+cap2+d0.4+robust+lag5+hist+speed+hands+ststride10",
    "torso+online+mirror+cap2+d0.4+robust+lag5+hist+speed+hands+ststride60",
];

/// The candidates of a grid for architecture A (or B): the preset `base` (layer 1 trained on every 4th
/// frame, higher layers on every 2nd, the `seed`) with each spec's changes ([`variant`]; `+mirror` adds
/// mirrored training copies), each with its readouts ([`readout_grid`]).
pub fn candidates(
    base: &ArchitectureConfig,
    specs: &[String],
    quick: bool,
    seed: u64,
) -> std::result::Result<Vec<Candidate>, ConfigError> {
    let mut base = with_subsample(base, 4, 2);
    base.seed = seed;
    specs
        .iter()
        .map(|spec| {
            let has = |token: &str| spec.split('+').any(|t| t.trim() == token);
            let mirror = has("mirror");
            let feet = has("feet");
            let config = variant(&base, spec)?;
            Ok(Candidate {
                readouts: readout_grid(&config, quick),
                config,
                name: spec.clone(),
                mirror,
                feet,
            })
        })
        .collect()
}
