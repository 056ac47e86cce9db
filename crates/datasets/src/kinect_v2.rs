//! The Kinect v2 body CSV (the KIMORE raw layout): 25 joints in `JointType` order 0-24
//! ([`Layout::KinectV2`]), metres, 30 Hz.
//!
//! One frame a line, 100 comma-separated values and a trailing comma: 25 joints x (x, y, z, tracking state),
//! the state 0 not tracked, 1 inferred, 2 tracked (kept as confidence `state / 2`). Lines before the body is
//! found are empty and skipped. Every `*.csv` below the folder is read, except KIMORE's companion files
//! whose names start with `JointOrientation` or `TimeStamp`. The sequence id is the path below the folder
//! without `.csv`; the subject is taken from a path component `..._ID<n>` (KIMORE's `E_ID12`) or is 0, and
//! the label from a component `Es1`..`Es5` (KIMORE's exercises), if any.

use std::path::Path;

use features::layout::Layout;
use ndarray::{Array2, Array3};

use super::text::{comma_fields, excerpt, number, numbered_lines, read_bytes, to_str};
use super::{display_path, find_files, require_dir, Dataset, LoadError, Sequence, Units};

/// Where to get Kinect v2 body CSVs.
pub const HOW_TO_GET: &str = "put Kinect v2 body CSVs (e.g. KIMORE's Raw/JointPosition*.csv, https://vrai.dii.univpm.it/content/kimore-dataset) under $SOM_DATASETS/kinect-v2/";

/// Frames per second.
pub const FRAME_RATE: f64 = 30.0;

/// Joints per frame.
pub const JOINTS: usize = 25;

/// Parses one body CSV: positions `(frames, 25, 3)` in metres and confidence `(frames, 25)`.
pub fn parse_body_csv(bytes: &[u8], file: &str) -> Result<(Array3<f64>, Array2<f64>), LoadError> {
    let text = to_str(bytes, file)?;
    let mut positions = Vec::new();
    let mut confidence = Vec::new();
    let mut frames = 0;
    for (line_number, line) in numbered_lines(text) {
        let trimmed = line.trim();
        if trimmed.is_empty() || trimmed.chars().all(|c| c == ',') {
            continue;
        }
        let fields = comma_fields(trimmed);
        if fields.len() != 4 * JOINTS {
            return Err(LoadError::Shape {
                file: file.to_string(),
                line: line_number,
                expected: "100 comma-separated values (25 joints x x, y, z, state)".to_string(),
                got: fields.len().to_string(),
            });
        }
        for joint in 0..JOINTS {
            for axis in 0..3 {
                let column = 4 * joint + axis;
                positions.push(number(fields[column], file, line_number, column + 1)?);
            }
            let column = 4 * joint + 3;
            let state = number(fields[column], file, line_number, column + 1)?;
            if !(state == 0.0 || state == 1.0 || state == 2.0) {
                return Err(LoadError::Parse {
                    file: file.to_string(),
                    line: line_number,
                    column: column + 1,
                    expected: "a tracking state 0, 1 or 2".to_string(),
                    got: excerpt(fields[column]),
                });
            }
            confidence.push(state / 2.0);
        }
        frames += 1;
    }
    if frames == 0 {
        return Err(LoadError::Format {
            file: file.to_string(),
            message: "no body frames (empty file or only empty lines)".to_string(),
        });
    }
    let shape_error = |e: ndarray::ShapeError| LoadError::Format {
        file: file.to_string(),
        message: e.to_string(),
    };
    Ok((
        Array3::from_shape_vec((frames, JOINTS, 3), positions).map_err(shape_error)?,
        Array2::from_shape_vec((frames, JOINTS), confidence).map_err(shape_error)?,
    ))
}

fn is_body_csv(name: &str) -> bool {
    name.to_ascii_lowercase().ends_with(".csv")
        && !name.starts_with("JointOrientation")
        && !name.starts_with("TimeStamp")
}

fn subject_from(relative: &Path) -> u32 {
    relative
        .components()
        .filter_map(|c| c.as_os_str().to_str())
        .find_map(|part| {
            let at = part.rfind("ID")?;
            part[at + 2..].parse::<u32>().ok()
        })
        .unwrap_or(0)
}

fn label_from(relative: &Path) -> Option<String> {
    relative
        .components()
        .filter_map(|c| c.as_os_str().to_str())
        .find(|part| {
            part.strip_prefix("Es")
                .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
        })
        .map(str::to_string)
}

/// Loads every body CSV below `dir` (the `kinect-v2` folder).
pub fn load(dir: &Path) -> Result<Dataset, LoadError> {
    require_dir(dir, "kinect-v2", HOW_TO_GET)?;
    let files = find_files(dir, &is_body_csv)?;
    if files.is_empty() {
        return Err(LoadError::NotFound {
            dataset: "kinect-v2".to_string(),
            path: dir.to_path_buf(),
            how_to_get: format!("no body .csv files; {HOW_TO_GET}"),
        });
    }
    let mut sequences = Vec::new();
    for path in files {
        let display = display_path(dir, &path);
        let (positions, confidence) = parse_body_csv(&read_bytes(&path, &display)?, &display)?;
        let relative = path.strip_prefix(dir).unwrap_or(&path);
        let id = relative
            .with_extension("")
            .to_string_lossy()
            .replace('\\', "/");
        sequences.push(Sequence {
            id,
            subject: subject_from(relative),
            label: label_from(relative),
            layout: Layout::KinectV2,
            frame_rate: FRAME_RATE,
            units: Units::Metres,
            positions,
            confidence: Some(confidence),
            correct: None,
            repetition: None,
            movement: None,
        });
    }
    sequences.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(Dataset {
        name: "kinect-v2".to_string(),
        sequences,
        skipped: Vec::new(),
    })
}
