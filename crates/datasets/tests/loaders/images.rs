use super::*;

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

pub(crate) fn weizmann_mat(compressed: bool) -> Vec<u8> {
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
pub(crate) fn weizmann_mat_masks_become_frames_height_width() {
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
