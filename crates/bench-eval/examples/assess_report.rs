//! Rewrites the `ui-prmd-assessment` results file, tables and plots from a run's records of every tested
//! repetition, without training anything:
//!
//! ```sh
//! bench-eval run ui-prmd-assessment --json run.json      # the records (megabytes), once
//! cargo run --release -p bench-eval --example assess_report -- run.json OUT_DIR [--pictures]
//! ```
//!
//! The pictures in OUT_DIR are kept, or with `--pictures` drawn again (this loads the data: UI-PRMD from
//! `SOM_DATASETS` when the run was on real data, and trains the one single-subject model they show).

use bench_eval::protocols::assessment::{load_data, pictures, report, ExerciseData, Tested, ID};
use bench_eval::protocols::Context;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let redraw = args.iter().any(|a| a == "--pictures");
    let paths: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let [records, dir] = paths[..] else {
        anyhow::bail!("usage: assess_report RUN_JSON OUT_DIR [--pictures]");
    };
    let dir = std::path::PathBuf::from(dir);
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(records).map_err(|e| anyhow::anyhow!("reading {records}: {e}"))?,
    )
    .map_err(|e| {
        anyhow::anyhow!("{records}: expected the JSON of `bench-eval run {ID} --json`: {e}")
    })?;
    let tested = |key: &str| -> anyhow::Result<Vec<Tested>> {
        Ok(serde_json::from_value(json[key]["tested"].clone())?)
    };
    let single = tested("single_subject")?;
    let with_enrolment = tested("enrolment")?;
    let real = json["real"].as_bool().unwrap_or(false);
    let mut movements: Vec<u32> = single.iter().map(|t| t.movement).collect();
    movements.sort_unstable();
    movements.dedup();
    let data = ExerciseData {
        repetitions: Vec::new(),
        movements: if real {
            datasets::ui_prmd::MOVEMENTS
                .iter()
                .map(|m| m.to_string())
                .collect()
        } else {
            vec![
                "squat (synthetic)".into(),
                "shoulder abduction (synthetic)".into(),
            ]
        },
        unit: if real { "cm".into() } else { "m".into() },
        source: json["data"].as_str().unwrap_or("").to_string(),
        real,
    };
    let params = serde_json::from_value(json["params"].clone())?;
    let ctx = Context {
        datasets: None,
        out_dir: dir.clone(),
        quick: json["quick"].as_bool().unwrap_or(false),
        seed: json["seed"].as_u64().unwrap_or(7),
        verbose: false,
        progress: Default::default(),
    };
    let picture_files = if redraw {
        let ctx = Context {
            datasets: datasets::dataset_root(),
            ..ctx.clone()
        };
        let data = load_data(&ctx)?;
        if data.real != real {
            anyhow::bail!(
                "the run was on {} data, but SOM_DATASETS {} UI-PRMD",
                if real { "real" } else { "synthetic" },
                if data.real { "has" } else { "has no" }
            );
        }
        pictures(&ctx, &data, &params)?
    } else {
        existing_pictures(&dir, real)
    };
    let seconds = (
        json["seconds"]["single"].as_f64().unwrap_or(f64::NAN),
        json["seconds"]["multi"].as_f64().unwrap_or(f64::NAN),
    );
    report(
        &ctx,
        &data,
        &params,
        &movements,
        &single,
        &with_enrolment,
        seconds,
        picture_files,
    )?;
    println!("rewrote {}", dir.join(format!("{ID}.md")).display());
    Ok(())
}

/// The pictures an earlier run left in `dir`.
fn existing_pictures(dir: &std::path::Path, real: bool) -> Vec<String> {
    let prefix = if real {
        ID.to_string()
    } else {
        format!("{ID}-synthetic")
    };
    [
        "correct.png",
        "correct.gif",
        "incorrect.png",
        "incorrect.gif",
    ]
    .iter()
    .map(|f| format!("{prefix}-{f}"))
    .filter(|f| dir.join(f).exists())
    .collect()
}
