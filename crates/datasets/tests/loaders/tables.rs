use super::*;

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

pub(crate) fn generic_header(names: &[&str]) -> String {
    let mut header = String::from("sequence,subject,label,frame");
    for name in names {
        header.push_str(&format!(",{name}.x,{name}.y,{name}.z"));
    }
    header
}

pub(crate) fn generic_row(
    sequence: &str,
    subject: u32,
    label: &str,
    frame: u32,
    joints: usize,
) -> String {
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
