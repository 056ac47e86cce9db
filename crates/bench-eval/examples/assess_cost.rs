//! Cost harness for the assessment protocol (issue 11, section 4): the protocol's single-subject and
//! multi-subject settings with changed training effort, timed, with the mean TPR / TNR per setting.
//!
//! `SOM_DATASETS=... cargo run --release -p bench-eval --example assess_cost -- [movements]`
//! Env: L1 and INT (epochs of layer 1 and of the integration network), NODES (the integration network's
//! node cap), CONV (the convergence tolerance, `AssessParams::convergence`; `none` for every epoch),
//! PEOPLE (comma-separated; all when unset), SEED (default 7).

use std::time::Instant;

use assess::AssessParams;
use bench_eval::protocols::assessment::{load_ui_prmd, multi_subject, single_subject, Tested};
use bench_eval::protocols::Context;

fn env_usize(name: &str) -> Option<usize> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

/// Mean over movements of (TPR, TNR) of f_Omega and of f_b, for the tested repetitions with `k` enrolled.
fn rates(tested: &[Tested], k: usize) -> [f64; 4] {
    let mut movements: Vec<u32> = tested.iter().map(|t| t.movement).collect();
    movements.sort_unstable();
    movements.dedup();
    let mut sum = [0.0; 4];
    for &m in &movements {
        let of: Vec<&Tested> = tested
            .iter()
            .filter(|t| t.movement == m && t.enrolled == k)
            .collect();
        let rate = |correct: bool, flag: &dyn Fn(&Tested) -> bool| {
            let set: Vec<&&Tested> = of.iter().filter(|t| t.correct == correct).collect();
            let hits = set.iter().filter(|t| flag(t) != correct).count();
            hits as f64 / set.len().max(1) as f64
        };
        sum[0] += rate(false, &|t| t.score > t.threshold);
        sum[1] += rate(true, &|t| t.score > t.threshold);
        sum[2] += rate(false, &|t| t.score_baseline > t.threshold_baseline);
        sum[3] += rate(true, &|t| t.score_baseline > t.threshold_baseline);
    }
    sum.map(|s| s / movements.len().max(1) as f64)
}

fn main() -> anyhow::Result<()> {
    let Some(root) = datasets::dataset_root() else {
        anyhow::bail!(
            "assess_cost needs the real UI-PRMD: set SOM_DATASETS to the datasets folder"
        );
    };
    let data = load_ui_prmd(&datasets::DatasetId::UiPrmd.dir(&root))?;
    let movements: Vec<u32> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("a movement number"))
        .collect();
    let movements = if movements.is_empty() {
        (1..=10).collect()
    } else {
        movements
    };
    let people: Option<Vec<u32>> = std::env::var("PEOPLE")
        .ok()
        .map(|v| v.split(',').map(|p| p.parse().expect("a person")).collect());
    let seed = env_usize("SEED").unwrap_or(7) as u64;
    let mut params = AssessParams::protocol(seed, false);
    if let Some(e) = env_usize("L1") {
        params.layer1_epochs = e;
    }
    if let Some(e) = env_usize("INT") {
        params.integration_epochs = e;
    }
    if let Ok(v) = std::env::var("CONV") {
        params.convergence = if v == "none" {
            None
        } else {
            Some(v.parse().expect("CONV: a fraction or none"))
        };
    }
    if let Some(n) = env_usize("NODES") {
        params.integration.gwr.max_nodes = n;
    }
    let ctx = Context {
        datasets: None,
        out_dir: std::env::temp_dir(),
        quick: false,
        seed,
        verbose: false,
        progress: Default::default(),
    };
    let start = Instant::now();
    let single = single_subject(&data, &movements, people.as_deref(), &params, &ctx)?;
    let t_single = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let multi = multi_subject(&data, &movements, people.as_deref(), &params, &ctx)?;
    let t_multi = start.elapsed().as_secs_f64();
    let s = rates(&single, 0);
    let m0 = rates(&multi, 0);
    let m3 = rates(&multi, 3);
    println!(
        "L1 {} INT {} CONV {:?} NODES {}: single {:.0} s, multi {:.0} s",
        params.layer1_epochs,
        params.integration_epochs,
        params.convergence,
        params.integration.gwr.max_nodes,
        t_single,
        t_multi
    );
    println!(
        "single  f_Omega TPR {:.3} TNR {:.3}  f_b TPR {:.3} TNR {:.3}",
        s[0], s[1], s[2], s[3]
    );
    println!(
        "multi   f_Omega TPR {:.3} TNR {:.3}  f_b TPR {:.3} TNR {:.3}",
        m0[0], m0[1], m0[2], m0[3]
    );
    println!(
        "enrol 3 f_Omega TPR {:.3} TNR {:.3}  f_b TPR {:.3} TNR {:.3}",
        m3[0], m3[1], m3[2], m3[3]
    );
    Ok(())
}
