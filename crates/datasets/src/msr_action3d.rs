//! MSR Action3D (Li, Zhang, Liu 2010): 20 actions x 10 subjects x 2-3 executions, 20 joints (its own order,
//! [`Layout::MsrAction3d`]), metres, 15 Hz.
//!
//! Files `aAA_sSS_eEE_skeleton3D.txt` anywhere below the folder: whitespace-separated, 4 numbers a line
//! (x, y, z, confidence), 20 consecutive lines one frame. Some official sequences are all zeros: they are
//! skipped and reported. Standard protocol: action sets [`ACTION_SETS`], cross-subject (odd subjects
//! train, even test).

use std::path::Path;

use features::layout::Layout;
use ndarray::{Array2, Array3};

use super::text::{number, numbered_lines, read_bytes, to_str, two_digits};
use super::{
    all_zero, display_path, find_files, require_dir, Dataset, LoadError, Sequence, Skip, Units,
};

/// Where to get MSR Action3D.
pub const HOW_TO_GET: &str = "request MSR Action3D (skeleton3D files) from Microsoft Research (Wanqing Li's page, https://sites.google.com/view/wanqingli/data-sets/msr-action3d) and put the aAA_sSS_eEE_skeleton3D.txt files under $SOM_DATASETS/msr-action3d/";

/// Frames per second (the dataset's nominal rate).
pub const FRAME_RATE: f64 = 15.0;

/// Joints per frame.
pub const JOINTS: usize = 20;

/// The 20 actions a01..a20.
pub const ACTIONS: [&str; 20] = [
    "high arm wave",
    "horizontal arm wave",
    "hammer",
    "hand catch",
    "forward punch",
    "high throw",
    "draw x",
    "draw tick",
    "draw circle",
    "hand clap",
    "two hand wave",
    "side boxing",
    "bend",
    "forward kick",
    "side kick",
    "jogging",
    "tennis swing",
    "tennis serve",
    "golf swing",
    "pick up & throw",
];

/// The standard action sets AS1, AS2, AS3 (action numbers from 1).
pub const ACTION_SETS: [[u32; 8]; 3] = [
    [2, 3, 5, 6, 10, 13, 18, 20],
    [1, 4, 7, 8, 9, 11, 12, 14],
    [6, 14, 15, 16, 17, 18, 19, 20],
];

/// Action, subject and execution of an official file name.
pub fn parse_file_name(name: &str) -> Option<(u32, u32, u32)> {
    let stem = name.strip_suffix("_skeleton3D.txt")?;
    let parts: Vec<&str> = stem.split('_').collect();
    match parts.as_slice() {
        [a, s, e] => Some((
            two_digits(a, 'a')?,
            two_digits(s, 's')?,
            two_digits(e, 'e')?,
        )),
        _ => None,
    }
}

/// Parses one skeleton file: positions `(frames, 20, 3)` in metres and confidence `(frames, 20)`.
pub fn parse_skeleton(bytes: &[u8], file: &str) -> Result<(Array3<f64>, Array2<f64>), LoadError> {
    let text = to_str(bytes, file)?;
    let mut positions = Vec::new();
    let mut confidence = Vec::new();
    let mut last_line = 0;
    for (line_number, line) in numbered_lines(text) {
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.is_empty() {
            continue;
        }
        if fields.len() != 4 {
            return Err(LoadError::Shape {
                file: file.to_string(),
                line: line_number,
                expected: "4 whitespace-separated values (x y z confidence)".to_string(),
                got: fields.len().to_string(),
            });
        }
        for (index, field) in fields.iter().enumerate().take(3) {
            positions.push(number(field, file, line_number, index + 1)?);
        }
        let value = number(fields[3], file, line_number, 4)?;
        if !(0.0..=1.0).contains(&value) {
            return Err(LoadError::Parse {
                file: file.to_string(),
                line: line_number,
                column: 4,
                expected: "a confidence in [0, 1]".to_string(),
                got: fields[3].to_string(),
            });
        }
        confidence.push(value);
        last_line = line_number;
    }
    let joints_read = confidence.len();
    if joints_read == 0 {
        return Err(LoadError::Format {
            file: file.to_string(),
            message: "empty file: expected lines of x y z confidence".to_string(),
        });
    }
    if joints_read % JOINTS != 0 {
        return Err(LoadError::Shape {
            file: file.to_string(),
            line: last_line,
            expected: format!("a multiple of {JOINTS} joint lines (one frame = {JOINTS} lines)"),
            got: format!(
                "{joints_read} lines, truncated in frame {}",
                joints_read / JOINTS + 1
            ),
        });
    }
    let frames = joints_read / JOINTS;
    let shape_error = |e: ndarray::ShapeError| LoadError::Format {
        file: file.to_string(),
        message: e.to_string(),
    };
    Ok((
        Array3::from_shape_vec((frames, JOINTS, 3), positions).map_err(shape_error)?,
        Array2::from_shape_vec((frames, JOINTS), confidence).map_err(shape_error)?,
    ))
}

/// Loads every `aAA_sSS_eEE_skeleton3D.txt` below `dir`; all-zero sequences are skipped and reported.
pub fn load(dir: &Path) -> Result<Dataset, LoadError> {
    require_dir(dir, "msr-action3d", HOW_TO_GET)?;
    let files = find_files(dir, &|name| parse_file_name(name).is_some())?;
    if files.is_empty() {
        return Err(LoadError::NotFound {
            dataset: "msr-action3d".to_string(),
            path: dir.to_path_buf(),
            how_to_get: format!("no aAA_sSS_eEE_skeleton3D.txt files; {HOW_TO_GET}"),
        });
    }
    let mut sequences: Vec<Sequence> = Vec::new();
    let mut skipped = Vec::new();
    for path in files {
        let display = display_path(dir, &path);
        let Some((action, subject, execution)) = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(parse_file_name)
        else {
            continue;
        };
        let id = format!("a{action:02}_s{subject:02}_e{execution:02}");
        if sequences.iter().any(|s| s.id == id) {
            skipped.push(Skip {
                file: display,
                reason: format!("duplicate of sequence {id}"),
            });
            continue;
        }
        let (positions, confidence) = parse_skeleton(&read_bytes(&path, &display)?, &display)?;
        if all_zero(positions.as_slice().unwrap_or(&[])) {
            skipped.push(Skip {
                file: display,
                reason: "every position is zero (an empty official sequence)".to_string(),
            });
            continue;
        }
        let label = usize::try_from(action)
            .ok()
            .and_then(|a| a.checked_sub(1))
            .and_then(|a| ACTIONS.get(a))
            .map_or_else(|| format!("a{action:02}"), |name| name.to_string());
        sequences.push(Sequence {
            id,
            subject,
            label: Some(label),
            layout: Layout::MsrAction3d,
            frame_rate: FRAME_RATE,
            units: Units::Metres,
            positions,
            confidence: Some(confidence),
            correct: None,
            repetition: Some(execution),
            movement: None,
        });
    }
    sequences.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(Dataset {
        name: "msr-action3d".to_string(),
        sequences,
        skipped,
    })
}
