//! UI-PRMD, the University of Idaho Physical Rehabilitation Movement Data (Vakanski, Jun, Paul, Baker 2018,
//! Data 3(1)), Kinect part: 10 movements x 10 subjects x 10 repetitions, each once correct and once
//! incorrect, 22 joints at 30 Hz.
//!
//! # Files
//! `mMM_sSS_eEE_positions.txt[.gz]` and `mMM_sSS_eEE_angles.txt[.gz]` (correct, under
//! `Segmented Movements/Kinect/{Positions,Angles}/`) and the same with `_inc` before the extension
//! (incorrect, under `Incorrect Segmented Movements/...`), anywhere below the folder except below a `Vicon`
//! folder. One frame a line, 66 comma-separated numbers (joint j in columns 3j..3j+2).
//!
//! # Absolute positions
//! Joint 0 (waist) is absolute, in cm, y up; every other joint is a rest-pose offset from its parent, and the
//! angles file gives each joint's local Euler angles in degrees (x, y, z). [`forward_kinematics`] applies the
//! verified recipe of `docs/ui-prmd-kinematics.md`: `R(a) = Rz(az) Rx(ax) Ry(ay)`, `X[0] = p[0]`,
//! `G[0] = R(a[0])`, and for each joint j with parent q: `X[j] = X[q] + G[q] p[j]`, `G[j] = G[q] R(a[j])`.
//! The loaded positions are absolute, in centimetres ([`Units::Centimetres`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use features::layout::Layout;
use ndarray::{Array2, Array3, ArrayView2};

use super::text::{comma_fields, gunzip, number, numbered_lines, read_bytes, to_str, two_digits};
use super::{
    display_path, find_files, no_sequence, parallel_map, require_dir, Dataset, LoadError, Sequence,
    Skip, Units,
};

/// Where to get UI-PRMD.
pub const HOW_TO_GET: &str = "download UI-PRMD (Kinect: Segmented Movements and Incorrect Segmented Movements) from https://webpages.uidaho.edu/ui-prmd/ and unpack it under $SOM_DATASETS/ui-prmd/ (see datasets/ui-prmd/README.md)";

/// Frames per second (Kinect v2).
pub const FRAME_RATE: f64 = 30.0;

/// Joints per frame.
pub const JOINTS: usize = 22;

/// The parent of each joint (`-1` for the waist); every parent precedes its child.
pub const PARENTS: [i32; JOINTS] = [
    -1, 0, 1, 2, 3, 4, 2, 6, 7, 8, 2, 10, 11, 12, 0, 14, 15, 16, 0, 18, 19, 20,
];

// The joint names are `features::layout::Layout::UiPrmd.names()` (one list for the whole project).

/// The movements m01..m10, used as labels.
pub const MOVEMENTS: [&str; 10] = [
    "deep squat",
    "hurdle step",
    "inline lunge",
    "side lunge",
    "sit to stand",
    "standing active straight leg raise",
    "standing shoulder abduction",
    "standing shoulder extension",
    "standing shoulder internal-external rotation",
    "standing shoulder scaption",
];

/// A 3x3 rotation matrix, row-major.
pub type Matrix3 = [[f64; 3]; 3];

fn multiply(a: &Matrix3, b: &Matrix3) -> Matrix3 {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    out
}

fn apply(m: &Matrix3, v: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// The joint rotation `R(a) = Rz(az) * Rx(ax) * Ry(ay)` for Euler angles in degrees (column vectors, active,
/// right-handed). `rotation(10, 20, 30)` is
/// `[[0.784102, -0.492404, 0.377786], [0.521281, 0.852869, 0.029696], [-0.336824, 0.173648, 0.925417]]`.
pub fn rotation(ax_degrees: f64, ay_degrees: f64, az_degrees: f64) -> Matrix3 {
    let (sx, cx) = ax_degrees.to_radians().sin_cos();
    let (sy, cy) = ay_degrees.to_radians().sin_cos();
    let (sz, cz) = az_degrees.to_radians().sin_cos();
    let rx = [[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]];
    let ry = [[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]];
    let rz = [[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]];
    multiply(&rz, &multiply(&rx, &ry))
}

/// Absolute joint positions from the relative positions and the angles, both `(frames, 66)`; returns
/// `(frames, 22, 3)` in the positions' unit (cm). The two arrays must have the same shape with 66 columns;
/// otherwise an empty array is returned (loaders check the shapes first and report them).
pub fn forward_kinematics(positions: ArrayView2<f64>, angles: ArrayView2<f64>) -> Array3<f64> {
    let frames = positions.nrows();
    if positions.dim() != angles.dim() || positions.ncols() != 3 * JOINTS {
        return Array3::zeros((0, JOINTS, 3));
    }
    // Contiguous copies, so that the loop indexes plain slices (cheap even in unoptimised test builds).
    let positions = positions.as_standard_layout();
    let angles = angles.as_standard_layout();
    let (Some(positions), Some(angles)) = (positions.as_slice(), angles.as_slice()) else {
        return Array3::zeros((0, JOINTS, 3));
    };
    let mut out = Vec::with_capacity(frames * JOINTS * 3);
    let mut global = [[[0.0; 3]; 3]; JOINTS];
    let mut absolute = [[0.0; 3]; JOINTS];
    for (p_row, a_row) in positions
        .chunks_exact(3 * JOINTS)
        .zip(angles.chunks_exact(3 * JOINTS))
    {
        for joint in 0..JOINTS {
            let p = [p_row[3 * joint], p_row[3 * joint + 1], p_row[3 * joint + 2]];
            let r = rotation(a_row[3 * joint], a_row[3 * joint + 1], a_row[3 * joint + 2]);
            match usize::try_from(PARENTS[joint]) {
                Err(_) => {
                    absolute[joint] = p;
                    global[joint] = r;
                }
                Ok(parent) => {
                    let offset = apply(&global[parent], p);
                    absolute[joint] = [
                        absolute[parent][0] + offset[0],
                        absolute[parent][1] + offset[1],
                        absolute[parent][2] + offset[2],
                    ];
                    global[joint] = multiply(&global[parent], &r);
                }
            }
        }
        for position in &absolute {
            out.extend_from_slice(position);
        }
    }
    Array3::from_shape_vec((frames, JOINTS, 3), out)
        .unwrap_or_else(|_| Array3::zeros((0, JOINTS, 3)))
}

/// Parses one positions or angles file (already decompressed): `(frames, 66)`.
pub fn parse_table(bytes: &[u8], file: &str) -> Result<Array2<f64>, LoadError> {
    let text = to_str(bytes, file)?;
    let mut values = Vec::new();
    let mut frames = 0usize;
    let mut blank_at = None;
    for (line_number, line) in numbered_lines(text) {
        let trimmed = line.trim();
        if trimmed.is_empty() {
            blank_at.get_or_insert(line_number);
            continue;
        }
        if let Some(blank) = blank_at {
            return Err(LoadError::Shape {
                file: file.to_string(),
                line: blank,
                expected: "66 comma-separated values".to_string(),
                got: "an empty line".to_string(),
            });
        }
        let fields = comma_fields(trimmed);
        if fields.len() != 3 * JOINTS {
            return Err(LoadError::Shape {
                file: file.to_string(),
                line: line_number,
                expected: "66 comma-separated values".to_string(),
                got: fields.len().to_string(),
            });
        }
        for (index, field) in fields.iter().enumerate() {
            values.push(number(field, file, line_number, index + 1)?);
        }
        frames += 1;
    }
    if frames == 0 {
        return Err(LoadError::Format {
            file: file.to_string(),
            message: "empty file: expected lines of 66 values".to_string(),
        });
    }
    Array2::from_shape_vec((frames, 3 * JOINTS), values).map_err(|e| LoadError::Format {
        file: file.to_string(),
        message: e.to_string(),
    })
}

/// What a file name says: movement, subject, repetition, correct, and whether it holds positions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct FileKey {
    /// Movement 1-10.
    pub movement: u32,
    /// Subject 1-10.
    pub subject: u32,
    /// Repetition 1-10.
    pub repetition: u32,
    /// `false` for `_inc` files.
    pub correct: bool,
}

impl FileKey {
    /// The sequence id: `m01_s01_e01`, with `_inc` for an incorrect repetition.
    pub fn id(&self) -> String {
        format!(
            "m{:02}_s{:02}_e{:02}{}",
            self.movement,
            self.subject,
            self.repetition,
            if self.correct { "" } else { "_inc" }
        )
    }
}

/// Parses an official file name; returns the key and `true` for positions, `false` for angles.
pub fn parse_file_name(name: &str) -> Option<(FileKey, bool)> {
    let stem = name
        .strip_suffix(".txt.gz")
        .or_else(|| name.strip_suffix(".txt"))?;
    let parts: Vec<&str> = stem.split('_').collect();
    let (kind, correct) = match parts.as_slice() {
        [_, _, _, kind] => (*kind, true),
        [_, _, _, kind, "inc"] => (*kind, false),
        _ => return None,
    };
    let is_positions = match kind {
        "positions" => true,
        "angles" => false,
        _ => return None,
    };
    let key = FileKey {
        movement: two_digits(parts[0], 'm')?,
        subject: two_digits(parts[1], 's')?,
        repetition: two_digits(parts[2], 'e')?,
        correct,
    };
    Some((key, is_positions))
}

fn read_table(dir: &Path, path: &Path) -> Result<Array2<f64>, LoadError> {
    let display = display_path(dir, path);
    let bytes = read_bytes(path, &display)?;
    let is_gzip = path
        .file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.ends_with(".gz"));
    if is_gzip {
        parse_table(&gunzip(&bytes, &display)?, &display)
    } else {
        parse_table(&bytes, &display)
    }
}

/// Loads one repetition from its positions and angles files (each `.txt` or `.txt.gz`); `dir` is the
/// dataset folder, used to name the files in errors. Returns absolute positions `(frames, 22, 3)` in cm.
pub fn load_pair(dir: &Path, positions: &Path, angles: &Path) -> Result<Array3<f64>, LoadError> {
    let p = read_table(dir, positions)?;
    let a = read_table(dir, angles)?;
    if p.nrows() != a.nrows() {
        return Err(LoadError::Format {
            file: display_path(dir, angles),
            message: format!(
                "{} frames, but {} has {}",
                a.nrows(),
                display_path(dir, positions),
                p.nrows()
            ),
        });
    }
    Ok(forward_kinematics(p.view(), a.view()))
}

/// The positions and angles files of every repetition below `dir` (Vicon copies left out), by key; a second
/// file for the same key and kind goes into `skipped`.
fn file_pairs(
    dir: &Path,
    skipped: &mut Vec<Skip>,
) -> Result<BTreeMap<FileKey, FilePair>, LoadError> {
    let files = find_files(dir, &|name| parse_file_name(name).is_some())?;
    let mut pairs: BTreeMap<FileKey, FilePair> = BTreeMap::new();
    for path in files {
        let in_vicon = path
            .strip_prefix(dir)
            .unwrap_or(&path)
            .components()
            .any(|c| c.as_os_str().eq_ignore_ascii_case("vicon"));
        if in_vicon {
            continue;
        }
        let Some((key, is_positions)) = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(parse_file_name)
        else {
            continue;
        };
        let slot = pairs.entry(key).or_default();
        let slot = if is_positions {
            &mut slot.0
        } else {
            &mut slot.1
        };
        match slot {
            Some(first) => skipped.push(Skip {
                file: display_path(dir, &path),
                reason: format!("duplicate of {}", display_path(dir, first)),
            }),
            None => *slot = Some(path),
        }
    }
    Ok(pairs)
}

/// A repetition's positions file and angles file, as found.
type FilePair = (Option<PathBuf>, Option<PathBuf>);

/// The name of movement `movement` (1-10), or `mMM` for a number outside the official ten.
pub fn movement_name(movement: u32) -> String {
    usize::try_from(movement)
        .ok()
        .and_then(|m| m.checked_sub(1))
        .and_then(|m| MOVEMENTS.get(m))
        .map_or_else(|| format!("m{movement:02}"), |name| name.to_string())
}

fn sequence(key: &FileKey, positions: Array3<f64>) -> Sequence {
    Sequence {
        id: key.id(),
        subject: key.subject,
        label: Some(movement_name(key.movement)),
        layout: Layout::UiPrmd,
        frame_rate: FRAME_RATE,
        units: Units::Centimetres,
        positions,
        confidence: None,
        correct: Some(key.correct),
        repetition: Some(key.repetition),
        movement: Some(key.movement),
    }
}

/// Loads the one repetition `id` (`m01_s01_e01`, `_inc` for an incorrect one) below `dir`, reading only its
/// two files; also returns the files' names, for messages.
pub fn load_one(dir: &Path, id: &str) -> Result<(Sequence, String), LoadError> {
    require_dir(dir, "ui-prmd", HOW_TO_GET)?;
    let mut skipped = Vec::new();
    let mut pairs = file_pairs(dir, &mut skipped)?;
    let Some(key) = pairs.keys().find(|key| key.id() == id).copied() else {
        let ids: Vec<String> = pairs.keys().map(FileKey::id).collect();
        return Err(no_sequence("ui-prmd", id, dir, &ids));
    };
    let (positions, angles) = match pairs.remove(&key) {
        Some((Some(p), Some(a))) => (p, a),
        Some((Some(p), None)) => {
            return Err(LoadError::Format {
                file: display_path(dir, &p),
                message: format!(
                    "no matching angles file (expected {id}_angles.txt[.gz] beside the positions, with \
                     _inc before the extension for an incorrect repetition)"
                ),
            })
        }
        Some((None, Some(a))) => {
            return Err(LoadError::Format {
                file: display_path(dir, &a),
                message: format!("no matching positions file (expected the {id} positions file)"),
            })
        }
        _ => return Err(no_sequence("ui-prmd", id, dir, &[])),
    };
    let source = format!(
        "{} + {}",
        display_path(dir, &positions),
        display_path(dir, &angles)
    );
    let absolute = load_pair(dir, &positions, &angles)?;
    Ok((sequence(&key, absolute), source))
}

/// Loads every repetition below `dir` (the `ui-prmd` folder), in parallel, sorted by id.
pub fn load(dir: &Path) -> Result<Dataset, LoadError> {
    require_dir(dir, "ui-prmd", HOW_TO_GET)?;
    let mut skipped = Vec::new();
    let pairs = file_pairs(dir, &mut skipped)?;
    let mut work = Vec::new();
    for (key, (positions, angles)) in pairs {
        match (positions, angles) {
            (Some(p), Some(a)) => work.push((key, p, a)),
            (Some(p), None) => skipped.push(Skip {
                file: display_path(dir, &p),
                reason: "no matching angles file".to_string(),
            }),
            (None, Some(a)) => skipped.push(Skip {
                file: display_path(dir, &a),
                reason: "no matching positions file".to_string(),
            }),
            (None, None) => {}
        }
    }
    if work.is_empty() {
        return Err(LoadError::NotFound {
            dataset: "ui-prmd".to_string(),
            path: dir.to_path_buf(),
            how_to_get: format!("no mMM_sSS_eEE_positions/angles files; {HOW_TO_GET}"),
        });
    }
    let results = parallel_map(&work, &|(_, p, a): &(FileKey, PathBuf, PathBuf)| {
        load_pair(dir, p, a)
    });
    let mut sequences = Vec::with_capacity(work.len());
    for ((key, _, _), result) in work.iter().zip(results) {
        sequences.push(sequence(key, result?));
    }
    sequences.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(Dataset {
        name: "ui-prmd".to_string(),
        sequences,
        skipped,
    })
}
