//! `bench-eval fit`: the recognition protocols' model selection on a user's own labelled skeleton data,
//! then the chosen recogniser trained on all of it and saved.
//!
//! The data is a skeleton CSV file or folder (`--data`, the format of `assess`: `sequence,subject,label,
//! frame,` then `<joint>.x,<joint>.y,<joint>.z` per joint of a named layout) or a registered dataset
//! (`--dataset cad60`, under `$SOM_DATASETS` or `--datasets`). Every sequence needs a label and a
//! subject, and there must be at least two subjects: the candidates of the protocols' grid
//! ([`crate::protocols::recognition::grid`], architecture A or B) and their readouts are scored by
//! leave-one-subject-out cross-validation ([`hierarchy::select::select`]; `--max-folds N` groups the
//! subjects into at most N folds, [`hierarchy::select::select_folds`]; `--halving` trains only the better
//! half of the candidates past the first fold, [`hierarchy::select::Schedule::Halving`]), the best mean
//! macro F per decision wins, and that architecture (its torso scaling and readout included, so the
//! saved model reads raw joints) is trained on every sequence (with mirrored copies when the candidate
//! asks) and written atomically. Progress goes to standard error; the grid, the scores and the choice
//! go to `--report` as JSON and to standard output as a summary. `--candidate FILE` (repeatable) replaces
//! the grid with the user's own candidates, each an overlay file over the architecture
//! ([`hierarchy::config::overlay`]); the report writes every candidate as such a file's text.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context as _, Result};
use clap::Args;
use hierarchy::{Hierarchy, TrainingSequence};
use serde::Serialize;
use serde_json::json;

use crate::protocols::recognition::{
    base_a, base_b, candidate_sets, grid, prepare, select_scheduled, subjects, validation_folds,
    Candidate, Encoding, LabelledSequence, Schedule,
};
use crate::protocols::{heartbeat, Context};

/// The architecture a fit starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Architecture {
    /// The chapter's architecture A (pose and motion streams, two layers each, an STS on top).
    A,
    /// The chapter's architecture B (pose and motion integrated at the first layer).
    B,
}

/// `bench-eval fit`.
#[derive(Debug, Clone, Args)]
pub struct FitCmd {
    /// A skeleton CSV file or a folder of them (see `assess`); needs `label` and `subject` columns.
    #[arg(long, conflicts_with = "dataset", required_unless_present = "dataset")]
    pub data: Option<PathBuf>,
    /// A registered dataset instead (e.g. cad60, ui-prmd, msr-action3d, utkinect), found under
    /// --datasets or $SOM_DATASETS.
    #[arg(long)]
    pub dataset: Option<String>,
    /// The dataset root for --dataset (default: $SOM_DATASETS).
    #[arg(long)]
    pub datasets: Option<PathBuf>,
    /// The joint layout of --data (default: inferred from the joint names of the header).
    #[arg(long)]
    pub layout: Option<String>,
    /// The architecture the grid varies.
    #[arg(long, value_enum, default_value_t = Architecture::A)]
    pub architecture: Architecture,
    /// A candidate of the grid as an overlay file over the architecture (a partial architecture file:
    /// the keys to change, e.g. `torso_scaling = true` and `[layers.sts]` `max_nodes = 2000`, plus
    /// `mirror = true` for mirrored training copies, `feet = true` to read both feet beside the 13 joints);
    /// repeat for several. Replaces the default grid,
    /// whose candidates' overlays the report lists.
    #[arg(long = "candidate", value_name = "FILE")]
    pub candidates: Vec<PathBuf>,
    /// At most this many validation folds: with more subjects than that, subject number i (in increasing
    /// order) goes to fold i mod N and each fold leaves all of its subjects out at once
    /// (`hierarchy::select::select_folds`), which bounds the cost on data with many subjects. Default: one
    /// fold per subject (leave one subject out).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(2..))]
    pub max_folds: Option<u32>,
    /// Successive halving (`hierarchy::select::Schedule::Halving`, as the recognition
    /// protocols choose): every candidate is trained on the first fold, and only the better half of them
    /// (rounded up) by macro F per frame there go on to the other folds. Saves trainings on large grids;
    /// by default every candidate runs every fold.
    #[arg(long)]
    pub halving: bool,
    /// A smaller grid and one epoch a layer (for a first look; the protocols' `--quick`).
    #[arg(long)]
    pub quick: bool,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Where to save the recogniser (the model file of `recognise-train`, `serve --recogniser`, Python's
    /// `Recognizer.load`).
    #[arg(long)]
    pub out: PathBuf,
    /// Write the grid, every validation score and the choice here as JSON.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// What `fit` did.
#[derive(Debug, Clone, Serialize)]
pub struct FitSummary {
    /// The model file.
    pub model: String,
    /// The data.
    pub data: String,
    /// The classes, in label order.
    pub classes: Vec<String>,
    /// Sequences and subjects.
    pub sequences: usize,
    /// The subjects (the validation folds).
    pub subjects: Vec<u32>,
    /// The chosen candidate.
    pub chosen: String,
    /// Its readout `(readout_neighbours, frame_window)`.
    pub readout: (usize, usize),
    /// Its mean validation scores (macro F per decision, per window, sequence accuracy).
    pub validation: serde_json::Value,
    /// Nodes per layer of the saved model.
    pub nodes: Vec<(String, usize)>,
    /// Seconds: selection and final training.
    pub seconds: (f64, f64),
}

fn load(cmd: &FitCmd) -> Result<(String, Vec<datasets::Sequence>)> {
    if let Some(path) = &cmd.data {
        let layout = match &cmd.layout {
            None => None,
            Some(name) => Some(
                features::Layout::from_name(name)
                    .with_context(|| format!("--layout {name}: not a known layout"))?,
            ),
        };
        let options = datasets::generic_csv::Options {
            layout,
            ..Default::default()
        };
        let d = datasets::generic_csv::load(path, &options)?;
        return Ok((path.display().to_string(), d.sequences));
    }
    let name = cmd.dataset.as_deref().context("give --data or --dataset")?;
    let id: datasets::DatasetId = name.parse()?;
    let root = cmd
        .datasets
        .clone()
        .or_else(datasets::dataset_root)
        .context("--dataset: set SOM_DATASETS or pass --datasets")?;
    let dir = id.dir(&root);
    let d = id
        .load_skeletons(&dir)
        .with_context(|| format!("{name} is an image dataset; fit needs skeletons"))??;
    Ok((format!("{} ({})", id.name(), dir.display()), d.sequences))
}

/// Runs the selection and the final training; returns what it did.
pub fn run_fit(cmd: &FitCmd) -> Result<FitSummary> {
    let (source, sequences) = load(cmd)?;
    let unlabelled = sequences.iter().filter(|s| s.label.is_none()).count();
    if unlabelled > 0 {
        bail!(
            "{source}: {unlabelled} of {} sequences have no label; fit needs a label for every sequence",
            sequences.len()
        );
    }
    let (classes, prepared) = prepare(&sequences, Encoding::Joints, &|_| true)?;
    if classes.len() < 2 {
        bail!("{source}: fit needs at least two classes, found {classes:?}");
    }
    let all: Vec<&LabelledSequence> = prepared.iter().collect();
    let persons = subjects(&all);
    if persons.len() < 2 {
        bail!(
            "{source}: leave-one-subject-out needs at least two subjects, found {persons:?} (the CSV's \
             `subject` column)"
        );
    }
    let ctx = Context {
        datasets: None,
        out_dir: std::env::temp_dir(),
        quick: cmd.quick,
        seed: cmd.seed,
        verbose: true,
        progress: Default::default(),
    };
    let base = match cmd.architecture {
        Architecture::A => base_a(&ctx),
        Architecture::B => base_b(&ctx),
    };
    let candidates = if cmd.candidates.is_empty() {
        grid(&base, cmd.quick, cmd.seed, &prepared)?
    } else {
        cmd.candidates
            .iter()
            .map(|path| {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("--candidate {}", path.display()))?;
                let name = path.file_stem().map_or_else(
                    || path.display().to_string(),
                    |s| s.to_string_lossy().into(),
                );
                Candidate::from_overlay(&base, &name, &text, cmd.quick, cmd.seed)
                    .with_context(|| format!("--candidate {}", path.display()))
            })
            .collect::<Result<Vec<_>>>()?
    };
    crate::protocols::recognition::check_feet(&candidates, hierarchy::select::all_have_feet(&all))
        .with_context(|| source.to_string())?;
    let max_folds = cmd.max_folds.map_or(usize::MAX, |n| n as usize);
    let folds = validation_folds(&persons, max_folds);
    eprintln!(
        "fit: {} sequences of {} classes, {} subjects; {} candidates x {} readouts, {}",
        all.len(),
        classes.len(),
        persons.len(),
        candidates.len(),
        candidates.first().map_or(0, |c| c.readouts.len()),
        if folds.len() == persons.len() {
            "leave one subject out".to_string()
        } else {
            format!("{} folds of subjects {folds:?}", folds.len())
        }
    );
    let started = Instant::now();
    let selection = heartbeat::run("fit", &ctx, || {
        let schedule = if cmd.halving {
            Schedule::Halving
        } else {
            Schedule::Full
        };
        Ok::<_, anyhow::Error>(select_scheduled(
            &ctx,
            &candidates,
            &classes,
            &all,
            max_folds,
            schedule,
        )?)
    })?;
    let stopped: Vec<&str> = (0..candidates.len())
        .filter(|&c| selection.stopped_early(c))
        .map(|c| candidates[c].name.as_str())
        .collect();
    if !stopped.is_empty() {
        eprintln!(
            "fit: halving stopped {} after the first fold",
            stopped.join(", ")
        );
    }
    let select_seconds = started.elapsed().as_secs_f64();
    let chosen = selection.chosen(&candidates);
    let scores = selection.scores[selection.candidate]
        .iter()
        .zip(&candidates[selection.candidate].readouts)
        .find(|(_, r)| **r == selection.readout)
        .map(|(v, _)| json!(v))
        .unwrap_or(serde_json::Value::Null);
    eprintln!(
        "fit: chose {} with readout k {} w {} and the sequence vote {:?} ({} s); training it on every \
         sequence",
        chosen.name,
        selection.readout.0,
        selection.readout.1,
        selection.sequence_vote,
        select_seconds.round()
    );
    let (train, _) = candidate_sets(&chosen, &all, &[]);
    let seqs: Vec<TrainingSequence> = train
        .iter()
        .map(|s| TrainingSequence::labelled(s.poses.view(), s.label))
        .collect();
    let started = Instant::now();
    let (model, report) = Hierarchy::train(&chosen.config, &classes, &seqs, &mut |_| {})?;
    let train_seconds = started.elapsed().as_secs_f64();
    model
        .save(&cmd.out)
        .with_context(|| format!("saving {}", cmd.out.display()))?;
    if let Some(path) = &cmd.report {
        let text = serde_json::to_string_pretty(&json!({
            "data": source,
            "classes": classes,
            "subjects": persons,
            "folds": folds,
            "halving": cmd.halving,
            "architecture": format!("{:?}", cmd.architecture),
            "quick": cmd.quick,
            "seed": cmd.seed,
            "grid": selection.to_json(&candidates),
            "overlays": candidates.iter().map(|c| json!({"candidate": c.name,
                "overlay": c.overlay(&base, cmd.seed)})).collect::<Vec<_>>(),
            "chosen": {"candidate": chosen.name, "readout_neighbours": selection.readout.0,
                "frame_window": selection.readout.1, "sequence_vote": selection.sequence_vote,
                "validation": scores},
            "config": chosen.config.to_toml_string(),
        }))?;
        crate::output::write_file(path, text.as_bytes())?;
    }
    Ok(FitSummary {
        model: cmd.out.display().to_string(),
        data: source,
        classes,
        sequences: all.len(),
        subjects: persons,
        chosen: chosen.name.clone(),
        readout: selection.readout,
        validation: scores,
        nodes: report
            .layers
            .iter()
            .map(|l| (l.name.clone(), l.nodes))
            .collect(),
        seconds: (select_seconds, train_seconds),
    })
}
