//! Numeric CSV files for `train` and `predict`: with or without a header, an optional label column.
//!
//! Every problem names the file, the 1-based line and column, and what was expected.

use std::path::Path;

use ndarray::Array2;

/// A numeric table read from a CSV file.
#[derive(Debug, Clone)]
pub struct Table {
    /// Rows = samples, columns = the numeric columns (the label column removed).
    pub data: Array2<f64>,
    /// The label column's text per row, when one was named (empty text = unlabelled).
    pub labels: Option<Vec<String>>,
    /// Column names (from the header, or `c0, c1, ...`).
    pub columns: Vec<String>,
    /// Whether the first line was a header.
    pub had_header: bool,
}

/// Which column holds the label.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LabelColumn {
    /// 0-based column index.
    Index(usize),
    /// The last column.
    Last,
}

impl std::str::FromStr for LabelColumn {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "last" {
            return Ok(LabelColumn::Last);
        }
        s.parse::<usize>()
            .map(LabelColumn::Index)
            .map_err(|_| format!("expected a 0-based column index or 'last', got '{s}'"))
    }
}

/// The largest magnitude a table value may have (the networks' own limit, `som_core::MAX_ABS_INPUT`, which
/// this crate does not depend on): squared distances of such values stay finite.
pub const MAX_ABS_VALUE: f64 = 1e150;

/// A CSV problem, with its place.
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    /// The file could not be read (the operating system's message is part of this one's).
    #[error("{file}: {error}")]
    Io {
        /// The file.
        file: String,
        /// Why.
        error: std::io::Error,
    },
    /// The file is not UTF-8 text.
    #[error("{file} line {line} column {column}: expected UTF-8 text, got byte 0x{byte:02x}")]
    NotUtf8 {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column (in bytes).
        column: usize,
        /// The first byte that is not UTF-8.
        byte: u8,
    },
    /// A line whose field count differs from the first.
    #[error("{file} line {line}: expected {expected} columns, got {got}")]
    Ragged {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// Expected count.
        expected: usize,
        /// Found count.
        got: usize,
    },
    /// A field that is not a finite number.
    #[error("{file} line {line} column {column}: expected a finite number, got '{text}'")]
    NotANumber {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The text.
        text: String,
    },
    /// A number so large that the networks' squared distances would overflow.
    #[error(
        "{file} line {line} column {column}: {value:e} is outside +-1e150 (squared distances would \
         overflow to infinity; scale the data first)"
    )]
    TooLarge {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The value.
        value: f64,
    },
    /// No data rows.
    #[error("{file}: no data rows")]
    Empty {
        /// The file.
        file: String,
    },
    /// The label column is outside the row.
    #[error("{file}: label column {column} is outside the {columns} columns")]
    LabelColumn {
        /// The file.
        file: String,
        /// 0-based index asked for.
        column: usize,
        /// Columns in the file.
        columns: usize,
    },
    /// The table's width differs from what the model expects.
    #[error("{file} line {line}: expected {expected} numeric columns (the model's input dimension), got {got}")]
    Dimension {
        /// The file.
        file: String,
        /// 1-based line of the first data row.
        line: usize,
        /// The model's dimension.
        expected: usize,
        /// The file's numeric width.
        got: usize,
    },
}

/// Splits a line into trimmed fields. `trailing_comma`: the file ends every line with a comma (as CAD-60
/// and Kinect exports do), which then closes the line rather than opening an empty last field.
fn split(line: &str, trailing_comma: bool) -> Vec<&str> {
    let line = line.trim_end_matches(['\r', '\n']).trim_end();
    let line = if trailing_comma {
        line.strip_suffix(',').unwrap_or(line)
    } else {
        line
    };
    line.split(',').map(str::trim).collect()
}

/// Reads `path`; the header is detected (a first line with a field that is not a number).
pub fn read_table(path: &Path, label: Option<LabelColumn>) -> Result<Table, CsvError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|error| CsvError::Io {
        file: file.clone(),
        error,
    })?;
    let text = std::str::from_utf8(&bytes).map_err(|error| {
        let valid = &bytes[..error.valid_up_to()];
        let line_start = valid.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
        CsvError::NotUtf8 {
            file: file.clone(),
            line: valid.iter().filter(|&&b| b == b'\n').count() + 1,
            column: valid.len() - line_start + 1,
            byte: bytes.get(error.valid_up_to()).copied().unwrap_or(0),
        }
    })?;
    parse_table(&file, text, label)
}

/// Parses CSV text; `file` names it in errors.
pub fn parse_table(file: &str, text: &str, label: Option<LabelColumn>) -> Result<Table, CsvError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .peekable();
    let Some(&(_, first)) = lines.peek() else {
        return Err(CsvError::Empty { file: file.into() });
    };
    let trailing_comma = first.trim_end().ends_with(',');
    let first_fields = split(first, trailing_comma);
    let width = first_fields.len();
    let label_index = match label {
        None => None,
        Some(LabelColumn::Last) => Some(width - 1),
        Some(LabelColumn::Index(i)) if i < width => Some(i),
        Some(LabelColumn::Index(i)) => {
            return Err(CsvError::LabelColumn {
                file: file.into(),
                column: i,
                columns: width,
            })
        }
    };
    let had_header = first_fields
        .iter()
        .enumerate()
        .any(|(i, f)| Some(i) != label_index && f.parse::<f64>().is_err());
    let columns: Vec<String> = if had_header {
        lines.next();
        first_fields
            .iter()
            .enumerate()
            .filter(|(i, _)| Some(*i) != label_index)
            .map(|(_, f)| f.to_string())
            .collect()
    } else {
        (0..width)
            .filter(|i| Some(*i) != label_index)
            .map(|i| format!("c{i}"))
            .collect()
    };
    let mut values = Vec::new();
    let mut labels = label_index.map(|_| Vec::new());
    let mut rows = 0;
    for (index, line) in lines {
        let fields = split(line, trailing_comma);
        if fields.len() != width {
            return Err(CsvError::Ragged {
                file: file.into(),
                line: index + 1,
                expected: width,
                got: fields.len(),
            });
        }
        for (c, f) in fields.iter().enumerate() {
            if Some(c) == label_index {
                if let Some(l) = labels.as_mut() {
                    l.push(f.to_string());
                }
                continue;
            }
            match f.parse::<f64>() {
                Ok(v) if v.is_finite() && v.abs() > MAX_ABS_VALUE => {
                    return Err(CsvError::TooLarge {
                        file: file.into(),
                        line: index + 1,
                        column: c + 1,
                        value: v,
                    })
                }
                Ok(v) if v.is_finite() => values.push(v),
                _ => {
                    return Err(CsvError::NotANumber {
                        file: file.into(),
                        line: index + 1,
                        column: c + 1,
                        text: f.to_string(),
                    })
                }
            }
        }
        rows += 1;
    }
    if rows == 0 {
        return Err(CsvError::Empty { file: file.into() });
    }
    let cols = columns.len();
    let data = Array2::from_shape_vec((rows, cols), values)
        .map_err(|_| CsvError::Empty { file: file.into() })?;
    Ok(Table {
        data,
        labels,
        columns,
        had_header,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_labels_and_errors_name_the_place() {
        let t = parse_table(
            "a.csv",
            "x,y,species\n1,2,setosa\n3,4,\n",
            Some(LabelColumn::Last),
        )
        .unwrap();
        assert!(t.had_header);
        assert_eq!(t.data.dim(), (2, 2));
        assert_eq!(t.labels.unwrap(), vec!["setosa".to_string(), String::new()]);
        let e = parse_table("a.csv", "1,2\n3\n", None)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "a.csv line 2: expected 2 columns, got 1");
        let e = parse_table("a.csv", "1,2\n3,abc\n", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2 column 2") && e.contains("abc"));
        let e = parse_table("a.csv", "1,2\n3,NaN\n", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2 column 2"));
        assert!(parse_table("a.csv", "", None).is_err());
        assert!(parse_table("a.csv", "x,y\n", None).is_err());
        let t = parse_table("a.csv", "1,2,\n3,4,\n", None).unwrap();
        assert_eq!(t.data.dim(), (2, 2));
    }
}
