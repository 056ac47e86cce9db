//! Weizmann actions (Gorelick, Blank, Shechtman, Irani, Basri 2007): 9 persons x 10 actions (93 sequences:
//! one person has two takes of run, skip and walk), 180x144 foreground masks.
//!
//! # Files
//! - The official `classification_masks.mat` (MAT v5, read by [`super::mat5`]): struct variables
//!   `aligned_masks` and `original_masks`, one field per `<person>_<action>` sequence, each a logical
//!   `height x width x frames` array. [`load`] takes `original_masks` (the full 180x144 frames) when present,
//!   else `aligned_masks`, else the first struct variable; [`load_mat`] chooses.
//! - Or a folder of PNG masks per sequence, `<person>_<action>/NNNN.png`, anywhere below the folder (a
//!   sequence already read from the `.mat` file is reported and skipped).
//!
//! Masks are returned as 0/1 bytes `(frames, height, width)`. Frame rate 50 Hz (the dataset page:
//! "deinterlaced 50 fps"). Standard protocol: the first 28 frames, leave one person out.

use std::path::Path;

use ndarray::Array3;

use super::images::{has_frames, read_frames};
use super::mat5::{self, Data, Value};
use super::text::read_bytes;
use super::{
    display_path, find_dirs, find_files, require_dir, ImageDataset, ImageSequence, LoadError, Skip,
};

/// Where to get Weizmann.
pub const HOW_TO_GET: &str = "download classification_masks.mat from the Weizmann 'Actions as Space-Time Shapes' page (https://www.wisdom.weizmann.ac.il/~vision/SpaceTimeActions.html) into $SOM_DATASETS/weizmann/";

/// Frames per second.
pub const FRAME_RATE: f64 = 50.0;

/// The nine persons, numbered 1-9 in this order.
pub const PERSONS: [&str; 9] = [
    "daria", "denis", "eli", "ido", "ira", "lena", "lyova", "moshe", "shahar",
];

/// The ten actions.
pub const ACTIONS: [&str; 10] = [
    "bend", "jack", "jump", "pjump", "run", "side", "skip", "walk", "wave1", "wave2",
];

/// Person number, action and take of `<person>_<action>` (`lena_run2` -> `(6, "run", Some(2))`).
/// A person outside [`PERSONS`] or an unknown action gives `None` (the caller reports a skip).
pub fn parse_name(name: &str) -> Option<(u32, &'static str, Option<u32>)> {
    let (person, action) = name.split_once('_')?;
    let subject = PERSONS
        .iter()
        .position(|p| p.eq_ignore_ascii_case(person))? as u32
        + 1;
    let action = action.to_ascii_lowercase();
    if let Some(known) = ACTIONS.iter().find(|a| **a == action) {
        return Some((subject, known, None));
    }
    let digits = action.trim_start_matches(|c: char| c.is_ascii_alphabetic());
    let stem = &action[..action.len() - digits.len()];
    let take = digits.parse::<u32>().ok()?;
    let known = ACTIONS.iter().find(|a| **a == stem)?;
    Some((subject, known, Some(take)))
}

/// Converts a MATLAB `height x width x frames` array (column-major) to `(frames, height, width)` 0/1 bytes.
pub fn mask_frames(dims: &[usize], data: &Data) -> Option<Array3<u8>> {
    let (height, width, frames) = match dims {
        [h, w] => (*h, *w, 1),
        [h, w, f] => (*h, *w, *f),
        _ => return None,
    };
    if height.checked_mul(width)?.checked_mul(frames)? != data.len() {
        return None;
    }
    let value = |index: usize| -> u8 {
        match data {
            Data::Bytes(v) => u8::from(v.get(index).is_some_and(|&b| b != 0)),
            Data::Float(v) => u8::from(v.get(index).is_some_and(|&b| b != 0.0)),
        }
    };
    Some(Array3::from_shape_fn(
        (frames, height, width),
        |(f, i, j)| value(i + height * j + height * width * f),
    ))
}

/// Loads the mask sequences of struct variable `variable` of a MAT file (`None`: the default choice
/// described in the module documentation). `dir` names the file in messages.
pub fn load_mat(
    dir: &Path,
    path: &Path,
    variable: Option<&str>,
) -> Result<ImageDataset, LoadError> {
    let display = display_path(dir, path);
    let variables = mat5::parse(&read_bytes(path, &display)?, &display)?;
    let is_struct = |v: &&mat5::Variable| matches!(v.value, Value::Struct { .. });
    let chosen = match variable {
        Some(name) => variables.iter().find(|v| v.name == name),
        None => ["original_masks", "aligned_masks"]
            .iter()
            .find_map(|name| variables.iter().filter(is_struct).find(|v| v.name == *name))
            .or_else(|| variables.iter().find(is_struct)),
    };
    let Some(chosen) = chosen else {
        return Err(LoadError::Format {
            file: display,
            message: format!(
                "no struct variable {}(variables: {})",
                variable.map(|v| format!("'{v}' ")).unwrap_or_default(),
                variables
                    .iter()
                    .map(|v| v.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    };
    let Value::Struct { fields, values, .. } = &chosen.value else {
        return Err(LoadError::Format {
            file: display,
            message: format!("variable '{}' is not a struct", chosen.name),
        });
    };
    let mut sequences = Vec::new();
    let mut skipped = Vec::new();
    // Element 0 of the struct: `values[field]`.
    for (field, value) in fields.iter().zip(values.iter()) {
        let where_ = format!("{display} ({}.{field})", chosen.name);
        let Some((subject, action, take)) = parse_name(field) else {
            skipped.push(Skip {
                file: where_,
                reason: "field name is not <person>_<action> of a known person and action"
                    .to_string(),
            });
            continue;
        };
        let frames = match value {
            Value::Array { dims, data, .. } => mask_frames(dims, data),
            _ => None,
        };
        let Some(frames) = frames else {
            skipped.push(Skip {
                file: where_,
                reason: "not a height x width x frames numeric or logical array".to_string(),
            });
            continue;
        };
        sequences.push(ImageSequence {
            id: field.clone(),
            subject,
            label: action.to_string(),
            take,
            frame_rate: FRAME_RATE,
            frames,
        });
    }
    sequences.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(ImageDataset {
        name: "weizmann".to_string(),
        sequences,
        skipped,
    })
}

/// Loads `classification_masks.mat` and PNG mask folders below `dir` (the `weizmann` folder).
pub fn load(dir: &Path) -> Result<ImageDataset, LoadError> {
    require_dir(dir, "weizmann", HOW_TO_GET)?;
    let mut dataset = match find_files(dir, &|name| name == "classification_masks.mat")?.first() {
        Some(path) => load_mat(dir, path, None)?,
        None => ImageDataset {
            name: "weizmann".to_string(),
            sequences: Vec::new(),
            skipped: Vec::new(),
        },
    };
    for folder in find_dirs(dir)? {
        let Some(name) = folder.file_name().and_then(|n| n.to_str()) else {
            continue;
        };
        let Some((subject, action, take)) = parse_name(name) else {
            continue;
        };
        if !has_frames(&folder) {
            continue;
        }
        let display = display_path(dir, &folder);
        if dataset.sequences.iter().any(|s| s.id == name) {
            dataset.skipped.push(Skip {
                file: display,
                reason: format!("sequence {name} was already loaded"),
            });
            continue;
        }
        let (frames, _) = read_frames(dir, &folder, true)?;
        dataset.sequences.push(ImageSequence {
            id: name.to_string(),
            subject,
            label: action.to_string(),
            take,
            frame_rate: FRAME_RATE,
            frames,
        });
    }
    if dataset.sequences.is_empty() && dataset.skipped.is_empty() {
        return Err(LoadError::NotFound {
            dataset: "weizmann".to_string(),
            path: dir.to_path_buf(),
            how_to_get: format!(
                "no classification_masks.mat or <person>_<action>/NNNN.png folders; {HOW_TO_GET}"
            ),
        });
    }
    dataset.sequences.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(dataset)
}
