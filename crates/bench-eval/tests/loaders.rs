//! Tests of the dataset loaders: small files written from each format's specification, bad files, a
//! property test that mutates valid files, and (when `SOM_DATASETS` is set) the real data with its counts.

// Index loops over (frame, joint, axis) read more plainly than zipped iterators in these checks.
#![allow(clippy::needless_range_loop)]

mod support;

use std::path::{Path, PathBuf};

use bench_eval::datasets::{
    self, cad60, generic_csv, iris, kinect_v2, kth, manifest, mat5, msr_action3d, ui_prmd,
    utkinect, weizmann, LoadError, Units,
};
use features::layout::Layout;
use proptest::prelude::*;
use support::{
    cad60_file, cad60_labels, cad60_position, gzip, kinect_v2_file, mat_double, mat_file,
    mat_logical, mat_struct, msr_file, png, ui_prmd_table, utkinect_joints, write,
};

fn temp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temporary folder")
}

fn real_root() -> Option<PathBuf> {
    let root = datasets::dataset_root();
    if root.is_none() {
        println!("skipped: SOM_DATASETS not set");
    }
    root
}

// ---------------------------------------------------------------- iris

#[test]
fn iris_reads_header_rows_and_species() {
    let dir = temp();
    let text = "sepal_length,sepal_width,petal_length,petal_width,species\n\
                5.1,3.5,1.4,0.2,0\n7.0,3.2,4.7,1.4,1\n6.3,3.3,6.0,2.5,Iris-virginica\n\n";
    write(dir.path(), "iris/sub/iris.csv", text.as_bytes());
    let table = iris::load(&dir.path().join("iris")).expect("iris loads");
    assert_eq!(table.features.shape(), &[3, 4]);
    assert_eq!(table.labels, vec![0, 1, 2]);
    assert_eq!(table.features[[1, 2]], 4.7);
    assert_eq!(table.feature_names[3], "petal_width");
    let counts = table.summary();
    assert_eq!((counts.sequences, counts.labels), (3, 3));
}

#[test]
fn iris_bad_files_name_line_and_column() {
    let header = "sepal_length,sepal_width,petal_length,petal_width,species\n";
    let bad = format!("{header}5.1,3.5,1.4,0.2,0\n4.9,abc,1.4,0.2,0\n");
    let error = iris::parse(bad.as_bytes(), "iris/iris.csv").expect_err("garbled number");
    assert_eq!(
        error.to_string(),
        "iris/iris.csv line 3 column 2: expected a finite number, got 'abc'"
    );
    let short = format!("{header}5.1,3.5,1.4,0\n");
    assert!(matches!(
        iris::parse(short.as_bytes(), "f"),
        Err(LoadError::Shape { line: 2, .. })
    ));
    assert!(matches!(
        iris::parse(b"", "f"),
        Err(LoadError::Format { .. })
    ));
    assert!(iris::parse(header.as_bytes(), "f").is_err());
    let nan = format!("{header}NaN,3.5,1.4,0.2,0\n");
    assert!(matches!(
        iris::parse(nan.as_bytes(), "f"),
        Err(LoadError::Parse { column: 1, .. })
    ));
    let species = format!("{header}5.1,3.5,1.4,0.2,7\n");
    assert!(matches!(
        iris::parse(species.as_bytes(), "f"),
        Err(LoadError::Parse { column: 5, .. })
    ));
}

#[test]
fn absent_folders_are_not_found() {
    let dir = temp();
    for result in [
        cad60::load(&dir.path().join("cad60")).map(|_| ()),
        ui_prmd::load(&dir.path().join("ui-prmd")).map(|_| ()),
        iris::load(&dir.path().join("iris")).map(|_| ()),
    ] {
        assert!(
            matches!(result, Err(LoadError::NotFound { .. })),
            "{result:?}"
        );
    }
    // A present folder without the official files is "not found" too, and says what is missing.
    std::fs::create_dir_all(dir.path().join("cad60")).expect("mkdir");
    let error = cad60::load(&dir.path().join("cad60")).expect_err("no files");
    assert!(error.to_string().contains("10-digit"), "{error}");
}

// ---------------------------------------------------------------- CAD-60

#[test]
fn cad60_reads_positions_confidence_labels_and_persons() {
    let dir = temp();
    let root = dir.path().join("cad60");
    write(&root, "data2/0510160858.txt", cad60_file(4).as_bytes());
    write(&root, "data1/0512164529.txt", cad60_file(3).as_bytes());
    // Listed without a skeleton file: reported, not fatal. A file without a label: person from its id.
    write(&root, "extra/0511121410.txt", cad60_file(2).as_bytes());
    let labels = cad60_labels(&[
        ("0510160858", 2, "still", 4),
        ("0512164529", 1, "brushing teeth", 3),
        ("0511130138", 3, "brushing teeth", 900),
    ]);
    write(&root, "labels.csv", labels.as_bytes());
    let data = cad60::load(&root).expect("cad60 loads");
    let ids: Vec<&str> = data.sequences.iter().map(|s| s.id.as_str()).collect();
    assert_eq!(ids, ["0510160858", "0511121410", "0512164529"]);
    let first = &data.sequences[0];
    assert_eq!(first.positions.shape(), &[4, 15, 3]);
    assert_eq!((first.subject, first.label.as_deref()), (2, Some("still")));
    assert_eq!(first.frame_rate, 15.0);
    assert_eq!(first.units, Units::Millimetres);
    for frame in 0..4 {
        for joint in 0..15 {
            let expected = cad60_position(frame, joint);
            for axis in 0..3 {
                assert_eq!(first.positions[[frame, joint, axis]], expected[axis]);
            }
        }
    }
    let confidence = first.confidence.as_ref().expect("confidence");
    assert_eq!(confidence[[1, 14]], 0.0);
    assert_eq!(confidence[[2, 14]], 1.0);
    assert_eq!(confidence[[1, 13]], 1.0);
    let metres = first.positions_in_metres();
    assert!((metres[[0, 0, 2]] - 2.4).abs() < 1e-12);
    let unlabelled = data.get("0511121410").expect("loaded");
    assert_eq!((unlabelled.subject, unlabelled.label.as_deref()), (3, None));
    assert_eq!(data.skipped.len(), 1);
    assert!(data.skipped[0].reason.contains("0511130138"));
    let counts = data.summary();
    assert_eq!(
        (
            counts.sequences,
            counts.frames,
            counts.subjects,
            counts.labels
        ),
        (3, 9, 3, 2)
    );
}

#[test]
fn cad60_falls_back_to_activity_label_files() {
    let dir = temp();
    let root = dir.path().join("cad60");
    write(&root, "data4/0512150222.txt", cad60_file(2).as_bytes());
    write(
        &root,
        "data4/activityLabel.txt",
        b"0512150222,cooking (stirring),\nEND\n",
    );
    let data = cad60::load(&root).expect("loads");
    assert_eq!(
        data.sequences[0].label.as_deref(),
        Some("cooking (stirring)")
    );
    assert_eq!(data.sequences[0].subject, 4);
}

#[test]
fn cad60_bad_files_are_errors_with_file_and_line() {
    let good = cad60_file(3);
    let file = "cad60/skeletons/0510160858.txt";
    // Garbled number: line 2, field 171 (the last).
    let mut lines: Vec<String> = good.lines().map(str::to_string).collect();
    let mut fields: Vec<String> = lines[1].split(',').map(str::to_string).collect();
    fields[170] = "abc".to_string();
    lines[1] = fields.join(",");
    let garbled = lines.join("\n");
    let error = cad60::parse_skeleton(garbled.as_bytes(), file).expect_err("garbled");
    assert_eq!(
        error.to_string(),
        "cad60/skeletons/0510160858.txt line 2 column 171: expected a finite number, got 'abc'"
    );
    // Wrong column count.
    let mut lines: Vec<String> = good.lines().map(str::to_string).collect();
    lines[0] = lines[0].replacen("1.0,", "", 1);
    let short = lines.join("\n");
    let error = cad60::parse_skeleton(short.as_bytes(), file).expect_err("short line");
    assert!(matches!(error, LoadError::Shape { line: 1, .. }), "{error}");
    assert!(error.to_string().contains("170"), "{error}");
    // Truncated (no END), empty, NaN, data after END, and invalid UTF-8.
    let truncated = &good[..good.len() / 2];
    assert!(cad60::parse_skeleton(truncated.as_bytes(), file).is_err());
    let error = cad60::parse_skeleton(b"", file).expect_err("empty");
    assert!(error.to_string().contains("empty"), "{error}");
    assert!(cad60::parse_skeleton(b"END", file).is_err());
    let nan = good.replacen("-300.0", "NaN", 1);
    assert!(matches!(
        cad60::parse_skeleton(nan.as_bytes(), file),
        Err(LoadError::Parse { line: 1, .. })
    ));
    let after = format!("{good}\n1,2,3\n");
    assert!(cad60::parse_skeleton(after.as_bytes(), file).is_err());
    let mut binary = good.clone().into_bytes();
    binary[5] = 0xff;
    assert!(matches!(
        cad60::parse_skeleton(&binary, file),
        Err(LoadError::Parse {
            line: 1,
            column: 6,
            ..
        })
    ));
    // A frame count that disagrees with labels.csv names the file.
    let dir = temp();
    let root = dir.path().join("cad60");
    write(&root, "0510160858.txt", good.as_bytes());
    write(
        &root,
        "labels.csv",
        cad60_labels(&[("0510160858", 2, "still", 5)]).as_bytes(),
    );
    let error = cad60::load(&root).expect_err("frame count");
    assert!(
        error.to_string().starts_with("cad60/0510160858.txt"),
        "{error}"
    );
}

#[test]
fn cad60_all_zero_sequence_is_skipped_and_reported() {
    let dir = temp();
    let root = dir.path().join("cad60");
    let mut zero = String::new();
    for frame in 1..=3 {
        zero.push_str(&format!("{frame},"));
        for joint in 0..15 {
            if joint < 11 {
                zero.push_str("0,0,0,0,0,0,0,0,0,0,");
            }
            zero.push_str("0,0,0,0,");
        }
        zero.push('\n');
    }
    zero.push_str("END\n");
    write(&root, "0510160858.txt", zero.as_bytes());
    write(&root, "0510161326.txt", cad60_file(2).as_bytes());
    let data = cad60::load(&root).expect("loads");
    assert_eq!(data.sequences.len(), 1);
    assert_eq!(data.skipped.len(), 1);
    assert!(data.skipped[0].reason.contains("zero"));
}

// ---------------------------------------------------------------- UI-PRMD

#[test]
fn ui_prmd_rotation_test_vector() {
    let r = ui_prmd::rotation(10.0, 20.0, 30.0);
    let expected = [
        [0.784102, -0.492404, 0.377786],
        [0.521281, 0.852869, 0.029696],
        [-0.336824, 0.173648, 0.925417],
    ];
    for i in 0..3 {
        for j in 0..3 {
            assert!(
                (r[i][j] - expected[i][j]).abs() < 1e-6,
                "R[{i}][{j}] = {}",
                r[i][j]
            );
        }
    }
}

/// Relative positions: waist at (1, 90, -250); every other joint offset (0, 10, 0) from its parent.
fn chain_positions(_frame: usize, column: usize) -> f64 {
    match column {
        0 => 1.0,
        1 => 90.0,
        2 => -250.0,
        c if c % 3 == 1 => 10.0,
        _ => 0.0,
    }
}

#[test]
fn ui_prmd_forward_kinematics_follows_the_chain() {
    let frames = 2;
    let p = ndarray::Array2::from_shape_fn((frames, 66), |(f, c)| chain_positions(f, c));
    // No rotation: each joint sits 10 cm above its parent, so height = 90 + 10 * depth in the tree.
    let zero = ndarray::Array2::zeros((frames, 66));
    let absolute = ui_prmd::forward_kinematics(p.view(), zero.view());
    let mut depth = [0usize; 22];
    for joint in 1..22 {
        depth[joint] = depth[ui_prmd::PARENTS[joint] as usize] + 1;
        assert!((absolute[[1, joint, 1]] - (90.0 + 10.0 * depth[joint] as f64)).abs() < 1e-9);
        assert!((absolute[[1, joint, 0]] - 1.0).abs() < 1e-9);
    }
    // The waist turned 90 degrees about z: every offset (0, 10, 0) now points along -x, chained.
    let mut angles = ndarray::Array2::zeros((frames, 66));
    angles[[0, 2]] = 90.0;
    let turned = ui_prmd::forward_kinematics(p.view(), angles.view());
    assert!((turned[[0, 4, 0]] - (1.0 - 40.0)).abs() < 1e-9);
    assert!((turned[[0, 4, 1]] - 90.0).abs() < 1e-9);
    // Only frame 0 was turned.
    assert!((turned[[1, 4, 1]] - 130.0).abs() < 1e-9);
    // A chest rotation of 90 degrees about z moves the arms (children of the chest) but not the legs.
    let mut chest = ndarray::Array2::zeros((frames, 66));
    chest[[0, 3 * 2 + 2]] = 90.0;
    let arms = ui_prmd::forward_kinematics(p.view(), chest.view());
    assert!((arms[[0, 6, 0]] - (1.0 - 10.0)).abs() < 1e-9, "left collar");
    assert!(
        (arms[[0, 6, 1]] - 110.0).abs() < 1e-9,
        "collar stays at chest height"
    );
    assert!(
        (arms[[0, 14, 1]] - 100.0).abs() < 1e-9,
        "left upper leg unchanged"
    );
    // Mismatched shapes give an empty result rather than a panic.
    let wrong = ndarray::Array2::zeros((frames, 65));
    assert_eq!(
        ui_prmd::forward_kinematics(p.view(), wrong.view()).shape()[0],
        0
    );
}

fn write_ui_prmd_pair(root: &Path, id: &str, correct: bool, frames: usize, gz: bool) {
    let (folder, suffix) = if correct {
        ("Segmented Movements", "")
    } else {
        ("Incorrect Segmented Movements", "_inc")
    };
    let p = ui_prmd_table(frames, &chain_positions);
    let a = ui_prmd_table(frames, &|f, c| if c == 1 { 5.0 * f as f64 } else { 0.0 });
    let ext = if gz { ".txt.gz" } else { ".txt" };
    let (p, a) = if gz {
        (gzip(p.as_bytes()), gzip(a.as_bytes()))
    } else {
        (p.into_bytes(), a.into_bytes())
    };
    write(
        root,
        &format!("{folder}/Kinect/Positions/{id}_positions{suffix}{ext}"),
        &p,
    );
    write(
        root,
        &format!("{folder}/Kinect/Angles/{id}_angles{suffix}{ext}"),
        &a,
    );
}

#[test]
fn ui_prmd_loads_correct_and_incorrect_pairs() {
    let dir = temp();
    let root = dir.path().join("ui-prmd");
    write_ui_prmd_pair(&root, "m01_s02_e03", true, 5, true);
    write_ui_prmd_pair(&root, "m01_s02_e03", false, 4, true);
    write_ui_prmd_pair(&root, "m10_s10_e10", true, 3, false);
    // A Vicon file of the same name is ignored; a positions file without angles is reported.
    write(
        &root,
        "Segmented Movements/Vicon/Positions/m01_s02_e03_positions.txt",
        b"garbage",
    );
    let lone = gzip(ui_prmd_table(2, &chain_positions).as_bytes());
    write(
        &root,
        "Segmented Movements/Kinect/Positions/m02_s01_e01_positions.txt.gz",
        &lone,
    );
    let data = ui_prmd::load(&root).expect("loads");
    let ids: Vec<&str> = data.sequences.iter().map(|s| s.id.as_str()).collect();
    assert_eq!(ids, ["m01_s02_e03", "m01_s02_e03_inc", "m10_s10_e10"]);
    let s = &data.sequences[1];
    assert_eq!(
        (s.subject, s.repetition, s.correct, s.label.as_deref()),
        (2, Some(3), Some(false), Some("deep squat"))
    );
    assert_eq!(s.positions.shape(), &[4, 22, 3]);
    assert_eq!((s.units, s.frame_rate), (Units::Centimetres, 30.0));
    // Frame 0 has no rotation: the head (depth 4) is 40 cm above the waist.
    assert!((s.positions[[0, 4, 1]] - 130.0).abs() < 1e-9);
    assert_eq!(
        data.sequences[2].label.as_deref(),
        Some("standing shoulder scaption")
    );
    assert_eq!(data.skipped.len(), 1);
    assert!(data.skipped[0].reason.contains("angles"));
}

#[test]
fn ui_prmd_bad_files_are_errors() {
    let file = "ui-prmd/x_positions.txt";
    let good = ui_prmd_table(3, &chain_positions);
    let short = good.replacen("1.000000,", "", 1);
    assert!(matches!(
        ui_prmd::parse_table(short.as_bytes(), file),
        Err(LoadError::Shape { line: 1, .. })
    ));
    let garbled = good.replacen("90.000000", "9O.0", 1);
    let error = ui_prmd::parse_table(garbled.as_bytes(), file).expect_err("garbled");
    assert_eq!(
        error.to_string(),
        "ui-prmd/x_positions.txt line 1 column 2: expected a finite number, got '9O.0'"
    );
    assert!(ui_prmd::parse_table(b"", file).is_err());
    let gap = good.replacen('\n', "\n\n", 1);
    assert!(ui_prmd::parse_table(gap.as_bytes(), file).is_err());
    // Positions and angles with different frame counts, and a truncated gzip stream.
    let dir = temp();
    let root = dir.path().join("ui-prmd");
    write_ui_prmd_pair(&root, "m01_s01_e01", true, 3, true);
    let angles = gzip(ui_prmd_table(2, &|_, _| 0.0).as_bytes());
    write(
        &root,
        "Segmented Movements/Kinect/Angles/m01_s01_e01_angles.txt.gz",
        &angles,
    );
    let error = ui_prmd::load(&root).expect_err("frame counts differ");
    assert!(error.to_string().contains("frames"), "{error}");
    let truncated = &angles[..angles.len() / 2];
    write(
        &root,
        "Segmented Movements/Kinect/Angles/m01_s01_e01_angles.txt.gz",
        truncated,
    );
    let error = ui_prmd::load(&root).expect_err("truncated gzip");
    assert!(error.to_string().contains("gzip"), "{error}");
}

#[test]
fn ui_prmd_file_names() {
    let (key, positions) = ui_prmd::parse_file_name("m07_s10_e02_angles_inc.txt.gz").expect("name");
    assert!(!positions);
    assert_eq!(key.id(), "m07_s10_e02_inc");
    assert!(ui_prmd::parse_file_name("m07_s10_e02_velocity.txt").is_none());
    assert!(ui_prmd::parse_file_name("m7x_s10_e02_positions.txt").is_none());
}

// ---------------------------------------------------------------- MSR Action3D

#[test]
fn msr_action3d_reads_frames_and_skips_all_zero_sequences() {
    let dir = temp();
    let root = dir.path().join("msr-action3d");
    write(
        &root,
        "skeletons/a02_s03_e01_skeleton3D.txt",
        msr_file(3, false).as_bytes(),
    );
    write(
        &root,
        "a20_s10_e03_skeleton3D.txt",
        msr_file(2, true).as_bytes(),
    );
    write(
        &root,
        "a02_s03_e01_skeleton.txt",
        b"not an official 3D name, ignored",
    );
    let data = msr_action3d::load(&root).expect("loads");
    assert_eq!(data.sequences.len(), 1);
    let s = &data.sequences[0];
    assert_eq!(s.id, "a02_s03_e01");
    assert_eq!((s.subject, s.repetition), (3, Some(1)));
    assert_eq!(s.label.as_deref(), Some("horizontal arm wave"));
    assert_eq!(s.positions.shape(), &[3, 20, 3]);
    assert_eq!(s.layout, Layout::MsrAction3d);
    assert!((s.positions[[2, 5, 1]] - 0.2).abs() < 1e-12);
    assert!((s.positions[[2, 5, 0]] - 0.05).abs() < 1e-12);
    assert_eq!(data.skipped.len(), 1);
    assert!(data.skipped[0].file.ends_with("a20_s10_e03_skeleton3D.txt"));
    assert!(data.skipped[0].reason.contains("zero"));
}

#[test]
fn msr_action3d_bad_files() {
    let good = msr_file(2, false);
    // 39 lines: truncated inside the second frame.
    let truncated: String = good.lines().take(39).map(|l| format!("{l}\n")).collect();
    let error = msr_action3d::parse_skeleton(truncated.as_bytes(), "m").expect_err("truncated");
    assert!(
        matches!(error, LoadError::Shape { line: 39, .. }),
        "{error}"
    );
    let three = good.replacen(" 1\n", "\n", 1);
    assert!(matches!(
        msr_action3d::parse_skeleton(three.as_bytes(), "m"),
        Err(LoadError::Shape { line: 1, .. })
    ));
    let nan = good.replacen("2.5000", "nan", 1);
    assert!(matches!(
        msr_action3d::parse_skeleton(nan.as_bytes(), "m"),
        Err(LoadError::Parse {
            line: 1,
            column: 3,
            ..
        })
    ));
    assert!(msr_action3d::parse_skeleton(b"\n\n", "m").is_err());
}

// ---------------------------------------------------------------- UTKinect-Action3D

const UTK_LABELS: &str =
    "s01_e01\nwalk: 10 14\nsitDown: NaN NaN\nstandUp: 20 22\npickUp: 100 200\n\
    s02_e01\nwalk: 1 2\n";

#[test]
fn utkinect_cuts_segments_by_label_ranges() {
    let dir = temp();
    let root = dir.path().join("utkinect");
    // Non-contiguous ids, and 12 repeated (the first copy is kept).
    let ids = [10, 12, 12, 13, 14, 16, 20, 21, 22, 30];
    let mut joints = utkinect_joints(&ids);
    // Make the repeated line differ, so keeping the first is observable.
    let lines: Vec<&str> = joints.lines().collect();
    let changed = lines[2].replacen("  0.0000", "  9.0000", 1);
    joints = [&lines[..2], &[changed.as_str()], &lines[3..]]
        .concat()
        .join("\n");
    write(&root, "joints/joints_s01_e01.txt", joints.as_bytes());
    write(&root, "actionLabel.txt", UTK_LABELS.as_bytes());
    let data = utkinect::load(&root).expect("loads");
    let ids: Vec<&str> = data.sequences.iter().map(|s| s.id.as_str()).collect();
    assert_eq!(ids, ["s01_e01_standUp", "s01_e01_walk"]);
    let walk = data.get("s01_e01_walk").expect("walk");
    // Ids 10, 12, 13, 14 (the duplicate 12 dropped).
    assert_eq!(walk.positions.shape(), &[4, 20, 3]);
    assert_eq!(walk.positions[[1, 0, 0]], 0.0, "first copy of id 12 kept");
    assert!((walk.positions[[1, 0, 1]] - 0.012).abs() < 1e-12);
    assert_eq!((walk.subject, walk.repetition), (1, Some(1)));
    assert_eq!(walk.layout, Layout::KinectV1);
    let reasons: Vec<&str> = data.skipped.iter().map(|s| s.reason.as_str()).collect();
    assert_eq!(reasons.len(), 3, "{reasons:?}");
    assert!(reasons.iter().any(|r| r.contains("NaN")));
    assert!(reasons.iter().any(|r| r.contains("100..=200")));
    assert!(reasons
        .iter()
        .any(|r| r.contains("joints_s02_e01.txt is absent")));
}

#[test]
fn utkinect_bad_files() {
    let good = utkinect_joints(&[1, 2, 3]);
    let short = good.replacen(" 3.0000", "", 1);
    assert!(matches!(
        utkinect::parse_joints(short.as_bytes(), "j"),
        Err(LoadError::Shape { line: 1, .. })
    ));
    let backwards = utkinect_joints(&[5, 4]);
    assert!(matches!(
        utkinect::parse_joints(backwards.as_bytes(), "j"),
        Err(LoadError::Parse {
            line: 2,
            column: 1,
            ..
        })
    ));
    assert!(utkinect::parse_joints(b"", "j").is_err());
    assert!(utkinect::parse_labels(b"walk: 1 2\n", "l").is_err());
    assert!(utkinect::parse_labels(b"s01_e01\nwalk: 5 2\n", "l").is_err());
    assert!(utkinect::parse_labels(b"s01_e01\nwalk: 5\n", "l").is_err());
    assert!(utkinect::parse_labels(b"", "l").is_err());
}

// ---------------------------------------------------------------- Kinect v2 body CSV

#[test]
fn kinect_v2_reads_body_csv_and_skips_empty_lines() {
    let dir = temp();
    let root = dir.path().join("kinect-v2");
    write(
        &root,
        "CG/Expert/E_ID12/Es3/Raw/JointPosition1.csv",
        kinect_v2_file(3, 4).as_bytes(),
    );
    write(
        &root,
        "CG/Expert/E_ID12/Es3/Raw/JointOrientation1.csv",
        b"1,2,3\n",
    );
    let data = kinect_v2::load(&root).expect("loads");
    assert_eq!(data.sequences.len(), 1);
    let s = &data.sequences[0];
    assert_eq!(s.id, "CG/Expert/E_ID12/Es3/Raw/JointPosition1");
    assert_eq!((s.subject, s.label.as_deref()), (12, Some("Es3")));
    assert_eq!(s.positions.shape(), &[4, 25, 3]);
    assert!((s.positions[[3, 0, 1]] - 0.06).abs() < 1e-12);
    let confidence = s.confidence.as_ref().expect("confidence");
    assert_eq!((confidence[[0, 0]], confidence[[0, 24]]), (1.0, 0.5));
    // Bad files: wrong count, garbled state, only empty lines.
    let good = kinect_v2_file(0, 2);
    let short = good.replacen("0.000,", "", 1);
    assert!(matches!(
        kinect_v2::parse_body_csv(short.as_bytes(), "k"),
        Err(LoadError::Shape { line: 1, .. })
    ));
    let state = good.replacen(",2,", ",7,", 1);
    assert!(matches!(
        kinect_v2::parse_body_csv(state.as_bytes(), "k"),
        Err(LoadError::Parse { column: 4, .. })
    ));
    assert!(kinect_v2::parse_body_csv(b"\n\n\n", "k").is_err());
}

// ---------------------------------------------------------------- generic skeleton CSV

fn generic_header(names: &[&str]) -> String {
    let mut header = String::from("sequence,subject,label,frame");
    for name in names {
        header.push_str(&format!(",{name}.x,{name}.y,{name}.z"));
    }
    header
}

fn generic_row(sequence: &str, subject: u32, label: &str, frame: u32, joints: usize) -> String {
    let mut row = format!("{sequence},{subject},{label},{frame}");
    for joint in 0..joints {
        row.push_str(&format!(",{joint}.0,{frame}.0,0.5"));
    }
    row
}

#[test]
fn generic_csv_infers_layout_and_reads_sequences() {
    let names = Layout::Cad60.names();
    let mut text = generic_header(names) + "\n";
    for frame in 0..3 {
        text += &(generic_row("walk-1", 4, "walk", frame, names.len()) + "\n");
    }
    text += &(generic_row("idle", 5, "", 0, names.len()) + ",\n");
    let sequences = generic_csv::parse(text.as_bytes(), "g.csv", &generic_csv::Options::default())
        .expect("parses");
    assert_eq!(sequences.len(), 2);
    assert_eq!(sequences[0].layout, Layout::Cad60);
    assert_eq!(sequences[0].positions.shape(), &[3, 15, 3]);
    assert_eq!(sequences[0].positions[[2, 7, 0]], 7.0);
    assert_eq!(
        (sequences[1].subject, sequences[1].label.as_deref()),
        (5, None)
    );
    // Joint names in another order and spelling (CamelCase): reordered into the layout's order.
    let mut shuffled: Vec<String> = names
        .iter()
        .map(|n| {
            n.split('_')
                .map(|w| w[..1].to_uppercase() + &w[1..])
                .collect()
        })
        .collect();
    shuffled.swap(0, 14);
    let refs: Vec<&str> = shuffled.iter().map(String::as_str).collect();
    let text = generic_header(&refs) + "\n" + &generic_row("a", 1, "x", 0, 15) + "\n";
    let sequences = generic_csv::parse(text.as_bytes(), "g.csv", &generic_csv::Options::default())
        .expect("parses");
    assert_eq!(
        sequences[0].positions[[0, 0, 0]],
        14.0,
        "head came from column 15"
    );
    assert_eq!(sequences[0].positions[[0, 14, 0]], 0.0);
    // MSR Action3D and Kinect v1 share joint names: the order decides, and a given layout is honoured.
    let kinect = Layout::KinectV1.names();
    let text = generic_header(kinect) + "\n" + &generic_row("a", 1, "x", 0, 20) + "\n";
    let options = generic_csv::Options::default();
    assert_eq!(
        generic_csv::parse(text.as_bytes(), "g", &options).expect("parses")[0].layout,
        Layout::KinectV1
    );
    let given = generic_csv::Options {
        layout: Some(Layout::MsrAction3d),
        ..options
    };
    let as_msr = generic_csv::parse(text.as_bytes(), "g", &given).expect("parses");
    assert_eq!(as_msr[0].layout, Layout::MsrAction3d);
    // Folder loading: ids sorted across files, the same id twice is an error.
    let dir = temp();
    let one = generic_header(names) + "\n" + &generic_row("b", 1, "x", 0, 15) + "\n";
    let two = generic_header(names) + "\n" + &generic_row("a", 2, "y", 0, 15) + "\n";
    write(dir.path(), "mine/1.csv", one.as_bytes());
    write(dir.path(), "mine/2.csv", two.as_bytes());
    let data = generic_csv::load(&dir.path().join("mine"), &options).expect("folder loads");
    assert_eq!(
        data.sequences
            .iter()
            .map(|s| s.id.as_str())
            .collect::<Vec<_>>(),
        ["a", "b"]
    );
    write(dir.path(), "mine/3.csv", one.as_bytes());
    assert!(generic_csv::load(&dir.path().join("mine"), &options).is_err());
}

#[test]
fn generic_csv_bad_files() {
    let names = Layout::Cad60.names();
    let options = generic_csv::Options::default();
    let header = generic_header(names);
    let cases = [
        String::new(),
        "seq,subject,label,frame,head.x,head.y,head.z\n".to_string(),
        "sequence,subject,label,frame,head.x,head.y\n".to_string(),
        "sequence,subject,label,frame,a.x,a.y,a.z\na,1,,0,1,2,3\n".to_string(),
        format!("{header}\n"),
        format!("{header}\n{}\n", generic_row("a", 1, "x", 0, 14)),
        format!(
            "{header}\n{}\n{}\n",
            generic_row("a", 1, "x", 1, 15),
            generic_row("a", 1, "x", 0, 15)
        ),
        format!(
            "{header}\n{}\n{}\n{}\n",
            generic_row("a", 1, "x", 0, 15),
            generic_row("b", 1, "x", 0, 15),
            generic_row("a", 1, "x", 1, 15)
        ),
        format!(
            "{header}\n{}\n{}\n",
            generic_row("a", 1, "x", 0, 15),
            generic_row("a", 2, "x", 1, 15)
        ),
        format!(
            "{header}\n{}\n",
            generic_row("a", 1, "x", 0, 15).replacen("0.5", "NaN", 1)
        ),
    ];
    for (index, text) in cases.iter().enumerate() {
        assert!(
            generic_csv::parse(text.as_bytes(), "g", &options).is_err(),
            "case {index} should fail"
        );
    }
    let wrong_layout = generic_csv::Options {
        layout: Some(Layout::KinectV2),
        ..options
    };
    let text = format!("{header}\n{}\n", generic_row("a", 1, "x", 0, 15));
    assert!(generic_csv::parse(text.as_bytes(), "g", &wrong_layout).is_err());
}

// ---------------------------------------------------------------- MAT v5 and Weizmann

/// A 3 x 2 x 2 mask, column-major: element (i, j, k) at i + 3 j + 6 k is 1 where (i + j + k) is even.
fn mask_data() -> Vec<u8> {
    let mut data = vec![0u8; 12];
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..3 {
                data[i + 3 * j + 6 * k] = u8::from((i + j + k) % 2 == 0);
            }
        }
    }
    data
}

fn weizmann_mat(compressed: bool) -> Vec<u8> {
    let fields = vec![
        ("daria_bend", mat_logical("", [3, 2, 2], &mask_data())),
        ("lena_run2", mat_logical("", [3, 2, 1], &[1, 0, 0, 0, 0, 1])),
        ("notes", mat_double("", 1, 2, &[1.5, -2.0])),
    ];
    mat_file(
        &[
            mat_double("version", 1, 1, &[7.0]),
            mat_struct("aligned_masks", &fields[..1]),
            mat_struct("original_masks", &fields),
        ],
        compressed,
    )
}

#[test]
fn mat5_reads_compressed_and_uncompressed_files() {
    for compressed in [false, true] {
        let bytes = weizmann_mat(compressed);
        let variables = mat5::parse(&bytes, "m.mat").expect("parses");
        let names: Vec<&str> = variables.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(
            names,
            ["version", "aligned_masks", "original_masks"],
            "compressed {compressed}"
        );
        match &variables[0].value {
            mat5::Value::Array {
                dims,
                data: mat5::Data::Float(values),
                ..
            } => {
                assert_eq!(
                    (dims.as_slice(), values.as_slice()),
                    (&[1usize, 1][..], &[7.0][..])
                );
            }
            other => panic!("version is {other:?}"),
        }
        let masks = variables[2].value.field("daria_bend").expect("field");
        match masks {
            mat5::Value::Array {
                dims,
                logical,
                data: mat5::Data::Bytes(b),
                ..
            } => {
                assert_eq!(dims, &[3, 2, 2]);
                assert!(*logical);
                assert_eq!(b, &mask_data());
            }
            other => panic!("daria_bend is {other:?}"),
        }
    }
}

#[test]
fn weizmann_mat_masks_become_frames_height_width() {
    let dir = temp();
    let root = dir.path().join("weizmann");
    write(&root, "classification_masks.mat", &weizmann_mat(true));
    let data = weizmann::load(&root).expect("loads");
    let ids: Vec<&str> = data.sequences.iter().map(|s| s.id.as_str()).collect();
    assert_eq!(ids, ["daria_bend", "lena_run2"], "original_masks chosen");
    let bend = &data.sequences[0];
    assert_eq!(bend.frames.shape(), &[2, 3, 2]);
    for k in 0..2 {
        for i in 0..3 {
            for j in 0..2 {
                assert_eq!(bend.frames[[k, i, j]], u8::from((i + j + k) % 2 == 0));
            }
        }
    }
    assert_eq!((bend.subject, bend.label.as_str()), (1, "bend"));
    let run = &data.sequences[1];
    assert_eq!(
        (run.subject, run.label.as_str(), run.take),
        (6, "run", Some(2))
    );
    assert_eq!(run.frames.shape(), &[1, 3, 2]);
    assert_eq!(run.frames[[0, 2, 1]], 1);
    assert_eq!(data.skipped.len(), 1, "the 'notes' field");
    let aligned = weizmann::load_mat(
        &root,
        &root.join("classification_masks.mat"),
        Some("aligned_masks"),
    )
    .expect("aligned");
    assert_eq!(aligned.sequences.len(), 1);
    assert!(
        weizmann::load_mat(&root, &root.join("classification_masks.mat"), Some("nope")).is_err()
    );
}

#[test]
fn mat5_bad_files_are_errors() {
    let good = weizmann_mat(false);
    assert!(mat5::parse(&good[..100], "m").is_err(), "short header");
    let mut endian = good.clone();
    endian[126] = b'X';
    assert!(mat5::parse(&endian, "m").is_err());
    for cut in [130, 190, good.len() - 3] {
        assert!(
            mat5::parse(&good[..cut], "m").is_err(),
            "truncated at {cut}"
        );
    }
    let packed = weizmann_mat(true);
    let mut garbled = packed.clone();
    for b in garbled.iter_mut().skip(140).take(8) {
        *b ^= 0x5a;
    }
    assert!(mat5::parse(&garbled, "m").is_err());
    let error = mat5::parse(&packed[..packed.len() - 5], "w.mat").expect_err("truncated zlib");
    assert!(error.to_string().starts_with("w.mat byte "), "{error}");
}

#[test]
fn weizmann_and_kth_png_folders() {
    let dir = temp();
    let root = dir.path().join("weizmann");
    for n in 1..=3u32 {
        let frame = png(4, 3, &|x, y| if x + y == n { 255 } else { 0 });
        write(&root, &format!("masks/ido_wave2/{n:04}.png"), &frame);
    }
    write(&root, "masks/readme_folder/0001.png", &png(2, 2, &|_, _| 0));
    let data = weizmann::load(&root).expect("loads");
    assert_eq!(data.sequences.len(), 1);
    let wave = &data.sequences[0];
    assert_eq!(
        (wave.id.as_str(), wave.subject, wave.label.as_str()),
        ("ido_wave2", 4, "wave2")
    );
    assert_eq!(wave.frames.shape(), &[3, 3, 4]);
    assert_eq!((wave.frames[[0, 0, 1]], wave.frames[[0, 0, 2]]), (1, 0));

    let root = dir.path().join("kth");
    for n in 1..=6u32 {
        write(
            &root,
            &format!("boxing/person02_boxing_d3/{n:04}.png"),
            &png(5, 4, &|x, _| (10 * n + x) as u8),
        );
    }
    for n in 1..=2u32 {
        write(
            &root,
            &format!("person11_walking_d1/{n:04}.png"),
            &png(5, 4, &|_, _| 7),
        );
    }
    let sequences = "Some prose line\nperson02_boxing_d3\t\tframes\t1-3, 4-5,5-9\n";
    write(&root, "00sequences.txt", sequences.as_bytes());
    let data = kth::load(&root).expect("loads");
    let ids: Vec<&str> = data.sequences.iter().map(|s| s.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "person02_boxing_d3_1",
            "person02_boxing_d3_2",
            "person11_walking_d1"
        ]
    );
    let second = &data.sequences[1];
    assert_eq!(second.frames.shape(), &[2, 4, 5]);
    assert_eq!(second.frames[[0, 0, 1]], 41);
    assert_eq!(
        (second.subject, second.label.as_str(), second.take),
        (2, "boxing", Some(3))
    );
    assert_eq!(data.skipped.len(), 1, "5-9 is not all extracted");
    let counts = data.summary();
    assert_eq!(
        (
            counts.sequences,
            counts.frames,
            counts.subjects,
            counts.labels
        ),
        (3, 7, 2, 2)
    );
    // Frames of different sizes and a broken PNG are errors naming the file.
    write(&root, "person11_walking_d1/0003.png", &png(4, 4, &|_, _| 7));
    let error = kth::load(&root).expect_err("size");
    assert!(error.to_string().contains("0003.png"), "{error}");
    write(&root, "person11_walking_d1/0003.png", b"\x89PNG broken");
    assert!(kth::load(&root).is_err());
    assert!(kth::parse_sequences(b"person01_boxing_d1 frames 1-x\n", "s").is_err());
}

// ---------------------------------------------------------------- survey

#[test]
fn survey_reports_found_missing_and_problems() {
    let dir = temp();
    write(
        dir.path(),
        "iris/iris.csv",
        b"sepal_length,sepal_width,petal_length,petal_width,species\n5.1,3.5,1.4,0.2,0\n",
    );
    write(dir.path(), "cad60/0510160858.txt", b"1,2,3\nEND\n");
    write(
        dir.path(),
        "msr-action3d/a01_s01_e01_skeleton3D.txt",
        msr_file(1, true).as_bytes(),
    );
    let statuses = datasets::survey(dir.path());
    assert_eq!(statuses.len(), datasets::DATASET_NAMES.len());
    let by_name = |name: &str| statuses.iter().find(|s| s.name == name).expect("listed");
    let iris = by_name("iris");
    assert!(iris.found);
    assert_eq!(iris.counts.map(|c| c.sequences), Some(1));
    let cad = by_name("cad60");
    assert!(cad.found && cad.counts.is_none());
    assert!(
        cad.problems[0].contains("cad60/0510160858.txt line 1"),
        "{:?}",
        cad.problems
    );
    let msr = by_name("msr-action3d");
    assert_eq!(msr.counts.map(|c| (c.sequences, c.skipped)), Some((0, 1)));
    assert!(msr.problems[0].contains("zero"));
    let kth = by_name("kth");
    assert!(!kth.found && kth.how_to_get.contains("kth.se"));
}

// ---------------------------------------------------------------- every loader survives mutation

#[derive(Debug, Clone)]
enum Mutation {
    Truncate(usize),
    Flip(usize, u8),
    Insert(usize, Vec<u8>),
}

fn mutate(bytes: &[u8], mutations: &[Mutation]) -> Vec<u8> {
    let mut out = bytes.to_vec();
    for mutation in mutations {
        match mutation {
            Mutation::Truncate(at) => out.truncate(at % (out.len() + 1)),
            Mutation::Flip(at, mask) if !out.is_empty() => {
                let index = at % out.len();
                out[index] ^= mask.max(&1);
            }
            Mutation::Flip(..) => {}
            Mutation::Insert(at, garbage) => {
                let index = at % (out.len() + 1);
                out.splice(index..index, garbage.iter().copied());
            }
        }
    }
    out
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), any::<u8>()).prop_map(|(a, m)| Mutation::Flip(a, m)),
        (
            any::<usize>(),
            proptest::collection::vec(any::<u8>(), 1..12)
        )
            .prop_map(|(a, g)| Mutation::Insert(a, g)),
    ]
}

/// Runs a parser; `Ok` or `Err` are both fine, a panic fails the property.
fn survives<T>(result: Result<T, LoadError>) -> bool {
    if let Err(error) = &result {
        // Every error renders to a message naming the file.
        assert!(!error.to_string().is_empty());
    }
    true
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn every_loader_returns_on_mutated_files(mutations in proptest::collection::vec(mutation(), 1..4)) {
        let names = Layout::KinectV2.names();
        let generic = generic_header(names) + "\n" + &generic_row("a", 1, "x", 0, 25) + "\n";
        let iris_text = "sepal_length,sepal_width,petal_length,petal_width,species\n5.1,3.5,1.4,0.2,0\n";
        let inputs: Vec<(&str, Vec<u8>)> = vec![
            ("iris", iris_text.as_bytes().to_vec()),
            ("cad60", cad60_file(2).into_bytes()),
            ("cad60-labels", cad60_labels(&[("0510160858", 2, "still", 2)]).into_bytes()),
            ("ui-prmd", ui_prmd_table(2, &chain_positions).into_bytes()),
            ("ui-prmd-gz", gzip(ui_prmd_table(2, &chain_positions).as_bytes())),
            ("msr", msr_file(2, false).into_bytes()),
            ("utk-joints", utkinect_joints(&[1, 2, 4]).into_bytes()),
            ("utk-labels", UTK_LABELS.as_bytes().to_vec()),
            ("kinect-v2", kinect_v2_file(1, 2).into_bytes()),
            ("generic", generic.into_bytes()),
            ("mat", weizmann_mat(false)),
            ("mat-z", weizmann_mat(true)),
            ("kth-sequences", b"person01_boxing_d1 frames 1-3, 4-9\n".to_vec()),
            ("manifest", b"-  a.txt\n".to_vec()),
        ];
        for (kind, bytes) in inputs {
            let bad = mutate(&bytes, &mutations);
            let ok = match kind {
                "iris" => survives(iris::parse(&bad, kind)),
                "cad60" => survives(cad60::parse_skeleton(&bad, kind)),
                "cad60-labels" => survives(cad60::parse_labels_csv(&bad, kind)),
                "ui-prmd" => survives(ui_prmd::parse_table(&bad, kind)),
                "ui-prmd-gz" => {
                    let dir = temp();
                    write(dir.path(), "ui-prmd/m01_s01_e01_positions.txt.gz", &bad);
                    write(dir.path(), "ui-prmd/m01_s01_e01_angles.txt.gz", &bytes);
                    survives(ui_prmd::load(&dir.path().join("ui-prmd")))
                }
                "msr" => survives(msr_action3d::parse_skeleton(&bad, kind)),
                "utk-joints" => survives(utkinect::parse_joints(&bad, kind)),
                "utk-labels" => survives(utkinect::parse_labels(&bad, kind)),
                "kinect-v2" => survives(kinect_v2::parse_body_csv(&bad, kind)),
                "generic" => survives(generic_csv::parse(&bad, kind, &generic_csv::Options::default())),
                "mat" | "mat-z" => {
                    let dir = temp();
                    write(dir.path(), "weizmann/classification_masks.mat", &bad);
                    survives(weizmann::load(&dir.path().join("weizmann")))
                }
                "kth-sequences" => survives(kth::parse_sequences(&bad, kind)),
                _ => survives(manifest::parse(&bad, kind)),
            };
            prop_assert!(ok, "{kind}");
        }
    }
}

// ---------------------------------------------------------------- manifests

#[test]
fn manifest_parse_and_verify() {
    let dir = temp();
    write(dir.path(), "a.txt", b"abc");
    write(dir.path(), "sub dir/b.txt", b"");
    write(dir.path(), "c.txt", b"changed");
    let text = "# comment\n\
        ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad  a.txt\n\
        e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855 *sub dir/b.txt\n\
        e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855  c.txt\n\
        e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855  gone.txt\n\
        -  a.txt\n-  absent.txt\n";
    write(dir.path(), "MANIFEST.sha256", text.as_bytes());
    let report = manifest::verify_manifest(dir.path(), &dir.path().join("MANIFEST.sha256"))
        .expect("manifest parses");
    assert_eq!(report.ok, 2);
    assert_eq!(report.mismatched, ["c.txt"]);
    assert_eq!(report.missing, ["gone.txt"]);
    assert_eq!(report.unhashed_present, 1);
    assert_eq!(report.unhashed_absent, ["absent.txt"]);
    assert!(!report.is_ok());
    assert!(manifest::parse(b"abc  x.txt\n", "m").is_err());
    assert!(manifest::parse(b"-  ../etc/passwd\n", "m").is_err());
    assert!(manifest::parse(b"nospace\n", "m").is_err());
    // The committed manifests parse.
    for name in datasets::DATASET_NAMES {
        let text = manifest::embedded(name).expect("embedded manifest");
        manifest::parse(text.as_bytes(), name).expect("committed manifest parses");
    }
}

// ---------------------------------------------------------------- real data

#[test]
fn real_iris() {
    let Some(root) = real_root() else { return };
    let table = iris::load(&root.join("iris")).expect("Iris loads");
    assert_eq!(table.features.shape(), &[150, 4]);
    assert_eq!(
        (0..3)
            .map(|c| table.labels.iter().filter(|&&l| l == c).count())
            .collect::<Vec<_>>(),
        [50, 50, 50]
    );
}

#[test]
fn real_cad60() {
    let Some(root) = real_root() else { return };
    let data = cad60::load(&root.join("cad60")).expect("CAD-60 loads");
    let counts = data.summary();
    assert_eq!(counts.sequences, 69);
    assert_eq!(counts.frames, 80_770);
    assert_eq!(counts.subjects, 4);
    // 12 activities plus still and random; two takes are unlabelled.
    assert_eq!(counts.labels, 14);
    assert_eq!(
        data.sequences.iter().filter(|s| s.label.is_none()).count(),
        2
    );
    let confidence_zero: usize = data
        .sequences
        .iter()
        .filter_map(|s| s.confidence.as_ref())
        .map(|c| c.iter().filter(|&&v| v == 0.0).count())
        .sum();
    let fraction = confidence_zero as f64 / (80_770.0 * 15.0);
    assert!(
        (0.05..0.15).contains(&fraction),
        "confidence-0 fraction {fraction}"
    );
    // The first frame of 0510160858 from the file: head at (-317.1, 501.3, 2458.7) mm.
    let first = data.get("0510160858").expect("0510160858");
    assert_eq!(first.positions[[0, 0, 0]], -317.1);
    assert_eq!(first.positions[[0, 0, 2]], 2458.7);
    assert_eq!(first.label.as_deref(), Some("still"));
}

#[test]
fn real_ui_prmd_counts_and_oracle() {
    let Some(root) = real_root() else { return };
    let dir = root.join("ui-prmd");
    let data = ui_prmd::load(&dir).expect("UI-PRMD loads");
    let correct = data
        .sequences
        .iter()
        .filter(|s| s.correct == Some(true))
        .count();
    let incorrect = data
        .sequences
        .iter()
        .filter(|s| s.correct == Some(false))
        .count();
    assert_eq!((correct, incorrect), (1000, 1000));
    assert!(data.skipped.is_empty(), "{:?}", data.skipped);
    let counts = data.summary();
    assert_eq!((counts.subjects, counts.labels), (10, 10));
    let oracle = std::fs::read_to_string(dir.join("fk-oracle.csv")).expect("fk-oracle.csv");
    let mut checked = 0;
    for line in oracle.lines().skip(1) {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields.len(), 6, "oracle line {line}");
        let sequence = data.get(fields[0]).expect("oracle sequence");
        let frame: usize = fields[1].parse().expect("frame");
        let joint: usize = fields[2].parse().expect("joint");
        for axis in 0..3 {
            let expected: f64 = fields[3 + axis].parse().expect("coordinate");
            let actual = sequence.positions[[frame, joint, axis]];
            assert!(
                (actual - expected).abs() <= 1e-3 + 1e-9,
                "{} frame {frame} joint {joint} axis {axis}: {actual} vs {expected}",
                fields[0]
            );
        }
        checked += 1;
    }
    assert_eq!(checked, 132);
}

#[test]
fn real_manifests_verify() {
    let Some(root) = real_root() else { return };
    // Iris in full; for CAD-60 and UI-PRMD every listed file must exist, and a fixed sample of them is
    // hashed (hashing all 190 MB takes too long in a debug build: `cargo xtask datasets check` does it).
    for name in ["iris", "cad60", "ui-prmd"] {
        let text = manifest::embedded(name).expect("manifest");
        let entries = manifest::parse(text.as_bytes(), name).expect("parses");
        assert!(!entries.is_empty(), "{name}");
        for entry in &entries {
            assert!(
                root.join(name).join(&entry.path).is_file(),
                "{name}: {}",
                entry.path
            );
            assert!(
                entry.sha256.is_some(),
                "{name}: {} has no checksum",
                entry.path
            );
        }
        let step = if name == "iris" { 1 } else { entries.len() / 6 };
        let sample: Vec<manifest::Entry> = entries.iter().step_by(step).cloned().collect();
        let report = manifest::verify_entries(&root.join(name), &sample);
        assert!(report.is_ok(), "{name}: {report:?}");
        assert_eq!(report.ok, sample.len(), "{name}");
    }
}

#[test]
fn real_survey_lists_iris_cad60_and_ui_prmd() {
    let Some(root) = real_root() else { return };
    let statuses = datasets::survey(&root);
    for status in &statuses {
        println!(
            "{:13} found {:5} counts {:?} problems {}",
            status.name,
            status.found,
            status.counts,
            status.problems.len()
        );
    }
    let counts = |name: &str| {
        statuses
            .iter()
            .find(|s| s.name == name)
            .and_then(|s| s.counts)
            .expect("found and loaded")
    };
    assert_eq!(counts("iris").sequences, 150);
    assert_eq!(
        (counts("cad60").sequences, counts("cad60").frames),
        (69, 80_770)
    );
    assert_eq!(counts("ui-prmd").sequences, 2000);
}
