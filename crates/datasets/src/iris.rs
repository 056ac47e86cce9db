//! Iris (Fisher 1936; the common UCI file): 150 flowers, 4 measurements in cm, 3 species.
//!
//! File `iris.csv`, found anywhere below the folder, with the header
//! `sepal_length,sepal_width,petal_length,petal_width,species`. The species column holds 0/1/2 or the
//! names `setosa`/`versicolor`/`virginica` (optionally prefixed `Iris-`). Rows with a wrong number of
//! fields, a number that does not parse, or an unknown species are errors with the file and line.

use std::path::Path;

use ndarray::Array2;

use super::text::{comma_fields, excerpt, number, numbered_lines, read_bytes, to_str};
use super::{display_path, find_files, require_dir, Counts, LoadError};

/// Where to get Iris.
pub const HOW_TO_GET: &str =
    "put iris.csv (UCI Iris, header sepal_length,sepal_width,petal_length,petal_width,species) in $SOM_DATASETS/iris/";

/// The species, in label order.
pub const SPECIES: [&str; 3] = ["setosa", "versicolor", "virginica"];

/// The Iris table.
#[derive(Debug, Clone, PartialEq)]
pub struct Iris {
    /// The measurements, shape `(rows, 4)`, in cm.
    pub features: Array2<f64>,
    /// The species of each row, 0 setosa, 1 versicolor, 2 virginica.
    pub labels: Vec<usize>,
    /// The four measurement names from the header.
    pub feature_names: Vec<String>,
}

impl Iris {
    /// Counts: rows as sequences and frames, no subjects, distinct species as labels.
    pub fn summary(&self) -> Counts {
        let mut species = self.labels.clone();
        species.sort_unstable();
        species.dedup();
        Counts {
            sequences: self.labels.len(),
            frames: self.labels.len(),
            subjects: 0,
            labels: species.len(),
            skipped: 0,
        }
    }
}

/// Iris min-max normalised to `[0, 1]` per column (the chapter author's demo file), as embedded in this
/// crate: the rows as `(150, 4)` and the species. For running without `SOM_DATASETS`.
pub fn embedded_min_max() -> Result<crate::table::Table, crate::table::CsvError> {
    crate::table::parse_table(
        "crates/datasets/data/iris-minmax.csv",
        include_str!("../data/iris-minmax.csv"),
        Some(crate::table::LabelColumn::Last),
    )
}

impl Iris {
    /// The measurements min-max normalised to `[0, 1]` per column (a constant column becomes 0).
    pub fn min_max(&self) -> Array2<f64> {
        let mut data = self.features.clone();
        for mut col in data.columns_mut() {
            let lo = col.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = col.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let span = if hi > lo { hi - lo } else { 1.0 };
            col.mapv_inplace(|v| (v - lo) / span);
        }
        data
    }
}

/// Loads `iris.csv` from anywhere below `dir` (the shallowest, then the first by path, if several).
pub fn load(dir: &Path) -> Result<Iris, LoadError> {
    require_dir(dir, "iris", HOW_TO_GET)?;
    let mut files = find_files(dir, &|name| name == "iris.csv")?;
    files.sort_by_key(|path| (path.components().count(), path.clone()));
    let Some(path) = files.first() else {
        return Err(LoadError::NotFound {
            dataset: "iris".to_string(),
            path: dir.join("iris.csv"),
            how_to_get: HOW_TO_GET.to_string(),
        });
    };
    let display = display_path(dir, path);
    let bytes = read_bytes(path, &display)?;
    parse(&bytes, &display)
}

fn species(field: &str, file: &str, line: usize) -> Result<usize, LoadError> {
    let name = field.trim().trim_matches('"');
    let name = name.strip_prefix("Iris-").unwrap_or(name);
    match name {
        "0" => Ok(0),
        "1" => Ok(1),
        "2" => Ok(2),
        _ => SPECIES
            .iter()
            .position(|s| s.eq_ignore_ascii_case(name))
            .ok_or_else(|| LoadError::Parse {
                file: file.to_string(),
                line,
                column: 5,
                expected: "a species (0, 1, 2, setosa, versicolor or virginica)".to_string(),
                got: excerpt(name),
            }),
    }
}

/// Parses the text of an Iris CSV file named `file` (for messages).
pub fn parse(bytes: &[u8], file: &str) -> Result<Iris, LoadError> {
    let text = to_str(bytes, file)?;
    let mut lines = numbered_lines(text).filter(|(_, line)| !line.trim().is_empty());
    let Some((header_line, header)) = lines.next() else {
        return Err(LoadError::Format {
            file: file.to_string(),
            message: "empty file: expected a header and 150 rows".to_string(),
        });
    };
    let names: Vec<&str> = comma_fields(header).into_iter().map(str::trim).collect();
    if names.len() != 5 || names.iter().any(|n| n.parse::<f64>().is_ok()) {
        return Err(LoadError::Shape {
            file: file.to_string(),
            line: header_line,
            expected: "a header of 5 column names".to_string(),
            got: format!("'{}'", excerpt(header)),
        });
    }
    let mut values = Vec::with_capacity(600);
    let mut labels = Vec::with_capacity(150);
    for (line_number, line) in lines {
        let fields = comma_fields(line);
        if fields.len() != 5 {
            return Err(LoadError::Shape {
                file: file.to_string(),
                line: line_number,
                expected: "5 comma-separated values".to_string(),
                got: fields.len().to_string(),
            });
        }
        for (index, field) in fields.iter().take(4).enumerate() {
            values.push(number(field, file, line_number, index + 1)?);
        }
        labels.push(species(fields[4], file, line_number)?);
    }
    if labels.is_empty() {
        return Err(LoadError::Format {
            file: file.to_string(),
            message: "no data rows after the header".to_string(),
        });
    }
    let features =
        Array2::from_shape_vec((labels.len(), 4), values).map_err(|e| LoadError::Format {
            file: file.to_string(),
            message: e.to_string(),
        })?;
    Ok(Iris {
        features,
        labels,
        feature_names: names.iter().take(4).map(|n| n.to_string()).collect(),
    })
}
