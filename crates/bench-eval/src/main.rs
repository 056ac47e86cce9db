//! `bench-eval`: train, inspect and query growing networks; list datasets; run the chapter's protocols.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{anyhow, Context as _, Result};
use bench_eval::commands::{run_inspect, run_predict, run_train, TrainArgs};
use bench_eval::protocols::{self, Context};
use clap::{Args, Parser, Subcommand};
use datasets::table::LabelColumn;
use som_core::NetworkConfig;

#[derive(Parser)]
#[command(
    name = "bench-eval",
    version,
    about = "Growing self-organizing networks for action recognition and assessment"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train a network on a numeric CSV file and save it.
    Train(Box<TrainCmd>),
    /// Summarise a saved network (--json for every node, edge, habituation and label).
    Inspect {
        /// The model file.
        model: PathBuf,
        /// Print everything as JSON (every node's weights, habituation and labels, every edge) instead of a
        /// readable summary.
        #[arg(long)]
        json: bool,
    },
    /// BMU, distance, activity and label for each row of a CSV file.
    Predict {
        /// The model file.
        model: PathBuf,
        /// The CSV file.
        #[arg(long)]
        input: PathBuf,
        /// A label column to skip (0-based index or 'last').
        #[arg(long)]
        label_column: Option<LabelColumn>,
        /// One JSON object a row (row, bmu, distance, activity, label or null) instead of CSV.
        #[arg(long)]
        json: bool,
    },
    /// Which datasets are found under SOM_DATASETS (or --dir), their counts, and what is missing.
    Datasets {
        /// The dataset root (default: $SOM_DATASETS).
        #[arg(long)]
        dir: Option<PathBuf>,
        /// Verify the files against the checksum manifests in datasets/ (fails on a mismatch).
        #[arg(long)]
        check: bool,
    },
    /// List the protocols.
    Protocols,
    /// Rebuild a results folder's index (`DIR/README.md`) from the `<id>.summary.json` files in it (what
    /// every `run` does after its protocol; for a protocol's files copied in from another run's folder).
    Index {
        /// The results folder (e.g. docs/results).
        dir: PathBuf,
    },
    /// Run one protocol.
    Run(RunCmd),
    /// Run every protocol (what `cargo xtask reproduce-paper` does).
    RunAll(RunAllCmd),
    /// Draw one frame (PNG), a strip of frames (PNG) or a whole sequence (GIF, at most 60 frames) of a dataset.
    Render(bench_eval::render::RenderCmd),
    /// Per-frame motion-assessment feedback for a skeleton CSV file, or live from `--input -` (JSON lines).
    Assess(bench_eval::assess_cli::AssessCmd),
    /// Train a motion-assessment model (UI-PRMD or synthetic) and save it.
    AssessTrain(bench_eval::assess_cli::AssessTrainCmd),
    /// The live feedback page: a local web server that shows a replayed or streamed skeleton assessed
    /// frame by frame (and the recognised action) in a browser.
    Serve(Box<bench_eval::serve::ServeCmd>),
    /// Train an action recogniser (UI-PRMD exercises or synthetic) for `serve --recogniser` and save it.
    RecogniseTrain(bench_eval::serve::models::RecogniseTrainCmd),
    /// Choose a recogniser's architecture by leave-one-subject-out cross-validation on your own labelled
    /// skeleton data (the protocols' grid), train the choice on all of it and save it.
    Fit(bench_eval::fit_cli::FitCmd),
    /// Load test of `serve` on the loopback interface: viewers and input streams for a fixed time.
    ServeLoad(bench_eval::serve::load::LoadCmd),
}

#[derive(Args)]
struct RunOpts {
    /// Output folder for results files and plots [default: docs/results for a protocol whose datasets are
    /// all found, target/results-synthetic for one that runs on synthetic or embedded data].
    #[arg(long)]
    out: Option<PathBuf>,
    /// A smaller run (for smoke tests).
    #[arg(long)]
    quick: bool,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// The dataset root (default: $SOM_DATASETS).
    #[arg(long)]
    datasets: Option<PathBuf>,
}

#[derive(Args)]
struct RunCmd {
    /// Protocol id (see `bench-eval protocols`).
    protocol: String,
    /// Also write the metrics as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    #[command(flatten)]
    opts: RunOpts,
}

#[derive(Args)]
struct RunAllCmd {
    #[command(flatten)]
    opts: RunOpts,
    /// Only these protocols (comma-separated ids).
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
}

#[derive(Args)]
struct TrainCmd {
    /// Numeric CSV, with or without a header.
    #[arg(long)]
    input: PathBuf,
    /// A TOML file with network parameters (flags override it).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Label column (0-based index or 'last'); its text labels the samples, empty = unlabelled.
    #[arg(long)]
    label_column: Option<LabelColumn>,
    /// Passes over the data, 1 to 1,000,000.
    #[arg(long, default_value_t = 1,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1_000_000))]
    epochs: usize,
    /// Seed of the initialisation.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Where to save the model (MessagePack).
    #[arg(long)]
    out: PathBuf,
    /// Always show a progress bar (default: on a terminal, for long runs).
    #[arg(long)]
    progress: bool,
    /// The network's parameters (som_core::NetworkConfig; `--network` is required, here or as
    /// `network = ...` in --config).
    #[command(flatten)]
    params: NetworkConfig,
}

fn print_survey(root: Option<PathBuf>) -> Result<()> {
    let Some(root) = root else {
        bench_eval::outln!(
            "SOM_DATASETS is not set and no --dir was given: no real dataset is found."
        );
        bench_eval::outln!(
            "Protocols then run on embedded Iris and on the synthetic motion generator."
        );
        for id in datasets::DatasetId::ALL {
            bench_eval::outln!("  {:<14} missing; {}", id.name(), id.how_to_get());
        }
        return Ok(());
    };
    if !root.is_dir() {
        anyhow::bail!(
            "dataset root {} is not a folder (give the folder that holds cad60/, ui-prmd/, ...)",
            root.display()
        );
    }
    bench_eval::outln!("dataset root: {}", root.display());
    let mut unreadable = Vec::new();
    for status in datasets::survey(&root) {
        if status.found && status.counts.is_none() {
            unreadable.push(status.name.clone());
        }
        match (&status.counts, status.found) {
            (Some(c), _) => bench_eval::outln!(
                "  {:<14} found: {} sequences, {} frames, {} subjects, {} labels, {} skipped",
                status.name,
                c.sequences,
                c.frames,
                c.subjects,
                c.labels,
                c.skipped
            ),
            (None, true) => bench_eval::outln!(
                "  {:<14} found at {} but could not be read",
                status.name,
                status.path.display()
            ),
            (None, false) => {
                bench_eval::outln!("  {:<14} missing; {}", status.name, status.how_to_get)
            }
        }
        for problem in status.problems.iter().take(5) {
            bench_eval::outln!("      {problem}");
        }
        if status.problems.len() > 5 {
            bench_eval::outln!("      ... and {} more", status.problems.len() - 5);
        }
    }
    if !unreadable.is_empty() {
        anyhow::bail!(
            "found but could not be read: {} (the messages above name the file and line)",
            unreadable.join(", ")
        );
    }
    Ok(())
}

fn check_manifests(root: Option<PathBuf>) -> Result<()> {
    let root = root.ok_or_else(|| {
        anyhow!("SOM_DATASETS is not set and no --dir was given: nothing to check")
    })?;
    let reports = datasets::manifest::verify_all(&root)?;
    let mut bad = 0;
    for (name, report) in &reports {
        bench_eval::outln!(
            "{name:<14} {} files match, {} mismatched, {} missing, {} name-only entries present",
            report.ok,
            report.mismatched.len(),
            report.missing.len(),
            report.unhashed_present
        );
        for f in report.mismatched.iter().take(5) {
            bench_eval::outln!("    mismatch: {f}");
        }
        for f in report.missing.iter().take(5) {
            bench_eval::outln!("    missing: {f}");
        }
        bad += (!report.is_ok()) as usize;
    }
    if reports.is_empty() {
        bench_eval::outln!(
            "no dataset folder with a manifest found under {}",
            root.display()
        );
    }
    if bad > 0 {
        anyhow::bail!("{bad} dataset(s) do not match their manifests");
    }
    Ok(())
}

/// The context `protocol` runs in: its output folder chosen by whether its datasets are there.
fn context(opts: &RunOpts, protocol: &protocols::Protocol) -> Context {
    let datasets = opts.datasets.clone().or_else(datasets::dataset_root);
    let out_dir = protocols::out_dir_for(
        protocol,
        datasets.as_deref(),
        opts.out.as_deref(),
        Path::new("."),
    );
    Context {
        datasets,
        out_dir,
        quick: opts.quick,
        seed: opts.seed,
        verbose: true,
        progress: Default::default(),
    }
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Train(cmd) => {
            let cmd = *cmd;
            let args = TrainArgs {
                input: cmd.input,
                config: cmd.config,
                overrides: cmd.params,
                label_column: cmd.label_column,
                epochs: cmd.epochs,
                seed: cmd.seed,
                out: cmd.out,
                progress: cmd.progress.then_some(true),
            };
            bench_eval::outln!("{}", serde_json::to_string_pretty(&run_train(&args)?)?);
        }
        Command::Inspect { model, json } => {
            let v = run_inspect(&model, json)?;
            if json {
                bench_eval::outln!("{}", serde_json::to_string(&v)?);
            } else {
                bench_eval::outln!("{}", bench_eval::commands::inspect_text(&model, &v));
            }
        }
        Command::Predict {
            model,
            input,
            label_column,
            json,
        } => {
            let stdout = std::io::stdout();
            let mut lock = stdout.lock();
            run_predict(&model, &input, label_column, json, &mut lock)?;
        }
        Command::Datasets { dir, check } => {
            let root = dir.or_else(datasets::dataset_root);
            if check {
                check_manifests(root)?;
            } else {
                print_survey(root)?;
            }
        }
        Command::Protocols => {
            for p in protocols::registry() {
                bench_eval::outln!("{:<24} {}", p.id, p.title);
            }
        }
        Command::Index { dir } => {
            if !dir.is_dir() {
                anyhow::bail!("{}: not a folder", dir.display());
            }
            protocols::write_index(&dir)?;
            eprintln!("results index: {}", dir.join("README.md").display());
        }
        Command::Run(cmd) => {
            let p = protocols::find(&cmd.protocol).ok_or_else(|| {
                anyhow!(
                    "unknown protocol '{}'; known: {}",
                    cmd.protocol,
                    protocols::registry()
                        .iter()
                        .map(|p| p.id)
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })?;
            let ctx = context(&cmd.opts, &p);
            eprintln!("running {} into {} ...", p.id, ctx.out_dir.display());
            hierarchy::memo::set_capacity(MEMO_MODELS);
            let before = protocols::snapshot_files(&ctx.out_dir);
            let (outcome, secs) = protocols::run_one(&p, &ctx)?;
            eprintln!("{} done in {secs:.1} s{}", p.id, memo_line());
            report_written(&ctx.out_dir, &before);
            for r in &outcome.rows {
                bench_eval::outln!(
                    "{}: {} = {} (chapter: {}; data: {})",
                    r.protocol,
                    r.measure,
                    r.ours,
                    r.chapter,
                    r.data
                );
            }
            if let Some(path) = cmd.json {
                bench_eval::output::write_file(
                    &path,
                    serde_json::to_string_pretty(&outcome.metrics)?,
                )?;
            }
        }
        Command::Render(cmd) => bench_eval::render::run_render(&cmd)?,
        Command::Assess(cmd) => bench_eval::assess_cli::run_assess_stdio(&cmd)?,
        Command::AssessTrain(cmd) => {
            let summary = bench_eval::assess_cli::run_assess_train(&cmd)?;
            bench_eval::outln!("{}", serde_json::to_string_pretty(&summary)?);
        }
        Command::Serve(cmd) => bench_eval::serve::run_serve(&cmd)?,
        Command::Fit(cmd) => {
            let summary = bench_eval::fit_cli::run_fit(&cmd)?;
            bench_eval::outln!("{}", serde_json::to_string_pretty(&summary)?);
        }
        Command::RecogniseTrain(cmd) => {
            let summary = bench_eval::serve::models::run_recognise_train(&cmd)?;
            bench_eval::outln!("{}", serde_json::to_string_pretty(&summary)?);
        }
        Command::ServeLoad(cmd) => {
            let report = bench_eval::serve::load::run_load(&cmd)?;
            bench_eval::outln!("{}", serde_json::to_string_pretty(&report)?);
        }
        Command::RunAll(cmd) => {
            let root = cmd.opts.datasets.clone().or_else(datasets::dataset_root);
            match &root {
                Some(d) => eprintln!("datasets: {}", d.display()),
                None => eprintln!("datasets: SOM_DATASETS not set; protocols without embedded data use synthetic data"),
            }
            let known: Vec<&str> = protocols::registry().iter().map(|p| p.id).collect();
            if let Some(bad) = cmd.only.iter().find(|o| !known.contains(&o.as_str())) {
                return Err(anyhow!(
                    "unknown protocol '{bad}'; known: {}",
                    known.join(", ")
                ));
            }
            hierarchy::memo::set_capacity(MEMO_MODELS);
            let mut failed = Vec::new();
            let mut folders = std::collections::BTreeSet::new();
            for p in protocols::registry() {
                if !cmd.only.is_empty() && !cmd.only.iter().any(|o| o == p.id) {
                    continue;
                }
                let ctx = context(&cmd.opts, &p);
                let data = if p.has_real_data(ctx.datasets.as_deref()) {
                    "real data"
                } else {
                    "SYNTHETIC or embedded data (a dataset it needs is not under SOM_DATASETS)"
                };
                eprintln!(
                    "[{}] {} on {data}, into {} ...",
                    p.id,
                    p.title,
                    ctx.out_dir.display()
                );
                folders.insert(ctx.out_dir.clone());
                let before = protocols::snapshot_files(&ctx.out_dir);
                match protocols::run_one(&p, &ctx) {
                    Ok((outcome, secs)) => {
                        eprintln!("[{}] done in {secs:.1} s{}", p.id, memo_line());
                        for r in &outcome.rows {
                            eprintln!(
                                "    {} = {} (chapter: {}; data: {})",
                                r.measure, r.ours, r.chapter, r.data
                            );
                        }
                        report_written(&ctx.out_dir, &before);
                    }
                    Err(e) => {
                        eprintln!("[{}] FAILED: {e:#}", p.id);
                        failed.push(p.id);
                    }
                }
            }
            for folder in &folders {
                eprintln!("results index: {}", folder.join("README.md").display());
            }
            if !failed.is_empty() {
                anyhow::bail!("protocols failed: {}", failed.join(", "));
            }
        }
    }
    Ok(())
}

/// Says which files of `dir` a protocol wrote.
fn report_written(dir: &Path, before: &protocols::FileStamps) {
    let written = protocols::written_since(dir, before);
    let names: Vec<String> = written
        .iter()
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    eprintln!("    wrote in {}: {}", dir.display(), names.join(", "));
}

/// Trained hierarchies `run` and `run-all` keep for trainings that recur across a protocol's steps and
/// across protocols (`hierarchy::memo`; results are the same without it, only slower). A CAD-60 or
/// UI-PRMD model of architecture A holds about 28 MB (the STS's 2,000 x 702 weights, twice: node-major
/// and in scan blocks), so the memo can hold up to about 0.9 GB. `run-all` needs 26 of them kept for
/// cad60-locations to find the chapter split's selection trainings.
const MEMO_MODELS: usize = 32;

/// The memo's count so far, for the "done" lines (empty before any hierarchy was trained).
fn memo_line() -> String {
    let (hits, misses) = hierarchy::memo::stats();
    let scored = hierarchy::memo::evaluation_hits();
    if hits + misses + scored == 0 {
        String::new()
    } else {
        format!(
            " (hierarchy trainings so far: {misses} run, {hits} reused from the memo; \
             {scored} evaluations reused whole)"
        )
    }
}

fn main() -> ExitCode {
    let result = run().and_then(|()| {
        std::io::Write::flush(&mut std::io::stdout()).context("writing to standard output")
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if bench_eval::output::is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
