//! The `train`, `inspect`, `predict` and `run` commands, end to end through the binary.

use std::path::Path;
use std::process::Command;

fn bench_eval() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bench-eval"))
}

fn iris_csv(dir: &Path) -> std::path::PathBuf {
    let path = dir.join("iris.csv");
    let text = format!(
        "a,b,c,d,species\n{}",
        include_str!("../../datasets/data/iris-minmax.csv")
    );
    std::fs::write(&path, text).unwrap();
    path
}

fn run_ok(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn run_err(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        !out.status.success(),
        "should have failed: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8(out.stderr).unwrap()
}

#[test]
fn train_inspect_predict_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let csv = iris_csv(dir.path());
    let model = dir.path().join("m.msgpack");
    let out = run_ok(
        bench_eval()
            .args(["train", "--network", "gwr", "--input"])
            .arg(&csv)
            .args([
                "--label-column",
                "last",
                "--max-nodes",
                "150",
                "--init",
                "first",
                "--epochs",
                "5",
                "--out",
            ])
            .arg(&model),
    );
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["network"], "gwr");
    assert!(v["nodes"].as_u64().unwrap() >= 2);
    assert!(v["peak_nodes"].as_u64().unwrap() >= v["nodes"].as_u64().unwrap());
    assert!(v["us_per_sample"].as_f64().unwrap() > 0.0);
    assert_eq!(v["parameters"]["max_nodes"], 150);
    assert_eq!(v["labels"].as_array().unwrap().len(), 3);

    let summary: serde_json::Value =
        serde_json::from_str(&run_ok(bench_eval().arg("inspect").arg(&model))).unwrap();
    assert_eq!(summary["nodes"], v["nodes"]);
    let full: serde_json::Value = serde_json::from_str(&run_ok(
        bench_eval().arg("inspect").arg(&model).arg("--json"),
    ))
    .unwrap();
    assert_eq!(
        full["node_list"].as_array().unwrap().len() as u64,
        v["nodes"].as_u64().unwrap()
    );

    let pred = run_ok(
        bench_eval()
            .arg("predict")
            .arg(&model)
            .arg("--input")
            .arg(&csv)
            .args(["--label-column", "last"]),
    );
    let lines: Vec<&str> = pred.lines().collect();
    assert_eq!(lines[0], "row,bmu,distance,activity,label");
    assert_eq!(lines.len(), 151);
    // Label association on Iris: most flowers get their own species back.
    let truth: Vec<String> = include_str!("../../datasets/data/iris-minmax.csv")
        .lines()
        .map(|l| l.rsplit(',').next().unwrap().to_string())
        .collect();
    let right = lines[1..]
        .iter()
        .zip(&truth)
        .filter(|(l, t)| l.rsplit(',').next().unwrap() == t.as_str())
        .count();
    assert!(right > 120, "{right} of 150");
}

#[test]
fn errors_name_the_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "1,2,3\n4,5,6\n7,8\n").unwrap();
    let model = dir.path().join("m.msgpack");
    let err = run_err(
        bench_eval()
            .arg("train")
            .arg("--input")
            .arg(&bad)
            .args(["--max-nodes", "10", "--out"])
            .arg(&model),
    );
    assert!(
        err.contains("bad.csv line 3: expected 3 columns, got 2"),
        "{err}"
    );
    assert!(!model.exists(), "no model is written on failure");

    std::fs::write(&bad, "1,2,3\n4,x,6\n").unwrap();
    let err = run_err(
        bench_eval()
            .arg("train")
            .arg("--input")
            .arg(&bad)
            .args(["--max-nodes", "10", "--out"])
            .arg(&model),
    );
    assert!(
        err.contains("bad.csv line 2 column 2: expected a finite number, got 'x'"),
        "{err}"
    );

    let good = dir.path().join("good.csv");
    std::fs::write(&good, "1,2,3\n4,5,6\n7,8,9\n").unwrap();
    let err = run_err(
        bench_eval()
            .arg("train")
            .arg("--input")
            .arg(&good)
            .arg("--out")
            .arg(&model),
    );
    assert!(err.contains("max_nodes must be given"), "{err}");
    let err = run_err(
        bench_eval()
            .arg("train")
            .arg("--input")
            .arg(&good)
            .args(["--max-nodes", "10", "--activity-threshold", "1.7", "--out"])
            .arg(&model),
    );
    assert!(
        err.contains("activity_threshold must be in (0, 1], got 1.7"),
        "{err}"
    );
    let err = run_err(
        bench_eval()
            .arg("train")
            .args(["--network", "gng"])
            .arg("--input")
            .arg(&good)
            .args(["--max-nodes", "10", "--beta", "0.5", "--out"])
            .arg(&model),
    );
    assert!(
        err.contains("'beta' does not apply to network 'gng'"),
        "{err}"
    );

    let config = dir.path().join("net.toml");
    std::fs::write(
        &config,
        "network = \"gamma-gwr\"\nmax_nodes = 10\nactivty_threshold = 0.9\n",
    )
    .unwrap();
    let err = run_err(
        bench_eval()
            .arg("train")
            .arg("--input")
            .arg(&good)
            .arg("--config")
            .arg(&config)
            .arg("--out")
            .arg(&model),
    );
    assert!(
        err.contains("net.toml") && err.contains("activty_threshold"),
        "{err}"
    );

    run_ok(
        bench_eval()
            .arg("train")
            .arg("--input")
            .arg(&good)
            .args(["--max-nodes", "10", "--out"])
            .arg(&model),
    );
    let wide = dir.path().join("wide.csv");
    std::fs::write(&wide, "1,2,3,4\n").unwrap();
    let err = run_err(
        bench_eval()
            .arg("predict")
            .arg(&model)
            .arg("--input")
            .arg(&wide),
    );
    assert!(
        err.contains("wide.csv line 1: expected 3 numeric columns"),
        "{err}"
    );

    let garbage = dir.path().join("garbage.msgpack");
    std::fs::write(&garbage, b"\x93\x01\x02").unwrap();
    let err = run_err(bench_eval().arg("inspect").arg(&garbage));
    assert!(
        err.contains("garbage.msgpack") && err.contains("not a model snapshot"),
        "{err}"
    );
}

#[test]
fn a_config_file_and_flags_combine() {
    let dir = tempfile::tempdir().unwrap();
    let csv = iris_csv(dir.path());
    let config = dir.path().join("net.toml");
    std::fs::write(
        &config,
        "network = \"gamma-gwr\"\nmax_nodes = 40\ncontext_depth = 2\nactivity_threshold = 0.8\n",
    )
    .unwrap();
    let model = dir.path().join("m.msgpack");
    let out = run_ok(
        bench_eval()
            .arg("train")
            .arg("--input")
            .arg(&csv)
            .args(["--label-column", "last", "--config"])
            .arg(&config)
            .args(["--activity-threshold", "0.9", "--out"])
            .arg(&model),
    );
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["network"], "gamma-gwr");
    assert_eq!(v["parameters"]["context_depth"], 2);
    assert_eq!(v["parameters"]["activity_threshold"], 0.9);
}

#[test]
fn the_fig2_protocol_writes_its_table_plot_and_index() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results");
    run_ok(
        bench_eval()
            .args(["run", "iris-gng-vs-gwr", "--out"])
            .arg(&out)
            .env_remove("SOM_DATASETS"),
    );
    let md = std::fs::read_to_string(out.join("iris-gng-vs-gwr.md")).unwrap();
    assert!(
        md.contains("| 30 | 47 |"),
        "GNG has 47 nodes after epoch 30:\n{md}"
    );
    let png = std::fs::read(out.join("iris-gng-vs-gwr.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let index = std::fs::read_to_string(out.join("README.md")).unwrap();
    assert!(
        index.contains("iris-gng-vs-gwr") && index.contains("30 / 47"),
        "{index}"
    );
}

/// A grey frame with a dark 4 x 4 square at (x, y): the KTH look (dark person, bright background).
fn square_png(path: &Path, width: u32, height: u32, x: u32, y: u32) {
    let img = image::GrayImage::from_fn(width, height, |px, py| {
        let inside = px >= x && px < x + 4 && py >= y && py < y + 4;
        image::Luma([if inside { 20 } else { 230 }])
    });
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    img.save(path).unwrap();
}

/// KTH and Weizmann, when their folders are present, run end to end: the loaders, the deep hierarchy,
/// the splits (KTH: the standard one and four drawn with the seed; Weizmann: one per person) and the
/// results file with its summary row. The frames are tiny synthetic squares moving right ("boxing",
/// "bend") or down ("walking", "jack"), written in a temporary folder.
#[test]
fn kth_and_weizmann_protocols_run_on_installed_folders() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("datasets");
    for person in [1u32, 2, 3, 4, 11, 12] {
        for (action, dx, dy) in [("boxing", 2, 0), ("walking", 0, 2)] {
            for f in 0..6u32 {
                let path = root.join(format!(
                    "kth/person{person:02}_{action}_d1/{:04}.png",
                    f + 1
                ));
                square_png(&path, 24, 18, 2 + dx * f, 2 + dy * f);
            }
        }
    }
    for person in ["daria", "ido", "lena"] {
        for (action, dx, dy) in [("bend", 2, 0), ("jack", 0, 2)] {
            for f in 0..6u32 {
                let path = root.join(format!("weizmann/{person}_{action}/{:04}.png", f + 1));
                // Weizmann masks are white on black.
                let img = image::GrayImage::from_fn(24, 18, |px, py| {
                    let (x, y) = (2 + dx * f, 2 + dy * f);
                    let inside = px >= x && px < x + 4 && py >= y && py < y + 4;
                    image::Luma([if inside { 255 } else { 0 }])
                });
                std::fs::create_dir_all(path.parent().unwrap()).unwrap();
                img.save(&path).unwrap();
            }
        }
    }
    let out = dir.path().join("results");
    for id in ["kth", "weizmann-loso"] {
        run_ok(
            bench_eval()
                .args(["run", id, "--quick", "--seed", "3"])
                .args([
                    "--datasets".as_ref(),
                    root.as_os_str(),
                    "--out".as_ref(),
                    out.as_os_str(),
                ]),
        );
    }
    let kth = std::fs::read_to_string(out.join("kth.md")).unwrap();
    assert!(kth.contains("Mean accuracy over the 5 splits"), "{kth}");
    // Squares moving right against squares moving down: the motion pathway tells them apart.
    let mean: f64 = kth
        .split("Mean accuracy over the 5 splits ")
        .nth(1)
        .and_then(|rest| rest.split('%').next())
        .and_then(|v| v.parse().ok())
        .expect("a mean accuracy");
    assert!(mean >= 75.0, "{kth}");
    assert!(
        kth.contains("trial 1: the standard split (persons 2, 3 test)"),
        "{kth}"
    );
    for trial in 2..=5 {
        assert!(kth.contains(&format!("trial {trial}: persons ")), "{kth}");
    }
    let weizmann = std::fs::read_to_string(out.join("weizmann-loso.md")).unwrap();
    assert!(
        weizmann.contains("Mean accuracy over the 3 splits"),
        "{weizmann}"
    );
    let summary = std::fs::read_to_string(out.join("kth.summary.json")).unwrap();
    assert!(
        summary.contains("KTH (real, extracted frames)"),
        "{summary}"
    );
}
