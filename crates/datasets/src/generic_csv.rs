//! The project's generic skeleton CSV, for anyone's own recordings (Kinect, OpenPose, MediaPipe converted).
//!
//! One file, or a folder of `*.csv` files, each with a header row `sequence,subject,label,frame,` then
//! `<joint>.x,<joint>.y,<joint>.z` for every joint of a named layout (a trailing comma is allowed). Joint
//! names are compared ignoring case, `_`, `-` and spaces, so `LeftShoulder.x` matches `left_shoulder`. The
//! layout is given ([`Options::layout`]) or inferred: the layout whose joint names are exactly the header's,
//! in the same order, or else in any order (the columns are then reordered). `label` may be empty
//! (unlabelled). A joint's three columns may come in any order. Rows of one sequence are consecutive and
//! ordered by increasing frame; a sequence's subject and label do not change between its rows.
//!
//! [`load`] and [`parse`] read whole files; [`Header`] and [`Header::row`] read one line at a time, for live
//! input (`bench-eval assess --input -`), with [`read_line`] bounding a line's length; [`write_skeleton_csv`]
//! writes the format.

use std::io::{BufRead, Read as _, Write};
use std::path::Path;

use features::layout::Layout;
use features::SkeletonSequence;
use ndarray::{Array2, Array3};

use super::text::{csv_fields, excerpt, integer, number, numbered_lines, read_bytes, to_str};
use super::{display_path, find_files, Dataset, LoadError, Sequence, Units};

/// How to read generic CSV files.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// The joint layout; `None` infers it from the joint names.
    pub layout: Option<Layout>,
    /// Frames per second of the recording (default 30).
    pub frame_rate: f64,
    /// The unit of the coordinates (default metres).
    pub units: Units,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            layout: None,
            frame_rate: 30.0,
            units: Units::Metres,
        }
    }
}

fn normalise(name: &str) -> String {
    name.chars()
        .filter(|c| !matches!(c, '_' | '-' | ' '))
        .flat_map(char::to_lowercase)
        .collect()
}

/// For each joint of `layout` (in its order), the index of the header joint that holds it; `None` if the
/// header's joints are not exactly the layout's.
fn column_order(layout: Layout, header_joints: &[String]) -> Option<Vec<usize>> {
    let names = layout.names();
    if names.len() != header_joints.len() {
        return None;
    }
    names
        .iter()
        .map(|name| {
            let key = normalise(name);
            header_joints.iter().position(|h| *h == key)
        })
        .collect()
}

/// The layout and column order for a header's joints (normalised names).
fn resolve_layout(
    given: Option<Layout>,
    header_joints: &[String],
    file: &str,
) -> Result<(Layout, Vec<usize>), LoadError> {
    let identity: Vec<usize> = (0..header_joints.len()).collect();
    if let Some(layout) = given {
        return column_order(layout, header_joints)
            .map(|order| (layout, order))
            .ok_or_else(|| LoadError::Format {
                file: file.to_string(),
                message: format!(
                    "header joints are not those of layout {} ({})",
                    layout.name(),
                    layout.names().join(", ")
                ),
            });
    }
    let mut in_order = Vec::new();
    let mut any_order = Vec::new();
    for layout in Layout::ALL {
        if let Some(order) = column_order(layout, header_joints) {
            if order == identity {
                in_order.push((layout, order));
            } else {
                any_order.push((layout, order));
            }
        }
    }
    let candidates = if in_order.is_empty() {
        any_order
    } else {
        in_order
    };
    match candidates.len() {
        1 => Ok(candidates
            .into_iter()
            .next()
            .unwrap_or((Layout::Common13, identity))),
        0 => Err(LoadError::Format {
            file: file.to_string(),
            message: format!(
                "header joints match no layout ({}); name them as one of the layouts",
                Layout::ALL.map(|l| l.name()).join(", ")
            ),
        }),
        _ => Err(LoadError::Format {
            file: file.to_string(),
            message: format!(
                "header joints fit several layouts ({}); give the layout",
                candidates
                    .iter()
                    .map(|(l, _)| l.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }),
    }
}

/// The first four columns of every generic CSV file.
const FIXED: [&str; 4] = ["sequence", "subject", "label", "frame"];

/// The number of fields of a row whose joints have the columns `columns_of`.
fn columns_len(columns_of: &[[usize; 3]]) -> usize {
    FIXED.len() + 3 * columns_of.len()
}

/// A parsed header: the layout, and for each of its joints the header joint that holds it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Header {
    /// The joint layout of the rows.
    pub layout: Layout,
    /// `columns[j]` are the fields holding x, y and z of joint `j` of `layout`.
    columns: Vec<[usize; 3]>,
    /// The number of fields of every row.
    width: usize,
}

/// One data row: its sequence, subject, label, frame number and the frame's joints `(joints, 3)` in the
/// header layout's order.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The `sequence` column.
    pub sequence: String,
    /// The `subject` column.
    pub subject: u32,
    /// The `label` column; `None` when empty.
    pub label: Option<String>,
    /// The `frame` column.
    pub frame: u64,
    /// The joint positions, `(joints, 3)`, in the order of [`Header::layout`].
    pub positions: Array2<f64>,
}

impl Header {
    /// Parses the header line (`line_number` and `file` name it in errors); `layout` as in
    /// [`Options::layout`].
    pub fn parse(
        header: &str,
        line_number: usize,
        file: &str,
        layout: Option<Layout>,
    ) -> Result<Header, LoadError> {
        let columns = csv_fields(header);
        let columns: Vec<&str> = columns.iter().map(|c| c.as_ref()).collect();
        for (index, expected) in FIXED.iter().enumerate() {
            if columns.get(index).map(|c| c.to_ascii_lowercase()) != Some(expected.to_string()) {
                return Err(LoadError::Parse {
                    file: file.to_string(),
                    line: line_number,
                    column: index + 1,
                    expected: format!("the column name '{expected}'"),
                    got: excerpt(columns.get(index).copied().unwrap_or("")),
                });
            }
        }
        let coordinate_columns = &columns[FIXED.len()..];
        if coordinate_columns.is_empty() || coordinate_columns.len() % 3 != 0 {
            return Err(LoadError::Shape {
                file: file.to_string(),
                line: line_number,
                expected: "<joint>.x,<joint>.y,<joint>.z columns after frame".to_string(),
                got: format!("{} coordinate columns", coordinate_columns.len()),
            });
        }
        // Joints in the order of their first column; for each, the columns of x, y and z (any order).
        let mut header_joints: Vec<String> = Vec::new();
        let mut axes: Vec<[Option<usize>; 3]> = Vec::new();
        for (index, column) in coordinate_columns.iter().enumerate() {
            let column_number = FIXED.len() + index + 1;
            let bad = |expected: &str| LoadError::Parse {
                file: file.to_string(),
                line: line_number,
                column: column_number,
                expected: expected.to_string(),
                got: excerpt(column),
            };
            let (name, axis) = column
                .rsplit_once('.')
                .filter(|(name, _)| !name.is_empty())
                .ok_or_else(|| bad("<joint>.x, <joint>.y or <joint>.z"))?;
            let axis = match axis {
                "x" | "X" => 0,
                "y" | "Y" => 1,
                "z" | "Z" => 2,
                _ => return Err(bad("<joint>.x, <joint>.y or <joint>.z")),
            };
            let key = normalise(name);
            let joint = match header_joints.iter().position(|j| *j == key) {
                Some(joint) => joint,
                None => {
                    header_joints.push(key);
                    axes.push([None; 3]);
                    header_joints.len() - 1
                }
            };
            if axes[joint][axis].replace(FIXED.len() + index).is_some() {
                return Err(bad("each joint's coordinate once"));
            }
        }
        let mut columns_of = Vec::with_capacity(axes.len());
        for (joint, found) in axes.iter().enumerate() {
            match found {
                [Some(x), Some(y), Some(z)] => columns_of.push([*x, *y, *z]),
                _ => {
                    return Err(LoadError::Shape {
                        file: file.to_string(),
                        line: line_number,
                        expected: format!("x, y and z columns of joint '{}'", header_joints[joint]),
                        got: format!("{} of them", found.iter().filter(|c| c.is_some()).count()),
                    })
                }
            }
        }
        let (layout, order) = resolve_layout(layout, &header_joints, file)?;
        let columns = order.iter().map(|&joint| columns_of[joint]).collect();
        Ok(Header {
            layout,
            columns,
            width: columns_len(&columns_of),
        })
    }

    /// The number of joints of every row.
    pub fn joints(&self) -> usize {
        self.columns.len()
    }

    /// Parses one data row (`line_number` and `file` name it in errors).
    pub fn row(&self, line: &str, line_number: usize, file: &str) -> Result<Row, LoadError> {
        let fields = csv_fields(line);
        let fields: Vec<&str> = fields.iter().map(|f| f.as_ref()).collect();
        if fields.len() != self.width {
            return Err(LoadError::Shape {
                file: file.to_string(),
                line: line_number,
                expected: format!("{} comma-separated values", self.width),
                got: fields.len().to_string(),
            });
        }
        let id = fields[0];
        if id.is_empty() {
            return Err(LoadError::Parse {
                file: file.to_string(),
                line: line_number,
                column: 1,
                expected: "a sequence name".to_string(),
                got: String::new(),
            });
        }
        let subject = integer(fields[1], file, line_number, 2)?;
        let subject = u32::try_from(subject).map_err(|_| LoadError::Parse {
            file: file.to_string(),
            line: line_number,
            column: 2,
            expected: "a subject number below 2^32".to_string(),
            got: excerpt(fields[1]),
        })?;
        let label = (!fields[2].is_empty()).then(|| fields[2].to_string());
        let frame = integer(fields[3], file, line_number, 4)?;
        let joints = self.joints();
        let mut positions = Array2::zeros((joints, 3));
        for (joint, columns) in self.columns.iter().enumerate() {
            for (axis, &column) in columns.iter().enumerate() {
                positions[[joint, axis]] = number(fields[column], file, line_number, column + 1)?;
            }
        }
        Ok(Row {
            sequence: id.to_string(),
            subject,
            label,
            frame,
            positions,
        })
    }
}

/// Parses one generic CSV file into its sequences (in file order).
pub fn parse(bytes: &[u8], file: &str, options: &Options) -> Result<Vec<Sequence>, LoadError> {
    let text = to_str(bytes, file)?;
    let mut lines = numbered_lines(text).filter(|(_, l)| !l.trim().is_empty());
    let Some((header_line, header)) = lines.next() else {
        return Err(LoadError::Format {
            file: file.to_string(),
            message: "empty file: expected a header sequence,subject,label,frame,<joint>.x,..."
                .to_string(),
        });
    };
    let header = Header::parse(header, header_line, file, options.layout)?;
    let layout = header.layout;
    let joints = header.joints();

    struct Building {
        id: String,
        subject: u32,
        label: Option<String>,
        last_frame: u64,
        values: Vec<f64>,
        frames: usize,
    }
    let mut done: Vec<Building> = Vec::new();
    let mut current: Option<Building> = None;
    for (line_number, line) in lines {
        let Row {
            sequence: id,
            subject,
            label,
            frame,
            positions: row,
        } = header.row(line, line_number, file)?;
        let id = id.as_str();
        let continues = current.as_ref().is_some_and(|c| c.id == id);
        if !continues {
            if done.iter().any(|d| d.id == id) {
                return Err(LoadError::Parse {
                    file: file.to_string(),
                    line: line_number,
                    column: 1,
                    expected: "the rows of one sequence to be consecutive".to_string(),
                    got: excerpt(id),
                });
            }
            if let Some(finished) = current.take() {
                done.push(finished);
            }
            current = Some(Building {
                id: id.to_string(),
                subject,
                label: label.clone(),
                last_frame: frame,
                values: Vec::new(),
                frames: 0,
            });
        } else if let Some(c) = current.as_mut() {
            if frame <= c.last_frame {
                return Err(LoadError::Parse {
                    file: file.to_string(),
                    line: line_number,
                    column: 4,
                    expected: format!("a frame above {}", c.last_frame),
                    got: frame.to_string(),
                });
            }
            if c.subject != subject || c.label != label {
                return Err(LoadError::Parse {
                    file: file.to_string(),
                    line: line_number,
                    column: if c.subject != subject { 2 } else { 3 },
                    expected: "the same subject and label on every row of a sequence".to_string(),
                    got: if c.subject != subject {
                        subject.to_string()
                    } else {
                        label.clone().unwrap_or_default()
                    },
                });
            }
            c.last_frame = frame;
        }
        if let Some(c) = current.as_mut() {
            c.values.extend(row.iter().copied());
            c.frames += 1;
        }
    }
    done.extend(current);
    if done.is_empty() {
        return Err(LoadError::Format {
            file: file.to_string(),
            message: "no data rows after the header".to_string(),
        });
    }
    done.into_iter()
        .map(|b| {
            let positions =
                Array3::from_shape_vec((b.frames, joints, 3), b.values).map_err(|e| {
                    LoadError::Format {
                        file: file.to_string(),
                        message: e.to_string(),
                    }
                })?;
            Ok(Sequence {
                id: b.id,
                subject: b.subject,
                label: b.label,
                layout,
                frame_rate: options.frame_rate,
                units: options.units,
                positions,
                confidence: None,
                correct: None,
                repetition: None,
                movement: None,
            })
        })
        .collect()
}

/// Loads a generic CSV file, or every `*.csv` below a folder. Sequence ids must be unique across files.
/// The dataset is named after the file or folder.
pub fn load(path: &Path, options: &Options) -> Result<Dataset, LoadError> {
    let files = if path.is_dir() {
        find_files(path, &|name| name.to_ascii_lowercase().ends_with(".csv"))?
    } else if path.is_file() {
        vec![path.to_path_buf()]
    } else {
        return Err(LoadError::NotFound {
            dataset: "generic skeleton CSV".to_string(),
            path: path.to_path_buf(),
            how_to_get:
                "give a .csv file or a folder of them (docs/datasets.md, the generic skeleton CSV)"
                    .to_string(),
        });
    };
    let base = if path.is_dir() {
        path.to_path_buf()
    } else {
        path.parent().unwrap_or(path).to_path_buf()
    };
    let mut sequences: Vec<Sequence> = Vec::new();
    for file in files {
        let display = display_path(&base, &file);
        let parsed = parse(&read_bytes(&file, &display)?, &display, options)?;
        for sequence in parsed {
            if let Some(layout) = sequences.first().map(|s| s.layout) {
                if layout != sequence.layout {
                    return Err(LoadError::Format {
                        file: display,
                        message: format!(
                            "layout {} differs from the {} of the files before",
                            sequence.layout.name(),
                            layout.name()
                        ),
                    });
                }
            }
            if sequences.iter().any(|s| s.id == sequence.id) {
                return Err(LoadError::Format {
                    file: display,
                    message: format!("sequence {} also appears in an earlier file", sequence.id),
                });
            }
            sequences.push(sequence);
        }
    }
    if sequences.is_empty() {
        return Err(LoadError::NotFound {
            dataset: "generic skeleton CSV".to_string(),
            path: path.to_path_buf(),
            how_to_get: "no .csv files".to_string(),
        });
    }
    sequences.sort_by(|a, b| a.id.cmp(&b.id));
    let name = path
        .file_stem()
        .and_then(|n| n.to_str())
        .unwrap_or("generic")
        .to_string();
    Ok(Dataset {
        name,
        sequences,
        skipped: Vec::new(),
    })
}

/// Writes a repetition as skeleton CSV rows (with the header first when `header`).
pub fn write_skeleton_csv<W: Write>(
    w: &mut W,
    header: bool,
    sequence: &str,
    subject: u32,
    label: &str,
    skeleton: &SkeletonSequence,
) -> std::io::Result<()> {
    let names = skeleton.layout().names();
    // The csv crate quotes a field that needs it (a sequence name or label with a comma or a quote).
    let mut out = csv::WriterBuilder::new().from_writer(w);
    if header {
        let mut record: Vec<String> = FIXED.iter().map(|c| c.to_string()).collect();
        for n in names {
            record.extend(["x", "y", "z"].map(|axis| format!("{n}.{axis}")));
        }
        out.write_record(&record)?;
    }
    let mut record = Vec::with_capacity(FIXED.len() + 3 * names.len());
    for t in 0..skeleton.frames() {
        record.clear();
        record.extend([
            sequence.to_string(),
            subject.to_string(),
            label.to_string(),
            t.to_string(),
        ]);
        for j in 0..names.len() {
            for c in 0..3 {
                record.push(skeleton.positions()[[t, j, c]].to_string());
            }
        }
        out.write_record(&record)?;
    }
    out.flush()
}

/// The longest input line [`read_line`] accepts (`bench-eval assess`, `serve`) (a frame of 25 joints is about 1 KB).
pub const MAX_LINE_BYTES: usize = 64 * 1024;

/// Reads one line into `raw` (at most [`MAX_LINE_BYTES`]; a longer one is read to its end and dropped):
/// `None` at the end of the input, `Some(Err(why))` for a line that is too long or not UTF-8, so that a
/// live stream can report it and go on.
pub fn read_line<R: BufRead>(
    input: &mut R,
    raw: &mut Vec<u8>,
) -> std::io::Result<Option<std::result::Result<String, String>>> {
    raw.clear();
    let read = input
        .by_ref()
        .take(MAX_LINE_BYTES as u64 + 1)
        .read_until(b'\n', raw)?;
    if read == 0 {
        return Ok(None);
    }
    if raw.len() > MAX_LINE_BYTES && raw.last() != Some(&b'\n') {
        // Skip the rest of the line without keeping it.
        let mut rest = Vec::new();
        loop {
            rest.clear();
            let n = input
                .by_ref()
                .take(MAX_LINE_BYTES as u64)
                .read_until(b'\n', &mut rest)?;
            if n == 0 || rest.last() == Some(&b'\n') {
                break;
            }
        }
        return Ok(Some(Err(format!(
            "line longer than {MAX_LINE_BYTES} bytes (a frame is one line of comma-separated numbers)"
        ))));
    }
    Ok(Some(match std::str::from_utf8(raw) {
        Ok(text) => Ok(text.trim_end_matches(['\n', '\r']).to_string()),
        Err(error) => Err(format!(
            "not UTF-8 text (byte {} of the line)",
            error.valid_up_to() + 1
        )),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_read_through_the_generic_csv_header_in_any_column_order() {
        let mut names: Vec<String> = Vec::new();
        for n in Layout::UiPrmd.names() {
            for a in ["z", "x", "y"] {
                names.push(format!("{n}.{a}"));
            }
        }
        let line = format!("sequence,subject,label,frame,{}", names.join(","));
        let h = Header::parse(&line, 1, "t.csv", None).unwrap();
        assert_eq!(h.layout, Layout::UiPrmd);
        assert!(Header::parse("a,b,c", 1, "t.csv", None).is_err());
        assert!(Header::parse(
            "sequence,subject,label,frame,foo.x,foo.y,foo.z",
            1,
            "t.csv",
            None
        )
        .is_err());
        let mut row = vec!["s1".to_string(), "1".into(), "squat".into(), "0".into()];
        row.extend((0..66).map(|i| i.to_string()));
        let parsed = h.row(&row.join(","), 2, "t.csv").unwrap();
        assert_eq!(parsed.sequence, "s1");
        // waist.x is the second of the waist's three columns (z, x, y).
        assert_eq!(parsed.positions[[0, 0]], 1.0);
        assert_eq!(parsed.positions[[0, 2]], 0.0);
        row[10] = "nan".into();
        let error = h.row(&row.join(","), 3, "t.csv").unwrap_err().to_string();
        assert!(error.contains("t.csv line 3 column 11"), "{error}");
        assert!(h.row("s1,1,squat", 4, "t.csv").is_err());
    }

    /// Quoted fields (as pandas or a spreadsheet writes them) are read, and a label with a comma or a
    /// quote is quoted by the writer and read back whole.
    #[test]
    fn quoted_fields_are_read_and_written_as_csv_quotes_them() {
        let joints = Layout::UiPrmd.joint_count();
        let positions = Array3::from_shape_fn((2, joints, 3), |(t, j, c)| {
            (t * 100 + j * 3 + c) as f64 / 8.0 - 3.0
        });
        let skeleton = SkeletonSequence::new(Layout::UiPrmd, positions, None).unwrap();
        let mut bytes = Vec::new();
        let label = "drinking, \"water\"";
        write_skeleton_csv(&mut bytes, true, "take 1", 3, label, &skeleton).unwrap();
        let text = String::from_utf8(bytes).unwrap();
        let first_row = text.lines().nth(1).unwrap();
        assert!(
            first_row.starts_with("take 1,3,\"drinking, \"\"water\"\"\",0,"),
            "{first_row}"
        );
        let read = parse(text.as_bytes(), "t.csv", &Options::default()).unwrap();
        assert_eq!(read.len(), 1);
        assert_eq!(read[0].label.as_deref(), Some(label));
        assert_eq!(read[0].positions, skeleton.positions());
        // A header and a row with every field quoted, and a trailing comma.
        let quoted: String = text
            .lines()
            .take(2)
            .map(|line| {
                let fields = csv_fields(line);
                let quoted: Vec<String> = fields
                    .iter()
                    .map(|f| format!("\"{}\"", f.replace('"', "\"\"")))
                    .collect();
                format!("{},\n", quoted.join(","))
            })
            .collect();
        let again = parse(quoted.as_bytes(), "q.csv", &Options::default()).unwrap();
        assert_eq!(again[0].label.as_deref(), Some(label));
        assert_eq!(again[0].positions.dim().0, 1);
    }
}
