//! What `synthetic_capture` writes and outputs besides the pixels: the true response as a
//! Table and as CSV, and the files of its `folder` (the bracket's PNGs, `exposures.csv`,
//! `response.csv`, the ground truth as EXR and PFM), each written atomically.

use std::path::Path;

use specgraph_capture::synthetic::KneeResponse;
use specgraph_core::{Cell, ChannelLayout, Exposure, FileRecord, Image, NodeError, Table};

use crate::io::exr::{self as exr_io, ExrCompression};
use crate::io::write_atomic;

/// The true response as a Table `code,R,G,B` (the same curve for every channel).
pub fn response_table(r: &KneeResponse) -> Table {
    Table {
        columns: vec!["code".into(), "R".into(), "G".into(), "B".into()],
        rows: r
            .code_table()
            .iter()
            .enumerate()
            .map(|(z, &x)| {
                vec![
                    Cell::Num(z as f64),
                    Cell::Num(x),
                    Cell::Num(x),
                    Cell::Num(x),
                ]
            })
            .collect(),
    }
}

/// A response table as CSV text.
pub fn table_csv(t: &Table) -> String {
    let mut s = t.columns.join(",");
    s.push('\n');
    for row in &t.rows {
        let cells: Vec<String> = row
            .iter()
            .map(|c| match c {
                Cell::Num(v) => format!("{v:e}"),
                Cell::Text(t) => t.clone(),
                Cell::Bool(b) => b.to_string(),
            })
            .collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

fn pfm_bytes(img: &Image) -> Vec<u8> {
    // Portable float map, colour, little-endian (negative scale), rows bottom to top.
    let mut out = format!("PF\n{} {}\n-1.0\n", img.width, img.height).into_bytes();
    for y in (0..img.height).rev() {
        for v in &img.data[y * img.width * 3..(y + 1) * img.width * 3] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// What goes into the folder.
pub struct Written<'a> {
    /// The bracket, each exposure written to its own `path`.
    pub exposures: &'a [Exposure],
    /// The true camera RGB.
    pub truth: &'a Image,
    pub response: &'a Table,
    /// The spectral reflectance and radiance, with `spectral_truth`.
    pub spectral: Option<(&'a Image, &'a Image)>,
}

/// Write the files of `folder` (module doc), in a fixed order; their records.
pub fn write_files(folder: &Path, w: &Written<'_>) -> Result<Vec<FileRecord>, NodeError> {
    let mut files: Vec<FileRecord> = Vec::new();
    let mut index = String::from("file,time_s\n");
    for ex in w.exposures {
        let rgb = Image::new(
            ex.width,
            ex.height,
            ChannelLayout::Named(vec!["R".into(), "G".into(), "B".into()]),
            ex.data.iter().map(|&c| f32::from(c) / 255.0).collect(),
        );
        let bytes = crate::io::write_image::encode_png(&rgb, 8)
            .map_err(|e| NodeError::file(&ex.path, e))?;
        files.push(write_atomic(&ex.path, &bytes)?);
        let fname = ex.path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        index.push_str(&format!("{fname},{:e}\n", ex.time));
    }
    files.push(write_atomic(
        &folder.join("exposures.csv"),
        index.as_bytes(),
    )?);
    files.push(write_atomic(
        &folder.join("response.csv"),
        table_csv(w.response).as_bytes(),
    )?);
    files.push(exr_io::write(
        &folder.join("camera_rgb.exr"),
        w.truth,
        ExrCompression::Zip,
    )?);
    files.push(write_atomic(
        &folder.join("camera_rgb.pfm"),
        &pfm_bytes(w.truth),
    )?);
    if let Some((reflectance, radiance)) = w.spectral {
        files.push(exr_io::write(
            &folder.join("reflectance.exr"),
            reflectance,
            ExrCompression::Zip,
        )?);
        files.push(exr_io::write(
            &folder.join("radiance.exr"),
            radiance,
            ExrCompression::Zip,
        )?);
    }
    Ok(files)
}
