//! The chapter's evaluation protocols: a registry, the context every protocol runs in, and the results
//! index (`docs/results/README.md`) built from what each protocol reports.
//!
//! A protocol writes `<out>/<id>.md` (and any plots), returns summary rows (the chapter's number beside
//! ours, and the data ours was measured on), and the runner stores them as `<out>/<id>.summary.json`, from
//! which the index is rebuilt, so running one protocol keeps the other rows.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result};
use datasets::DatasetId::{self, *};
use serde::{Deserialize, Serialize};

pub mod assessment;
pub mod continual;
pub mod deep;
pub mod iris;
pub mod recognition;
pub mod recognition_probes;

/// Where a protocol runs: data, output, size, seed.
#[derive(Debug, Clone)]
pub struct Context {
    /// The dataset root (`SOM_DATASETS`), if any.
    pub datasets: Option<PathBuf>,
    /// Where results go (`docs/results` for `reproduce-paper`).
    pub out_dir: PathBuf,
    /// A smaller run for smoke tests.
    pub quick: bool,
    /// The seed of every random choice.
    pub seed: u64,
    /// Print progress to stderr.
    pub verbose: bool,
}

impl Context {
    /// The command line that reproduces this run, for results files.
    pub fn command(&self, id: &str) -> String {
        let mut cmd = format!("bench-eval run {id} --seed {}", self.seed);
        if self.quick {
            cmd.push_str(" --quick");
        }
        cmd
    }

    /// A dataset's folder under the root, when present.
    pub fn dataset_dir(&self, id: datasets::DatasetId) -> Option<PathBuf> {
        let dir = id.dir(self.datasets.as_ref()?);
        dir.is_dir().then_some(dir)
    }

    /// Progress output (stderr), when verbose.
    pub fn say(&self, msg: impl AsRef<str>) {
        if self.verbose {
            eprintln!("  {}", msg.as_ref());
        }
    }
}

/// One row of the results index.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryRow {
    /// Protocol id.
    pub protocol: String,
    /// What is measured (e.g. "F1, new person").
    pub measure: String,
    /// The chapter's number (or what the chapter shows).
    pub chapter: String,
    /// Ours.
    pub ours: String,
    /// The data ours was measured on (real dataset name, or "synthetic ...").
    pub data: String,
}

/// What a protocol run produced.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Outcome {
    /// Rows for the index.
    pub rows: Vec<SummaryRow>,
    /// Files written (relative to the output dir).
    pub files: Vec<String>,
    /// Machine-readable metrics (written by `--json`).
    pub metrics: serde_json::Value,
}

/// A registered protocol.
pub struct Protocol {
    /// Id on the command line.
    pub id: &'static str,
    /// One line on what it is.
    pub title: &'static str,
    /// The datasets its real-data run needs; without all of them under the root it runs on synthetic or
    /// embedded data, and its files go to the synthetic results folder (see [`out_dir_for`]).
    pub needs: &'static [DatasetId],
    /// The runner.
    pub run: fn(&Context) -> Result<Outcome>,
}

impl Protocol {
    /// Whether every dataset it needs is under `root`.
    pub fn has_real_data(&self, root: Option<&Path>) -> bool {
        root.is_some_and(|root| self.needs.iter().all(|d| d.dir(root).is_dir()))
    }
}

/// Where results go unless `--out` says otherwise: real-data runs write the committed `docs/results/`,
/// runs on synthetic or embedded data `target/results-synthetic/`, so that a run without the datasets
/// never overwrites a committed real-data result.
pub const REAL_RESULTS: &str = "docs/results";
/// See [`REAL_RESULTS`].
pub const SYNTHETIC_RESULTS: &str = "target/results-synthetic";

/// The folder a protocol's files go to: `out` if given, else [`REAL_RESULTS`] or [`SYNTHETIC_RESULTS`]
/// below `base` by whether its data are there.
pub fn out_dir_for(
    protocol: &Protocol,
    root: Option<&Path>,
    out: Option<&Path>,
    base: &Path,
) -> PathBuf {
    match out {
        Some(out) => out.to_path_buf(),
        None if protocol.has_real_data(root) => base.join(REAL_RESULTS),
        None => base.join(SYNTHETIC_RESULTS),
    }
}

/// The files below `dir` with their modification times, to tell afterwards which a run wrote.
pub fn snapshot_files(dir: &Path) -> std::collections::BTreeMap<PathBuf, std::time::SystemTime> {
    std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .flatten()
                .filter_map(|e| {
                    let modified = e.metadata().ok()?.modified().ok()?;
                    Some((e.path(), modified))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The files of `dir` that are new or changed since `before`, sorted.
pub fn written_since(
    dir: &Path,
    before: &std::collections::BTreeMap<PathBuf, std::time::SystemTime>,
) -> Vec<PathBuf> {
    snapshot_files(dir)
        .into_iter()
        .filter(|(path, modified)| before.get(path) != Some(modified))
        .map(|(path, _)| path)
        .collect()
}

/// Every protocol, in the order `run-all` runs them.
pub fn registry() -> Vec<Protocol> {
    vec![
        Protocol {
            id: "iris-gng-vs-gwr",
            needs: &[Iris],
            title: iris::TITLE,
            run: iris::run,
        },
        Protocol {
            id: "cad60-new-person",
            needs: &[Cad60],
            title: recognition::CAD60_TITLE,
            run: recognition::run_cad60,
        },
        Protocol {
            id: "cad60-new-person-b",
            needs: &[Cad60],
            title: recognition::CAD60_B_TITLE,
            run: recognition::run_cad60_b,
        },
        Protocol {
            id: "cad60-gwr-vs-gng",
            needs: &[Cad60],
            title: recognition::GWR_GNG_TITLE,
            run: recognition::run_gwr_vs_gng,
        },
        Protocol {
            id: "ui-prmd-recognition",
            needs: &[UiPrmd],
            title: recognition::UI_PRMD_TITLE,
            run: recognition::run_ui_prmd,
        },
        Protocol {
            id: "msr-action3d",
            needs: &[MsrAction3d],
            title: recognition::MSR_TITLE,
            run: recognition::run_msr,
        },
        Protocol {
            id: "utkinect",
            needs: &[Utkinect],
            title: recognition::UTK_TITLE,
            run: recognition::run_utkinect,
        },
        Protocol {
            id: assessment::ID,
            needs: &[UiPrmd],
            title: assessment::TITLE,
            run: assessment::run,
        },
        Protocol {
            id: "deep-silhouettes",
            needs: &[Cad60, UiPrmd],
            title: deep::SILHOUETTES_TITLE,
            run: deep::run_silhouettes,
        },
        Protocol {
            id: "weizmann-loso",
            needs: &[Weizmann],
            title: deep::WEIZMANN_TITLE,
            run: deep::run_weizmann,
        },
        Protocol {
            id: "kth",
            needs: &[Kth],
            title: deep::KTH_TITLE,
            run: deep::run_kth,
        },
        Protocol {
            id: "continual",
            needs: &[Cad60, UiPrmd],
            title: continual::TITLE,
            run: continual::run,
        },
    ]
}

/// Finds a protocol by id.
pub fn find(id: &str) -> Option<Protocol> {
    registry().into_iter().find(|p| p.id == id)
}

/// Runs one protocol, stores its summary and rebuilds the index. Returns the outcome and seconds taken.
pub fn run_one(protocol: &Protocol, ctx: &Context) -> Result<(Outcome, f64)> {
    std::fs::create_dir_all(&ctx.out_dir)
        .with_context(|| format!("creating {}", ctx.out_dir.display()))?;
    let start = Instant::now();
    let outcome = (protocol.run)(ctx).with_context(|| format!("protocol {}", protocol.id))?;
    let seconds = start.elapsed().as_secs_f64();
    let summary = ctx.out_dir.join(format!("{}.summary.json", protocol.id));
    crate::output::write_file(&summary, serde_json::to_string_pretty(&outcome.rows)?)?;
    write_index(&ctx.out_dir)?;
    Ok((outcome, seconds))
}

/// Rebuilds `<out>/README.md` from every `<id>.summary.json` there, in registry order.
pub fn write_index(out_dir: &Path) -> Result<()> {
    let mut text = String::from(
        "# Results\n\nGenerated by `cargo xtask reproduce-paper` (each protocol also runs alone as \
         `bench-eval run ID`). One row per measure: the chapter's number, ours, and the data ours was measured \
         on. A number measured on synthetic data is never a real-data result; the chapter's own data sets \
         (KT, BEE, the powerlifting recordings) are private, so where the row says so, ours comes from the \
         nearest public data. Each protocol's file has the command, the seed and the parameters.\n\n\
         | protocol | measure | chapter | ours | data |\n| --- | --- | --- | --- | --- |\n",
    );
    for p in registry() {
        let path = out_dir.join(format!("{}.summary.json", p.id));
        let Ok(bytes) = std::fs::read(&path) else {
            // No link: the protocol's file is not in this folder.
            text.push_str(&format!(
                "| {id} | {} | | not run into this folder | |\n",
                p.title,
                id = p.id
            ));
            continue;
        };
        let rows: Vec<SummaryRow> = serde_json::from_slice(&bytes)
            .with_context(|| format!("reading {}", path.display()))?;
        for r in rows {
            text.push_str(&format!(
                "| [{id}]({id}.md) | {} | {} | {} | {} |\n",
                r.measure,
                r.chapter,
                r.ours,
                r.data,
                id = r.protocol
            ));
        }
    }
    let path = out_dir.join("README.md");
    crate::output::write_file(&path, text)
}

/// Runs `work` on every item on rayon's thread pool (`RAYON_NUM_THREADS` threads, default one a core) and
/// returns the results in item order. Every protocol's work is deterministic per item, so the thread count
/// changes only the wall time.
pub fn parallel_map<T: Sync, R: Send>(items: &[T], work: &(dyn Fn(&T) -> R + Sync)) -> Vec<R> {
    use rayon::prelude::*;
    items.par_iter().map(work).collect()
}

/// [`parallel_map`] for fallible work: the results in item order, or the first error in item order.
pub fn try_parallel_map<T: Sync, R: Send>(
    items: &[T],
    work: &(dyn Fn(&T) -> Result<R> + Sync),
) -> Result<Vec<R>> {
    parallel_map(items, work).into_iter().collect()
}

/// A markdown table from a header and rows.
pub fn markdown_table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = format!(
        "| {} |\n|{}\n",
        header.join(" | "),
        " --- |".repeat(header.len())
    );
    for r in rows {
        s.push_str(&format!("| {} |\n", r.join(" | ")));
    }
    s
}
