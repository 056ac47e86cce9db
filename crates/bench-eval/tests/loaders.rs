//! Tests of the dataset loaders: small files written from each format's specification, bad files, a
//! property test that mutates valid files, and (when `SOM_DATASETS` is set) the real data with its counts.

mod support;

use std::path::{Path, PathBuf};

use bench_eval::datasets::{self, cad60, iris, manifest, ui_prmd, LoadError, Units};
use support::{cad60_file, cad60_labels, cad60_position, gzip, ui_prmd_table, write};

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
    for name in ["iris", "cad60"] {
        let text = manifest::embedded(name).expect("manifest");
        let entries = manifest::parse(text.as_bytes(), name).expect("parses");
        let report = manifest::verify_entries(&root.join(name), &entries);
        assert!(report.is_ok(), "{name}: {report:?}");
        assert_eq!(report.ok, entries.len(), "{name}");
    }
}
