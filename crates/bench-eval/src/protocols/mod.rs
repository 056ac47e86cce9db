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
pub mod heartbeat;
pub mod iris;
pub mod prose;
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
    /// The counters the progress watcher reads (see [`heartbeat`]).
    pub progress: heartbeat::Progress,
}

impl Context {
    /// The context of an exploration program (`crates/bench-eval/examples`): the data sets under
    /// `SOM_DATASETS`, output to the temporary folder, the full (not quick) configuration, seed 7, quiet.
    pub fn exploration() -> Self {
        Context {
            datasets: datasets::dataset_root(),
            out_dir: std::env::temp_dir(),
            quick: false,
            seed: 7,
            verbose: false,
            progress: Default::default(),
        }
    }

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
            self.progress.printed();
        }
    }

    /// Names the step under way, `total` units of it, for the progress lines printed when the protocol
    /// is quiet for 10 s; count units done with [`Context::advance`].
    pub fn stage(&self, what: impl Into<String>, total: usize) {
        self.progress.stage(what.into(), total);
    }

    /// One unit of the current [`Context::stage`] is done (callable from worker threads).
    pub fn advance(&self) {
        self.progress.advance();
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

/// The files of a folder with what tells a rewritten file from an untouched one: the modification time
/// and (on Unix) the inode, since an atomic write replaces the file and the clock may not have moved.
pub type FileStamps = std::collections::BTreeMap<PathBuf, (std::time::SystemTime, u64)>;

/// The files below `dir` with their [`FileStamps`], to tell afterwards which a run wrote.
pub fn snapshot_files(dir: &Path) -> FileStamps {
    std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .flatten()
                .filter_map(|e| {
                    let meta = e.metadata().ok()?;
                    #[cfg(unix)]
                    let inode = std::os::unix::fs::MetadataExt::ino(&meta);
                    #[cfg(not(unix))]
                    let inode = 0;
                    Some((e.path(), (meta.modified().ok()?, inode)))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The files of `dir` that are new or changed since `before`, sorted.
pub fn written_since(dir: &Path, before: &FileStamps) -> Vec<PathBuf> {
    snapshot_files(dir)
        .into_iter()
        .filter(|(path, stamp)| before.get(path) != Some(stamp))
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
            id: "cad60-locations",
            needs: &[Cad60],
            title: recognition::LOCATIONS_TITLE,
            run: recognition::run_cad60_locations,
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

/// What `<out>/<id>.summary.json` holds: the protocol's index rows and the files its last run wrote (so
/// that the next run can remove what it no longer writes).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Rows for the index.
    pub rows: Vec<SummaryRow>,
    /// The files of the folder the run wrote (names), the summary and the index excepted.
    #[serde(default)]
    pub files: Vec<String>,
}

/// Reads a summary file; an older file holds only the rows (a JSON array).
pub fn read_summary(path: &Path) -> Result<Summary> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Stored {
        Full(Summary),
        Rows(Vec<SummaryRow>),
    }
    let stored: Stored = serde_json::from_slice(&bytes).with_context(|| {
        format!(
            "{}: expected a protocol summary ({{\"rows\": [...], \"files\": [...]}})",
            path.display()
        )
    })?;
    Ok(match stored {
        Stored::Full(summary) => summary,
        Stored::Rows(rows) => Summary {
            rows,
            files: Vec::new(),
        },
    })
}

/// Runs one protocol, stores its summary and rebuilds the index. Files the protocol's previous run into
/// the same folder wrote and this run did not are removed (and named on standard error), so nothing stale
/// stays. Returns the outcome and seconds taken.
pub fn run_one(protocol: &Protocol, ctx: &Context) -> Result<(Outcome, f64)> {
    std::fs::create_dir_all(&ctx.out_dir)
        .with_context(|| format!("creating {}", ctx.out_dir.display()))?;
    let summary_path = ctx.out_dir.join(format!("{}.summary.json", protocol.id));
    let previous = read_summary(&summary_path)
        .map(|s| s.files)
        .unwrap_or_default();
    let before = snapshot_files(&ctx.out_dir);
    let start = Instant::now();
    let outcome = heartbeat::run(protocol.id, ctx, || {
        (protocol.run)(ctx).with_context(|| format!("protocol {}", protocol.id))
    })?;
    let seconds = start.elapsed().as_secs_f64();
    let summary_name = format!("{}.summary.json", protocol.id);
    let files: Vec<String> = written_since(&ctx.out_dir, &before)
        .iter()
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .filter(|n| n != "README.md" && *n != summary_name)
        .collect();
    for stale in previous.iter().filter(|f| !files.contains(f)) {
        // Only plain names: a summary edited to hold a path cannot remove anything outside the folder.
        if stale.contains(['/', '\\']) || stale == "README.md" || stale.starts_with('.') {
            continue;
        }
        match std::fs::remove_file(ctx.out_dir.join(stale)) {
            Ok(()) => eprintln!(
                "    removed {} (written by this protocol's previous run, not by this one)",
                ctx.out_dir.join(stale).display()
            ),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => {
                return Err(e).with_context(|| format!("removing stale {stale}"));
            }
        }
    }
    let summary = Summary {
        rows: outcome.rows.clone(),
        files,
    };
    crate::output::write_file(&summary_path, serde_json::to_string_pretty(&summary)?)?;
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
        if !path.is_file() {
            // No link: the protocol's file is not in this folder.
            text.push_str(&format!(
                "| {id} | {} | | not run into this folder | |\n",
                p.title,
                id = p.id
            ));
            continue;
        }
        for r in read_summary(&path)?.rows {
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

/// Every data file (prose/<id>.toml): (protocol id, text); `recognition-probes` holds the words of the
/// baselines and probes that the recognition protocols include, `recognition` the words those protocols
/// share (header, data notes, parameter choice, readout), `cad60-new-person` is shared with
/// `cad60-new-person-b`, and `cross-subject` holds the words of `ui-prmd-recognition`, `msr-action3d`
/// and `utkinect`.
pub const PROSE: [(&str, &str); 10] = [
    ("iris-gng-vs-gwr", iris::PROSE),
    ("deep-silhouettes", deep::SILHOUETTES_PROSE),
    ("continual", continual::PROSE),
    ("recognition-probes", recognition_probes::PROSE),
    ("recognition", recognition::PROSE),
    ("cad60-new-person", recognition::NEW_PERSON_PROSE),
    ("cad60-locations", recognition::LOCATIONS_PROSE),
    ("cad60-gwr-vs-gng", recognition::GWR_GNG_PROSE),
    ("cross-subject", recognition::CROSS_SUBJECT_PROSE),
    ("ui-prmd-assessment", assessment::PROSE),
];

#[cfg(test)]
mod tests {
    use super::*;

    fn writes_two(ctx: &Context) -> Result<Outcome> {
        crate::output::write_file(&ctx.out_dir.join("t-proto.md"), "one")?;
        crate::output::write_file(&ctx.out_dir.join("t-proto.png"), "picture")?;
        Ok(Outcome::default())
    }

    fn writes_one(ctx: &Context) -> Result<Outcome> {
        crate::output::write_file(&ctx.out_dir.join("t-proto.md"), "two")?;
        Ok(Outcome::default())
    }

    fn protocol(run: fn(&Context) -> Result<Outcome>) -> Protocol {
        Protocol {
            id: "t-proto",
            title: "a test protocol",
            needs: &[],
            run,
        }
    }

    #[test]
    fn a_rerun_removes_what_the_protocol_no_longer_writes_and_nothing_else() {
        let dir = tempfile::tempdir().expect("temporary folder");
        let ctx = Context {
            datasets: None,
            out_dir: dir.path().to_path_buf(),
            quick: true,
            seed: 1,
            verbose: false,
            progress: Default::default(),
        };
        std::fs::write(dir.path().join("someone-elses.md"), "keep").unwrap();
        run_one(&protocol(writes_two), &ctx).expect("first run");
        let summary = read_summary(&dir.path().join("t-proto.summary.json")).unwrap();
        assert_eq!(summary.files, ["t-proto.md", "t-proto.png"]);
        run_one(&protocol(writes_one), &ctx).expect("second run");
        assert!(
            !dir.path().join("t-proto.png").exists(),
            "stale picture stays"
        );
        assert_eq!(
            std::fs::read_to_string(dir.path().join("t-proto.md")).unwrap(),
            "two"
        );
        assert!(dir.path().join("someone-elses.md").exists());
        assert!(dir.path().join("README.md").exists());
        // A summary of the older format (rows only) reads, and removes nothing.
        std::fs::write(dir.path().join("t-proto.summary.json"), "[]").unwrap();
        assert!(read_summary(&dir.path().join("t-proto.summary.json"))
            .unwrap()
            .files
            .is_empty());
        // A damaged summary names its file and what was expected.
        std::fs::write(dir.path().join("t-proto.summary.json"), "{").unwrap();
        let e = format!(
            "{:#}",
            read_summary(&dir.path().join("t-proto.summary.json")).unwrap_err()
        );
        assert!(
            e.contains("t-proto.summary.json") && e.contains("protocol summary"),
            "{e}"
        );
    }
}
