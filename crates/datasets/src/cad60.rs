//! CAD-60, the Cornell Activity Dataset (Sung, Ponce, Selman, Saxena 2011): 4 persons, 12 activities plus
//! `still` and `random`, OpenNI skeletons of 15 joints.
//!
//! # Files
//! - `<10-digit id>.txt` anywhere below the folder: one frame a line, 171 comma-separated numbers and a
//!   trailing comma, the last line `END`. Frame number (from 1), then joints 1-11 as
//!   `[3x3 orientation row-major, orientation confidence, x, y, z, position confidence]`, then joints 12-15
//!   as `[x, y, z, confidence]`. Millimetres, y up, z the distance from the sensor; confidence 0/1.
//! - `labels.csv` (columns `sequence_id,person,...,activity,frames,...`; `UNLABELED` means no label), or,
//!   without it, the official `activityLabel.txt` files (`id,activity,` lines; the person from a `dataN`
//!   folder or from the id's prefix).
//!
//! # Choices
//! - Frame rate 15 Hz: the chapter states 15 fps for CAD-60 (some CAD-60 pages say about 30); this is the
//!   rate the chapter's temporal windows assume. See [`FRAME_RATE`].
//! - Positions are kept in millimetres ([`Units::Millimetres`]); the orientations are checked as numbers
//!   but not kept. Confidence is kept as a `(frames, 15)` array of 0/1.
//! - A sequence listed in the labels but without a skeleton file (this copy lacks person 3's
//!   brushing-teeth take 0511130138) is reported in `skipped`; a skeleton file without a label entry is
//!   loaded unlabelled, its person from its id. An all-zero sequence is skipped and reported.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use features::layout::Layout;
use ndarray::{Array2, Array3};

use super::text::{comma_fields, excerpt, integer, number, numbered_lines, read_bytes, to_str};
use super::{
    all_zero, display_path, find_files, no_sequence, parallel_map, require_dir, Dataset, LoadError,
    Sequence, Skip, Units,
};

/// Where to get CAD-60.
pub const HOW_TO_GET: &str = "download the skeleton zips of CAD-60 from https://www.re3data.org/repository/r3d100012216 (Cornell, pr.cs.cornell.edu/humanactivities) and unzip them under $SOM_DATASETS/cad60/ (see datasets/cad60/README.md)";

/// Frames per second assumed for CAD-60 (the chapter's figure).
pub const FRAME_RATE: f64 = 15.0;

/// Joints per frame.
pub const JOINTS: usize = 15;

/// Numbers per frame line.
pub const VALUES_PER_LINE: usize = 171;

/// The activity names as the label files spell them.
pub const ACTIVITIES: [&str; 14] = [
    "rinsing mouth with water",
    "brushing teeth",
    "wearing contact lenses",
    "talking on the phone",
    "drinking water",
    "opening pill container",
    "cooking (chopping)",
    "cooking (stirring)",
    "talking on couch",
    "relaxing on couch",
    "writing on whiteboard",
    "working on computer",
    "still",
    "random",
];

/// One parsed skeleton file.
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    /// Positions, `(frames, 15, 3)`, millimetres.
    pub positions: Array3<f64>,
    /// Position confidence, `(frames, 15)`, 0 or 1.
    pub confidence: Array2<f64>,
}

/// The person of a sequence id by its prefix (the official folders: `0512164333..0512175502` person 1,
/// `0510*` person 2, `0511*` person 3, `0512150222..0512160254` person 4); `None` for other ids.
pub fn person_from_id(id: &str) -> Option<u32> {
    if id.len() != 10 || !id.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let value: u64 = id.parse().ok()?;
    if id.starts_with("0510") {
        Some(2)
    } else if id.starts_with("0511") {
        Some(3)
    } else if (512_164_333..=512_175_502).contains(&value) {
        Some(1)
    } else if (512_150_222..=512_160_254).contains(&value) {
        Some(4)
    } else {
        None
    }
}

fn offset_of(joint: usize) -> usize {
    if joint < 11 {
        1 + 14 * joint + 10
    } else {
        1 + 14 * 11 + 4 * (joint - 11)
    }
}

/// Parses the text of one skeleton file named `file` (for messages).
pub fn parse_skeleton(bytes: &[u8], file: &str) -> Result<Skeleton, LoadError> {
    let text = to_str(bytes, file)?;
    let mut positions = Vec::new();
    let mut confidence = Vec::new();
    let mut frames = 0usize;
    let mut previous_frame = 0u64;
    let mut end_line = None;
    let mut values = [0.0f64; VALUES_PER_LINE];
    for (line_number, line) in numbered_lines(text) {
        let trimmed = line.trim();
        if let Some(end) = end_line {
            if !trimmed.is_empty() {
                return Err(LoadError::Format {
                    file: file.to_string(),
                    message: format!("line {line_number}: data after END (line {end})"),
                });
            }
            continue;
        }
        if trimmed == "END" {
            end_line = Some(line_number);
            continue;
        }
        if trimmed.is_empty() {
            return Err(LoadError::Shape {
                file: file.to_string(),
                line: line_number,
                expected: format!("{VALUES_PER_LINE} comma-separated values or END"),
                got: "an empty line".to_string(),
            });
        }
        let fields = comma_fields(trimmed);
        if fields.len() != VALUES_PER_LINE {
            return Err(LoadError::Shape {
                file: file.to_string(),
                line: line_number,
                expected: format!("{VALUES_PER_LINE} comma-separated values"),
                got: fields.len().to_string(),
            });
        }
        let frame_number = integer(fields[0], file, line_number, 1)?;
        if frame_number <= previous_frame {
            return Err(LoadError::Parse {
                file: file.to_string(),
                line: line_number,
                column: 1,
                expected: format!("a frame number above {previous_frame}"),
                got: excerpt(fields[0]),
            });
        }
        previous_frame = frame_number;
        for (index, field) in fields.iter().enumerate().skip(1) {
            values[index] = number(field, file, line_number, index + 1)?;
        }
        for joint in 0..JOINTS {
            let at = offset_of(joint);
            positions.extend_from_slice(&values[at..at + 3]);
            let c = values[at + 3];
            if c != 0.0 && c != 1.0 {
                return Err(LoadError::Parse {
                    file: file.to_string(),
                    line: line_number,
                    column: at + 4,
                    expected: "a confidence of 0 or 1".to_string(),
                    got: excerpt(fields[at + 3]),
                });
            }
            confidence.push(c);
        }
        frames += 1;
    }
    if end_line.is_none() {
        return Err(LoadError::Format {
            file: file.to_string(),
            message: if frames == 0 {
                "empty file: expected frame lines and END".to_string()
            } else {
                format!("truncated: no END line after {frames} frames")
            },
        });
    }
    if frames == 0 {
        return Err(LoadError::Format {
            file: file.to_string(),
            message: "no frames before END".to_string(),
        });
    }
    let shape_error = |e: ndarray::ShapeError| LoadError::Format {
        file: file.to_string(),
        message: e.to_string(),
    };
    Ok(Skeleton {
        positions: Array3::from_shape_vec((frames, JOINTS, 3), positions).map_err(shape_error)?,
        confidence: Array2::from_shape_vec((frames, JOINTS), confidence).map_err(shape_error)?,
    })
}

/// A label entry: person, activity (`None` for unlabelled) and the frame count the label file states.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LabelEntry {
    /// The person (1-4).
    pub person: u32,
    /// The activity.
    pub activity: Option<String>,
    /// The number of frames, where the label file states it.
    pub frames: Option<usize>,
}

/// Parses `labels.csv` (a header naming at least `sequence_id`, `person` and `activity`).
pub fn parse_labels_csv(
    bytes: &[u8],
    file: &str,
) -> Result<BTreeMap<String, LabelEntry>, LoadError> {
    let text = to_str(bytes, file)?;
    let mut lines = numbered_lines(text).filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(LoadError::Format {
            file: file.to_string(),
            message: "empty file: expected a header sequence_id,person,...,activity".to_string(),
        });
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let column = |name: &str| {
        names
            .iter()
            .position(|n| *n == name)
            .ok_or_else(|| LoadError::Format {
                file: file.to_string(),
                message: format!("header has no column '{name}'"),
            })
    };
    let (id_col, person_col, activity_col) = (
        column("sequence_id")?,
        column("person")?,
        column("activity")?,
    );
    let frames_col = names.iter().position(|n| *n == "frames");
    let mut out = BTreeMap::new();
    for (line_number, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() < names.len() {
            return Err(LoadError::Shape {
                file: file.to_string(),
                line: line_number,
                expected: format!("{} comma-separated values", names.len()),
                got: fields.len().to_string(),
            });
        }
        let id = fields[id_col].to_string();
        let person = integer(fields[person_col], file, line_number, person_col + 1)?;
        let person = u32::try_from(person).map_err(|_| LoadError::Parse {
            file: file.to_string(),
            line: line_number,
            column: person_col + 1,
            expected: "a person number".to_string(),
            got: excerpt(fields[person_col]),
        })?;
        let activity = match fields[activity_col] {
            "" | "UNLABELED" | "UNLABELLED" => None,
            name => Some(name.to_string()),
        };
        let frames = match frames_col {
            Some(c) => Some(integer(fields[c], file, line_number, c + 1)? as usize),
            None => None,
        };
        if out.contains_key(&id) {
            return Err(LoadError::Parse {
                file: file.to_string(),
                line: line_number,
                column: id_col + 1,
                expected: "a sequence id not listed before".to_string(),
                got: excerpt(&id),
            });
        }
        out.insert(
            id,
            LabelEntry {
                person,
                activity,
                frames,
            },
        );
    }
    Ok(out)
}

/// Parses an official `activityLabel.txt` (`id,activity,` lines; later fields ignored). `person` is used
/// when given (from a `dataN` folder), else the id's prefix decides.
pub fn parse_activity_label(
    bytes: &[u8],
    file: &str,
    person: Option<u32>,
) -> Result<BTreeMap<String, LabelEntry>, LoadError> {
    let text = to_str(bytes, file)?;
    let mut out = BTreeMap::new();
    for (line_number, line) in numbered_lines(text) {
        let trimmed = line.trim();
        if trimmed.is_empty() || trimmed == "END" {
            continue;
        }
        let fields: Vec<&str> = trimmed.split(',').map(str::trim).collect();
        let id = fields[0];
        let activity = fields.get(1).copied().unwrap_or("");
        let Some(person) = person.or_else(|| person_from_id(id)) else {
            return Err(LoadError::Parse {
                file: file.to_string(),
                line: line_number,
                column: 1,
                expected: "a CAD-60 sequence id (10 digits of a known person)".to_string(),
                got: excerpt(id),
            });
        };
        out.entry(id.to_string()).or_insert(LabelEntry {
            person,
            activity: (!activity.is_empty()).then(|| activity.to_string()),
            frames: None,
        });
    }
    Ok(out)
}

fn is_skeleton_name(name: &str) -> bool {
    name.strip_suffix(".txt")
        .is_some_and(|stem| stem.len() == 10 && stem.bytes().all(|b| b.is_ascii_digit()))
}

fn read_labels(dir: &Path) -> Result<BTreeMap<String, (LabelEntry, String)>, LoadError> {
    let mut labels = BTreeMap::new();
    let csv = find_files(dir, &|name| name == "labels.csv")?;
    if let Some(path) = csv.first() {
        let display = display_path(dir, path);
        for (id, entry) in parse_labels_csv(&read_bytes(path, &display)?, &display)? {
            labels.insert(id, (entry, display.clone()));
        }
        return Ok(labels);
    }
    for path in find_files(dir, &|name| name == "activityLabel.txt")? {
        let display = display_path(dir, &path);
        let person = path
            .parent()
            .and_then(|p| p.file_name())
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_prefix("data"))
            .and_then(|n| n.parse::<u32>().ok());
        for (id, entry) in parse_activity_label(&read_bytes(&path, &display)?, &display, person)? {
            labels.entry(id).or_insert((entry, display.clone()));
        }
    }
    Ok(labels)
}

/// Loads the one recording `id` (its 10-digit name) below `dir`, reading only `<id>.txt` and the label
/// files; also returns the file's name, for messages. A recording whose positions are all zero is an error.
pub fn load_one(dir: &Path, id: &str) -> Result<(Sequence, String), LoadError> {
    require_dir(dir, "cad60", HOW_TO_GET)?;
    let files = find_files(dir, &is_skeleton_name)?;
    let stem = |p: &PathBuf| {
        p.file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default()
            .to_string()
    };
    let Some(path) = files.iter().find(|p| stem(p) == id) else {
        let mut ids: Vec<String> = files.iter().map(stem).collect();
        ids.sort();
        ids.dedup();
        return Err(no_sequence("cad60", id, dir, &ids));
    };
    let display = display_path(dir, path);
    let skeleton = parse_skeleton(&read_bytes(path, &display)?, &display)?;
    if all_zero(skeleton.positions.as_slice().unwrap_or(&[])) {
        return Err(LoadError::Format {
            file: display,
            message: "every position is zero (no body tracked)".to_string(),
        });
    }
    let labels = read_labels(dir)?;
    let sequence = sequence(id, skeleton, labels.get(id), &display)?;
    Ok((sequence, display))
}

/// The sequence of recording `id`, with its label entry (checked against the frame count) if there is one.
fn sequence(
    id: &str,
    skeleton: Skeleton,
    entry: Option<&(LabelEntry, String)>,
    display: &str,
) -> Result<Sequence, LoadError> {
    if let Some((
        LabelEntry {
            frames: Some(stated),
            ..
        },
        label_file,
    )) = entry
    {
        if *stated != skeleton.positions.shape()[0] {
            return Err(LoadError::Format {
                file: display.to_string(),
                message: format!(
                    "{} frames, but {label_file} states {stated}",
                    skeleton.positions.shape()[0]
                ),
            });
        }
    }
    let (subject, label) = match entry {
        Some((e, _)) => (e.person, e.activity.clone()),
        None => (person_from_id(id).unwrap_or(0), None),
    };
    Ok(Sequence {
        id: id.to_string(),
        subject,
        label,
        layout: Layout::Cad60,
        frame_rate: FRAME_RATE,
        units: Units::Millimetres,
        positions: skeleton.positions,
        confidence: Some(skeleton.confidence),
        correct: None,
        repetition: None,
        movement: None,
    })
}

/// Loads every skeleton file below `dir` (the `cad60` folder), with labels and persons.
pub fn load(dir: &Path) -> Result<Dataset, LoadError> {
    require_dir(dir, "cad60", HOW_TO_GET)?;
    let files = find_files(dir, &is_skeleton_name)?;
    if files.is_empty() {
        return Err(LoadError::NotFound {
            dataset: "cad60".to_string(),
            path: dir.to_path_buf(),
            how_to_get: format!("no <10-digit id>.txt skeleton files; {HOW_TO_GET}"),
        });
    }
    let labels = read_labels(dir)?;
    // The same id twice (a copy left in another folder): keep the first by path, report the others.
    let mut by_id: BTreeMap<String, PathBuf> = BTreeMap::new();
    let mut skipped = Vec::new();
    for path in files {
        let id = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default()
            .to_string();
        if let Some(first) = by_id.get(&id) {
            skipped.push(Skip {
                file: display_path(dir, &path),
                reason: format!("duplicate of {}", display_path(dir, first)),
            });
        } else {
            by_id.insert(id, path);
        }
    }
    let work: Vec<(String, PathBuf)> = by_id.into_iter().collect();
    let parsed = parallel_map(&work, &|(_, path): &(String, PathBuf)| {
        let display = display_path(dir, path);
        read_bytes(path, &display).and_then(|bytes| parse_skeleton(&bytes, &display))
    });
    let mut sequences = Vec::with_capacity(work.len());
    for ((id, path), result) in work.iter().zip(parsed) {
        let skeleton = result?;
        let display = display_path(dir, path);
        if all_zero(skeleton.positions.as_slice().unwrap_or(&[])) {
            // The stated frame count is checked first, as for any other recording.
            sequence(id, skeleton, labels.get(id), &display)?;
            skipped.push(Skip {
                file: display,
                reason: "every position is zero (no body tracked)".to_string(),
            });
            continue;
        }
        sequences.push(sequence(id, skeleton, labels.get(id), &display)?);
    }
    for (id, (_, label_file)) in &labels {
        if !work.iter().any(|(loaded, _)| loaded == id) {
            skipped.push(Skip {
                file: label_file.clone(),
                reason: format!("sequence {id} is listed but its skeleton file {id}.txt is absent"),
            });
        }
    }
    Ok(Dataset {
        name: "cad60".to_string(),
        sequences,
        skipped,
    })
}
