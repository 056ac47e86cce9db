use super::*;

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
pub(crate) fn chain_positions(_frame: usize, column: usize) -> f64 {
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

pub(crate) const UTK_LABELS: &str =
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
