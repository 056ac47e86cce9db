//! Loaders for the datasets of the chapter's experiments, from their official file formats.
//!
//! Every dataset lives in a folder of a fixed name below one root (the environment variable `SOM_DATASETS`,
//! see [`dataset_root`]): `iris/`, `cad60/`, `ui-prmd/`, `msr-action3d/`, `utkinect/`, `kinect-v2/`,
//! `weizmann/`, `kth/`. A loader takes that folder and finds its files by their official names anywhere
//! below it. An absent folder gives [`LoadError::NotFound`]; a present but broken file gives an error naming
//! the file, the 1-based line and column and what was expected; known-bad cases of the official releases (an
//! all-zero MSR Action3D sequence, a `NaN NaN` UTKinect segment) are reported in [`Dataset::skipped`] and
//! left out. No loader panics on bad input.
//!
//! Skeleton datasets load into [`Dataset`]s of [`Sequence`]s: positions as an `(frames, joints, 3)` array in
//! the dataset's native units ([`Units`]; [`Sequence::positions_in_metres`] converts), the joint order of a
//! [`Layout`], and a confidence per joint and frame where the sensor gives one. Mask and video datasets load
//! into [`ImageDataset`]s of [`ImageSequence`]s (`(frames, height, width)` bytes). Iris is a plain table
//! ([`iris::Iris`]).
//!
//! Results never depend on directory order or on the number of threads: files are sorted by path and
//! sequences by id.
//!
//! | module | dataset | units | frame rate |
//! | --- | --- | --- | --- |
//! | [`iris`] | Iris (150 rows) | cm | - |
//! | [`cad60`] | CAD-60, 15 joints | mm | 15 Hz (the chapter's figure) |
//! | [`ui_prmd`] | UI-PRMD Kinect, 22 joints through forward kinematics | cm | 30 Hz |
//! | [`msr_action3d`] | MSR Action3D, 20 joints | m | 15 Hz |
//! | [`utkinect`] | UTKinect-Action3D, 20 joints, segments by label | m | 30 Hz (ids index the video) |
//! | [`kinect_v2`] | Kinect v2 body CSV (KIMORE raw), 25 joints | m | 30 Hz |
//! | [`generic_csv`] | the project's skeleton CSV, any layout | as given | as given |
//! | [`weizmann`] | Weizmann masks (`classification_masks.mat`, PNG folders) | pixels | 50 Hz |
//! | [`kth`] | KTH frames (PNG folders, `00sequences.txt`) | pixels | 25 Hz |

use std::path::{Path, PathBuf};

use features::layout::Layout;
use ndarray::{Array2, Array3};

pub mod cad60;
pub mod generic_csv;
mod images;
pub mod iris;
pub mod kinect_v2;
pub mod kth;
pub mod manifest;
pub mod mat5;
pub mod msr_action3d;
pub mod sha256;
mod text;
pub mod ui_prmd;
pub mod utkinect;
pub mod weizmann;

/// The environment variable naming the folder that holds one sub-folder per dataset.
pub const DATASETS_ENV: &str = "SOM_DATASETS";

/// The dataset root from the environment variable `SOM_DATASETS`, if it is set and not empty.
pub fn dataset_root() -> Option<PathBuf> {
    match std::env::var_os(DATASETS_ENV) {
        Some(value) if !value.is_empty() => Some(PathBuf::from(value)),
        _ => None,
    }
}

/// The unit of a dataset's positions, as its files hold them (loaders never rescale).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Units {
    /// Millimetres (CAD-60).
    Millimetres,
    /// Centimetres (UI-PRMD, Iris).
    Centimetres,
    /// Metres (MSR Action3D, UTKinect-Action3D, Kinect v2).
    Metres,
}

impl Units {
    /// How many metres one unit is (0.001 for millimetres).
    pub fn metres_per_unit(self) -> f64 {
        match self {
            Units::Millimetres => 0.001,
            Units::Centimetres => 0.01,
            Units::Metres => 1.0,
        }
    }

    /// The unit's short symbol (`mm`, `cm`, `m`).
    pub fn symbol(self) -> &'static str {
        match self {
            Units::Millimetres => "mm",
            Units::Centimetres => "cm",
            Units::Metres => "m",
        }
    }
}

/// One skeleton sequence: a take, a segmented repetition or a labelled segment of a take.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence {
    /// The dataset's own name for it (`0510160858`, `m01_s01_e01_inc`, `a01_s01_e01`, `s01_e01_walk`).
    pub id: String,
    /// The person, numbered as the dataset numbers them (from 1); 0 when the files do not say.
    pub subject: u32,
    /// The activity, action or movement; `None` when the dataset leaves the sequence unlabelled.
    pub label: Option<String>,
    /// The joint order of `positions`.
    pub layout: Layout,
    /// Frames per second.
    pub frame_rate: f64,
    /// The unit of `positions` (the dataset's native unit).
    pub units: Units,
    /// Joint positions, shape `(frames, joints, 3)`, in `units`; axes as the dataset defines them (y up).
    pub positions: Array3<f64>,
    /// Per frame and joint confidence in `[0, 1]`, shape `(frames, joints)`, where the sensor gives one
    /// (CAD-60 0/1; MSR Action3D as given; Kinect v2 tracking state / 2).
    pub confidence: Option<Array2<f64>>,
    /// UI-PRMD: whether the repetition is the correct (`true`) or the incorrect (`false`) execution.
    pub correct: Option<bool>,
    /// The repetition, execution or take number (UI-PRMD `eEE`, MSR `eEE`, UTKinect `eEE`).
    pub repetition: Option<u32>,
}

impl Sequence {
    /// The number of frames.
    pub fn frames(&self) -> usize {
        self.positions.shape()[0]
    }

    /// The number of joints.
    pub fn joints(&self) -> usize {
        self.positions.shape()[1]
    }

    /// The positions as a checked [`features::SkeletonSequence`] (joint count of the layout, finite values,
    /// confidence in `[0, 1]`), for the feature functions.
    pub fn skeleton(&self) -> features::Result<features::SkeletonSequence> {
        features::SkeletonSequence::new(
            self.layout,
            self.positions.clone(),
            self.confidence.clone(),
        )
    }

    /// The positions converted to metres (same shape and axes).
    pub fn positions_in_metres(&self) -> Array3<f64> {
        let scale = self.units.metres_per_unit();
        self.positions.mapv(|value| value * scale)
    }
}

/// A file or segment a loader left out on purpose, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Skip {
    /// The file (relative to the dataset root), with the segment where only a segment was skipped.
    pub file: String,
    /// Why it was left out.
    pub reason: String,
}

/// A loaded skeleton dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// The dataset's folder name (`cad60`, `ui-prmd`, ...).
    pub name: String,
    /// The sequences, sorted by id.
    pub sequences: Vec<Sequence>,
    /// What was left out, in file order.
    pub skipped: Vec<Skip>,
}

/// Counts that describe a loaded dataset, for `bench-eval datasets`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct Counts {
    /// Sequences (for Iris: rows).
    pub sequences: usize,
    /// Frames over all sequences (for Iris: rows).
    pub frames: usize,
    /// Distinct subjects (0 for Iris).
    pub subjects: usize,
    /// Distinct labels (unlabelled sequences not counted).
    pub labels: usize,
    /// Files or segments left out (see the loader's `skipped`).
    pub skipped: usize,
}

fn distinct_count<T: Ord>(items: impl Iterator<Item = T>) -> usize {
    items.collect::<std::collections::BTreeSet<T>>().len()
}

impl Dataset {
    /// Counts of sequences, frames, subjects and labels.
    pub fn summary(&self) -> Counts {
        Counts {
            sequences: self.sequences.len(),
            frames: self.sequences.iter().map(Sequence::frames).sum(),
            subjects: distinct_count(self.sequences.iter().map(|s| s.subject)),
            labels: distinct_count(self.sequences.iter().filter_map(|s| s.label.as_deref())),
            skipped: self.skipped.len(),
        }
    }

    /// The sequence with this id, if loaded.
    pub fn get(&self, id: &str) -> Option<&Sequence> {
        self.sequences
            .binary_search_by(|s| s.id.as_str().cmp(id))
            .ok()
            .and_then(|index| self.sequences.get(index))
    }
}

/// One sequence of images: silhouette masks (Weizmann, values 0/1) or grayscale video frames (KTH, 0-255).
#[derive(Debug, Clone, PartialEq)]
pub struct ImageSequence {
    /// The dataset's own name (`daria_bend`, `person01_boxing_d1_2`).
    pub id: String,
    /// The person (from 1).
    pub subject: u32,
    /// The action.
    pub label: String,
    /// Weizmann: the take of a person's repeated action (`lena_run2` -> 2); KTH: the scenario `dD`.
    pub take: Option<u32>,
    /// Frames per second.
    pub frame_rate: f64,
    /// Pixels, shape `(frames, height, width)`, row-major images with row 0 at the top.
    pub frames: Array3<u8>,
}

impl ImageSequence {
    /// The number of frames.
    pub fn frame_count(&self) -> usize {
        self.frames.shape()[0]
    }
}

/// A loaded image dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageDataset {
    /// The dataset's folder name (`weizmann`, `kth`).
    pub name: String,
    /// The sequences, sorted by id.
    pub sequences: Vec<ImageSequence>,
    /// What was left out.
    pub skipped: Vec<Skip>,
}

impl ImageDataset {
    /// Counts of sequences, frames, subjects and labels.
    pub fn summary(&self) -> Counts {
        Counts {
            sequences: self.sequences.len(),
            frames: self.sequences.iter().map(ImageSequence::frame_count).sum(),
            subjects: distinct_count(self.sequences.iter().map(|s| s.subject)),
            labels: distinct_count(self.sequences.iter().map(|s| s.label.as_str())),
            skipped: self.skipped.len(),
        }
    }
}

/// Why a dataset could not be loaded. Every variant names the file (relative to the dataset root).
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The dataset's folder, or its files, are not there.
    #[error("{dataset}: not found at {} ({how_to_get})", path.display())]
    NotFound {
        /// The dataset's folder name.
        dataset: String,
        /// Where it was looked for.
        path: PathBuf,
        /// What to install, and where to get it.
        how_to_get: String,
    },
    /// A file could not be read.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A field could not be parsed.
    #[error("{file} line {line} column {column}: expected {expected}, got '{got}'")]
    Parse {
        /// The file.
        file: String,
        /// The 1-based line.
        line: usize,
        /// The 1-based column: the field's position in its line (for UTF-8 errors, the byte position).
        column: usize,
        /// What the format requires there.
        expected: String,
        /// What the file holds there.
        got: String,
    },
    /// A line has the wrong number of fields, or lines do not add up to frames.
    #[error("{file} line {line}: expected {expected}, got {got}")]
    Shape {
        /// The file.
        file: String,
        /// The 1-based line.
        line: usize,
        /// What the format requires.
        expected: String,
        /// What the file holds.
        got: String,
    },
    /// A file breaks its format as a whole (empty, truncated, inconsistent with a companion file).
    #[error("{file}: {message}")]
    Format {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A MATLAB file breaks the MAT v5 format at a byte offset.
    #[error("{file} byte {offset}: {message}")]
    Mat {
        /// The file.
        file: String,
        /// The byte offset (in the decompressed element for compressed data).
        offset: usize,
        /// What is wrong.
        message: String,
    },
}

/// The name under which errors report `path`: relative to the parent of the dataset folder `dir`
/// (`cad60/skeletons/0510160858.txt`), or the whole path if it is not below it.
pub(crate) fn display_path(dir: &Path, path: &Path) -> String {
    let base = dir.parent().unwrap_or(dir);
    path.strip_prefix(base)
        .unwrap_or(path)
        .to_string_lossy()
        .into_owned()
}

/// Checks that a dataset folder exists.
pub(crate) fn require_dir(dir: &Path, dataset: &str, how_to_get: &str) -> Result<(), LoadError> {
    if dir.is_dir() {
        Ok(())
    } else {
        Err(LoadError::NotFound {
            dataset: dataset.to_string(),
            path: dir.to_path_buf(),
            how_to_get: how_to_get.to_string(),
        })
    }
}

/// Every file below `dir` (at most 16 folders deep, so that a symlink loop cannot hang) whose file name
/// satisfies `keep`, sorted by path.
pub(crate) fn find_files(
    dir: &Path,
    keep: &dyn Fn(&str) -> bool,
) -> Result<Vec<PathBuf>, LoadError> {
    let mut found = Vec::new();
    walk(dir, dir, keep, 0, &mut found)?;
    found.sort();
    Ok(found)
}

fn walk(
    root: &Path,
    dir: &Path,
    keep: &dyn Fn(&str) -> bool,
    depth: usize,
    found: &mut Vec<PathBuf>,
) -> Result<(), LoadError> {
    const MAX_DEPTH: usize = 16;
    let io_error = |source| LoadError::Io {
        file: display_path(root, dir),
        source,
    };
    let entries = std::fs::read_dir(dir).map_err(io_error)?;
    for entry in entries {
        let entry = entry.map_err(io_error)?;
        let path = entry.path();
        // `metadata` follows symlinks, so that a dataset linked into the root is found.
        let Ok(metadata) = std::fs::metadata(&path) else {
            continue;
        };
        if metadata.is_dir() {
            if depth < MAX_DEPTH {
                walk(root, &path, keep, depth + 1, found)?;
            }
        } else if let Some(name) = path.file_name().and_then(|n| n.to_str()) {
            if keep(name) {
                found.push(path);
            }
        }
    }
    Ok(())
}

/// Every folder below `dir` (at most 16 deep), sorted by path.
pub(crate) fn find_dirs(dir: &Path) -> Result<Vec<PathBuf>, LoadError> {
    fn go(root: &Path, dir: &Path, depth: usize, out: &mut Vec<PathBuf>) -> Result<(), LoadError> {
        let io_error = |source| LoadError::Io {
            file: display_path(root, dir),
            source,
        };
        for entry in std::fs::read_dir(dir).map_err(io_error)? {
            let path = entry.map_err(io_error)?.path();
            if path.is_dir() {
                out.push(path.clone());
                if depth < 16 {
                    go(root, &path, depth + 1, out)?;
                }
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    go(dir, dir, 0, &mut out)?;
    out.sort();
    Ok(out)
}

/// True if every position of every frame is exactly zero (the sensor lost the body for the whole take).
pub(crate) fn all_zero(values: &[f64]) -> bool {
    values.iter().all(|&v| v == 0.0)
}

/// Runs `work` on every item on up to `available_parallelism` threads and returns the results in item order,
/// so that nothing depends on the thread count or on scheduling.
pub(crate) fn parallel_map<T: Sync, R: Send>(
    items: &[T],
    work: &(dyn Fn(&T) -> R + Sync),
) -> Vec<R> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, 16)
        .min(items.len().max(1));
    if threads <= 1 {
        return items.iter().map(work).collect();
    }
    let chunk = items.len().div_ceil(threads);
    std::thread::scope(|scope| {
        let handles: Vec<_> = items
            .chunks(chunk)
            .map(|part| scope.spawn(move || part.iter().map(work).collect::<Vec<R>>()))
            .collect();
        let mut out = Vec::with_capacity(items.len());
        for handle in handles {
            match handle.join() {
                Ok(part) => out.extend(part),
                // A panic inside `work` is a bug of this crate, not bad input; pass it on unchanged.
                Err(payload) => std::panic::resume_unwind(payload),
            }
        }
        out
    })
}

/// What `bench-eval datasets` shows for one dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetStatus {
    /// The folder name (`cad60`).
    pub name: String,
    /// Whether the folder exists under the root.
    pub found: bool,
    /// Where it was looked for.
    pub path: PathBuf,
    /// Counts, if it loaded.
    pub counts: Option<Counts>,
    /// A load error or the skipped files and segments, one message each.
    pub problems: Vec<String>,
    /// Where to get it and how to install it (from its README).
    pub how_to_get: String,
}

/// The dataset folder names, in the order `bench-eval datasets` lists them.
pub const DATASET_NAMES: [&str; 8] = [
    "iris",
    "cad60",
    "ui-prmd",
    "msr-action3d",
    "utkinect",
    "kinect-v2",
    "weizmann",
    "kth",
];

/// Where to get a dataset (one line; the full story is in `datasets/<name>/README.md`).
pub fn how_to_get(name: &str) -> &'static str {
    match name {
        "iris" => iris::HOW_TO_GET,
        "cad60" => cad60::HOW_TO_GET,
        "ui-prmd" => ui_prmd::HOW_TO_GET,
        "msr-action3d" => msr_action3d::HOW_TO_GET,
        "utkinect" => utkinect::HOW_TO_GET,
        "kinect-v2" => kinect_v2::HOW_TO_GET,
        "weizmann" => weizmann::HOW_TO_GET,
        "kth" => kth::HOW_TO_GET,
        _ => "unknown dataset",
    }
}

fn skip_problems(skipped: &[Skip]) -> Vec<String> {
    skipped
        .iter()
        .map(|skip| format!("skipped {}: {}", skip.file, skip.reason))
        .collect()
}

/// Loads every dataset found under `root` and reports, for each of [`DATASET_NAMES`], whether it is there,
/// its counts, its problems and where to get it. Loading all of UI-PRMD takes a few seconds.
pub fn survey(root: &Path) -> Vec<DatasetStatus> {
    DATASET_NAMES
        .iter()
        .map(|&name| {
            let path = root.join(name);
            let found = path.is_dir();
            let mut status = DatasetStatus {
                name: name.to_string(),
                found,
                path: path.clone(),
                counts: None,
                problems: Vec::new(),
                how_to_get: how_to_get(name).to_string(),
            };
            if !found {
                return status;
            }
            let result: Result<(Counts, Vec<String>), LoadError> = match name {
                "iris" => iris::load(&path).map(|t| (t.summary(), Vec::new())),
                "cad60" => cad60::load(&path).map(|d| (d.summary(), skip_problems(&d.skipped))),
                "ui-prmd" => ui_prmd::load(&path).map(|d| (d.summary(), skip_problems(&d.skipped))),
                "msr-action3d" => {
                    msr_action3d::load(&path).map(|d| (d.summary(), skip_problems(&d.skipped)))
                }
                "utkinect" => {
                    utkinect::load(&path).map(|d| (d.summary(), skip_problems(&d.skipped)))
                }
                "kinect-v2" => {
                    kinect_v2::load(&path).map(|d| (d.summary(), skip_problems(&d.skipped)))
                }
                "weizmann" => {
                    weizmann::load(&path).map(|d| (d.summary(), skip_problems(&d.skipped)))
                }
                "kth" => kth::load(&path).map(|d| (d.summary(), skip_problems(&d.skipped))),
                _ => Ok((Counts::default(), Vec::new())),
            };
            match result {
                Ok((counts, problems)) => {
                    status.counts = Some(counts);
                    status.problems = problems;
                }
                Err(error) => status.problems.push(error.to_string()),
            }
            status
        })
        .collect()
}
