//! Writers of small dataset files from the formats' specifications (`docs/datasets.md`), shared by the
//! loader tests.
#![allow(dead_code)]

use std::io::Write;
use std::path::Path;

/// Writes `contents` to `dir/relative`, creating folders.
pub fn write(dir: &Path, relative: &str, contents: &[u8]) {
    let path = dir.join(relative);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).expect("create test folder");
    }
    std::fs::write(&path, contents).expect("write test file");
}

/// Gzips bytes.
pub fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    encoder.write_all(bytes).expect("gzip");
    encoder.finish().expect("gzip")
}

/// The position CAD-60 test files give joint `joint` at frame `frame` (mm).
pub fn cad60_position(frame: usize, joint: usize) -> [f64; 3] {
    [
        -300.0 + 10.0 * joint as f64 + frame as f64,
        500.0 - 50.0 * joint as f64,
        2400.0 + 0.5 * frame as f64,
    ]
}

/// A CAD-60 skeleton file of `frames` frames, the trailing comma and the final `END`; joint 14's
/// confidence is 0 in odd frames.
pub fn cad60_file(frames: usize) -> String {
    let mut out = String::new();
    for frame in 0..frames {
        out.push_str(&format!("{},", frame + 1));
        for joint in 0..15 {
            let p = cad60_position(frame, joint);
            let confidence = if joint == 14 && frame % 2 == 1 { 0 } else { 1 };
            if joint < 11 {
                out.push_str("1.0,0.0,0.0,0.0,1.0,0.0,0.0,0.0,1.0,1,");
            }
            out.push_str(&format!(
                "{:.1},{:.1},{:.1},{confidence},",
                p[0], p[1], p[2]
            ));
        }
        out.push('\n');
    }
    out.push_str("END");
    out
}

/// A CAD-60 `labels.csv` for the given `(id, person, activity, frames)` rows.
pub fn cad60_labels(rows: &[(&str, u32, &str, usize)]) -> String {
    let mut out = String::from("sequence_id,person,official_folder,activity,frames,label_source\n");
    for (id, person, activity, frames) in rows {
        out.push_str(&format!(
            "{id},{person},data{person},{activity},{frames},test\n"
        ));
    }
    out
}

/// A UI-PRMD table of `frames` lines of 66 values, each `f(frame, column)`.
pub fn ui_prmd_table(frames: usize, f: &dyn Fn(usize, usize) -> f64) -> String {
    let mut out = String::new();
    for frame in 0..frames {
        let line: Vec<String> = (0..66).map(|c| format!("{:.6}", f(frame, c))).collect();
        out.push_str(&line.join(","));
        out.push('\n');
    }
    out
}

/// An MSR Action3D skeleton file: `frames` x 20 lines of `x y z confidence`.
pub fn msr_file(frames: usize, zero: bool) -> String {
    let mut out = String::new();
    for frame in 0..frames {
        for joint in 0..20 {
            if zero {
                out.push_str("0 0 0 0\n");
            } else {
                out.push_str(&format!(
                    "{:.4} {:.4} {:.4} 1\n",
                    0.01 * joint as f64,
                    0.1 * frame as f64,
                    2.5
                ));
            }
        }
    }
    out
}

/// A UTKinect joints file: one line per frame id, `id` then 20 joints x (x, y, z).
pub fn utkinect_joints(ids: &[u32]) -> String {
    let mut out = String::new();
    for &id in ids {
        out.push_str(&id.to_string());
        for joint in 0..20 {
            out.push_str(&format!(
                "  {:.4} {:.4} {:.4}",
                0.01 * joint as f64,
                0.001 * id as f64,
                3.0
            ));
        }
        out.push('\n');
    }
    out
}

/// A Kinect v2 body CSV: `empty` blank lines, then `frames` lines of 25 x (x, y, z, state) and a trailing
/// comma.
pub fn kinect_v2_file(empty: usize, frames: usize) -> String {
    let mut out = "\n".repeat(empty);
    for frame in 0..frames {
        for joint in 0..25 {
            out.push_str(&format!(
                "{:.3},{:.3},{:.3},{},",
                0.01 * joint as f64,
                0.02 * frame as f64,
                2.0,
                if joint == 24 { 1 } else { 2 }
            ));
        }
        out.push('\n');
    }
    out
}

/// A grayscale PNG of `width` x `height` whose pixel (x, y) is `f(x, y)`.
pub fn png(width: u32, height: u32, f: &dyn Fn(u32, u32) -> u8) -> Vec<u8> {
    let image = image::GrayImage::from_fn(width, height, |x, y| image::Luma([f(x, y)]));
    let mut out = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut out, image::ImageFormat::Png)
        .expect("encode png");
    out.into_inner()
}

/// A MAT v5 data element: tag, data, padding to 8 bytes (little-endian).
pub fn mat_element(kind: u32, data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&kind.to_le_bytes());
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
    while out.len() % 8 != 0 {
        out.push(0);
    }
    out
}

/// A MAT v5 small data element (at most 4 bytes of data packed into the tag's 8 bytes).
pub fn mat_small_element(kind: u32, data: &[u8]) -> Vec<u8> {
    assert!(data.len() <= 4);
    let mut out = Vec::new();
    out.extend_from_slice(&(((data.len() as u32) << 16) | kind).to_le_bytes());
    out.extend_from_slice(data);
    out.resize(8, 0);
    out
}

fn mat_header(flags: u32, dims: &[i32], name: &str) -> Vec<u8> {
    let mut out = mat_element(6, &[flags.to_le_bytes(), 0u32.to_le_bytes()].concat());
    let dims: Vec<u8> = dims.iter().flat_map(|d| d.to_le_bytes()).collect();
    out.extend(mat_element(5, &dims));
    out.extend(mat_element(1, name.as_bytes()));
    out
}

/// A logical `h x w x f` array (class uint8 with the logical flag), column-major `data`, as a full
/// `miMATRIX` element.
pub fn mat_logical(name: &str, dims: [usize; 3], data: &[u8]) -> Vec<u8> {
    let mut body = mat_header(
        9 | 0x0200,
        &[dims[0] as i32, dims[1] as i32, dims[2] as i32],
        name,
    );
    body.extend(mat_element(2, data));
    mat_element(14, &body)
}

/// A double `rows x cols` array as a full `miMATRIX` element.
pub fn mat_double(name: &str, rows: usize, cols: usize, data: &[f64]) -> Vec<u8> {
    let mut body = mat_header(6, &[rows as i32, cols as i32], name);
    let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
    body.extend(mat_element(9, &bytes));
    mat_element(14, &body)
}

/// A 1x1 struct variable whose fields are full `miMATRIX` elements (written with empty names).
pub fn mat_struct(name: &str, fields: &[(&str, Vec<u8>)]) -> Vec<u8> {
    let mut body = mat_header(2, &[1, 1], name);
    let length = 32usize;
    body.extend(mat_small_element(5, &(length as i32).to_le_bytes()));
    let mut names = Vec::new();
    for (field, _) in fields {
        let mut n = field.as_bytes().to_vec();
        n.resize(length, 0);
        names.extend(n);
    }
    body.extend(mat_element(1, &names));
    for (_, value) in fields {
        body.extend_from_slice(value);
    }
    mat_element(14, &body)
}

/// A MAT v5 file of the given top-level elements; `compressed` wraps each in a zlib `miCOMPRESSED`.
pub fn mat_file(elements: &[Vec<u8>], compressed: bool) -> Vec<u8> {
    let mut out = b"MATLAB 5.0 MAT-file, Platform: test, Created on: today".to_vec();
    out.resize(116, b' ');
    out.extend_from_slice(&[0u8; 8]);
    out.extend_from_slice(&0x0100u16.to_le_bytes());
    out.extend_from_slice(b"IM");
    for element in elements {
        if compressed {
            let mut encoder =
                flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
            encoder.write_all(element).expect("zlib");
            let packed = encoder.finish().expect("zlib");
            out.extend_from_slice(&15u32.to_le_bytes());
            out.extend_from_slice(&(packed.len() as u32).to_le_bytes());
            out.extend(packed);
        } else {
            out.extend_from_slice(element);
        }
    }
    out
}
