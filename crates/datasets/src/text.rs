//! Small, panic-free helpers for reading text dataset files: UTF-8 checks with a line and column, numbered
//! lines, numbers that name their position, gzip.

use std::borrow::Cow;
use std::io::Read;
use std::path::Path;

use super::LoadError;

/// Reads a whole file, naming it (as `display`) in the error.
pub(crate) fn read_bytes(path: &Path, display: &str) -> Result<Vec<u8>, LoadError> {
    std::fs::read(path).map_err(|source| LoadError::Io {
        file: display.to_string(),
        error: source,
    })
}

/// Checks that `bytes` are UTF-8; an invalid byte is reported with its 1-based line and column.
pub(crate) fn to_str<'a>(bytes: &'a [u8], file: &str) -> Result<&'a str, LoadError> {
    match std::str::from_utf8(bytes) {
        Ok(text) => Ok(text),
        Err(error) => {
            let valid = &bytes[..error.valid_up_to()];
            let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
            let line_start = valid.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
            let column = valid.len() - line_start + 1;
            let bad = bytes
                .get(error.valid_up_to())
                .map_or(String::new(), |b| format!("byte 0x{b:02x}"));
            Err(LoadError::Parse {
                file: file.to_string(),
                line,
                column,
                expected: "UTF-8 text".to_string(),
                got: bad,
            })
        }
    }
}

/// The lines of `text`, numbered from 1, without their `\n` or `\r\n` ending.
pub(crate) fn numbered_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.split('\n')
        .enumerate()
        .map(|(index, line)| (index + 1, line.strip_suffix('\r').unwrap_or(line)))
}

/// Shortens a field for an error message so that a garbled megabyte line does not flood the terminal.
pub(crate) fn excerpt(field: &str) -> String {
    const MAX: usize = 40;
    if field.chars().count() <= MAX {
        field.to_string()
    } else {
        let head: String = field.chars().take(MAX).collect();
        format!("{head}...")
    }
}

/// Parses a finite decimal number (NaN and infinities are refused) at a named line and column.
pub(crate) fn number(
    field: &str,
    file: &str,
    line: usize,
    column: usize,
) -> Result<f64, LoadError> {
    let trimmed = field.trim();
    match trimmed.parse::<f64>() {
        Ok(value) if value.is_finite() => Ok(value),
        _ => Err(LoadError::Parse {
            file: file.to_string(),
            line,
            column,
            expected: "a finite number".to_string(),
            got: excerpt(trimmed),
        }),
    }
}

/// Parses a non-negative integer at a named line and column.
pub(crate) fn integer(
    field: &str,
    file: &str,
    line: usize,
    column: usize,
) -> Result<u64, LoadError> {
    let trimmed = field.trim();
    trimmed.parse::<u64>().map_err(|_| LoadError::Parse {
        file: file.to_string(),
        line,
        column,
        expected: "a non-negative integer".to_string(),
        got: excerpt(trimmed),
    })
}

/// Splits a comma-separated line into fields, allowing one trailing comma (an empty last field).
pub(crate) fn comma_fields(line: &str) -> Vec<&str> {
    let line = line.strip_suffix(',').unwrap_or(line);
    line.split(',').collect()
}

/// The fields of one CSV line as the `csv` crate reads them (RFC 4180 quoting, so a quoted field may hold
/// commas and `""` quotes), each trimmed of surrounding whitespace, allowing one trailing comma as
/// [`comma_fields`] does. For the users' own files (generic skeleton CSV), which other tools write with
/// quotes; the chapter's datasets keep [`comma_fields`] (plain numbers, no quoting). A line without a
/// quote is split directly (the same fields: without quotes CSV is a split at commas), since building
/// the `csv` reader costs more than a live frame's whole assessment.
pub(crate) fn csv_fields(line: &str) -> Vec<Cow<'_, str>> {
    if !line.contains('"') {
        return comma_fields(line.trim())
            .into_iter()
            .map(|f| Cow::Borrowed(f.trim()))
            .collect();
    }
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(line.as_bytes());
    let mut record = csv::StringRecord::new();
    // Reading from a string cannot fail on I/O, and the input is already UTF-8.
    let mut fields: Vec<Cow<'_, str>> = match reader.read_record(&mut record) {
        Ok(true) => record.iter().map(|f| Cow::Owned(f.to_string())).collect(),
        _ => vec![Cow::Borrowed("")],
    };
    if fields.len() > 1 && fields.last().is_some_and(|f| f.is_empty()) {
        fields.pop();
    }
    fields
}

/// Decompresses a gzip file: every member in turn (a file of several members, as `cat a.gz b.gz` makes,
/// is their concatenation), reporting a truncated or garbled member, and any bytes after the last member
/// that do not start another, as a format error.
pub(crate) fn gunzip(bytes: &[u8], file: &str) -> Result<Vec<u8>, LoadError> {
    let mut rest = bytes;
    let mut out = Vec::with_capacity(bytes.len() * 4);
    let mut members = 0;
    while !rest.is_empty() || members == 0 {
        let offset = bytes.len() - rest.len();
        if members > 0 && !rest.starts_with(&[0x1f, 0x8b]) {
            return Err(LoadError::Format {
                file: file.to_string(),
                message: format!(
                    "{} bytes after the end of the gzip data at byte {offset} are not gzip data",
                    rest.len()
                ),
            });
        }
        let mut decoder = flate2::bufread::GzDecoder::new(&mut rest);
        decoder
            .read_to_end(&mut out)
            .map_err(|error| LoadError::Format {
                file: file.to_string(),
                message: format!("not a complete gzip stream at byte {offset} ({error})"),
            })?;
        members += 1;
    }
    Ok(out)
}

/// Parses a number from a fixed-width run of digits in a file name (`s07` -> 7).
pub(crate) fn two_digits(text: &str, prefix: char) -> Option<u32> {
    let rest = text.strip_prefix(prefix)?;
    if rest.is_empty() || !rest.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    rest.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write as _;

    fn gzip(bytes: &[u8]) -> Vec<u8> {
        let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        encoder.write_all(bytes).expect("compresses");
        encoder.finish().expect("compresses")
    }

    #[test]
    fn every_gzip_member_is_read_and_junk_after_them_is_an_error() {
        let mut two = gzip(b"1,2\n");
        two.extend(gzip(b"3,4\n"));
        assert_eq!(gunzip(&two, "f.gz").expect("two members"), b"1,2\n3,4\n");
        let mut junk = gzip(b"1,2\n");
        junk.extend_from_slice(b"junk");
        let error = gunzip(&junk, "f.gz").expect_err("junk").to_string();
        assert!(
            error.contains("f.gz") && error.contains("4 bytes after"),
            "{error}"
        );
        let whole = gzip(b"1,2\n");
        assert!(gunzip(&whole[..whole.len() - 3], "f.gz").is_err());
        assert!(gunzip(b"", "f.gz").is_err());
    }
}
