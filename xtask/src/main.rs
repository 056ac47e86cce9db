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
    /// Regenerate every results table and plot (or one protocol by id): real-data results under
    /// docs/results, synthetic ones under target/results-synthetic.
    ReproducePaper {
        /// Only this protocol (see `cargo run -p bench-eval -- protocols`).
        id: Option<String>,
        /// A smaller run for smoke tests; writes to target/quick-results unless --out is given.
        #[arg(long)]
        quick: bool,
        /// Output folder [default: docs/results for protocols whose datasets are found,
        /// target/results-synthetic for those that run on synthetic or embedded data; target/quick-results
        /// with --quick].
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
    /// Time the performance.md workloads W1-W3 through `bench-eval train` (release) and write
    /// docs/results/performance.md.
    Perf {
        /// Runs per workload (the median is reported).
        #[arg(long, default_value_t = 3)]
        runs: usize,
        /// Folder of the benchmark inputs (default ../shared/bench beside the project).
        #[arg(long)]
        bench_dir: Option<PathBuf>,
    },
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
    // Not --quiet: the release build takes minutes on two cores, and cargo's progress shows it.
    c.args(["run", "--release", "--package", "bench-eval", "--"])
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
            // Without --out, bench-eval puts each protocol's files by its data: docs/results for real
            // data, target/results-synthetic for synthetic or embedded data (never over committed
            // real-data results). A quick run always goes to target/quick-results.
            let out = out.or_else(|| quick.then(|| PathBuf::from("target/quick-results")));
            let mut args = vec!["run-all".to_string(), "--seed".into(), seed.to_string()];
            if let Some(out) = &out {
                args.push("--out".into());
                args.push(out.display().to_string());
            }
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
                     into target/results-synthetic (docs/results keeps the committed real-data results; \
                     point SOM_DATASETS at the datasets folder to regenerate them)"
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
        Task::Perf { runs, bench_dir } => perf(runs, bench_dir)?,
        Task::Bench => {
            let mut c = cargo();
            c.args(["bench", "--workspace"]);
            status(c)?;
        }
    }
    Ok(())
}

struct Workload {
    id: &'static str,
    what: &'static str,
    input: &'static str,
    config: &'static str,
    epochs: usize,
    label_last: bool,
    peer_us: f64,
    peer_note: &'static str,
}

const WORKLOADS: [Workload; 3] = [
    Workload {
        id: "W1",
        what: "GWR on Iris, 30 epochs, a_T 0.85, eps 0.2/0.001, first two samples",
        input: "iris-minmax.csv",
        config: "network = \"gwr\"\nmax_nodes = 150\nactivity_threshold = 0.85\nbmu_learning_rate = 0.2\nneighbor_learning_rate = 0.001\nmax_edge_age = 600\ninit = \"first\"\nedge_aging = \"global\"\npruning = \"per-epoch\"\n",
        epochs: 30,
        label_last: true,
        peer_us: 56.0,
        peer_note: "gwr-tb, 56 us a sample",
    },
    Workload {
        id: "W2",
        what: "Gamma-GWR K=2, beta 0.7, eps 0.2/0.001, a_T 0.76, 1 epoch of the 39-d stream",
        input: "stream-39d-20k.csv",
        config: "network = \"gamma-gwr\"\nmax_nodes = 20000\nactivity_threshold = 0.76\nbmu_learning_rate = 0.2\nneighbor_learning_rate = 0.001\nmax_edge_age = 600\ninit = \"first\"\nedge_aging = \"global\"\npruning = \"per-epoch\"\ncontext_depth = 2\nbeta = 0.7\n",
        epochs: 1,
        label_last: false,
        peer_us: 1520.0,
        peer_note: "gwr-tb, 1,520 us a sample (857 nodes at the peak with its own distance)",
    },
    Workload {
        id: "W3",
        what: "GWR, a_T 0.80, max_nodes 2,000, 1 epoch of the 39-d stream",
        input: "stream-39d-20k.csv",
        config: "network = \"gwr\"\nmax_nodes = 2000\nactivity_threshold = 0.80\nbmu_learning_rate = 0.2\nneighbor_learning_rate = 0.001\nmax_edge_age = 600\ninit = \"first\"\nedge_aging = \"global\"\npruning = \"per-epoch\"\n",
        epochs: 1,
        label_last: false,
        peer_us: 3560.0,
        peer_note: "gwr-tb, 3,560 us a sample",
    },
];

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown processor".into())
}

fn perf(runs: usize, bench_dir: Option<PathBuf>) -> Result<()> {
    let dir = bench_dir.unwrap_or_else(|| root().join("../shared/bench"));
    let tmp = root().join("target/perf");
    std::fs::create_dir_all(&tmp)?;
    let mut build = cargo();
    build.args(["build", "--quiet", "--release", "--package", "bench-eval"]);
    status(build)?;
    let exe = root().join("target/release/bench-eval");
    let mut rows = String::new();
    for w in &WORKLOADS {
        let input = dir.join(w.input);
        if !input.is_file() {
            eprintln!("perf: {} not found, skipping {}", input.display(), w.id);
            continue;
        }
        let config = tmp.join(format!("{}.toml", w.id));
        std::fs::write(&config, w.config)?;
        let mut results = Vec::new();
        for run in 0..runs.max(1) {
            let mut c = Command::new(&exe);
            c.arg("train")
                .arg("--input")
                .arg(&input)
                .arg("--config")
                .arg(&config);
            c.args(["--epochs", &w.epochs.to_string(), "--out"])
                .arg(tmp.join(format!("{}.msgpack", w.id)));
            if w.label_last {
                c.args(["--label-column", "last"]);
            }
            let out = c
                .output()
                .with_context(|| format!("running {}", exe.display()))?;
            if !out.status.success() {
                bail!("{} failed: {}", w.id, String::from_utf8_lossy(&out.stderr));
            }
            let summary: serde_json::Value =
                serde_json::from_slice(&out.stdout).with_context(|| {
                    format!("{}: bench-eval train did not print its JSON summary", w.id)
                })?;
            let field = |name: &str| -> f64 {
                summary
                    .get(name)
                    .and_then(serde_json::Value::as_f64)
                    .unwrap_or(f64::NAN)
            };
            let r = (
                field("us_per_sample"),
                field("seconds"),
                field("peak_nodes"),
                field("nodes"),
                field("peak_rss_kb"),
            );
            eprintln!(
                "perf: {} run {}: {:.2} us a sample, {:.3} s, peak {} nodes, final {}, {:.1} MB",
                w.id,
                run + 1,
                r.0,
                r.1,
                r.2,
                r.3,
                r.4 / 1024.0
            );
            results.push(r);
        }
        results.sort_by(|a, b| a.0.total_cmp(&b.0));
        let m = results[results.len() / 2];
        rows.push_str(&format!(
            "| {} | {} | {:.2} | {:.3} | {} / {} | {:.1} | {} | {:.0}x |\n",
            w.id,
            w.what,
            m.0,
            m.1,
            m.2,
            m.3,
            m.4 / 1024.0,
            w.peer_note,
            w.peer_us / m.0
        ));
    }
    let text = format!(
        "# Performance: the workloads of performance.md through `bench-eval train`\n\n\
         Generated by `cargo xtask perf --runs {runs}` (median of {runs} runs, release build, one thread) on \
         {cpu}, {cores} cores. Each run is a fresh process: the time is the training loop, the memory the \
         process's peak resident set. All runs use the author's options (first two samples, global edge \
         ageing, per-epoch pruning, max edge age 600) so that they compare with the peers measured in \
         performance.md; W2 uses the chapter's distance (a weighted sum of norms), which grows more nodes than \
         the author's code does (about 1,400 at the peak against 857), so our work a sample is the larger.\n\n\
         | workload | what | us a sample | seconds | peak / final nodes | peak memory (MB) | the author's code | speed-up |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- |\n{rows}",
        cpu = cpu_model(),
        cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
    );
    let path = root().join("docs/results/performance.md");
    std::fs::create_dir_all(path.parent().unwrap_or(Path::new(".")))?;
    std::fs::write(&path, text)?;
    eprintln!("perf: wrote {}", path.display());
    Ok(())
}
