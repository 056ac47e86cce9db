//! Action recognition with the pose-motion hierarchies (the chapter's Sections 3.1 and 3.2): CAD-60 new
//! person and leave-one-person-out, GWR against GNG, UI-PRMD movements, MSR Action3D and UTKinect, with
//! architecture A and architecture B.
//!
//! # Common method
//! - Features: the 13 common joints without the feet, relative to the hip centre (39 values; the
//!   chapter), or the body model of three centroids and two slopes (11 values; the chapter's KT data).
//!   Joints with confidence 0 are held at their last good position (causal, as a live stream would).
//!   Motion is computed inside the hierarchy. Inputs are min-max normalised on the training data.
//! - Metrics (`crate::metrics`), at three levels, each labelled in the results files:
//!   - per frame (per decision: every frame for A, every 10 frames for B, after each sequence's
//!     warm-up): precision, recall and F1 per class and macro; the headline F is the harmonic mean of
//!     macro precision and recall (the chapter's definition);
//!   - per window: at every decision, the majority of the last [`WINDOW_FRAMES`] frames' decisions (3 s,
//!     what a live stream reports), scored like the per-frame labels;
//!   - per sequence: the majority of all of a sequence's decisions, one label per recording (CAD-60's
//!     "new person" literature, after Sung et al., scores activities; with 15-16 test recordings one
//!     recording is 6 points of accuracy).
//!
//!   The chapter does not say which level its 91.9 / 90.2 / 91 is on; the results files put it beside
//!   all three.
//! - Parameters: a grid of architecture variants ([`variant`]; `SOM_RECOG_GRID` replaces the default
//!   grid and `SOM_RECOG_VALIDATE_ONLY` stops after the validation, for exploration) is scored by
//!   leave-one-training-person-out inside the training persons only (mean macro F per frame); the best is
//!   retrained on all training persons and tested once on the test person(s), who are never used for the
//!   choice. The grid, the scores and the chosen config (as a full architecture file) are in the results
//!   file. A candidate may add left-right mirrored copies of the training sequences ([`mirrored`]).
//! - Readout (a departure from the chapter, which labels a frame by its top BMU): each candidate is also
//!   scored with every readout of [`readout_grid`], k nearest top nodes weighted by 1/distance
//!   ([`READOUT_NEIGHBOURS`]; k > 1 only over a top without temporal context) by a causal window of w
//!   frames' summed histograms ([`FRAME_WINDOWS`]), in the same folds (the readout needs no retraining,
//!   [`hierarchy::Hierarchy::predict_sequence_readouts`]); the choice is the best (candidate, readout)
//!   pair. The cross-subject protocols choose from the same grid on their training subjects (at most 3
//!   folds of them, by successive halving): UI-PRMD and MSR Action3D on their fixed splits, UTKinect by
//!   leave one subject out with a choice of its own in each fold (`leave_one_subject_out`). The readout
//!   grid, its scores and the choice are in the results files; the chapter's readout is k = w = 1,
//!   always in the grid.
//! - Folds and candidates train in parallel on rayon's pool (`RAYON_NUM_THREADS`, default one thread a
//!   core); training is deterministic, so this changes only the wall time.
//! - Training cost: layers see every `subsample`-th frame of their input (CAD-60 is 80,770 frames at
//!   15 fps; consecutive frames are nearly identical, so this loses little and keeps training in minutes);
//!   inference and label counting use every frame.
//! - Baselines (issue 10): every recognition results file has, on the same 39 values and the same split,
//!   a frame 5-NN with a per-sequence majority and a sequence-level logistic regression
//!   ([`super::recognition_probes`]: `hierarchy::nearest_blocked` and linfa-logistic) beside the hierarchy's rows;
//!   `cad60-new-person` also writes the per-layer probes (the same k-NN on each layer's representation,
//!   leave-one-training-person-out; `SOM_RECOG_PROBES` runs them in a validation-only run).
//! - `cad60-locations` (the CAD-60 literature's protocol: each of the 5 locations its own classification,
//!   leave one person out, macro P / R averaged over the folds and the locations) uses one fixed
//!   configuration, `cad60-new-person`'s selection run once on the chapter's split's training persons
//!   ([`run_cad60_locations`]).
//! - Without the real dataset a protocol runs on `features::synth` sequences and says so in every row.

use std::time::Instant;

use anyhow::{Context as _, Result};
use features::body_model::skeleton_body_model;
use features::missing::{fill_missing, RECOGNITION};
use features::synth::{generate, Action, SynthConfig};
use features::{Layout, SkeletonSequence};
use hierarchy::{ArchitectureConfig, SequenceVote};
use ndarray::Array2;
use serde_json::json;

use super::prose::{Prose, Values};
use super::{markdown_table, try_parallel_map, Context, Outcome, SummaryRow};
use crate::metrics::Metrics;
use datasets::{self, Sequence};

mod cad60;
mod locations;
mod others;
mod select;

pub use cad60::*;
pub use locations::*;
pub use others::*;
pub use select::*;

/// Title of `cad60-new-person`.
pub const CAD60_TITLE: &str = "CAD-60 new person, architecture A (Section 3.1)";
/// Title of `cad60-new-person-b`.
pub const CAD60_B_TITLE: &str = "CAD-60 new person, architecture B (Section 3.2)";
/// Title of `cad60-gwr-vs-gng`.
pub const GWR_GNG_TITLE: &str =
    "CAD-60, GWR against GNG layers, joints and body model (Section 3.1)";
/// Title of `ui-prmd-recognition`.
pub const UI_PRMD_TITLE: &str = "UI-PRMD 10 movements, cross-subject, architectures A and B";
/// Title of `msr-action3d`.
pub const MSR_TITLE: &str = "MSR Action3D AS1-AS3, cross-subject, architecture A";
/// Title of `utkinect`.
pub const UTK_TITLE: &str = "UTKinect-Action3D, leave one subject out, architecture A";

/// The words the recognition protocols share (prose/recognition.toml): the header, the data sets'
/// notes, the parameter choice and the readout.
pub const PROSE: &str = include_str!("../prose/recognition.toml");

pub(super) fn prose() -> Result<Prose> {
    Prose::parse(PROSE, "prose/recognition.toml")
}

/// The summary row `row` of a data file that several protocols share, for the protocol `id` (a filled
/// row names the data file's protocol).
pub(super) fn shared_summary_row(
    prose: &Prose,
    id: &str,
    row: &str,
    values: &Values<'_>,
) -> Result<SummaryRow> {
    let mut r = prose.summary_row(row, values)?;
    r.protocol = id.into();
    Ok(r)
}

/// The pose encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// 13 hip-relative joints, 39 values.
    Joints,
    /// Three centroids and two slopes, 11 values.
    BodyModel,
}

impl Encoding {
    fn name(self) -> &'static str {
        match self {
            Encoding::Joints => "39-value hip-relative joints",
            Encoding::BodyModel => "body model (3 centroids + 2 slopes, 11 values)",
        }
    }
}

/// A prepared data set.
#[derive(Debug, Clone)]
pub struct Data {
    /// Class names.
    pub classes: Vec<String>,
    /// Sequences.
    pub sequences: Vec<LabelledSequence>,
    /// "CAD-60 (real)" or "synthetic ...".
    pub source: String,
    /// True for real data.
    pub real: bool,
    /// Notes on what was left out and why.
    pub notes: Vec<String>,
}

/// The poses of `skeleton` in `encoding` and, for the joints of a layout that has feet, both feet
/// beside them ([`LabelledSequence::feet`]: what candidates reading the feet append; the 39 values are
/// the same either way).
pub(super) fn encode_with_feet(
    skeleton: &SkeletonSequence,
    encoding: Encoding,
) -> Result<(Array2<f64>, Option<Array2<f64>>)> {
    if encoding == Encoding::Joints && skeleton.layout().feet().is_some() {
        let all = features::encode::recognition_joints_with_feet(skeleton)?;
        let d = features::encode::POSE_DIM;
        return Ok((
            all.slice(ndarray::s![.., ..d]).to_owned(),
            Some(all.slice(ndarray::s![.., d..]).to_owned()),
        ));
    }
    Ok((encode(skeleton, encoding)?, None))
}

pub(super) fn encode(skeleton: &SkeletonSequence, encoding: Encoding) -> Result<Array2<f64>> {
    Ok(match encoding {
        Encoding::Joints => features::encode::recognition_joints(skeleton)?,
        Encoding::BodyModel => skeleton_body_model(&fill_missing(skeleton, &RECOGNITION)?)?,
    })
}

/// The labelled sequences of `sequences` whose label `keep` accepts, encoded (`encoding`), with the
/// sorted class names; label ids index them.
pub fn prepare(
    sequences: &[Sequence],
    encoding: Encoding,
    keep: &dyn Fn(&str) -> bool,
) -> Result<(Vec<String>, Vec<LabelledSequence>)> {
    let mut classes: Vec<String> = sequences
        .iter()
        .filter_map(|s| s.label.clone())
        .filter(|l| keep(l))
        .collect();
    classes.sort();
    classes.dedup();
    let mut out = Vec::new();
    for s in sequences {
        let Some(label) = s.label.as_ref().filter(|l| keep(l)) else {
            continue;
        };
        let skeleton = s.skeleton().with_context(|| format!("sequence {}", s.id))?;
        let (poses, feet) =
            encode_with_feet(&skeleton, encoding).with_context(|| format!("sequence {}", s.id))?;
        out.push(LabelledSequence {
            id: s.id.clone(),
            subject: s.subject,
            label: classes.iter().position(|c| c == label).expect("class") as u32,
            poses,
            feet,
        });
    }
    Ok((classes, out))
}

/// Synthetic stand-in: 4 subjects x 8 actions x 3 repetitions in the given layout.
pub(super) fn synthetic(
    ctx: &Context,
    layout: Layout,
    frame_rate: f64,
    encoding: Encoding,
) -> Result<Data> {
    let config = SynthConfig {
        subjects: 4,
        repetitions: if ctx.quick { 2 } else { 3 },
        actions: Action::ALL.to_vec(),
        include_mistakes: false,
        layout,
        frame_rate,
        seed: ctx.seed,
        noise_std: 0.01,
        dropout: 0.02,
    };
    let classes: Vec<String> = Action::ALL.iter().map(|a| a.name().to_string()).collect();
    let mut sequences = Vec::new();
    for (i, s) in generate(&config)?.into_iter().enumerate() {
        let label = classes.iter().position(|c| *c == s.action).expect("class") as u32;
        let (poses, feet) = encode_with_feet(&s.skeleton, encoding)?;
        sequences.push(LabelledSequence {
            id: format!("synthetic-{i}"),
            subject: s.subject as u32 + 1,
            label,
            poses,
            feet,
        });
    }
    Ok(Data {
        classes,
        sequences,
        source: prose()?.text("source_synthetic", &[("seed", ctx.seed.to_string())])?,
        real: false,
        notes: vec![],
    })
}

/// CAD-60: 12 activities plus random; "still" and unlabelled recordings left out.
pub fn cad60(ctx: &Context, encoding: Encoding) -> Result<Data> {
    let Some(dir) = ctx.dataset_dir(datasets::DatasetId::Cad60) else {
        return synthetic(ctx, Layout::Cad60, 15.0, encoding);
    };
    let ds = datasets::cad60::load(&dir).with_context(|| format!("loading {}", dir.display()))?;
    let keep = |l: &str| l != "still" && !l.eq_ignore_ascii_case("unlabeled");
    let (classes, sequences) = prepare(&ds.sequences, encoding, &keep)?;
    let frames: usize = sequences.iter().map(|s| s.poses.nrows()).sum();
    let prose = prose()?;
    let mut notes = vec![
        prose.text(
            "cad60_counts",
            &[
                ("sequences", sequences.len().to_string()),
                ("frames", frames.to_string()),
                ("classes", classes.len().to_string()),
            ],
        )?,
        prose.text("cad60_still", &[])?,
        prose.text("cad60_brushing", &[])?,
    ];
    for s in &ds.skipped {
        notes.push(prose.text(
            "skipped_file",
            &[("file", s.file.clone()), ("reason", s.reason.clone())],
        )?);
    }
    Ok(Data {
        classes,
        sequences,
        source: prose.text("cad60_source", &[])?,
        real: true,
        notes,
    })
}

/// Test data for the recognition protocols: prepared synthetic sequences of `actions` (3 subjects
/// numbered from `first_subject`, 2 repetitions each, hip-relative joints), their class names, and a small
/// architecture A (every GWR layer capped at `max_nodes`, seeded with `seed`).
#[cfg(test)]
pub(super) fn synthetic_task(
    actions: &[Action],
    first_subject: u32,
    max_nodes: usize,
    seed: u64,
) -> (Vec<String>, Vec<LabelledSequence>, ArchitectureConfig) {
    use features::encode::{hip_relative, PoseScaling};
    let config = SynthConfig {
        subjects: 3,
        repetitions: 2,
        actions: actions.to_vec(),
        include_mistakes: false,
        layout: Layout::Cad60,
        frame_rate: 15.0,
        seed: 5,
        noise_std: 0.01,
        dropout: 0.0,
    };
    let classes: Vec<String> = actions.iter().map(|a| a.name().to_string()).collect();
    let seqs = generate(&config)
        .expect("the synthetic generator")
        .into_iter()
        .enumerate()
        .map(|(i, s)| LabelledSequence {
            id: format!("s{i}"),
            subject: s.subject as u32 + first_subject,
            label: classes
                .iter()
                .position(|c| *c == s.action)
                .expect("a listed action") as u32,
            poses: hip_relative(&s.skeleton, PoseScaling::None).expect("finite poses"),
            feet: None,
        })
        .collect();
    let mut arch = quick_config(ArchitectureConfig::architecture_a());
    for l in &mut arch.layers {
        if let som_core::NetworkParams::Gwr(g) = &mut l.network {
            g.max_nodes = max_nodes;
        }
    }
    arch.seed = seed;
    (classes, seqs, arch)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_readout_section_marks_the_choice_and_names_the_departure() {
        let candidate = Candidate {
            name: "small".into(),
            readouts: vec![(1, 1), (1, 5), (3, 1)],
            config: ArchitectureConfig::architecture_a(),
            mirror: false,
            feet: false,
        };
        let v = |f: f64| Validation {
            f_frame: f,
            f_window: f,
            sequence_accuracy: f,
            sequence_accuracy_majority: f,
            sequence_accuracy_histograms: 1.0 - f,
        };
        let sel = Selection {
            candidate: 0,
            readout: (1, 5),
            sequence_vote: SequenceVote::Histograms,
            scores: vec![vec![v(0.5), v(0.75), v(0.25)]],
            folds: vec![3],
        };
        let text = readout_section(&candidate, &sel).unwrap();
        assert!(text.contains("(chosen)"), "{text}");
        assert!(text.contains("departure from the chapter"), "{text}");
        assert!(text.contains("chosen k 1, w 5"), "{text}");
        // The readout (1, 5) scores 75 by the majority and 25 by the histograms; the selection said
        // histograms, and the text reports what it was given.
        assert!(
            text.contains("75.0 by the majority of the decisions and 25.0 by the argmax"),
            "{text}"
        );
        assert!(
            text.contains("chosen (a tie keeps the candidate's own): summed label histograms"),
            "{text}"
        );
    }

    /// Every placeholder of the shared text (prose/recognition.toml), of prose/cad60-new-person.toml and
    /// of the skipped protocols' text that a quick run on synthetic data reaches is given a value and
    /// every value is used: the cheapest protocols run (architecture B decides every 10th frame; MSR and
    /// UTKinect are skipped without their folders), and their rows name them. The other recognition
    /// protocols take minutes in a debug build; their text is checked by running them.
    #[test]
    fn the_synthetic_runs_fill_their_text() {
        let dir = tempfile::tempdir().unwrap();
        let ctx = Context {
            datasets: None,
            out_dir: dir.path().to_path_buf(),
            quick: true,
            seed: 3,
            verbose: false,
            progress: Default::default(),
        };
        type Run = fn(&Context) -> Result<Outcome>;
        let runs: [(&str, Run, &str); 3] = [
            (
                "cad60-new-person-b",
                run_cad60_b,
                "| chapter | BEE (private): 66.3 | 68 | 66.8 |  |",
            ),
            (
                "msr-action3d",
                run_msr,
                "Skipped: no `msr-action3d/` folder under SOM_DATASETS (not set).",
            ),
            (
                "utkinect",
                run_utkinect,
                "Skipped: no `utkinect/` folder under SOM_DATASETS (not set).",
            ),
        ];
        for (id, run, line) in runs {
            let out = run(&ctx).unwrap();
            let md = std::fs::read_to_string(dir.path().join(format!("{id}.md"))).unwrap();
            assert!(md.contains(line), "{id}: {md}");
            assert!(!out.rows.is_empty() && out.rows.iter().all(|r| r.protocol == id));
        }
        let md = std::fs::read_to_string(dir.path().join("cad60-new-person-b.md")).unwrap();
        assert!(md.starts_with(
            "# CAD-60 new person, architecture B (Section 3.2) (on SYNTHETIC data)\n\n- Command: "
        ));
        assert!(md.contains("## New person (train persons [1, 2, 3], test person 4)"));
    }

    /// The fragments that only real data or a full run reach, filled as the code fills them (the
    /// leave-one-person-out section from a made-up result).
    #[test]
    fn the_fragments_of_real_and_full_runs_fill_their_text() {
        let lopo = Lopo {
            precision: 0.5,
            recall: 0.25,
            f: 0.375,
            f_window: 0.5,
            sequence_accuracy: 1.0,
            folds: [(1, 0.5), (2, 0.25)]
                .into_iter()
                .map(|(person, f)| super::cad60::LopoFold {
                    person,
                    f,
                    f_window: 0.5,
                    sequence_accuracy: 1.0,
                    knn: (0.125, 0.75),
                    linear: 0.625,
                })
                .collect(),
            baselines: (0.125, 0.75, 0.625),
        };
        let new_person = new_person_prose().unwrap();
        let md = lopo_section(&new_person, &lopo).unwrap();
        assert!(
            md.contains("precision 50.0, recall 25.0, F 37.5 per frame; F 50.0 with the 45-frame")
        );
        assert!(
            md.contains("frame 5-NN F 12.5 per frame and 75.0 per sequence (majority), the sequence-level logistic regression 62.5 per sequence"),
            "{md}"
        );
        assert!(
            md.contains("| 2 | 25.0 | 50.0 | 100.0 | 12.5 | 75.0 | 62.5 |"),
            "{md}"
        );
        let row = shared_summary_row(
            &new_person,
            "cad60-new-person",
            "leave-one-out-baselines",
            &[
                ("f", "37.5".into()),
                ("accuracy", "100.0".into()),
                ("knn_f", "12.5".into()),
                ("knn_sequence", "75.0".into()),
                ("linear_sequence", "62.5".into()),
                ("data", "CAD-60 (real)".into()),
            ],
        )
        .unwrap();
        assert_eq!(row.ours, "37.5 / 100.0; 12.5 / 75.0; 62.5");
        assert!(row
            .measure
            .starts_with("F per frame / accuracy per sequence, leave one person out"));
        let v = |names: &[&'static str]| -> Vec<(&'static str, String)> {
            names.iter().map(|n| (*n, "x".to_string())).collect()
        };
        let files = [
            (
                prose().unwrap(),
                vec![
                    ("cad60_source", v(&[])),
                    ("cad60_counts", v(&["sequences", "frames", "classes"])),
                    ("cad60_still", v(&[])),
                    ("cad60_brushing", v(&[])),
                    ("skipped_file", v(&["file", "reason"])),
                ],
            ),
            (
                new_person,
                vec![
                    ("probes", v(&["probes", "seconds"])),
                    ("confusion_title", v(&["title", "person"])),
                    ("confusion_title_synthetic", v(&["title", "person"])),
                    ("validation_title", v(&["title"])),
                ],
            ),
            (
                Prose::parse(LOCATIONS_PROSE, "cad60-locations").unwrap(),
                vec![("tested_many", v(&[])), ("seen_one", v(&[]))],
            ),
            (
                Prose::parse(CROSS_SUBJECT_PROSE, "cross-subject").unwrap(),
                vec![
                    ("ui_prmd_source", v(&[])),
                    ("ui_prmd_note", v(&["repetitions", "movements"])),
                    ("ui_prmd_split", v(&[])),
                    ("msr_source", v(&[])),
                    ("msr_note", v(&["set"])),
                    ("msr_split", v(&[])),
                    ("msr_measure", v(&["set", "measure"])),
                    ("utk_source", v(&[])),
                    ("utk_split", v(&[])),
                ],
            ),
        ];
        for (prose, fragments) in files {
            for (name, values) in fragments {
                prose
                    .text(name, &values)
                    .unwrap_or_else(|e| panic!("{name}: {e:#}"));
            }
        }
    }
}
