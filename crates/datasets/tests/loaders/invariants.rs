//! The architecture invariant of docs/ARCHITECTURE.md that this crate owns: it is the only crate that reads
//! dataset files. Checked on the workspace's sources: no other crate finds dataset folders (the
//! `SOM_DATASETS` variable, directory walks), decompresses dataset files, or depends on the crates that do;
//! and this crate depends on no workspace crate but `features`.

use std::path::{Path, PathBuf};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("the workspace root")
}

/// Every `.rs` file below `dir`.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The source directories of every workspace member but this crate (library, binaries, tests, benches,
/// examples).
fn other_sources() -> Vec<PathBuf> {
    let root = workspace();
    let mut members: Vec<PathBuf> = std::fs::read_dir(root.join("crates"))
        .expect("crates/")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.join("Cargo.toml").is_file() && !p.ends_with("datasets"))
        .collect();
    members.push(root.join("xtask"));
    members.sort();
    assert!(
        members.len() >= 5,
        "found the workspace members: {members:?}"
    );
    let mut files = Vec::new();
    for member in &members {
        for sub in ["src", "tests", "benches", "examples"] {
            rust_files(&member.join(sub), &mut files);
        }
    }
    files
}

#[test]
fn no_other_crate_reads_dataset_folders() {
    // Code (not comments) that would find or decode dataset files outside this crate.
    let forbidden = [
        "env::var_os(\"SOM_DATASETS\")",
        "env::var(\"SOM_DATASETS\")",
        "GzDecoder",
        "ZlibDecoder",
        "walkdir::",
        "mat5::",
        "parse_skeleton(",
        "load_pair(",
    ];
    let mut found = Vec::new();
    for file in other_sources() {
        let text = std::fs::read_to_string(&file).expect("a source file");
        // xtask only says whether the variable is set (it runs bench-eval, which loads through this crate).
        let in_xtask = file.components().any(|c| c.as_os_str() == "xtask");
        for (number, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for pattern in forbidden {
                if in_xtask && pattern.contains("SOM_DATASETS") {
                    continue;
                }
                if code.contains(pattern) {
                    found.push(format!("{}:{}: {pattern}", file.display(), number + 1));
                }
            }
        }
    }
    assert!(
        found.is_empty(),
        "dataset files are read only by crates/datasets:\n{}",
        found.join("\n")
    );
}

#[test]
fn no_other_crate_depends_on_the_file_format_crates() {
    let root = workspace();
    let mut found = Vec::new();
    for entry in std::fs::read_dir(root.join("crates"))
        .expect("crates/")
        .flatten()
    {
        let manifest = entry.path().join("Cargo.toml");
        if entry.path().ends_with("datasets") || !manifest.is_file() {
            continue;
        }
        let text = std::fs::read_to_string(&manifest).expect("Cargo.toml");
        for dependency in ["flate2", "walkdir"] {
            if text.lines().any(|l| l.trim_start().starts_with(dependency)) {
                found.push(format!("{} depends on {dependency}", manifest.display()));
            }
        }
    }
    assert!(found.is_empty(), "{}", found.join("\n"));
}

#[test]
fn this_crate_depends_on_features_only_among_the_workspace_crates() {
    let manifest =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml"))
            .expect("Cargo.toml");
    for crate_name in ["som-core", "hierarchy", "assess", "bench-eval"] {
        assert!(
            !manifest
                .lines()
                .any(|l| l.trim_start().starts_with(crate_name)),
            "datasets must not depend on {crate_name}"
        );
    }
    assert!(manifest
        .lines()
        .any(|l| l.trim_start().starts_with("features")));
}
