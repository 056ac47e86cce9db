//! Every file a command writes goes through here: written atomically (`som_core::persist::write_atomic`:
//! a temporary file in the same folder, flushed, renamed into place), so a failed write (a full disk, a
//! file-size limit, a folder in the way) leaves an existing file as it was and no temporary behind.
//! Pictures are drawn into memory and encoded before anything touches the disk.

use std::path::Path;

/// `println!` that returns the error instead of panicking when standard output fails (a closed pipe, a
/// full disk): use it in functions returning `anyhow::Result`.
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => {
        ::std::io::Write::write_fmt(
            &mut ::std::io::stdout(),
            format_args!("{}\n", format_args!($($arg)*)),
        )?
    };
}

/// True if `error` comes from writing to a pipe whose reader has gone (`bench-eval datasets | head`):
/// the command then stops quietly, as Unix tools do.
pub fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

use anyhow::{Context as _, Result};

/// Writes `bytes` to `path` atomically, creating missing folders.
pub fn write_file(path: &Path, bytes: impl AsRef<[u8]>) -> Result<()> {
    som_core::persist::write_atomic(path, bytes.as_ref())
        .with_context(|| format!("writing {}", path.display()))
}

/// Warns on standard error when a model file has no checksum (written before checksums were added): it
/// still loads, but damage to it cannot be detected. Save it again to add one.
pub fn warn_if_unchecked(path: &Path, bytes: &[u8]) {
    if som_core::persist::integrity(bytes) == Ok(som_core::persist::Integrity::Unchecked) {
        eprintln!(
            "warning: {} has no checksum (written by an older version); it loads, but damage to it \
             cannot be detected; save it again to add one",
            path.display()
        );
    }
}

/// An RGB canvas of `width` x `height` for plotters' `BitMapBackend::with_buffer`.
pub fn rgb_buffer(width: u32, height: u32) -> Vec<u8> {
    vec![255; width as usize * height as usize * 3]
}

/// Encodes an RGB buffer (from [`rgb_buffer`]) as PNG and writes it to `path` atomically.
pub fn write_png(path: &Path, width: u32, height: u32, rgb: Vec<u8>) -> Result<()> {
    let image = image::RgbImage::from_raw(width, height, rgb)
        .with_context(|| format!("{}: the picture buffer has the wrong size", path.display()))?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut bytes, image::ImageFormat::Png)
        .with_context(|| format!("encoding {}", path.display()))?;
    write_file(path, bytes.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_keeps_the_old_file() {
        let dir = tempfile::tempdir().expect("temporary folder");
        let path = dir.path().join("results.md");
        write_file(&path, "old").expect("writes");
        // A picture whose buffer does not match its size fails before the disk is touched.
        assert!(write_png(&path, 10, 10, vec![0; 5]).is_err());
        assert_eq!(std::fs::read_to_string(&path).expect("reads"), "old");
        write_png(&dir.path().join("p.png"), 2, 3, rgb_buffer(2, 3)).expect("writes a PNG");
        let names: Vec<String> = std::fs::read_dir(dir.path())
            .expect("lists")
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
    }
}
