//! Writing results to disk. Every writer goes through [`write_atomic`]: the bytes go to a
//! temporary file in the destination folder, which is then renamed over the destination, so a
//! failed or interrupted run never leaves a half-written file.

use std::io::Write;
use std::path::Path;

use specgraph_core::{FileRecord, NodeError};

pub mod exr;
pub mod write_image;
pub mod write_table;

/// Write `bytes` to `path` atomically and return its record (path + blake3 of the bytes).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<FileRecord, NodeError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir)
        .map_err(|e| NodeError::file(dir, format!("cannot create folder: {e}")))?;
    let mut tmp = tempfile::Builder::new()
        .prefix(".specgraph-")
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|e| NodeError::file(path, format!("cannot create temporary file: {e}")))?;
    tmp.write_all(bytes)
        .and_then(|_| tmp.flush())
        .map_err(|e| NodeError::file(path, format!("cannot write: {e}")))?;
    tmp.persist(path)
        .map_err(|e| NodeError::file(path, format!("cannot rename into place: {}", e.error)))?;
    Ok(FileRecord {
        path: path.to_path_buf(),
        hash: *blake3::hash(bytes).as_bytes(),
        bytes: bytes.len() as u64,
    })
}
