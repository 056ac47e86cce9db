//! `bench-eval fit` on a user's skeleton CSV: the selection runs, the saved recogniser loads and reads raw
//! joints, the report lists the grid and the choice; data it cannot use is an error that says why.

use std::path::{Path, PathBuf};

use bench_eval::assess_cli::write_skeleton_csv;
use bench_eval::fit_cli::{run_fit, Architecture, FitCmd};
use features::synth::{generate_sequence, Action, SynthConfig};
use features::Layout;
use hierarchy::Hierarchy;

const ACTIONS: [Action; 3] = [Action::Walk, Action::Wave, Action::Squat];

/// A skeleton CSV of `subjects` people doing each action once (Kinect v1 joints, as CAD-60).
fn csv(dir: &Path, subjects: usize, labelled: bool) -> PathBuf {
    csv_of(dir, subjects, labelled, Layout::Cad60)
}

/// [`csv`] in `layout`.
fn csv_of(dir: &Path, subjects: usize, labelled: bool, layout: Layout) -> PathBuf {
    let config = SynthConfig {
        layout,
        frame_rate: 15.0,
        ..SynthConfig::default()
    };
    let mut text = Vec::new();
    let mut first = true;
    for s in 0..subjects {
        for a in ACTIONS {
            let seq = generate_sequence(&config, s, a, None, 0).unwrap();
            let label = if labelled { a.name() } else { "" };
            let id = format!("{}-s{s}", a.name());
            write_skeleton_csv(&mut text, first, &id, s as u32 + 1, label, &seq.skeleton).unwrap();
            first = false;
        }
    }
    let path = dir.join("mine.csv");
    std::fs::write(&path, text).unwrap();
    path
}

fn cmd(data: PathBuf, out: PathBuf, report: Option<PathBuf>) -> FitCmd {
    FitCmd {
        data: Some(data),
        dataset: None,
        datasets: None,
        layout: None,
        architecture: Architecture::A,
        candidates: Vec::new(),
        max_folds: None,
        halving: false,
        quick: true,
        seed: 3,
        out,
        report,
    }
}

#[test]
fn fit_selects_by_leave_one_subject_out_and_saves_a_recogniser_of_raw_joints() {
    let dir = tempfile::tempdir().unwrap();
    let data = csv(dir.path(), 2, true);
    let (out, report) = (dir.path().join("mine.model"), dir.path().join("fit.json"));
    let summary = run_fit(&cmd(data, out.clone(), Some(report.clone()))).unwrap();
    assert_eq!(summary.subjects, vec![1, 2]);
    assert_eq!(summary.sequences, 6);
    let mut names: Vec<String> = ACTIONS.iter().map(|a| a.name().to_string()).collect();
    names.sort();
    assert_eq!(summary.classes, names);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let grid = json["grid"].as_array().unwrap();
    assert!(!grid.is_empty());
    assert!(!grid[0]["readouts"].as_array().unwrap().is_empty());
    assert_eq!(json["chosen"]["candidate"], summary.chosen.as_str());
    let overlays = json["overlays"].as_array().unwrap();
    assert_eq!(overlays.len(), grid.len());
    assert!(overlays[0]["overlay"].is_string(), "{overlays:?}");
    assert_eq!(
        json["chosen"]["readout_neighbours"].as_u64(),
        Some(summary.readout.0 as u64)
    );
    // The model reads the 39 raw hip-relative joint values of the CSV's sequences.
    let model = Hierarchy::load(&out).unwrap();
    assert_eq!(model.class_names(), &names[..]);
    assert_eq!(model.pose_dim(), 39);
    assert_eq!(model.config().readout_neighbours, summary.readout.0);
    assert_eq!(model.config().frame_window, summary.readout.1);
    let config = SynthConfig {
        layout: Layout::Cad60,
        frame_rate: 15.0,
        ..SynthConfig::default()
    };
    let seq = generate_sequence(&config, 5, Action::Wave, None, 1).unwrap();
    let poses = features::encode::recognition_joints(&seq.skeleton).unwrap();
    let p = model.predict_sequence(poses.view()).unwrap();
    assert!(p.label.is_some());
}

#[test]
fn fit_refuses_one_subject_unlabelled_data_and_a_missing_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.model");
    let one = csv(dir.path(), 1, true);
    let err = run_fit(&cmd(one, out.clone(), None)).unwrap_err();
    assert!(
        format!("{err:#}").contains("at least two subjects"),
        "{err:#}"
    );
    let unlabelled = csv(dir.path(), 2, false);
    let err = run_fit(&cmd(unlabelled, out.clone(), None)).unwrap_err();
    assert!(format!("{err:#}").contains("no label"), "{err:#}");
    let err = run_fit(&cmd(dir.path().join("absent.csv"), out.clone(), None)).unwrap_err();
    assert!(format!("{err:#}").contains("absent.csv"), "{err:#}");
    assert!(!out.exists(), "nothing is written on an error");
}

#[test]
fn fit_takes_its_candidates_as_overlay_files_and_names_a_bad_one() {
    let dir = tempfile::tempdir().unwrap();
    let data = csv(dir.path(), 2, true);
    let out = dir.path().join("m.model");
    let (plain, torso) = (dir.path().join("plain.toml"), dir.path().join("torso.toml"));
    std::fs::write(&plain, "").unwrap();
    std::fs::write(
        &torso,
        "torso_scaling = true\nmirror = true\n[layers.sts]\nmax_nodes = 90\n",
    )
    .unwrap();
    let mut c = cmd(data.clone(), out.clone(), None);
    c.candidates = vec![plain, torso.clone()];
    let summary = run_fit(&c).unwrap();
    assert!(
        ["plain", "torso"].contains(&summary.chosen.as_str()),
        "{}",
        summary.chosen
    );
    let model = Hierarchy::load(&out).unwrap();
    assert_eq!(model.config().torso_scaling, summary.chosen == "torso");
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[layers.nope]\nwindow = 2\n").unwrap();
    c.candidates = vec![torso, bad];
    let err = format!("{:#}", run_fit(&c).unwrap_err());
    assert!(err.contains("bad.toml") && err.contains("nope"), "{err}");
}

#[test]
fn a_candidate_with_the_feet_gives_a_model_of_45_values_and_is_an_error_without_feet() {
    let dir = tempfile::tempdir().unwrap();
    let data = csv(dir.path(), 2, true);
    let out = dir.path().join("m.model");
    let feet = dir.path().join("feet.toml");
    std::fs::write(&feet, "feet = true\nmirror = true\ntorso_scaling = true\n").unwrap();
    let mut c = cmd(data, out.clone(), None);
    c.candidates = vec![feet.clone()];
    let summary = run_fit(&c).unwrap();
    assert_eq!(summary.chosen, "feet");
    let model = Hierarchy::load(&out).unwrap();
    assert_eq!(model.pose_dim(), 45);
    let config = SynthConfig {
        layout: Layout::Cad60,
        frame_rate: 15.0,
        ..SynthConfig::default()
    };
    let seq = generate_sequence(&config, 5, Action::Wave, None, 1).unwrap();
    let poses = features::encode::recognition_joints_with_feet(&seq.skeleton).unwrap();
    assert!(model
        .predict_sequence(poses.view())
        .unwrap()
        .label
        .is_some());
    // The common body has no feet: the candidate cannot read them there.
    let common = csv_of(dir.path(), 2, true, Layout::Common13);
    let mut c = cmd(common, dir.path().join("c.model"), None);
    c.candidates = vec![feet];
    let err = format!("{:#}", run_fit(&c).unwrap_err());
    assert!(err.contains("feet") && err.contains("mine.csv"), "{err}");
    assert!(!dir.path().join("c.model").exists());
}

#[test]
fn fit_groups_subjects_into_at_most_max_folds_folds() {
    let dir = tempfile::tempdir().unwrap();
    let data = csv(dir.path(), 3, true);
    let (out, report) = (dir.path().join("mine.model"), dir.path().join("fit.json"));
    let mut c = cmd(data, out.clone(), Some(report.clone()));
    c.max_folds = Some(2);
    let summary = run_fit(&c).unwrap();
    assert_eq!(summary.subjects, vec![1, 2, 3]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(json["folds"], serde_json::json!([[1, 3], [2]]));
    assert!(Hierarchy::load(&out).is_ok());
    // Without it, one fold a subject.
    let c = cmd(csv(dir.path(), 3, true), out, Some(report.clone()));
    run_fit(&c).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(json["folds"], serde_json::json!([[1], [2], [3]]));
}

#[test]
fn fit_halves_its_candidates_after_the_first_fold_when_asked() {
    let dir = tempfile::tempdir().unwrap();
    let data = csv(dir.path(), 3, true);
    let (out, report) = (dir.path().join("mine.model"), dir.path().join("fit.json"));
    // The preset against one whose top layer has two nodes for five actions: far behind on any fold.
    let (plain, starved) = (
        dir.path().join("plain.toml"),
        dir.path().join("starved.toml"),
    );
    std::fs::write(&plain, "").unwrap();
    std::fs::write(&starved, "[layers.sts]\nmax_nodes = 2\n").unwrap();
    let mut c = cmd(data, out.clone(), Some(report.clone()));
    c.candidates = vec![plain, starved];
    c.halving = true;
    let summary = run_fit(&c).unwrap();
    assert_eq!(summary.chosen, "plain");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(json["halving"], serde_json::json!(true));
    let folds: Vec<u64> = json["grid"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["folds"].as_u64().unwrap())
        .collect();
    assert_eq!(
        folds,
        vec![3, 1],
        "the starved candidate stops after the first fold"
    );
    assert!(Hierarchy::load(&out).is_ok());
}
