//! UTKinect-Action3D (Xia, Chen, Aggarwal 2012): 10 subjects x 2 takes, each take holding all 10 actions,
//! 20 joints in Kinect SDK v1 order ([`Layout::KinectV1`]), metres.
//!
//! # Files
//! - `joints/joints_sSS_eEE.txt`: a line per frame, the frame id then 20 joints x (x, y, z). Frame ids are
//!   not contiguous (the skeleton stream drops frames); a line repeating the previous id is dropped (the
//!   first is kept).
//! - `actionLabel.txt`: blocks of a `sSS_eEE` line and 10 lines `action: start end` (inclusive frame ids).
//!   A segment `NaN NaN` is missing in the release: it is skipped and reported, as is a segment with no
//!   frame in its range.
//!
//! Each labelled segment becomes one [`Sequence`] with id `sSS_eEE_<action>`, the take as `repetition`.
//! Frame rate 30 Hz: the ids count frames of the 30 Hz video; gaps are not filled.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use features::layout::Layout;
use ndarray::Array3;

use super::text::{excerpt, integer, number, numbered_lines, read_bytes, to_str, two_digits};
use super::{display_path, find_files, require_dir, Dataset, LoadError, Sequence, Skip, Units};

/// Where to get UTKinect-Action3D.
pub const HOW_TO_GET: &str = "download UTKinect-Action3D (joints.zip and actionLabel.txt) from https://cvrc.ece.utexas.edu/KinectDatasets/HOJ3D.html and unpack it under $SOM_DATASETS/utkinect/";

/// Nominal frames per second.
pub const FRAME_RATE: f64 = 30.0;

/// Joints per frame.
pub const JOINTS: usize = 20;

/// The 10 actions in the label file's order.
pub const ACTIONS: [&str; 10] = [
    "walk",
    "sitDown",
    "standUp",
    "pickUp",
    "carry",
    "throw",
    "push",
    "pull",
    "waveHands",
    "clapHands",
];

/// One parsed joints file: frame ids (increasing, duplicates dropped) and positions `(frames, 20, 3)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Joints {
    /// The frame id of each row.
    pub frame_ids: Vec<u64>,
    /// Positions, metres.
    pub positions: Array3<f64>,
}

/// A segment of a take: `None` where the label file says `NaN NaN`.
pub type Segment = Option<(u64, u64)>;

/// Parses a joints file.
pub fn parse_joints(bytes: &[u8], file: &str) -> Result<Joints, LoadError> {
    let text = to_str(bytes, file)?;
    let mut frame_ids: Vec<u64> = Vec::new();
    let mut values = Vec::new();
    for (line_number, line) in numbered_lines(text) {
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.is_empty() {
            continue;
        }
        if fields.len() != 1 + 3 * JOINTS {
            return Err(LoadError::Shape {
                file: file.to_string(),
                line: line_number,
                expected: "61 whitespace-separated values (frame id, 20 joints x 3)".to_string(),
                got: fields.len().to_string(),
            });
        }
        let id = integer(fields[0], file, line_number, 1)?;
        if let Some(&last) = frame_ids.last() {
            if id == last {
                continue;
            }
            if id < last {
                return Err(LoadError::Parse {
                    file: file.to_string(),
                    line: line_number,
                    column: 1,
                    expected: format!("a frame id of at least {last}"),
                    got: excerpt(fields[0]),
                });
            }
        }
        for (index, field) in fields.iter().enumerate().skip(1) {
            values.push(number(field, file, line_number, index + 1)?);
        }
        frame_ids.push(id);
    }
    if frame_ids.is_empty() {
        return Err(LoadError::Format {
            file: file.to_string(),
            message: "empty file: expected lines of a frame id and 60 numbers".to_string(),
        });
    }
    let positions = Array3::from_shape_vec((frame_ids.len(), JOINTS, 3), values).map_err(|e| {
        LoadError::Format {
            file: file.to_string(),
            message: e.to_string(),
        }
    })?;
    Ok(Joints {
        frame_ids,
        positions,
    })
}

/// Parses `actionLabel.txt`: for each take `sSS_eEE`, its segments by action name, in file order.
pub fn parse_labels(
    bytes: &[u8],
    file: &str,
) -> Result<BTreeMap<String, Vec<(String, Segment)>>, LoadError> {
    let text = to_str(bytes, file)?;
    let mut takes: BTreeMap<String, Vec<(String, Segment)>> = BTreeMap::new();
    let mut current: Option<String> = None;
    for (line_number, line) in numbered_lines(text) {
        let trimmed = line.trim();
        if trimmed.is_empty() {
            continue;
        }
        let Some((action, range)) = trimmed.split_once(':') else {
            if take_key(trimmed).is_none() {
                return Err(LoadError::Parse {
                    file: file.to_string(),
                    line: line_number,
                    column: 1,
                    expected: "a take 'sSS_eEE' or 'action: start end'".to_string(),
                    got: excerpt(trimmed),
                });
            }
            if takes.contains_key(trimmed) {
                return Err(LoadError::Parse {
                    file: file.to_string(),
                    line: line_number,
                    column: 1,
                    expected: "a take not listed before".to_string(),
                    got: excerpt(trimmed),
                });
            }
            takes.insert(trimmed.to_string(), Vec::new());
            current = Some(trimmed.to_string());
            continue;
        };
        let Some(take) = current.as_ref().and_then(|t| takes.get_mut(t)) else {
            return Err(LoadError::Parse {
                file: file.to_string(),
                line: line_number,
                column: 1,
                expected: "a take line 'sSS_eEE' before the first action".to_string(),
                got: excerpt(trimmed),
            });
        };
        let bounds: Vec<&str> = range.split_whitespace().collect();
        if bounds.len() != 2 {
            return Err(LoadError::Shape {
                file: file.to_string(),
                line: line_number,
                expected: "'action: start end'".to_string(),
                got: format!("{} values after ':'", bounds.len()),
            });
        }
        let segment = if bounds.iter().all(|b| b.eq_ignore_ascii_case("nan")) {
            None
        } else {
            let start = integer(bounds[0], file, line_number, 2)?;
            let end = integer(bounds[1], file, line_number, 3)?;
            if end < start {
                return Err(LoadError::Parse {
                    file: file.to_string(),
                    line: line_number,
                    column: 3,
                    expected: format!("an end frame of at least {start}"),
                    got: excerpt(bounds[1]),
                });
            }
            Some((start, end))
        };
        let action = action.trim();
        if take.iter().any(|(listed, _)| listed == action) {
            return Err(LoadError::Parse {
                file: file.to_string(),
                line: line_number,
                column: 1,
                expected: "each action once per take (this one is on an earlier line too)"
                    .to_string(),
                got: excerpt(action),
            });
        }
        take.push((action.to_string(), segment));
    }
    if takes.is_empty() {
        return Err(LoadError::Format {
            file: file.to_string(),
            message: "no takes: expected 'sSS_eEE' lines followed by 'action: start end'"
                .to_string(),
        });
    }
    Ok(takes)
}

/// Subject and take of `sSS_eEE`.
pub fn take_key(text: &str) -> Option<(u32, u32)> {
    let (s, e) = text.split_once('_')?;
    Some((two_digits(s, 's')?, two_digits(e, 'e')?))
}

/// Loads every labelled segment below `dir` (the `utkinect` folder).
pub fn load(dir: &Path) -> Result<Dataset, LoadError> {
    require_dir(dir, "utkinect", HOW_TO_GET)?;
    let label_files = find_files(dir, &|name| name == "actionLabel.txt")?;
    let Some(label_path) = label_files.first() else {
        return Err(LoadError::NotFound {
            dataset: "utkinect".to_string(),
            path: dir.join("actionLabel.txt"),
            how_to_get: HOW_TO_GET.to_string(),
        });
    };
    let label_display = display_path(dir, label_path);
    let labels = parse_labels(&read_bytes(label_path, &label_display)?, &label_display)?;
    let mut joint_files: BTreeMap<String, PathBuf> = BTreeMap::new();
    let mut skipped = Vec::new();
    for path in find_files(dir, &|name| {
        name.strip_prefix("joints_")
            .and_then(|n| n.strip_suffix(".txt"))
            .and_then(take_key)
            .is_some()
    })? {
        let take = path
            .file_stem()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_prefix("joints_"))
            .unwrap_or_default()
            .to_string();
        if let Some(first) = joint_files.get(&take) {
            skipped.push(Skip {
                file: display_path(dir, &path),
                reason: format!("duplicate of {}", display_path(dir, first)),
            });
        } else {
            joint_files.insert(take, path);
        }
    }
    for (take, path) in &joint_files {
        if !labels.contains_key(take) {
            skipped.push(Skip {
                file: display_path(dir, path),
                reason: format!("take {take} has no block in {label_display}"),
            });
        }
    }
    let mut sequences = Vec::new();
    for (take, segments) in &labels {
        let Some((subject, take_number)) = take_key(take) else {
            continue;
        };
        let Some(path) = joint_files.get(take) else {
            skipped.push(Skip {
                file: label_display.clone(),
                reason: format!("take {take} is labelled but joints_{take}.txt is absent"),
            });
            continue;
        };
        let display = display_path(dir, path);
        let joints = parse_joints(&read_bytes(path, &display)?, &display)?;
        for (action, segment) in segments {
            let Some((start, end)) = *segment else {
                skipped.push(Skip {
                    file: format!("{display} ({action})"),
                    reason: "segment is NaN NaN in the label file".to_string(),
                });
                continue;
            };
            let rows: Vec<usize> = joints
                .frame_ids
                .iter()
                .enumerate()
                .filter(|(_, &id)| (start..=end).contains(&id))
                .map(|(row, _)| row)
                .collect();
            if rows.is_empty() {
                skipped.push(Skip {
                    file: format!("{display} ({action})"),
                    reason: format!("no skeleton frame with an id in {start}..={end}"),
                });
                continue;
            }
            let positions = joints.positions.select(ndarray::Axis(0), &rows);
            sequences.push(Sequence {
                id: format!("{take}_{action}"),
                subject,
                label: Some(action.clone()),
                layout: Layout::KinectV1,
                frame_rate: FRAME_RATE,
                units: Units::Metres,
                positions,
                confidence: None,
                correct: None,
                repetition: Some(take_number),
                movement: None,
            });
        }
    }
    sequences.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(Dataset {
        name: "utkinect".to_string(),
        sequences,
        skipped,
    })
}
