//! The bad-input corpus: `tests/corpus/<format>/<case>` holds one small bad file, `<case>.error` the exact
//! message its loader must give (naming the file as `corpus/<format>/<case>`, and the line and column where
//! there is one). Every file of the corpus is checked; a case without its `.error` fails. After a deliberate
//! change of a message, `CORPUS_BLESS=1 cargo test -p datasets --test loaders corpus` rewrites the `.error`
//! files, to be read in review.

use super::*;

fn corpus_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus")
}

/// The message the loader for `format` gives for `path` (named `file` in messages), or `None` if it loads.
fn load_error(format: &str, path: &Path, file: &str) -> Option<String> {
    let bytes = std::fs::read(path).expect("a corpus file");
    let message = |e: &dyn std::fmt::Display| Some(e.to_string());
    match format {
        "iris" => iris::parse(&bytes, file).err().and_then(|e| message(&e)),
        "table" => datasets::table::read_table(path, None)
            .map(|_| ())
            .err()
            .map(|e| e.to_string().replace(&path.display().to_string(), file)),
        "generic-csv" => generic_csv::parse(&bytes, file, &Default::default())
            .err()
            .and_then(|e| message(&e)),
        "cad60" => cad60::parse_skeleton(&bytes, file)
            .err()
            .and_then(|e| message(&e)),
        "msr-action3d" => msr_action3d::parse_skeleton(&bytes, file)
            .err()
            .and_then(|e| message(&e)),
        "utkinect-labels" => utkinect::parse_labels(&bytes, file)
            .err()
            .and_then(|e| message(&e)),
        "utkinect-joints" => utkinect::parse_joints(&bytes, file)
            .err()
            .and_then(|e| message(&e)),
        "ui-prmd" => {
            // The same file as positions and angles: the table (or the gzip stream) is what is bad.
            let dir = path
                .parent()
                .and_then(Path::parent)
                .expect("corpus/ui-prmd");
            ui_prmd::load_pair(dir, path, path)
                .err()
                .and_then(|e| message(&e))
        }
        "kinect-v2" => kinect_v2::parse_body_csv(&bytes, file)
            .err()
            .and_then(|e| message(&e)),
        "manifest" => manifest::parse(&bytes, file)
            .err()
            .and_then(|e| message(&e)),
        "mat5" => mat5::parse(&bytes, file).err().and_then(|e| message(&e)),
        "kth-sequences" => kth::parse_sequences(&bytes, file)
            .err()
            .and_then(|e| message(&e)),
        other => panic!("corpus format {other} has no loader in this test"),
    }
}

#[test]
fn every_bad_file_of_the_corpus_gives_its_exact_error() {
    let bless = std::env::var_os("CORPUS_BLESS").is_some();
    let mut checked = 0;
    let mut formats: Vec<PathBuf> = std::fs::read_dir(corpus_root())
        .expect("tests/corpus")
        .flatten()
        .map(|e| e.path())
        .collect();
    formats.sort();
    for format_dir in formats {
        let format = format_dir
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let mut cases: Vec<PathBuf> = std::fs::read_dir(&format_dir)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_none_or(|e| e != "error"))
            .collect();
        cases.sort();
        for case in cases {
            let name = case.file_name().unwrap().to_string_lossy().into_owned();
            let file = format!("corpus/{format}/{name}");
            let got = load_error(&format, &case, &file)
                .unwrap_or_else(|| panic!("{file} loads, but it is in the bad-input corpus"));
            assert!(
                got.contains(&file),
                "{file}: the message does not name the file: {got}"
            );
            let expected_path = case.with_file_name(format!("{name}.error"));
            if bless {
                std::fs::write(&expected_path, format!("{got}\n")).unwrap();
            }
            let expected = std::fs::read_to_string(&expected_path)
                .unwrap_or_else(|_| panic!("{file}: no {name}.error beside it"));
            assert_eq!(got, expected.trim_end_matches('\n'), "{file}");
            checked += 1;
        }
    }
    assert!(checked >= 25, "only {checked} corpus cases");
}
