//! The project's driver (`cargo xtask ...`). It stays small: it runs `bench-eval` in release mode through
//! cargo rather than linking it.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "xtask",
    about = "Project tasks: reproduce the chapter, check datasets, run CI, run benches"
)]
struct Cli {
    #[command(subcommand)]
    task: Task,
}

#[derive(Subcommand)]
enum Task {
    /// Regenerate every results table and plot under docs/results (or one protocol by id).
    ReproducePaper {
        /// Only this protocol (see `cargo run -p bench-eval -- protocols`).
        id: Option<String>,
        /// A smaller run for smoke tests; writes to target/quick-results unless --out is given.
        #[arg(long)]
        quick: bool,
        /// Output folder (default docs/results, or target/quick-results with --quick).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Seed of every random choice.
        #[arg(long, default_value_t = 7)]
        seed: u64,
    },
    /// Dataset tasks.
    Datasets {
        #[command(subcommand)]
        task: DatasetTask,
    },
    /// The same steps CI runs (.ci/run).
    Ci,
    /// Run the criterion benches.
    Bench,
}

#[derive(Subcommand)]
enum DatasetTask {
    /// Verify the datasets under SOM_DATASETS against the manifests in datasets/.
    Check,
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

fn cargo() -> Command {
    let mut c = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    c.current_dir(root());
    c
}

fn status(mut cmd: Command) -> Result<()> {
    let shown = format!("{cmd:?}");
    let st = cmd.status().with_context(|| format!("starting {shown}"))?;
    if !st.success() {
        bail!("{shown} failed with {st}");
    }
    Ok(())
}

fn bench_eval(args: &[String]) -> Command {
    let mut c = cargo();
    c.args([
        "run",
        "--quiet",
        "--release",
        "--package",
        "bench-eval",
        "--",
    ])
    .args(args);
    c
}

fn main() -> Result<()> {
    match Cli::parse().task {
        Task::ReproducePaper {
            id,
            quick,
            out,
            seed,
        } => {
            let out = out.unwrap_or_else(|| {
                if quick {
                    PathBuf::from("target/quick-results")
                } else {
                    PathBuf::from("docs/results")
                }
            });
            let mut args = vec![
                "run-all".to_string(),
                "--out".into(),
                out.display().to_string(),
                "--seed".into(),
                seed.to_string(),
            ];
            if quick {
                args.push("--quick".into());
            }
            if let Some(id) = id {
                args.push("--only".into());
                args.push(id);
            }
            match std::env::var_os("SOM_DATASETS") {
                Some(d) => eprintln!("reproduce-paper: real data from SOM_DATASETS={}", PathBuf::from(d).display()),
                None => eprintln!(
                    "reproduce-paper: SOM_DATASETS is not set; running on embedded Iris and synthetic motion \
                     (point SOM_DATASETS at the datasets folder for the real-data results)"
                ),
            }
            status(bench_eval(&args))?;
        }
        Task::Datasets {
            task: DatasetTask::Check,
        } => {
            status(bench_eval(&["datasets".into(), "--check".into()]))?;
        }
        Task::Ci => {
            let mut c = Command::new("bash");
            c.current_dir(root()).arg(".ci/run");
            status(c)?;
        }
        Task::Bench => {
            let mut c = cargo();
            c.args(["bench", "--workspace"]);
            status(c)?;
        }
    }
    Ok(())
}
