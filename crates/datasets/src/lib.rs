//! Loaders for the datasets of the chapter's experiments, from their official file formats, and for users'
//! own recordings (the generic skeleton CSV, numeric tables).
//!
//! This is the only crate of the workspace that reads dataset files (an architecture invariant, checked by
//! `tests/invariants.rs`): the protocols, `bench-eval render`, `bench-eval assess` and `train` all load
//! through it. It depends on `features` only (for the joint layouts and skeleton sequences).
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
//! ([`iris::Iris`]); a numeric CSV table for `bench-eval train` is [`table::Table`]. The datasets are named by
//! [`DatasetId`].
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

#![warn(missing_docs)]

use std::path::{Path, PathBuf};

use features::layout::Layout;
use ndarray::{Array2, Array3};

pub mod cad60;
pub mod exercises;
pub mod generic_csv;
mod images;
pub mod iris;
pub mod kinect_v2;
pub mod kth;
pub mod manifest;
pub mod mat5;
pub mod msr_action3d;
pub mod table;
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

/// For tests of real data: the dataset root, or `None` after a line on the terminal that names the
/// skipped test (`SKIPPED <test>: <why>`). The line goes straight to the standard error stream, which the
/// test harness does not capture, so `cargo test` shows every real-data check it skipped.
pub fn dataset_root_or_skip(needs: &str) -> Option<PathBuf> {
    let root = dataset_root();
    if root.is_none() {
        skip_test(&format!("needs {needs}; {DATASETS_ENV} is not set"));
    }
    root
}

/// For tests of one real dataset: its folder `$SOM_DATASETS/<name>`, or `None` after a `SKIPPED` line
/// when the variable is not set or the folder is missing (a root may hold only some of the datasets).
pub fn dataset_dir_or_skip(name: &str) -> Option<PathBuf> {
    let dir = dataset_root_or_skip(name)?.join(name);
    if !dir.is_dir() {
        skip_test(&format!("no {name} folder at {}", dir.display()));
        return None;
    }
    Some(dir)
}

/// Writes `SKIPPED <test>: <why>` to the (uncaptured) standard error stream; the test's name is the
/// harness's thread name.
pub fn skip_test(why: &str) {
    use std::io::Write;
    let thread = std::thread::current();
    let name = thread.name().unwrap_or("a test");
    let _ = writeln!(std::io::stderr(), "SKIPPED {name}: {why}");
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
    /// UI-PRMD: the movement number 1-10 (`mMM`; `label` holds its name).
    pub movement: Option<u32>,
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
    /// A file could not be read. (The operating system's message is part of this one's, not a separate
    /// cause, so that a chain of contexts does not print it twice.)
    #[error("{file}: {error}")]
    Io {
        /// The file.
        file: String,
        /// The operating system's error.
        error: std::io::Error,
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
    /// A sequence's frames are not a valid skeleton sequence.
    #[error("sequence {id}: {error}")]
    Sequence {
        /// The sequence.
        id: String,
        /// What the skeleton check said.
        error: features::FeatureError,
    },
    /// The dataset has no sequence of the id asked for.
    #[error("{dataset}: no sequence '{id}' in {}; valid ids: {valid}", dir.display())]
    NoSequence {
        /// The dataset's folder name.
        dataset: String,
        /// The id asked for.
        id: String,
        /// The folder looked in.
        dir: PathBuf,
        /// A few of the valid ids (the first ones and the ones nearest to `id`), with their count.
        valid: String,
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

/// The error for a sequence id that `dir` does not hold, listing a few of `ids`.
pub(crate) fn no_sequence(dataset: &str, id: &str, dir: &Path, ids: &[String]) -> LoadError {
    LoadError::NoSequence {
        dataset: dataset.to_string(),
        id: id.to_string(),
        dir: dir.to_path_buf(),
        valid: some_ids(ids.iter().map(String::as_str), id),
    }
}

/// A few ids (the first ones and the ones closest to `wanted` by common prefix), for messages.
pub fn some_ids<'a>(ids: impl Iterator<Item = &'a str>, wanted: &str) -> String {
    let all: Vec<&str> = ids.collect();
    if all.is_empty() {
        return "none".to_string();
    }
    let common = |a: &str| {
        a.bytes()
            .zip(wanted.bytes())
            .take_while(|(x, y)| x == y)
            .count()
    };
    let best = all.iter().map(|a| common(a)).max().unwrap_or(0);
    let mut shown: Vec<&str> = all.iter().copied().take(3).collect();
    for id in all.iter().filter(|a| best > 0 && common(a) == best).take(3) {
        if !shown.contains(id) {
            shown.push(id);
        }
    }
    format!(
        "{}{} ({} in all)",
        shown.join(", "),
        if shown.len() < all.len() { ", ..." } else { "" },
        all.len()
    )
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

/// How deep below a dataset folder files are looked for (so that a symlink loop cannot hang).
const MAX_DEPTH: usize = 16;

/// The entries below `dir` (following symlinks, at most [`MAX_DEPTH`] folders deep), sorted by path.
/// An unreadable `dir` is an error; an entry below it that cannot be read (a broken symlink, a loop) is
/// passed over, as a file that is not there.
fn walk(dir: &Path) -> Result<Vec<walkdir::DirEntry>, LoadError> {
    std::fs::read_dir(dir).map_err(|source| LoadError::Io {
        file: display_path(dir, dir),
        error: source,
    })?;
    Ok(walkdir::WalkDir::new(dir)
        .follow_links(true)
        .min_depth(1)
        .max_depth(MAX_DEPTH + 1)
        .sort_by_file_name()
        .into_iter()
        .filter_map(Result::ok)
        .collect())
}

/// Every file below `dir` (at most 16 folders deep, so that a symlink loop cannot hang) whose file name
/// satisfies `keep`, sorted by path.
pub(crate) fn find_files(
    dir: &Path,
    keep: &dyn Fn(&str) -> bool,
) -> Result<Vec<PathBuf>, LoadError> {
    let mut found: Vec<PathBuf> = walk(dir)?
        .into_iter()
        .filter(|entry| !entry.file_type().is_dir())
        .filter(|entry| entry.file_name().to_str().is_some_and(keep))
        .map(walkdir::DirEntry::into_path)
        .collect();
    found.sort();
    Ok(found)
}

/// Every folder below `dir` (at most 16 deep), sorted by path.
pub(crate) fn find_dirs(dir: &Path) -> Result<Vec<PathBuf>, LoadError> {
    let mut found: Vec<PathBuf> = walk(dir)?
        .into_iter()
        .filter(|entry| entry.file_type().is_dir())
        .map(walkdir::DirEntry::into_path)
        .collect();
    found.sort();
    Ok(found)
}

/// True if every position of every frame is exactly zero (the sensor lost the body for the whole take).
pub(crate) fn all_zero(values: &[f64]) -> bool {
    values.iter().all(|&v| v == 0.0)
}

/// Runs `work` on every item on rayon's thread pool and returns the results in item order, so that nothing
/// depends on the thread count or on scheduling.
pub(crate) fn parallel_map<T: Sync, R: Send>(
    items: &[T],
    work: &(dyn Fn(&T) -> R + Sync),
) -> Vec<R> {
    use rayon::prelude::*;
    items.par_iter().map(work).collect()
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

/// The datasets the loaders read, each under a folder of a fixed name below the dataset root.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DatasetId {
    /// Iris (`iris/`).
    Iris,
    /// CAD-60 skeletons (`cad60/`).
    Cad60,
    /// UI-PRMD Kinect (`ui-prmd/`).
    UiPrmd,
    /// MSR Action3D skeletons (`msr-action3d/`).
    MsrAction3d,
    /// UTKinect-Action3D (`utkinect/`).
    Utkinect,
    /// Kinect v2 body CSV, the KIMORE raw layout (`kinect-v2/`).
    KinectV2,
    /// Weizmann actions, silhouette masks (`weizmann/`).
    Weizmann,
    /// KTH actions, video frames (`kth/`).
    Kth,
}

impl DatasetId {
    /// Every dataset, in the order `bench-eval datasets` lists them.
    pub const ALL: [DatasetId; 8] = [
        DatasetId::Iris,
        DatasetId::Cad60,
        DatasetId::UiPrmd,
        DatasetId::MsrAction3d,
        DatasetId::Utkinect,
        DatasetId::KinectV2,
        DatasetId::Weizmann,
        DatasetId::Kth,
    ];

    /// The folder name below the dataset root (`cad60`), which is also the name users type.
    pub fn name(self) -> &'static str {
        match self {
            DatasetId::Iris => "iris",
            DatasetId::Cad60 => "cad60",
            DatasetId::UiPrmd => "ui-prmd",
            DatasetId::MsrAction3d => "msr-action3d",
            DatasetId::Utkinect => "utkinect",
            DatasetId::KinectV2 => "kinect-v2",
            DatasetId::Weizmann => "weizmann",
            DatasetId::Kth => "kth",
        }
    }

    /// Where to get it (one line; the full story is in `datasets/<name>/README.md`).
    pub fn how_to_get(self) -> &'static str {
        match self {
            DatasetId::Iris => iris::HOW_TO_GET,
            DatasetId::Cad60 => cad60::HOW_TO_GET,
            DatasetId::UiPrmd => ui_prmd::HOW_TO_GET,
            DatasetId::MsrAction3d => msr_action3d::HOW_TO_GET,
            DatasetId::Utkinect => utkinect::HOW_TO_GET,
            DatasetId::KinectV2 => kinect_v2::HOW_TO_GET,
            DatasetId::Weizmann => weizmann::HOW_TO_GET,
            DatasetId::Kth => kth::HOW_TO_GET,
        }
    }

    /// Whether it holds image sequences (Weizmann, KTH) rather than skeletons or a table.
    pub fn is_image(self) -> bool {
        matches!(self, DatasetId::Weizmann | DatasetId::Kth)
    }

    /// Its folder below `root`.
    pub fn dir(self, root: &Path) -> PathBuf {
        root.join(self.name())
    }

    /// Loads a skeleton dataset from its folder `dir`; `None` for Iris and the image datasets, which are
    /// not skeletons.
    pub fn load_skeletons(self, dir: &Path) -> Option<Result<Dataset, LoadError>> {
        match self {
            DatasetId::Cad60 => Some(cad60::load(dir)),
            DatasetId::UiPrmd => Some(ui_prmd::load(dir)),
            DatasetId::MsrAction3d => Some(msr_action3d::load(dir)),
            DatasetId::Utkinect => Some(utkinect::load(dir)),
            DatasetId::KinectV2 => Some(kinect_v2::load(dir)),
            DatasetId::Iris | DatasetId::Weizmann | DatasetId::Kth => None,
        }
    }

    /// Loads the one skeleton sequence `id` from the folder `dir`, with the file(s) it came from. CAD-60 and
    /// UI-PRMD read only that sequence's files; the others load the whole dataset and pick the sequence.
    /// Iris and the image datasets are an error.
    pub fn load_sequence(self, dir: &Path, id: &str) -> Result<(Sequence, String), LoadError> {
        match self {
            DatasetId::Cad60 => cad60::load_one(dir, id),
            DatasetId::UiPrmd => ui_prmd::load_one(dir, id),
            _ => {
                let Some(loaded) = self.load_skeletons(dir) else {
                    return Err(LoadError::Format {
                        file: self.name().to_string(),
                        message: "not a skeleton dataset".to_string(),
                    });
                };
                let dataset = loaded?;
                match dataset.get(id) {
                    Some(sequence) => Ok((sequence.clone(), dir.display().to_string())),
                    None => {
                        let ids: Vec<String> =
                            dataset.sequences.iter().map(|s| s.id.clone()).collect();
                        Err(no_sequence(self.name(), id, dir, &ids))
                    }
                }
            }
        }
    }

    /// Loads the one image sequence `id` from the folder `dir` (Weizmann, KTH); an error for the others.
    pub fn load_image_sequence(self, dir: &Path, id: &str) -> Result<ImageSequence, LoadError> {
        let Some(loaded) = self.load_images(dir) else {
            return Err(LoadError::Format {
                file: self.name().to_string(),
                message: "not an image dataset".to_string(),
            });
        };
        let dataset = loaded?;
        let ids: Vec<String> = dataset.sequences.iter().map(|s| s.id.clone()).collect();
        dataset
            .sequences
            .into_iter()
            .find(|s| s.id == id)
            .ok_or_else(|| no_sequence(self.name(), id, dir, &ids))
    }

    /// Loads an image dataset from its folder `dir`; `None` for the others.
    pub fn load_images(self, dir: &Path) -> Option<Result<ImageDataset, LoadError>> {
        match self {
            DatasetId::Weizmann => Some(weizmann::load(dir)),
            DatasetId::Kth => Some(kth::load(dir)),
            _ => None,
        }
    }
}

impl std::fmt::Display for DatasetId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A dataset name that is none of [`DatasetId::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown dataset '{given}'; the datasets are {}", DatasetId::ALL.map(DatasetId::name).join(", "))]
pub struct UnknownDataset {
    /// What was given.
    pub given: String,
}

impl std::str::FromStr for DatasetId {
    type Err = UnknownDataset;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        DatasetId::ALL
            .into_iter()
            .find(|id| id.name() == text)
            .ok_or_else(|| UnknownDataset {
                given: text.to_string(),
            })
    }
}

fn skip_problems(skipped: &[Skip]) -> Vec<String> {
    skipped
        .iter()
        .map(|skip| format!("skipped {}: {}", skip.file, skip.reason))
        .collect()
}

/// Loads every dataset found under `root` and reports, for each of [`DatasetId::ALL`], whether it is there,
/// its counts, its problems and where to get it. Loading all of UI-PRMD takes a few seconds.
pub fn survey(root: &Path) -> Vec<DatasetStatus> {
    DatasetId::ALL
        .iter()
        .map(|&id| {
            let path = id.dir(root);
            let found = path.is_dir();
            let mut status = DatasetStatus {
                name: id.name().to_string(),
                found,
                path: path.clone(),
                counts: None,
                problems: Vec::new(),
                how_to_get: id.how_to_get().to_string(),
            };
            if !found {
                return status;
            }
            let result: Result<(Counts, Vec<String>), LoadError> = if id == DatasetId::Iris {
                iris::load(&path).map(|t| (t.summary(), Vec::new()))
            } else if let Some(loaded) = id.load_skeletons(&path) {
                loaded.map(|d| (d.summary(), skip_problems(&d.skipped)))
            } else if let Some(loaded) = id.load_images(&path) {
                loaded.map(|d| (d.summary(), skip_problems(&d.skipped)))
            } else {
                Ok((Counts::default(), Vec::new()))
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
