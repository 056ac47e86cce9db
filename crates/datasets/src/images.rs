//! Folders of numbered PNG frames (`0001.png`, `0002.png`, ...), shared by the Weizmann and KTH loaders.

use std::path::Path;

use ndarray::Array3;

use super::{display_path, LoadError};

/// The frame number of a file named `NNNN.png` (digits only).
pub(crate) fn frame_number(name: &str) -> Option<u32> {
    let stem = name
        .strip_suffix(".png")
        .or_else(|| name.strip_suffix(".PNG"))?;
    if stem.is_empty() || !stem.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    stem.parse().ok()
}

/// True if `folder` directly holds at least one `NNNN.png`.
pub(crate) fn has_frames(folder: &Path) -> bool {
    std::fs::read_dir(folder).is_ok_and(|entries| {
        entries
            .flatten()
            .any(|entry| entry.file_name().to_str().and_then(frame_number).is_some())
    })
}

/// Reads the numbered PNGs directly in `folder`, in frame-number order, as grayscale
/// `(frames, height, width)` with their numbers. `binary` maps every nonzero pixel to 1 (masks).
/// Frames of different sizes, undecodable files, or the same number twice are errors; `dir` is the
/// dataset folder, used to name files.
pub(crate) fn read_frames(
    dir: &Path,
    folder: &Path,
    binary: bool,
) -> Result<(Array3<u8>, Vec<u32>), LoadError> {
    let io_error = |source| LoadError::Io {
        file: display_path(dir, folder),
        error: source,
    };
    let mut numbered = Vec::new();
    for entry in std::fs::read_dir(folder).map_err(io_error)? {
        let path = entry.map_err(io_error)?.path();
        if let Some(number) = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(frame_number)
        {
            numbered.push((number, path));
        }
    }
    numbered.sort();
    if numbered.is_empty() {
        return Err(LoadError::Format {
            file: display_path(dir, folder),
            message: "no NNNN.png frames".to_string(),
        });
    }
    let mut pixels = Vec::new();
    let mut size = None;
    let mut numbers = Vec::with_capacity(numbered.len());
    for (number, path) in &numbered {
        let display = display_path(dir, path);
        if numbers.last() == Some(number) {
            return Err(LoadError::Format {
                file: display,
                message: format!("frame number {number} appears twice"),
            });
        }
        let bytes = std::fs::read(path).map_err(|source| LoadError::Io {
            file: display.clone(),
            error: source,
        })?;
        let image = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
            .map_err(|error| LoadError::Format {
                file: display.clone(),
                message: format!("not a readable PNG ({error})"),
            })?
            .to_luma8();
        let dimensions = image.dimensions();
        match size {
            None => size = Some(dimensions),
            Some(first) if first != dimensions => {
                return Err(LoadError::Format {
                    file: display,
                    message: format!(
                        "{}x{} pixels, but the first frame is {}x{}",
                        dimensions.0, dimensions.1, first.0, first.1
                    ),
                })
            }
            Some(_) => {}
        }
        let raw = image.into_raw();
        if binary {
            pixels.extend(raw.iter().map(|&p| u8::from(p != 0)));
        } else {
            pixels.extend_from_slice(&raw);
        }
        numbers.push(*number);
    }
    let (width, height) = size.unwrap_or((0, 0));
    let frames = Array3::from_shape_vec((numbers.len(), height as usize, width as usize), pixels)
        .map_err(|e| LoadError::Format {
        file: display_path(dir, folder),
        message: e.to_string(),
    })?;
    Ok((frames, numbers))
}
