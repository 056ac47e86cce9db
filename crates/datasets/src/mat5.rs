//! A reader for the subset of MATLAB's Level 5 MAT-file format that the Weizmann masks use.
//!
//! Supported: the 128-byte header (little- or big-endian, `IM`/`MI`), top-level `miCOMPRESSED` (zlib)
//! and `miMATRIX` elements, the small data element format, numeric and logical arrays of every integer and
//! floating class (uint8 and logical data kept as bytes, everything else as `f64`), char arrays, structs
//! (field names, every element's fields) and cell arrays. Sparse, complex, object and function-handle
//! arrays are read past and returned as [`Value::Unsupported`]. Arrays are column-major as MATLAB stores
//! them. Every offset and length is checked: a truncated or garbled file is an error, never a panic.

use std::io::Read;

use super::LoadError;

const MI_INT8: u32 = 1;
const MI_UINT8: u32 = 2;
const MI_INT16: u32 = 3;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_SINGLE: u32 = 7;
const MI_DOUBLE: u32 = 9;
const MI_INT64: u32 = 12;
const MI_UINT64: u32 = 13;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
const MI_UTF8: u32 = 16;

const MX_CELL: u8 = 1;
const MX_STRUCT: u8 = 2;
const MX_CHAR: u8 = 4;
const MX_DOUBLE: u8 = 6;
const MX_UINT64: u8 = 15;
const MX_INT8: u8 = 8;
const MX_UINT8: u8 = 9;

/// Decompressed elements larger than this are refused (a guard against zlib bombs).
const MAX_DECOMPRESSED: u64 = 1 << 32;

/// The numbers of an array.
#[derive(Debug, Clone, PartialEq)]
pub enum Data {
    /// uint8, int8 and logical arrays stored as bytes (int8 as its two's-complement byte).
    Bytes(Vec<u8>),
    /// Every other numeric class, converted to `f64`.
    Float(Vec<f64>),
}

impl Data {
    /// The number of elements.
    pub fn len(&self) -> usize {
        match self {
            Data::Bytes(v) => v.len(),
            Data::Float(v) => v.len(),
        }
    }

    /// True if there are no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A MATLAB value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A numeric or logical array.
    Array {
        /// Dimensions (at least 2), column-major.
        dims: Vec<usize>,
        /// The MATLAB class number (6 double, 9 uint8, ...).
        class: u8,
        /// Whether the logical flag is set.
        logical: bool,
        /// The elements, column-major.
        data: Data,
    },
    /// A char array, as text (column-major order, which for a row vector is the string).
    Char {
        /// Dimensions.
        dims: Vec<usize>,
        /// The characters.
        text: String,
    },
    /// A struct array: `values[element * fields.len() + field]`.
    Struct {
        /// Dimensions of the struct array.
        dims: Vec<usize>,
        /// The field names in order.
        fields: Vec<String>,
        /// The field values.
        values: Vec<Value>,
    },
    /// A cell array, column-major.
    Cell {
        /// Dimensions.
        dims: Vec<usize>,
        /// The cells.
        values: Vec<Value>,
    },
    /// A class this reader does not decode (sparse, complex, object, function handle), or an empty matrix
    /// element; the class number is given (0 for an empty element).
    Unsupported {
        /// The MATLAB class number.
        class: u8,
    },
}

impl Value {
    /// For a struct, the value of `field` in element 0.
    pub fn field(&self, field: &str) -> Option<&Value> {
        match self {
            Value::Struct { fields, values, .. } => {
                let index = fields.iter().position(|f| f == field)?;
                values.get(index)
            }
            _ => None,
        }
    }
}

/// A named top-level variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// The variable name.
    pub name: String,
    /// Its value.
    pub value: Value,
}

struct Reader<'a> {
    bytes: &'a [u8],
    big_endian: bool,
    file: &'a str,
    /// Added to offsets in messages (the position of a compressed element's data in the file).
    base: usize,
}

impl<'a> Reader<'a> {
    fn error(&self, offset: usize, message: impl Into<String>) -> LoadError {
        LoadError::Mat {
            file: self.file.to_string(),
            offset: self.base + offset,
            message: message.into(),
        }
    }

    fn slice(&self, at: usize, len: usize) -> Result<&'a [u8], LoadError> {
        at.checked_add(len)
            .and_then(|end| self.bytes.get(at..end))
            .ok_or_else(|| self.error(at, format!("truncated: {len} bytes needed")))
    }

    fn u32_at(&self, at: usize) -> Result<u32, LoadError> {
        let b = self.slice(at, 4)?;
        let b = [b[0], b[1], b[2], b[3]];
        Ok(if self.big_endian {
            u32::from_be_bytes(b)
        } else {
            u32::from_le_bytes(b)
        })
    }

    /// Reads the element at `at`: its type, its data, and the offset of the next element.
    fn element(&self, at: usize, padded: bool) -> Result<(u32, &'a [u8], usize), LoadError> {
        let first = self.u32_at(at)?;
        if first >> 16 != 0 {
            // Small data element: type and size share the first word, data in the second.
            let kind = first & 0xffff;
            let size = (first >> 16) as usize;
            if size > 4 {
                return Err(self.error(at, format!("small element of {size} bytes (at most 4)")));
            }
            return Ok((kind, self.slice(at + 4, size)?, at + 8));
        }
        let size = self.u32_at(at + 4)? as usize;
        let data = self.slice(at + 8, size)?;
        let mut next = at + 8 + size;
        if padded {
            next = next
                .div_ceil(8)
                .saturating_mul(8)
                .min(self.bytes.len().max(next));
        }
        Ok((first, data, next))
    }

    fn numbers(&self, kind: u32, data: &[u8], at: usize) -> Result<Vec<f64>, LoadError> {
        let width = match kind {
            MI_INT8 | MI_UINT8 => 1,
            MI_INT16 | MI_UINT16 => 2,
            MI_INT32 | MI_UINT32 | MI_SINGLE => 4,
            MI_DOUBLE | MI_INT64 | MI_UINT64 => 8,
            other => return Err(self.error(at, format!("data type {other} is not numeric"))),
        };
        if data.len() % width != 0 {
            return Err(self.error(
                at,
                format!(
                    "{} bytes is not a whole number of {width}-byte values",
                    data.len()
                ),
            ));
        }
        let big = self.big_endian;
        Ok(data
            .chunks_exact(width)
            .map(|c| {
                let mut b = [0u8; 8];
                b[..width].copy_from_slice(c);
                if big {
                    b[..width].reverse();
                }
                match kind {
                    MI_INT8 => f64::from(c[0] as i8),
                    MI_UINT8 => f64::from(c[0]),
                    MI_INT16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
                    MI_UINT16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
                    MI_INT32 => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    MI_UINT32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    MI_SINGLE => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    MI_INT64 => i64::from_le_bytes(b) as f64,
                    MI_UINT64 => u64::from_le_bytes(b) as f64,
                    _ => f64::from_le_bytes(b),
                }
            })
            .collect())
    }

    /// Parses the body of a `miMATRIX` element (`data`, starting at `at`); returns its name and value.
    fn matrix(
        &self,
        data: &'a [u8],
        at: usize,
        depth: usize,
    ) -> Result<(String, Value), LoadError> {
        if depth > 32 {
            return Err(self.error(at, "arrays nested more than 32 deep"));
        }
        if data.is_empty() {
            return Ok((String::new(), Value::Unsupported { class: 0 }));
        }
        let sub = Reader {
            bytes: data,
            big_endian: self.big_endian,
            file: self.file,
            base: self.base + at,
        };
        let (kind, flags, next) = sub.element(0, true)?;
        if kind != MI_UINT32 || flags.len() < 8 {
            return Err(sub.error(0, "expected the array flags (miUINT32, 8 bytes)"));
        }
        let word = sub.u32_at(8)?;
        let class = (word & 0xff) as u8;
        let logical = word & 0x0200 != 0;
        let complex = word & 0x0800 != 0;
        let (kind, dims_data, next) = sub.element(next, true)?;
        if kind != MI_INT32 {
            return Err(sub.error(next, "expected the dimensions (miINT32)"));
        }
        let dims: Vec<usize> = sub
            .numbers(MI_INT32, dims_data, next)?
            .into_iter()
            .map(|d| if d < 0.0 { usize::MAX } else { d as usize })
            .collect();
        if dims.len() < 2 || dims.contains(&usize::MAX) {
            return Err(sub.error(next, format!("bad dimensions {dims:?}")));
        }
        let count = dims
            .iter()
            .try_fold(1usize, |acc, &d| acc.checked_mul(d))
            .ok_or_else(|| sub.error(next, format!("dimensions {dims:?} overflow")))?;
        let (kind, name_data, mut next) = sub.element(next, true)?;
        if kind != MI_INT8 && kind != MI_UTF8 && kind != MI_UINT8 {
            return Err(sub.error(next, "expected the array name (miINT8)"));
        }
        let name = String::from_utf8_lossy(name_data).into_owned();
        let value = match class {
            MX_STRUCT => {
                let (kind, length, after) = sub.element(next, true)?;
                let length = sub.numbers(kind, length, next)?;
                let length = length.first().copied().unwrap_or(0.0);
                if !(1.0..=4096.0).contains(&length) {
                    return Err(sub.error(next, format!("bad field name length {length}")));
                }
                let length = length as usize;
                let (_, names, after) = sub.element(after, true)?;
                if names.len() % length != 0 {
                    return Err(sub.error(after, "field names are not a whole number of names"));
                }
                let fields: Vec<String> = names
                    .chunks(length)
                    .map(|n| {
                        let end = n.iter().position(|&b| b == 0).unwrap_or(n.len());
                        String::from_utf8_lossy(&n[..end]).into_owned()
                    })
                    .collect();
                next = after;
                let total = count
                    .checked_mul(fields.len())
                    .ok_or_else(|| sub.error(next, "struct too large"))?;
                let mut values = Vec::with_capacity(total.min(1 << 16));
                for _ in 0..total {
                    let (kind, body, after) = sub.element(next, true)?;
                    if kind != MI_MATRIX {
                        return Err(sub.error(
                            next,
                            format!("expected a field (miMATRIX), got type {kind}"),
                        ));
                    }
                    values.push(sub.matrix(body, next + 8, depth + 1)?.1);
                    next = after;
                }
                Value::Struct {
                    dims,
                    fields,
                    values,
                }
            }
            MX_CELL => {
                let mut values = Vec::with_capacity(count.min(1 << 16));
                for _ in 0..count {
                    let (kind, body, after) = sub.element(next, true)?;
                    if kind != MI_MATRIX {
                        return Err(
                            sub.error(next, format!("expected a cell (miMATRIX), got type {kind}"))
                        );
                    }
                    values.push(sub.matrix(body, next + 8, depth + 1)?.1);
                    next = after;
                }
                Value::Cell { dims, values }
            }
            MX_CHAR => {
                let (kind, body, _) = sub.element(next, true)?;
                let text = if kind == MI_UTF8 || kind == MI_UINT8 || kind == MI_INT8 {
                    String::from_utf8_lossy(body).into_owned()
                } else {
                    sub.numbers(kind, body, next)?
                        .into_iter()
                        .map(|c| char::from_u32(c as u32).unwrap_or('\u{fffd}'))
                        .collect()
                };
                Value::Char { dims, text }
            }
            MX_DOUBLE..=MX_UINT64 if !complex => {
                let (kind, body, _) = sub.element(next, true)?;
                let bytes_class = logical || class == MX_UINT8 || class == MX_INT8;
                let data = if bytes_class && (kind == MI_UINT8 || kind == MI_INT8) {
                    Data::Bytes(body.to_vec())
                } else if bytes_class {
                    Data::Bytes(
                        sub.numbers(kind, body, next)?
                            .into_iter()
                            .map(|v| v.clamp(0.0, 255.0) as u8)
                            .collect(),
                    )
                } else {
                    Data::Float(sub.numbers(kind, body, next)?)
                };
                if data.len() != count {
                    return Err(sub.error(
                        next,
                        format!(
                            "{} values for dimensions {dims:?} ({count} expected)",
                            data.len()
                        ),
                    ));
                }
                Value::Array {
                    dims,
                    class,
                    logical,
                    data,
                }
            }
            other => Value::Unsupported { class: other },
        };
        Ok((name, value))
    }
}

/// Parses a whole MAT v5 file (`file` names it in errors): its top-level variables, in file order.
pub fn parse(bytes: &[u8], file: &str) -> Result<Vec<Variable>, LoadError> {
    let header_error = |message: &str| LoadError::Mat {
        file: file.to_string(),
        offset: 0,
        message: message.to_string(),
    };
    if bytes.len() < 128 {
        return Err(header_error("shorter than the 128-byte MAT v5 header"));
    }
    if bytes.starts_with(b"MATLAB 7.3") || bytes.starts_with(b"\x89HDF") {
        return Err(header_error(
            "a MAT v7.3 (HDF5) file; save it with -v7 or -v6",
        ));
    }
    let big_endian = match &bytes[126..128] {
        b"IM" => false,
        b"MI" => true,
        _ => {
            return Err(header_error(
                "no MAT v5 endian indicator (IM/MI) at bytes 126-127",
            ))
        }
    };
    let reader = Reader {
        bytes,
        big_endian,
        file,
        base: 0,
    };
    let mut variables = Vec::new();
    let mut at = 128;
    while at < bytes.len() {
        if bytes.len() - at < 8 && bytes[at..].iter().all(|&b| b == 0) {
            break;
        }
        let (kind, data, next) = reader.element(at, false)?;
        match kind {
            MI_COMPRESSED => {
                let mut inflated = Vec::new();
                flate2::read::ZlibDecoder::new(data)
                    .take(MAX_DECOMPRESSED)
                    .read_to_end(&mut inflated)
                    .map_err(|e| reader.error(at + 8, format!("bad zlib data ({e})")))?;
                let inner = Reader {
                    bytes: &inflated,
                    big_endian,
                    file,
                    base: at + 8,
                };
                let (kind, body, _) = inner.element(0, true)?;
                if kind != MI_MATRIX {
                    return Err(inner.error(
                        0,
                        format!("compressed element holds type {kind}, not miMATRIX"),
                    ));
                }
                let (name, value) = inner.matrix(body, 8, 0)?;
                variables.push(Variable { name, value });
            }
            MI_MATRIX => {
                let (name, value) = reader.matrix(data, at + 8, 0)?;
                variables.push(Variable { name, value });
            }
            other => {
                return Err(reader.error(
                    at,
                    format!("top-level element of type {other}, expected miMATRIX or miCOMPRESSED"),
                ))
            }
        }
        // Uncompressed elements are padded to 8 bytes; compressed ones are not.
        at = if kind == MI_MATRIX {
            next.div_ceil(8).saturating_mul(8)
        } else {
            next
        };
    }
    Ok(variables)
}
