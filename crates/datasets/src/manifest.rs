//! Checksum manifests of the official dataset files: `datasets/<name>/MANIFEST.sha256` in the repository.
//!
//! # Format
//! One file a line, paths relative to the dataset folder (`$SOM_DATASETS/<name>/`), `/`-separated, and
//! possibly containing spaces:
//! - `<64 lowercase hex digits>  <path>`: the file must exist with this SHA-256 (the `sha256sum` format, so
//!   `cd $SOM_DATASETS/cad60 && sha256sum -c MANIFEST.sha256` also works on these lines);
//! - `-  <path>`: the official name of a file whose checksum is not known here (a dataset not staged with
//!   the project); its presence is reported but never counted as a failure;
//! - empty lines and lines starting with `#` are comments.

use std::path::Path;

use super::text::{excerpt, numbered_lines, read_bytes, to_str};
use super::{parallel_map, LoadError};

/// One manifest line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Entry {
    /// The expected SHA-256 in lowercase hex, or `None` for a name-only line.
    pub sha256: Option<String>,
    /// The path relative to the dataset folder.
    pub path: String,
}

/// The outcome of checking a dataset folder against its manifest.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Report {
    /// Files whose checksum matched.
    pub ok: usize,
    /// Files present with another checksum.
    pub mismatched: Vec<String>,
    /// Files with a checksum in the manifest but absent (or unreadable) in the folder.
    pub missing: Vec<String>,
    /// Name-only entries that are present.
    pub unhashed_present: usize,
    /// Name-only entries that are absent.
    pub unhashed_absent: Vec<String>,
}

impl Report {
    /// True when no hashed file is missing or mismatched.
    pub fn is_ok(&self) -> bool {
        self.mismatched.is_empty() && self.missing.is_empty()
    }
}

/// Parses a manifest's text (`file` names it in errors).
pub fn parse(bytes: &[u8], file: &str) -> Result<Vec<Entry>, LoadError> {
    let text = to_str(bytes, file)?;
    let mut entries = Vec::new();
    for (line_number, line) in numbered_lines(text) {
        if line.trim().is_empty() || line.starts_with('#') {
            continue;
        }
        let Some((hash, path)) = line.split_once(' ') else {
            return Err(LoadError::Parse {
                file: file.to_string(),
                line: line_number,
                column: 1,
                expected: "'<sha256>  <path>' or '-  <path>'".to_string(),
                got: excerpt(line),
            });
        };
        // `sha256sum` writes two spaces, or a space and `*` for binary mode.
        let path = path.strip_prefix([' ', '*']).unwrap_or(path);
        if path.is_empty() || path.starts_with('/') || path.split('/').any(|part| part == "..") {
            return Err(LoadError::Parse {
                file: file.to_string(),
                line: line_number,
                column: 2,
                expected: "a relative path inside the dataset folder".to_string(),
                got: excerpt(path),
            });
        }
        let sha256 = if hash == "-" {
            None
        } else if hash.len() == 64 && hash.bytes().all(|b| b.is_ascii_hexdigit()) {
            Some(hash.to_ascii_lowercase())
        } else {
            return Err(LoadError::Parse {
                file: file.to_string(),
                line: line_number,
                column: 1,
                expected: "64 hex digits or '-'".to_string(),
                got: excerpt(hash),
            });
        };
        entries.push(Entry {
            sha256,
            path: path.to_string(),
        });
    }
    Ok(entries)
}

/// Checks the files of `dataset_dir` against parsed manifest entries (hashing in parallel).
pub fn verify_entries(dataset_dir: &Path, entries: &[Entry]) -> Report {
    let digests = parallel_map(entries, &|entry: &Entry| {
        let path = dataset_dir.join(&entry.path);
        match &entry.sha256 {
            None => (None, path.is_file()),
            Some(_) => {
                let digest = std::fs::File::open(&path)
                    .and_then(|f| sha256_hex(std::io::BufReader::new(f)))
                    .ok();
                (digest, path.is_file())
            }
        }
    });
    let mut report = Report::default();
    for (entry, (digest, present)) in entries.iter().zip(digests) {
        match (&entry.sha256, digest) {
            (None, _) if present => report.unhashed_present += 1,
            (None, _) => report.unhashed_absent.push(entry.path.clone()),
            (Some(expected), Some(actual)) if *expected == actual => report.ok += 1,
            (Some(_), Some(_)) => report.mismatched.push(entry.path.clone()),
            (Some(_), None) => report.missing.push(entry.path.clone()),
        }
    }
    report
}

/// Checks `dataset_dir` against the manifest file `manifest`.
pub fn verify_manifest(dataset_dir: &Path, manifest: &Path) -> Result<Report, LoadError> {
    let display = manifest.to_string_lossy().into_owned();
    let entries = parse(&read_bytes(manifest, &display)?, &display)?;
    Ok(verify_entries(dataset_dir, &entries))
}

/// The manifest committed in the repository's `datasets/<name>/MANIFEST.sha256`, built into the binary.
pub fn embedded(name: &str) -> Option<&'static str> {
    Some(match name {
        "iris" => include_str!("../../../datasets/iris/MANIFEST.sha256"),
        "cad60" => include_str!("../../../datasets/cad60/MANIFEST.sha256"),
        "ui-prmd" => include_str!("../../../datasets/ui-prmd/MANIFEST.sha256"),
        "msr-action3d" => include_str!("../../../datasets/msr-action3d/MANIFEST.sha256"),
        "utkinect" => include_str!("../../../datasets/utkinect/MANIFEST.sha256"),
        "kinect-v2" => include_str!("../../../datasets/kinect-v2/MANIFEST.sha256"),
        "weizmann" => include_str!("../../../datasets/weizmann/MANIFEST.sha256"),
        "kth" => include_str!("../../../datasets/kth/MANIFEST.sha256"),
        _ => return None,
    })
}

/// Checks every dataset folder present under `root` against its embedded manifest; datasets whose folder is
/// absent are left out. For `cargo xtask datasets check`.
pub fn verify_all(root: &Path) -> Result<Vec<(String, Report)>, LoadError> {
    let mut out = Vec::new();
    for id in super::DatasetId::ALL {
        let name = id.name();
        let dir = id.dir(root);
        if !dir.is_dir() {
            continue;
        }
        let Some(text) = embedded(name) else { continue };
        let entries = parse(text.as_bytes(), &format!("datasets/{name}/MANIFEST.sha256"))?;
        out.push((name.to_string(), verify_entries(&dir, &entries)));
    }
    Ok(out)
}

/// The SHA-256 of everything `reader` yields, as 64 lowercase hex digits (the `sha256sum` format).
pub fn sha256_hex(mut reader: impl std::io::Read) -> std::io::Result<String> {
    use sha2::Digest as _;
    let mut hasher = sha2::Sha256::new();
    std::io::copy(&mut reader, &mut hasher)?;
    Ok(hasher
        .finalize()
        .iter()
        .map(|byte| format!("{byte:02x}"))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_hex_gives_the_standard_vectors() {
        assert_eq!(
            sha256_hex(&b""[..]).ok().as_deref(),
            Some("e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855")
        );
        assert_eq!(
            sha256_hex(&b"abc"[..]).ok().as_deref(),
            Some("ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad")
        );
    }
}
