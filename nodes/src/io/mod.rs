//! Writing results to disk. Every writer goes through [`write_atomic`], a thin wrapper over the
//! engine's one atomic writer ([`specgraph_core::atomic`]: temp file in the destination folder,
//! fsync, rename, fsync the folder, the umask's mode), which also returns the file's record.

use std::path::Path;

use specgraph_core::{FileRecord, NodeError};

pub mod exr;
pub mod write_image;
pub mod write_table;

/// Write `bytes` to `path` atomically and return its record (path + blake3 of the bytes).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<FileRecord, NodeError> {
    specgraph_core::atomic::write_atomic(path, bytes)
        .map_err(|e| NodeError::file(path, format!("cannot write: {e}")))?;
    Ok(FileRecord {
        path: path.to_path_buf(),
        hash: *blake3::hash(bytes).as_bytes(),
        bytes: bytes.len() as u64,
    })
}
