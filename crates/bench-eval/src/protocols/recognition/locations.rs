//! `cad60-locations`: the CAD-60 literature's protocol (Sung et al. 2012 and the papers after it). Each
//! of the 5 locations is its own classification among its activities; "new person" is leave one person
//! out (4 folds); precision and recall are macro over the location's classes, averaged over the folds,
//! then over the 5 locations. A recording belongs to every location that lists its activity.
//!
//! One fixed configuration for every location and fold: the model selection of `cad60-new-person`
//! (its grid and readout grid, leave-one-training-person-out on the chapter's split's training persons,
//! all 13 classes), run once. Re-running it per location and fold would cost 20 selections.

use super::cad60::{base_a, grid_table, header, pct, readout_section, write};
use super::*;
use crate::protocols::recognition_probes::{frame_knn, sequence_linear};
use hierarchy::metrics::ConfusionMatrix;
use hierarchy::select::train_candidate;

/// The words of `cad60-locations` (prose/cad60-locations.toml).
pub const LOCATIONS_PROSE: &str = include_str!("../prose/cad60-locations.toml");

/// Title of `cad60-locations`.
pub const LOCATIONS_TITLE: &str =
    "CAD-60 per location, new person (leave one person out), architecture A";

/// The literature's 5 locations and their activities, spelt as the CAD-60 loader spells them
/// (`datasets::cad60::ACTIVITIES`).
pub const CAD60_LOCATIONS: [(&str, &[&str]); 5] = [
    (
        "bathroom",
        &[
            "rinsing mouth with water",
            "brushing teeth",
            "wearing contact lenses",
        ],
    ),
    (
        "bedroom",
        &[
            "talking on the phone",
            "drinking water",
            "opening pill container",
        ],
    ),
    (
        "kitchen",
        &[
            "cooking (chopping)",
            "cooking (stirring)",
            "drinking water",
            "opening pill container",
        ],
    ),
    (
        "living room",
        &[
            "talking on the phone",
            "drinking water",
            "talking on couch",
            "relaxing on couch",
        ],
    ),
    (
        "office",
        &[
            "talking on the phone",
            "writing on whiteboard",
            "drinking water",
            "working on computer",
        ],
    ),
];

/// Stand-in locations over `features::synth` actions (overlapping, like CAD-60's), used only without the
/// real data set.
pub const SYNTHETIC_LOCATIONS: [(&str, &[&str]); 3] = [
    ("synthetic room 1", &["walk", "sit-down", "stand-up"]),
    ("synthetic room 2", &["pick-up", "wave", "clap", "walk"]),
    ("synthetic room 3", &["squat", "shoulder-abduction", "wave"]),
];

/// One location's classification task: its classes (in the location's order) and its recordings,
/// relabelled to those classes.
#[derive(Debug, Clone)]
pub struct LocationTask {
    /// Location name.
    pub name: String,
    /// Its activities.
    pub classes: Vec<String>,
    /// Its recordings (labels are indices into `classes`).
    pub sequences: Vec<LabelledSequence>,
}

/// Builds each location's task from `data` by activity name; an activity a location lists that is not
/// among `data.classes`, or that has no recording, is an error naming it (nothing is dropped silently).
pub fn location_tasks(data: &Data, locations: &[(&str, &[&str])]) -> Result<Vec<LocationTask>> {
    let mut out = Vec::with_capacity(locations.len());
    for &(name, activities) in locations {
        let mut map = Vec::with_capacity(activities.len());
        for a in activities {
            let Some(c) = data.classes.iter().position(|c| c == a) else {
                anyhow::bail!(
                    "location {name}: activity {a:?} is not among the data's classes {:?}",
                    data.classes
                );
            };
            if map.contains(&(c as u32)) {
                anyhow::bail!("location {name}: activity {a:?} is listed twice");
            }
            map.push(c as u32);
        }
        let sequences: Vec<LabelledSequence> = data
            .sequences
            .iter()
            .filter_map(|s| {
                let label = map.iter().position(|&c| c == s.label)? as u32;
                Some(LabelledSequence {
                    id: s.id.clone(),
                    subject: s.subject,
                    label,
                    poses: s.poses.clone(),
                    feet: s.feet.clone(),
                })
            })
            .collect();
        for (i, a) in activities.iter().enumerate() {
            if !sequences.iter().any(|s| s.label == i as u32) {
                anyhow::bail!("location {name}: activity {a:?} has no recording");
            }
        }
        out.push(LocationTask {
            name: name.to_string(),
            classes: activities.iter().map(|a| a.to_string()).collect(),
            sequences,
        });
    }
    Ok(out)
}

/// What one (location, test person) fold measured.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct FoldScores {
    /// The hierarchy per frame: macro precision, recall, F (harmonic of the two).
    pub precision: f64,
    /// See `precision`.
    pub recall: f64,
    /// See `precision`.
    pub f: f64,
    /// The hierarchy per recording (majority of its decisions): accuracy.
    pub sequence_accuracy: f64,
    /// The frame 5-NN per frame: macro precision.
    pub knn_precision: f64,
    /// Macro recall.
    pub knn_recall: f64,
    /// Harmonic of the two.
    pub knn_f: f64,
    /// The 5-NN's per-recording majority: accuracy.
    pub knn_sequence_accuracy: f64,
    /// The sequence-level logistic regression: accuracy per recording.
    pub linear_sequence_accuracy: f64,
}

impl FoldScores {
    fn add_scaled(&mut self, o: &FoldScores, w: f64) {
        self.precision += w * o.precision;
        self.recall += w * o.recall;
        self.f += w * o.f;
        self.sequence_accuracy += w * o.sequence_accuracy;
        self.knn_precision += w * o.knn_precision;
        self.knn_recall += w * o.knn_recall;
        self.knn_f += w * o.knn_f;
        self.knn_sequence_accuracy += w * o.knn_sequence_accuracy;
        self.linear_sequence_accuracy += w * o.linear_sequence_accuracy;
    }

    /// The mean of `scores`, with each F the harmonic mean of the mean precision and mean recall (how
    /// the literature's and the chapter's F follow from their P and R).
    pub fn mean(scores: &[FoldScores]) -> FoldScores {
        let mut m = FoldScores::default();
        let w = 1.0 / scores.len().max(1) as f64;
        for s in scores {
            m.add_scaled(s, w);
        }
        m.f = harmonic(m.precision, m.recall);
        m.knn_f = harmonic(m.knn_precision, m.knn_recall);
        m
    }
}

fn harmonic(p: f64, r: f64) -> f64 {
    if p + r > 0.0 {
        2.0 * p * r / (p + r)
    } else {
        0.0
    }
}

/// Both baselines on one location with `test_person` left out, trained on the location's recordings
/// (the literature's way: each location its own classification); the hierarchy's fields stay 0.
pub fn location_baselines(task: &LocationTask, test_person: u32) -> Result<FoldScores> {
    let (train, test) = location_split(task, test_person)?;
    let (frame, seq) = frame_knn(&task.classes, &train, &test, 1)?;
    let (lin, _, _) = sequence_linear(&task.classes, &train, &test)?;
    let (fm, sm) = (frame.metrics(), seq.metrics());
    Ok(FoldScores {
        knn_precision: fm.precision_macro,
        knn_recall: fm.recall_macro,
        knn_f: fm.f_score,
        knn_sequence_accuracy: sm.accuracy,
        linear_sequence_accuracy: lin.metrics().accuracy,
        ..Default::default()
    })
}

/// A location's recordings without and with `test_person`; an error when either side is empty.
fn location_split(
    task: &LocationTask,
    test_person: u32,
) -> Result<(Vec<&LabelledSequence>, Vec<&LabelledSequence>)> {
    let (test, train): (Vec<&LabelledSequence>, Vec<&LabelledSequence>) = task
        .sequences
        .iter()
        .partition(|s| s.subject == test_person);
    if train.is_empty() || test.is_empty() {
        anyhow::bail!(
            "location {}: leaving person {test_person} out leaves {} training and {} test recordings",
            task.name,
            train.len(),
            test.len()
        );
    }
    Ok((train, test))
}

/// What one model, restricted to one location's activities, did on that location's recordings of the
/// persons left out, with one readout (labels are the location's: indices into its classes).
#[derive(Debug, Clone)]
pub struct Restricted {
    /// Per decision.
    pub frames: ConfusionMatrix,
    /// Per decision, the majority of the last [`WINDOW_FRAMES`] frames' decisions.
    pub window: ConfusionMatrix,
    /// Per recording, the majority of its decisions.
    pub majority: ConfusionMatrix,
    /// Per recording, the argmax of its summed label histograms.
    pub histograms: ConfusionMatrix,
}

impl Restricted {
    /// The hierarchy's fields of a fold: macro precision and recall per decision, F the harmonic of the
    /// two, and per recording the accuracy of `vote`.
    pub fn fold_scores(&self, vote: SequenceVote) -> FoldScores {
        let m = self.frames.metrics();
        let seq = match vote {
            SequenceVote::Majority => &self.majority,
            SequenceVote::Histograms => &self.histograms,
        };
        FoldScores {
            precision: m.precision_macro,
            recall: m.recall_macro,
            f: harmonic(m.precision_macro, m.recall_macro),
            sequence_accuracy: seq.metrics().accuracy,
            ..Default::default()
        }
    }
}

/// Tests `model` (trained on every activity of `classes`) on each location's recordings of the persons
/// `left_out`, its labels restricted to the location's activities
/// ([`hierarchy::Hierarchy::predict_sequence_restricted`]: the label given that it is one of the
/// location's), with each of `readouts`. Result `[readout][location]`. A location without a recording
/// of those persons is an error.
pub fn restricted_scores(
    model: &hierarchy::Hierarchy,
    classes: &[String],
    tasks: &[LocationTask],
    left_out: &[u32],
    readouts: &[(usize, usize)],
) -> Result<Vec<Vec<Restricted>>> {
    let w = (WINDOW_FRAMES / model.config().decision_interval.max(1)).max(1);
    let allowed: Vec<Vec<u32>> = tasks
        .iter()
        .map(|task| {
            task.classes
                .iter()
                .map(|c| {
                    classes
                        .iter()
                        .position(|d| d == c)
                        .map(|i| i as u32)
                        .ok_or_else(|| {
                            anyhow::anyhow!(
                                "location {}: activity {c:?} is not a class of the model",
                                task.name
                            )
                        })
                })
                .collect::<Result<_>>()
        })
        .collect::<Result<_>>()?;
    // [location][readout]
    let mut scores: Vec<Vec<Restricted>> = tasks
        .iter()
        .map(|task| {
            let empty = || ConfusionMatrix::new(&task.classes);
            readouts
                .iter()
                .map(|_| Restricted {
                    frames: empty(),
                    window: empty(),
                    majority: empty(),
                    histograms: empty(),
                })
                .collect()
        })
        .collect();
    // Each recording once, with every location it belongs to (the layers run once a recording; its
    // copies in the locations' tasks share its id and poses), in the order first met.
    let mut recordings: Vec<(&LabelledSequence, Vec<(usize, u32)>)> = Vec::new();
    for (l, task) in tasks.iter().enumerate() {
        let mut any = false;
        for s in task
            .sequences
            .iter()
            .filter(|s| left_out.contains(&s.subject))
        {
            any = true;
            match recordings
                .iter_mut()
                .find(|(r, _)| r.id == s.id && r.subject == s.subject && r.poses == s.poses)
            {
                Some((_, at)) => at.push((l, s.label)),
                None => recordings.push((s, vec![(l, s.label)])),
            }
        }
        if !any {
            anyhow::bail!(
                "location {}: no recording of the persons {left_out:?}",
                task.name
            );
        }
    }
    for (s, at) in &recordings {
        let subsets: Vec<&[u32]> = at.iter().map(|&(l, _)| allowed[l].as_slice()).collect();
        // Every frame labelled, as in `hierarchy::select::evaluate_readouts`.
        let input = s.input(model.pose_dim());
        let padded = hierarchy::select::padded_for_warm_up(model, input.view());
        let poses = padded.as_ref().map_or(input.view(), |p| p.view());
        let predictions = model
            .predict_sequence_restricted(poses, readouts, &subsets)
            .with_context(|| format!("recording {}", s.id))?;
        for (&(l, truth), per_readout) in at.iter().zip(predictions) {
            let local = |c: Option<u32>| {
                c.and_then(|c| allowed[l].iter().position(|&a| a == c))
                    .map(|i| i as u32)
            };
            for (sc, p) in scores[l].iter_mut().zip(per_readout) {
                let labels: Vec<Option<u32>> = p.decisions.iter().map(|d| local(d.label)).collect();
                for &c in &labels {
                    sc.frames.add(truth, c);
                }
                for c in sliding_majority(&labels, w, tasks[l].classes.len()) {
                    sc.window.add(truth, c);
                }
                sc.majority.add(truth, local(p.votes.majority));
                sc.histograms.add(truth, local(p.votes.histograms));
            }
        }
    }
    // [readout][location]
    let mut out: Vec<Vec<Restricted>> = (0..readouts.len()).map(|_| Vec::new()).collect();
    for per_location in scores {
        for (o, sc) in out.iter_mut().zip(per_location) {
            o.push(sc);
        }
    }
    Ok(out)
}

/// [`restricted_scores`] of a model that labels nothing: every frame and every recording of the persons
/// `left_out` counts as unlabelled in each of its locations. Result `[readout][location]`.
pub fn unlabelled_restricted(
    tasks: &[LocationTask],
    left_out: &[u32],
    readouts: usize,
) -> Vec<Vec<Restricted>> {
    let per_location: Vec<Restricted> = tasks
        .iter()
        .map(|task| {
            let empty = || ConfusionMatrix::new(&task.classes);
            let mut r = Restricted {
                frames: empty(),
                window: empty(),
                majority: empty(),
                histograms: empty(),
            };
            for s in task
                .sequences
                .iter()
                .filter(|s| left_out.contains(&s.subject))
            {
                for _ in 0..s.poses.nrows() {
                    r.frames.add(s.label, None);
                    r.window.add(s.label, None);
                }
                r.majority.add(s.label, None);
                r.histograms.add(s.label, None);
            }
            r
        })
        .collect();
    vec![per_location; readouts]
}

/// The sequences of `data` without the persons `left_out`.
fn without<'a>(data: &'a Data, left_out: &[u32]) -> Vec<&'a LabelledSequence> {
    data.sequences
        .iter()
        .filter(|s| !left_out.contains(&s.subject))
        .collect()
}

/// Every (location, test person) fold; result `[location][fold]` in the order of `tasks` and
/// `test_persons`. Per test person the hierarchy is trained once on every activity of the other persons
/// ([`restricted_scores`]: restricted to each location's activities, with the candidate's readout and
/// vote); the baselines per location ([`location_baselines`]). In parallel, independent of the thread
/// count (each fold is deterministic).
pub fn location_folds(
    ctx: &Context,
    candidate: &Candidate,
    data: &Data,
    tasks: &[LocationTask],
    test_persons: &[u32],
) -> Result<Vec<Vec<FoldScores>>> {
    let jobs: Vec<(usize, u32)> = (0..tasks.len())
        .flat_map(|l| test_persons.iter().map(move |&p| (l, p)))
        .collect();
    ctx.stage(
        format!(
            "the hierarchy trained once a person left out (every activity) and tested per location, \
             and both baselines per location and person ({} folds)",
            jobs.len()
        ),
        test_persons.len() + jobs.len(),
    );
    let readout = (
        candidate.config.readout_neighbours,
        candidate.config.frame_window,
    );
    let (hier, base) = rayon::join(
        || {
            try_parallel_map(test_persons, &|&p| {
                let (model, _, _) =
                    train_candidate(candidate, &data.classes, &without(data, &[p]))?;
                let mut r = restricted_scores(&model, &data.classes, tasks, &[p], &[readout])?;
                let r: Vec<FoldScores> = r
                    .pop()
                    .expect("one readout")
                    .iter()
                    .map(|s| s.fold_scores(candidate.config.sequence_vote))
                    .collect();
                for (t, s) in tasks.iter().zip(&r) {
                    ctx.say(format!(
                        "hierarchy, {} without person {p}: F {:.3}, per recording {:.3}",
                        t.name, s.f, s.sequence_accuracy
                    ));
                }
                ctx.advance();
                Ok(r)
            })
        },
        || {
            try_parallel_map(&jobs, &|&(l, p)| {
                let s = location_baselines(&tasks[l], p)?;
                ctx.say(format!(
                    "baselines, {} without person {p}: 5-NN F {:.3}, logistic {:.3}",
                    tasks[l].name, s.knn_f, s.linear_sequence_accuracy
                ));
                ctx.advance();
                Ok(s)
            })
        },
    );
    let (hier, base) = (hier?, base?);
    Ok((0..tasks.len())
        .map(|l| {
            test_persons
                .iter()
                .enumerate()
                .map(|(i, _)| {
                    let mut s = base[l * test_persons.len() + i];
                    let h = hier[i][l];
                    s.precision = h.precision;
                    s.recall = h.recall;
                    s.f = h.f;
                    s.sequence_accuracy = h.sequence_accuracy;
                    s
                })
                .collect()
        })
        .collect())
}

/// The validation scores of one readout over the folds a candidate ran (`[fold][location]`): per
/// location the means over the folds, then the means over the locations (each F the harmonic of the
/// mean precision and recall, as the protocol's).
fn location_validation(folds: &[&Vec<Restricted>], own: SequenceVote) -> Validation {
    let locations = folds.first().map_or(0, |f| f.len());
    let mean_over = |score: &dyn Fn(&Restricted) -> FoldScores| -> FoldScores {
        let per_location: Vec<FoldScores> = (0..locations)
            .map(|l| FoldScores::mean(&folds.iter().map(|f| score(&f[l])).collect::<Vec<_>>()))
            .collect();
        FoldScores::mean(&per_location)
    };
    let frame = mean_over(&|r| r.fold_scores(own));
    let window = mean_over(&|r| {
        let m = r.window.metrics();
        FoldScores {
            precision: m.precision_macro,
            recall: m.recall_macro,
            ..Default::default()
        }
    });
    let majority = mean_over(&|r| r.fold_scores(SequenceVote::Majority));
    let histograms = mean_over(&|r| r.fold_scores(SequenceVote::Histograms));
    Validation {
        f_frame: frame.f,
        f_window: window.f,
        sequence_accuracy: frame.sequence_accuracy,
        sequence_accuracy_majority: majority.sequence_accuracy,
        sequence_accuracy_histograms: histograms.sequence_accuracy,
    }
}

/// The model selection of `cad60-locations`, by its own measure: each candidate of `grid` is trained on
/// every activity of the persons `choosers` but one and tested, restricted per location
/// ([`restricted_scores`]), on the one left out, with every readout; scored by the protocol's measure
/// (the mean over the locations of the F per frame, [`location_validation`]). Successive halving as
/// [`Schedule::Halving`]: every candidate on the first fold, the better half (rounded up, by their best
/// F over their readouts there; ties to the earlier) on the others; the choice is the best (candidate,
/// readout) pair among those that ran every fold (ties to the earlier), and then its sequence vote by
/// the mean accuracy per recording (a tie keeps the candidate's own). The trainings are those of the
/// 13-class selection on the same persons (the memo serves them when it ran).
pub fn select_locations(
    ctx: &Context,
    grid: &[Candidate],
    data: &Data,
    tasks: &[LocationTask],
    choosers: &[u32],
    outside: &[u32],
) -> Result<Selection> {
    if grid.is_empty() || grid.iter().any(|c| c.readouts.is_empty()) {
        anyhow::bail!("the locations' model selection needs candidates with readouts");
    }
    let folds = validation_folds(choosers, usize::MAX);
    let work = |&(c, f): &(usize, usize)| -> Result<Vec<Vec<Restricted>>> {
        let candidate = &grid[c];
        let left: Vec<u32> = folds[f].iter().chain(outside).copied().collect();
        let model = match train_candidate(candidate, &data.classes, &without(data, &left)) {
            // As in `hierarchy::select::select_many`: a candidate whose windows the recordings cannot
            // fill labels nothing, scores 0 and is not chosen.
            Err(hierarchy::HierarchyError::Data(
                reason @ hierarchy::DataError::TooFewInputs { .. },
            )) => {
                ctx.say(format!(
                    "  {} without persons {:?}: cannot be trained ({reason}); it labels nothing",
                    candidate.name, folds[f]
                ));
                ctx.advance();
                return Ok(unlabelled_restricted(
                    tasks,
                    &folds[f],
                    candidate.readouts.len(),
                ));
            }
            other => other?.0,
        };
        let r = restricted_scores(&model, &data.classes, tasks, &folds[f], &candidate.readouts)?;
        let best = r
            .iter()
            .map(|per_loc| location_validation(&[per_loc], candidate.config.sequence_vote).f_frame)
            .fold(f64::NEG_INFINITY, f64::max);
        ctx.say(format!(
            "  {} without persons {:?}: best mean location F {best:.3}",
            candidate.name, folds[f]
        ));
        ctx.advance();
        Ok(r)
    };
    let first: Vec<(usize, usize)> = (0..grid.len()).map(|c| (c, 0)).collect();
    ctx.stage(
        "locations' validation, first fold (every candidate; the better half goes on)",
        first.len(),
    );
    let mut results = try_parallel_map(&first, &work)?;
    let mut jobs = first;
    if folds.len() > 1 {
        let mut ranked: Vec<(usize, f64)> = results
            .iter()
            .enumerate()
            .map(|(c, r)| {
                let best = r
                    .iter()
                    .map(|per_loc| {
                        location_validation(&[per_loc], grid[c].config.sequence_vote).f_frame
                    })
                    .fold(f64::NEG_INFINITY, f64::max);
                (c, best)
            })
            .collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        let keep = grid.len().div_ceil(2);
        let rest: Vec<(usize, usize)> = ranked[..keep]
            .iter()
            .flat_map(|&(c, _)| (1..folds.len()).map(move |f| (c, f)))
            .collect();
        ctx.stage(
            "locations' validation, other folds (the better half of the candidates)",
            rest.len(),
        );
        results.extend(try_parallel_map(&rest, &work)?);
        jobs.extend(rest);
    }
    let mut scores = Vec::with_capacity(grid.len());
    let mut ran = Vec::with_capacity(grid.len());
    let mut best: Option<(usize, usize, f64)> = None;
    for (c, candidate) in grid.iter().enumerate() {
        let mine: Vec<&Vec<Vec<Restricted>>> = jobs
            .iter()
            .zip(&results)
            .filter(|((jc, _), _)| *jc == c)
            .map(|(_, r)| r)
            .collect();
        let per_readout: Vec<Validation> = (0..candidate.readouts.len())
            .map(|r| {
                let per_fold: Vec<&Vec<Restricted>> = mine.iter().map(|m| &m[r]).collect();
                location_validation(&per_fold, candidate.config.sequence_vote)
            })
            .collect();
        if mine.len() == folds.len() {
            for (r, v) in per_readout.iter().enumerate() {
                if best.is_none_or(|(_, _, f)| v.f_frame > f) {
                    best = Some((c, r, v.f_frame));
                }
            }
        }
        scores.push(per_readout);
        ran.push(mine.len());
    }
    let (candidate, r, _) = best.expect("a candidate ran every fold");
    let sequence_vote = scores[candidate][r].better_vote(grid[candidate].config.sequence_vote);
    Ok(Selection {
        candidate,
        readout: grid[candidate].readouts[r],
        sequence_vote,
        scores,
        folds: ran,
    })
}

/// The parameter choice's section: the locations' own selection ([`select_locations`]), its tables in
/// the form of the 13-class selection's.
fn location_grid_section(
    prose: &Prose,
    grid: &[Candidate],
    selection: Option<&Selection>,
    choosers: &[u32],
    split_test: u32,
) -> Result<String> {
    let candidate = match selection {
        Some(sel) => sel.chosen(grid),
        None => grid[0].clone(),
    };
    let readout = match selection {
        Some(sel) => format!("\n{}", readout_section(&grid[sel.candidate], sel)?),
        None => String::new(),
    };
    prose.text(
        "grid",
        &[
            ("persons", format!("{choosers:?}")),
            ("split_test", split_test.to_string()),
            ("table", grid_table(grid, selection)),
            ("readout", readout),
            ("config", chosen_file(&candidate)),
        ],
    )
}

/// `cad60-locations`.
pub fn run_cad60_locations(ctx: &Context) -> Result<Outcome> {
    let id = "cad60-locations";
    let encoding = Encoding::Joints;
    let started = Instant::now();
    let data = cad60(ctx, encoding)?;
    let locations: &[(&str, &[&str])] = if data.real {
        &CAD60_LOCATIONS
    } else {
        &SYNTHETIC_LOCATIONS
    };
    let tasks = location_tasks(&data, locations)?;
    let persons = subjects(&data.sequences.iter().collect::<Vec<_>>());
    if persons.len() < 2 {
        anyhow::bail!("leave one person out needs at least 2 persons, found {persons:?}");
    }
    // The chapter's split: the last person tests; the others choose the configuration.
    let split_test = *persons.last().expect("two persons");
    let choosers: Vec<u32> = persons
        .iter()
        .copied()
        .filter(|&p| p != split_test)
        .collect();
    let grid = grid(&base_a(ctx), ctx.quick, ctx.seed, &data.sequences)?;
    let selection = if grid.len() > 1 || grid.iter().any(|c| c.readouts.len() > 1) {
        Some(select_locations(
            ctx,
            &grid,
            &data,
            &tasks,
            &choosers,
            &[split_test],
        )?)
    } else {
        None
    };
    let candidate = match &selection {
        Some(s) => s.chosen(&grid),
        None => grid[0].clone(),
    };
    // Quick: only the fold that tests the chapter's test person (the one fold the choice never saw).
    let test_persons: Vec<u32> = if ctx.quick {
        vec![split_test]
    } else {
        persons.clone()
    };
    let scores = location_folds(ctx, &candidate, &data, &tasks, &test_persons)?;
    let per_location: Vec<FoldScores> = scores.iter().map(|s| FoldScores::mean(s)).collect();
    let avg = FoldScores::mean(&per_location);
    let total_seconds = started.elapsed().as_secs_f64();

    let prose = Prose::parse(LOCATIONS_PROSE, "prose/cad60-locations.toml")?;
    let words = |name: &str| prose.text(name, &[]);
    let location_list = locations
        .iter()
        .map(|(l, a)| {
            prose.text(
                "location",
                &[("name", l.to_string()), ("activities", a.join(", "))],
            )
        })
        .collect::<Result<Vec<_>>>()?
        .join("; ");
    let prf = |p: f64, r: f64, f: f64| format!("{} / {} / {}", pct(p), pct(r), pct(f));
    let row = |name: &str, s: &FoldScores| {
        vec![
            name.to_string(),
            prf(s.precision, s.recall, s.f),
            pct(s.sequence_accuracy),
            prf(s.knn_precision, s.knn_recall, s.knn_f),
            pct(s.knn_sequence_accuracy),
            pct(s.linear_sequence_accuracy),
        ]
    };
    let count = [("count", tasks.len().to_string())];
    let mut rows: Vec<Vec<String>> = tasks
        .iter()
        .zip(&per_location)
        .map(|(t, s)| row(&t.name, s))
        .collect();
    rows.push(row(&prose.text("average_row", &count)?, &avg));
    let table = markdown_table(
        &[
            "location",
            "hierarchy P / R / F per frame",
            "hierarchy per recording",
            "5-NN P / R / F per frame",
            "5-NN majority per recording",
            "logistic per recording",
        ],
        &rows,
    );
    let beside = markdown_table(
        &["", "precision", "recall", "F"],
        &[
            vec![
                words("row_chapter")?,
                words("chapter_precision")?,
                words("chapter_recall")?,
                words("chapter_f")?,
            ],
            vec![
                words("row_peer")?,
                words("peer_precision")?,
                words("peer_recall")?,
                words("peer_f")?,
            ],
            vec![
                words("row_hierarchy")?,
                pct(avg.precision),
                pct(avg.recall),
                pct(avg.f),
            ],
            vec![
                words("row_knn")?,
                pct(avg.knn_precision),
                pct(avg.knn_recall),
                pct(avg.knn_f),
            ],
        ],
    );
    let fold_header: Vec<String> = std::iter::once("location".to_string())
        .chain(test_persons.iter().map(|p| format!("person {p} left out")))
        .collect();
    let fold_rows: Vec<Vec<String>> = tasks
        .iter()
        .zip(&scores)
        .map(|(t, s)| {
            std::iter::once(t.name.clone())
                .chain(
                    s.iter()
                        .map(|f| format!("{} / {}", pct(f.f), pct(f.sequence_accuracy))),
                )
                .collect()
        })
        .collect();
    let fold_header: Vec<&str> = fold_header.iter().map(String::as_str).collect();
    let text = prose.report(&[
        ("header", header(ctx, id, LOCATIONS_TITLE, &data, encoding)?),
        ("locations", location_list),
        (
            "tested",
            words(if test_persons.len() > 1 {
                "tested_many"
            } else {
                "tested_one"
            })?,
        ),
        ("test_persons", format!("{test_persons:?}")),
        (
            "quick",
            if ctx.quick {
                words("quick")?
            } else {
                String::new()
            },
        ),
        ("count", tasks.len().to_string()),
        ("choosers", format!("{choosers:?}")),
        ("classes", data.classes.len().to_string()),
        (
            "seen",
            words(if choosers.len() > 1 {
                "seen_many"
            } else {
                "seen_one"
            })?,
        ),
        ("split_test", split_test.to_string()),
        (
            "grid",
            location_grid_section(&prose, &grid, selection.as_ref(), &choosers, split_test)?,
        ),
        ("table", table),
        ("beside", beside),
        ("folds", markdown_table(&fold_header, &fold_rows)),
        (
            "recordings",
            tasks
                .iter()
                .map(|t| format!("{} {}", t.name, t.sequences.len()))
                .collect::<Vec<_>>()
                .join(", "),
        ),
        ("total_seconds", format!("{total_seconds:.0}")),
    ])?;
    let md = write(ctx, &format!("{id}.md"), &text)?;
    let rows_out = prose.summary(&[
        ("count", tasks.len().to_string()),
        (
            "quick",
            if ctx.quick {
                prose.text("summary_quick", &[])?
            } else {
                String::new()
            },
        ),
        ("precision", pct(avg.precision)),
        ("recall", pct(avg.recall)),
        ("f", pct(avg.f)),
        ("accuracy", pct(avg.sequence_accuracy)),
        ("knn_precision", pct(avg.knn_precision)),
        ("knn_recall", pct(avg.knn_recall)),
        ("knn_f", pct(avg.knn_f)),
        ("knn_accuracy", pct(avg.knn_sequence_accuracy)),
        ("linear_accuracy", pct(avg.linear_sequence_accuracy)),
        ("data", data.source.clone()),
    ])?;
    Ok(Outcome {
        rows: rows_out,
        files: vec![md],
        metrics: json!({
            "protocol": id,
            "data": data.source,
            "real_data": data.real,
            "seed": ctx.seed,
            "chosen": candidate.name,
            "chosen_on_persons": choosers,
            "config_toml": candidate.config.to_toml_string(),
            "validation": selection.as_ref().map(|s| s.to_json(&grid)),
            "test_persons": test_persons,
            "locations": tasks.iter().zip(&per_location).zip(&scores).map(|((t, m), f)| json!({
                "location": t.name, "classes": t.classes, "recordings": t.sequences.len(),
                "mean": m, "folds": f})).collect::<Vec<_>>(),
            "average": avg,
            "total_seconds": total_seconds,
        }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data_of(classes: &[&str], labels: &[(u32, u32)]) -> Data {
        Data {
            classes: classes.iter().map(|c| c.to_string()).collect(),
            sequences: labels
                .iter()
                .enumerate()
                .map(|(i, &(subject, label))| LabelledSequence {
                    id: format!("r{i}"),
                    subject,
                    label,
                    poses: Array2::from_elem((2, 3), i as f64),
                    feet: None,
                })
                .collect(),
            source: "test".into(),
            real: false,
            notes: vec![],
        }
    }

    #[test]
    fn the_locations_name_only_activities_of_the_loader() {
        for (l, acts) in CAD60_LOCATIONS {
            for a in acts {
                assert!(
                    datasets::cad60::ACTIVITIES.contains(a),
                    "{l}: {a} is not a loader activity"
                );
            }
        }
        let names: Vec<&str> = Action::ALL.iter().map(|a| a.name()).collect();
        for (_, acts) in SYNTHETIC_LOCATIONS {
            assert!(acts.iter().all(|a| names.contains(a)));
        }
    }

    #[test]
    fn a_recording_joins_every_location_of_its_activity_relabelled_and_unknown_activities_fail() {
        let data = data_of(&["a", "b", "c"], &[(1, 0), (1, 1), (2, 2), (2, 1)]);
        let locs: [(&str, &[&str]); 2] = [("x", &["b", "a"]), ("y", &["c", "b"])];
        let t = location_tasks(&data, &locs).unwrap();
        assert_eq!(t[0].classes, ["b", "a"]);
        let ids = |t: &LocationTask| {
            t.sequences
                .iter()
                .map(|s| (s.id.clone(), s.label))
                .collect::<Vec<_>>()
        };
        assert_eq!(
            ids(&t[0]),
            [("r0".into(), 1), ("r1".into(), 0), ("r3".into(), 0)]
        );
        assert_eq!(
            ids(&t[1]),
            [("r1".into(), 1), ("r2".into(), 0), ("r3".into(), 1)]
        );
        let e = location_tasks(&data, &[("z", &["a", "cooking"])]).unwrap_err();
        let e = format!("{e:#}");
        assert!(e.contains("location z") && e.contains("\"cooking\""), "{e}");
        let data = data_of(&["a", "b"], &[(1, 0)]);
        let e = format!(
            "{:#}",
            location_tasks(&data, &[("w", &["a", "b"])]).unwrap_err()
        );
        assert!(e.contains("\"b\" has no recording"), "{e}");
    }

    #[test]
    fn means_take_f_from_the_mean_precision_and_recall() {
        let a = FoldScores {
            precision: 1.0,
            recall: 0.5,
            f: 0.0,
            ..Default::default()
        };
        let b = FoldScores {
            precision: 0.5,
            recall: 0.5,
            f: 0.0,
            sequence_accuracy: 1.0,
            ..Default::default()
        };
        let m = FoldScores::mean(&[a, b]);
        assert!((m.precision - 0.75).abs() < 1e-12);
        assert!((m.recall - 0.5).abs() < 1e-12);
        assert!((m.f - 0.6).abs() < 1e-12);
        assert!((m.sequence_accuracy - 0.5).abs() < 1e-12);
    }

    #[test]
    fn location_folds_restrict_one_model_a_person_and_match_one_fold_run_alone() {
        let (classes, sequences, arch) =
            synthetic_task(&[Action::ALL[0], Action::ALL[4], Action::ALL[5]], 1, 60, 3);
        let data = Data {
            classes,
            sequences,
            source: "synthetic".into(),
            real: false,
            notes: vec![],
        };
        let tasks = location_tasks(
            &data,
            &[("one", &["walk", "wave"]), ("two", &["clap", "wave"])],
        )
        .unwrap();
        let candidate = Candidate {
            name: "small".into(),
            readouts: vec![(1, 1), (3, 5)],
            config: arch,
            mirror: false,
            feet: false,
        };
        let dir = tempfile::tempdir().unwrap();
        let ctx = Context {
            datasets: None,
            out_dir: dir.path().to_path_buf(),
            quick: true,
            seed: 3,
            verbose: false,
            progress: Default::default(),
        };
        let s = location_folds(&ctx, &candidate, &data, &tasks, &[1, 3]).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].len(), 2);
        for fold in s.iter().flatten() {
            for v in [
                fold.precision,
                fold.recall,
                fold.f,
                fold.sequence_accuracy,
                fold.knn_f,
                fold.knn_sequence_accuracy,
                fold.linear_sequence_accuracy,
            ] {
                assert!((0.0..=1.0).contains(&v), "{fold:?}");
            }
        }
        // The order of the results is that of (location, person), whatever the pool did: location
        // two without person 3 is the model trained on every activity of the others, restricted to
        // clap and wave, beside the baselines of that location alone.
        let (model, _, _) =
            train_candidate(&candidate, &data.classes, &without(&data, &[3])).unwrap();
        let r = restricted_scores(&model, &data.classes, &tasks, &[3], &[(1, 1)]).unwrap();
        let mut alone = location_baselines(&tasks[1], 3).unwrap();
        let h = r[0][1].fold_scores(candidate.config.sequence_vote);
        (
            alone.precision,
            alone.recall,
            alone.f,
            alone.sequence_accuracy,
        ) = (h.precision, h.recall, h.f, h.sequence_accuracy);
        assert_eq!(s[1][1], alone);
        // Restricted to a location, every decision is one of its activities: nothing unassigned
        // once the top has a label, and the confusion has the location's classes only.
        assert_eq!(r[0][1].frames.classes, ["clap", "wave"]);
        // Two well-separated synthetic actions: the 5-NN gets them all.
        assert!(s[0][0].knn_sequence_accuracy > 0.99, "{:?}", s[0][0]);
        // A person without recordings is an error, not an empty fold.
        let e = format!("{:#}", location_baselines(&tasks[0], 9).unwrap_err());
        assert!(e.contains("person 9") && e.contains("0 test"), "{e}");
        let e = format!(
            "{:#}",
            restricted_scores(&model, &data.classes, &tasks, &[9], &[(1, 1)]).unwrap_err()
        );
        assert!(e.contains("no recording of the persons [9]"), "{e}");
        // The locations' own selection: both candidates on the first fold, the better one on the
        // other; the choice ran every fold and its scores are probabilities.
        let other = Candidate {
            name: "other".into(),
            readouts: vec![(1, 1)],
            config: scale_thresholds(&candidate.config, 0.8),
            mirror: false,
            feet: false,
        };
        let grid = [candidate.clone(), other];
        let sel = select_locations(&ctx, &grid, &data, &tasks, &[1, 2], &[3]).unwrap();
        assert_eq!(sel.folds[sel.candidate], 2);
        assert_eq!(sel.folds.iter().sum::<usize>(), 3);
        for v in sel.scores.iter().flatten() {
            assert!((0.0..=1.0).contains(&v.f_frame), "{v:?}");
        }
        assert!(grid[sel.candidate].readouts.contains(&sel.readout));
        // A candidate whose top looks further back than the recordings are long cannot be trained:
        // it labels nothing, scores 0, and the selection chooses among the others.
        let mut long = Candidate {
            name: "long".into(),
            ..candidate.clone()
        };
        let top = long
            .config
            .layers
            .iter_mut()
            .find(|l| l.window > 1 && l.inputs.len() > 1)
            .expect("a windowed top");
        top.stride = 200;
        let grid = [long, candidate.clone()];
        let sel = select_locations(&ctx, &grid, &data, &tasks, &[1, 2], &[3]).unwrap();
        assert_eq!(sel.candidate, 1);
        assert!(sel.scores[0]
            .iter()
            .all(|v| v.f_frame == 0.0 && v.sequence_accuracy == 0.0));
        let none = unlabelled_restricted(&tasks, &[3], 2);
        assert_eq!((none.len(), none[0].len()), (2, tasks.len()));
        let frames: usize = tasks[0]
            .sequences
            .iter()
            .filter(|s| s.subject == 3)
            .map(|s| s.poses.nrows())
            .sum();
        assert_eq!(
            none[1][0].frames.unassigned.iter().sum::<u64>() as usize,
            frames
        );
    }
}
