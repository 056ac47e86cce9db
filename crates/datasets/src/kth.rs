//! KTH human actions (Schuldt, Laptev, Caputo 2004): 25 persons x 6 actions x 4 scenarios, 160x120
//! grayscale at 25 fps.
//!
//! The release is AVI video (`personPP_ACTION_dD_uncomp.avi`); this loader reads folders of extracted frames
//! `personPP_ACTION_dD/NNNN.png` (grayscale or colour, converted to luma), anywhere below the folder, frame
//! numbers from 1 as `ffmpeg -i X.avi X/%04d.png` writes them. If `00sequences.txt` is present, each video
//! is cut into its listed segments (`person01_boxing_d1  frames  1-95, 96-185, ...`; 2391 in the release),
//! with ids `personPP_ACTION_dD_K` (K from 1); a segment whose frames are not all extracted is skipped and
//! reported. Without it, each folder is one sequence. Standard protocol: persons [`TEST_PERSONS`] test,
//! the other 16 train.

use std::collections::BTreeMap;
use std::path::Path;

use ndarray::Axis;

use super::images::{has_frames, read_frames};
use super::text::{excerpt, integer, numbered_lines, read_bytes, to_str, two_digits};
use super::{
    display_path, find_dirs, find_files, require_dir, ImageDataset, ImageSequence, LoadError, Skip,
};

/// Where to get KTH.
pub const HOW_TO_GET: &str = "download the six KTH action zips and 00sequences.txt from https://www.csc.kth.se/cvap/actions/, extract frames with `ffmpeg -i personPP_ACTION_dD_uncomp.avi personPP_ACTION_dD/%04d.png`, under $SOM_DATASETS/kth/";

/// Frames per second.
pub const FRAME_RATE: f64 = 25.0;

/// The six actions.
pub const ACTIONS: [&str; 6] = [
    "boxing",
    "handclapping",
    "handwaving",
    "jogging",
    "running",
    "walking",
];

/// The standard test persons.
pub const TEST_PERSONS: [u32; 9] = [2, 3, 5, 6, 7, 8, 9, 10, 22];

/// Person, action and scenario of `personPP_ACTION_dD` (with or without `_uncomp`).
pub fn parse_name(name: &str) -> Option<(u32, &str, u32)> {
    let name = name.strip_suffix("_uncomp").unwrap_or(name);
    let parts: Vec<&str> = name.split('_').collect();
    let [person, action, scenario] = parts.as_slice() else {
        return None;
    };
    let person = person.strip_prefix("person")?.parse::<u32>().ok()?;
    let action = ACTIONS.iter().find(|a| **a == *action)?;
    Some((person, action, two_digits(scenario, 'd')?))
}

/// Parses `00sequences.txt`: for each video name, its inclusive frame ranges. Lines that do not start with
/// a `personPP_ACTION_dD` name (the file's prose) are ignored.
pub fn parse_sequences(
    bytes: &[u8],
    file: &str,
) -> Result<BTreeMap<String, Vec<(u64, u64)>>, LoadError> {
    let text = to_str(bytes, file)?;
    let mut out = BTreeMap::new();
    for (line_number, line) in numbered_lines(text) {
        let mut tokens = line.split_whitespace();
        let Some(name) = tokens.next() else { continue };
        if parse_name(name).is_none() {
            continue;
        }
        let rest: String = tokens
            .filter(|t| *t != "frames")
            .collect::<Vec<_>>()
            .join("");
        let mut ranges = Vec::new();
        for (index, range) in rest.split(',').filter(|r| !r.is_empty()).enumerate() {
            let bad = || LoadError::Parse {
                file: file.to_string(),
                line: line_number,
                column: index + 2,
                expected: "a frame range 'start-end'".to_string(),
                got: excerpt(range),
            };
            let (start, end) = range.split_once('-').ok_or_else(bad)?;
            let start = integer(start, file, line_number, index + 2).map_err(|_| bad())?;
            let end = integer(end, file, line_number, index + 2).map_err(|_| bad())?;
            if end < start {
                return Err(bad());
            }
            ranges.push((start, end));
        }
        if ranges.is_empty() {
            return Err(LoadError::Shape {
                file: file.to_string(),
                line: line_number,
                expected: "frame ranges after the name".to_string(),
                got: "none".to_string(),
            });
        }
        out.insert(name.to_string(), ranges);
    }
    Ok(out)
}

/// Loads every frame folder below `dir` (the `kth` folder), cut by `00sequences.txt` if present.
pub fn load(dir: &Path) -> Result<ImageDataset, LoadError> {
    require_dir(dir, "kth", HOW_TO_GET)?;
    let ranges = match find_files(dir, &|name| name == "00sequences.txt")?.first() {
        Some(path) => {
            let display = display_path(dir, path);
            parse_sequences(&read_bytes(path, &display)?, &display)?
        }
        None => BTreeMap::new(),
    };
    let mut sequences = Vec::new();
    let mut skipped = Vec::new();
    let mut seen = BTreeMap::new();
    for folder in find_dirs(dir)? {
        let Some(name) = folder.file_name().and_then(|n| n.to_str()) else {
            continue;
        };
        let Some((person, action, scenario)) = parse_name(name) else {
            continue;
        };
        if !has_frames(&folder) {
            continue;
        }
        let display = display_path(dir, &folder);
        if let Some(first) = seen.get(name) {
            skipped.push(Skip {
                file: display,
                reason: format!("duplicate of {first}"),
            });
            continue;
        }
        seen.insert(name.to_string(), display.clone());
        let (frames, numbers) = read_frames(dir, &folder, false)?;
        let make = |id: String, frames| ImageSequence {
            id,
            subject: person,
            label: action.to_string(),
            take: Some(scenario),
            frame_rate: FRAME_RATE,
            frames,
        };
        let Some(segments) = ranges.get(name) else {
            sequences.push(make(name.to_string(), frames));
            continue;
        };
        for (index, &(start, end)) in segments.iter().enumerate() {
            let rows: Vec<usize> = numbers
                .iter()
                .enumerate()
                .filter(|(_, &n)| (start..=end).contains(&u64::from(n)))
                .map(|(row, _)| row)
                .collect();
            let wanted = end - start + 1;
            if rows.len() as u64 != wanted {
                skipped.push(Skip {
                    file: format!("{display} (frames {start}-{end})"),
                    reason: format!("{} of {wanted} frames extracted", rows.len()),
                });
                continue;
            }
            sequences.push(make(
                format!("{name}_{}", index + 1),
                frames.select(Axis(0), &rows),
            ));
        }
    }
    if sequences.is_empty() && skipped.is_empty() {
        return Err(LoadError::NotFound {
            dataset: "kth".to_string(),
            path: dir.to_path_buf(),
            how_to_get: format!("no personPP_ACTION_dD/NNNN.png frame folders; {HOW_TO_GET}"),
        });
    }
    sequences.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(ImageDataset {
        name: "kth".to_string(),
        sequences,
        skipped,
    })
}
