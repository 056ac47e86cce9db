//! The `run`, `run-all` and `index` commands, end to end through the binary: protocols write their
//! results files, plots, summaries and the index, into the right folder.

use std::path::Path;

mod common;
use common::{bench_eval, run_err, run_ok};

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

#[test]
fn runs_without_the_datasets_never_write_the_committed_results_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out = bench_eval()
        .args(["run-all", "--only", "iris-gng-vs-gwr"])
        .current_dir(dir.path())
        .env_remove("SOM_DATASETS")
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("SYNTHETIC or embedded data") && err.contains("target/results-synthetic"),
        "{err}"
    );
    assert!(
        err.contains("wrote in") && err.contains("iris-gng-vs-gwr.md"),
        "{err}"
    );
    assert!(dir
        .path()
        .join("target/results-synthetic/iris-gng-vs-gwr.md")
        .is_file());
    assert!(
        !dir.path().join("docs").exists(),
        "docs/results is for real-data runs only"
    );
    // The index links only to files that are there.
    let index =
        std::fs::read_to_string(dir.path().join("target/results-synthetic/README.md")).unwrap();
    assert!(!index.contains("(cad60-new-person.md)"), "{index}");
    // With the dataset there, the committed folder.
    let data = dir.path().join("data/iris");
    std::fs::create_dir_all(&data).unwrap();
    std::fs::write(
        data.join("iris.csv"),
        "sepal_length,sepal_width,petal_length,petal_width,species\n5.1,3.5,1.4,0.2,0\n4.9,3.0,1.4,0.2,0\n7.0,3.2,4.7,1.4,1\n6.3,3.3,6.0,2.5,2\n",
    )
    .unwrap();
    run_ok(
        bench_eval()
            .args(["run", "iris-gng-vs-gwr"])
            .current_dir(dir.path())
            .env("SOM_DATASETS", dir.path().join("data")),
    );
    assert!(dir.path().join("docs/results/iris-gng-vs-gwr.md").is_file());
    // An unknown id is a failure that lists the known ones.
    let err = run_err(
        bench_eval()
            .args(["run-all", "--only", "bogus-id"])
            .current_dir(dir.path()),
    );
    assert!(
        err.contains("unknown protocol 'bogus-id'") && err.contains("continual"),
        "{err}"
    );
}

#[test]
fn index_rebuilds_a_folders_readme_from_its_summaries() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("cad60-locations.summary.json"),
        r#"{"rows": [{"protocol": "cad60-locations", "measure": "m", "chapter": "c", "ours": "12.5",
            "data": "d"}], "files": ["cad60-locations.md"]}"#,
    )
    .unwrap();
    run_ok(bench_eval().arg("index").arg(dir.path()));
    let index = std::fs::read_to_string(dir.path().join("README.md")).unwrap();
    assert!(
        index.contains("| [cad60-locations](cad60-locations.md) | m | c | 12.5 | d |"),
        "{index}"
    );
    assert!(index.contains("| cad60-new-person |"), "{index}");
    let err = run_err(bench_eval().arg("index").arg(dir.path().join("missing")));
    assert!(
        err.contains("not a folder") && !err.contains("panicked"),
        "{err}"
    );
}

/// MSR Action3D, when its folder is present, runs end to end on short clips (15 frames a second, about
/// 3 s a clip, as the real recordings): the loader, the action sets, the split and the results files; a
/// set none of whose actions the copy holds (here AS2) is skipped and says so, the others run. The
/// clips are synthetic (`features::synth`), written in a temporary folder in MSR's file format.
#[test]
fn msr_action3d_runs_on_short_clips_and_skips_an_absent_action_set() {
    use features::synth::{generate, Action, SynthConfig};
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("datasets");
    let msr = root.join("msr-action3d");
    std::fs::create_dir_all(&msr).unwrap();
    // The 8 synthetic actions stand for AS1's 8; AS3 shares 3 of them, AS2 none.
    let ids = [2, 3, 5, 6, 10, 13, 18, 20];
    let config = SynthConfig {
        subjects: 4,
        repetitions: 2,
        actions: Action::ALL.to_vec(),
        include_mistakes: false,
        layout: features::Layout::MsrAction3d,
        frame_rate: 15.0,
        seed: 3,
        noise_std: 0.01,
        dropout: 0.0,
    };
    for s in generate(&config).unwrap() {
        let a = Action::ALL
            .iter()
            .position(|x| x.name() == s.action)
            .unwrap();
        let p = s.skeleton.positions();
        let mut text = String::new();
        for t in 0..p.shape()[0] {
            for j in 0..p.shape()[1] {
                let (x, y, z) = (p[[t, j, 0]], p[[t, j, 1]], p[[t, j, 2]]);
                text.push_str(&format!("{x:.5} {y:.5} {z:.5} 1\n"));
            }
        }
        let name = format!(
            "a{:02}_s{:02}_e{:02}_skeleton3D.txt",
            ids[a],
            s.subject + 1,
            s.repetition + 1
        );
        std::fs::write(msr.join(name), text).unwrap();
    }
    let out = dir.path().join("results");
    let console = run_ok(
        bench_eval()
            .args(["run", "msr-action3d", "--quick", "--out"])
            .arg(&out)
            .env("SOM_DATASETS", &root),
    );
    assert!(out.join("msr-action3d-as1.md").exists(), "{console}");
    assert!(out.join("msr-action3d-as3.md").exists(), "{console}");
    assert!(!out.join("msr-action3d-as2.md").exists(), "{console}");
    let index = std::fs::read_to_string(out.join("README.md")).unwrap();
    let as2 = index
        .lines()
        .find(|l| l.contains("AS2"))
        .unwrap_or_else(|| panic!("{index}"));
    assert!(
        as2.contains("skipped") && as2.contains("none of the actions [1, 4, 7, 8, 9, 11, 12, 14]"),
        "{as2}"
    );
    let as1 = index.lines().find(|l| l.contains("AS1")).unwrap();
    assert!(!as1.contains("skipped"), "{as1}");
}

/// UTKinect, when its folder is present, runs leave one subject out: one fold per subject, each with
/// its own choice on its training subjects, the measures over the merged folds (every test sequence
/// once), a row per fold in the results file and in the summary. The takes are synthetic
/// (`features::synth`), written in a temporary folder in UTKinect's file formats (a joints file per
/// take, the 10 actions one after another, frame ids of a 30 Hz video with every second id present).
#[test]
fn utkinect_runs_leave_one_subject_out_with_a_choice_in_each_fold() {
    use features::synth::{generate_sequence, Action, SynthConfig};
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("datasets");
    let utk = root.join("utkinect");
    std::fs::create_dir_all(utk.join("joints")).unwrap();
    let config = SynthConfig {
        layout: features::Layout::KinectV1,
        frame_rate: 15.0,
        seed: 5,
        noise_std: 0.01,
        dropout: 0.0,
        ..SynthConfig::default()
    };
    let (subjects, takes) = (3, 1);
    let mut labels = String::new();
    for subject in 0..subjects {
        for take in 0..takes {
            let mut joints = String::new();
            let mut id = 10u64;
            labels.push_str(&format!("s{:02}_e{:02}\n", subject + 1, take + 1));
            for (i, name) in datasets::utkinect::ACTIONS.iter().enumerate() {
                let action = Action::ALL[i % Action::ALL.len()];
                let s = generate_sequence(&config, subject, action, None, take).unwrap();
                let p = s.skeleton.positions();
                let start = id;
                for t in 0..p.shape()[0] {
                    joints.push_str(&id.to_string());
                    for j in 0..p.shape()[1] {
                        for c in 0..3 {
                            joints.push_str(&format!(" {:.5}", p[[t, j, c]]));
                        }
                    }
                    joints.push('\n');
                    id += 2;
                }
                labels.push_str(&format!("{name}: {start} {}\n", id - 2));
                id += 10;
            }
            let file = format!("joints_s{:02}_e{:02}.txt", subject + 1, take + 1);
            std::fs::write(utk.join("joints").join(file), joints).unwrap();
        }
    }
    std::fs::write(utk.join("actionLabel.txt"), labels).unwrap();
    let out = dir.path().join("results");
    run_ok(
        bench_eval()
            .args(["run", "utkinect", "--quick", "--out"])
            .arg(&out)
            .arg("--json")
            .arg(dir.path().join("metrics.json"))
            .env("SOM_DATASETS", &root),
    );
    let md = std::fs::read_to_string(out.join("utkinect.md")).unwrap();
    assert!(md.contains("leave one subject out"), "{md}");
    for subject in 1..=subjects {
        assert!(
            md.lines()
                .any(|l| l.starts_with(&format!("| {subject} | 10 |"))),
            "no fold row testing subject {subject} on its 10 sequences:\n{md}"
        );
    }
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("metrics.json")).unwrap())
            .unwrap();
    let text = metrics.to_string();
    assert_eq!(metrics["split"], "leave one subject out", "{text}");
    let folds = metrics["folds"]
        .as_array()
        .unwrap_or_else(|| panic!("no folds in {text}"));
    assert_eq!(folds.len(), subjects);
    let tested: u64 = folds
        .iter()
        .map(|f| f["test_sequences"].as_u64().unwrap())
        .sum();
    assert_eq!(tested as usize, subjects * takes * 10);
}
