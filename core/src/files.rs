//! A file's identity (issue 21): how a path written in a graph becomes the file a node reads,
//! and how that file enters a cache key.
//!
//! A graph names files relative to its own folder (design.md §3.1). Whether the user typed
//! `specgraph run graphs/x.ron`, an absolute path, `cd graphs; specgraph run x.ron` or went
//! through a symlinked folder must not change which file is read nor the key it gives: once
//! that depended on how the path was typed, an edited mesh was served from the cache.
//!
//! **Architecture Invariant:** a path a node reads is resolved exactly once, by
//! [`resolve`], against the graph's folder made absolute when the graph is loaded
//! ([`graph_dir`]), or against the folder of the file that names it (a scene file's meshes).
//! What a node declares ([`crate::node::NodeInstance::file_dependencies`]) is therefore
//! absolute, and nothing downstream (the scheduler, `validate`) joins it to a folder again.
//!
//! **Architecture Invariant:** a file enters a cache key by its *content* ([`digest`]) and,
//! through the params, by the path as the user wrote it; never by the working directory, the
//! absolute path or how the graph's path was typed.

use std::io::Read;
use std::path::Path;

use crate::cache::Hash;

pub use specgraph_types::files::{
    absolute, graph_dir, open_limited, read_limited, read_text_limited, resolve, LimitedFile,
    ReadError,
};

/// Largest file hashed for a key: the largest any reader takes (an EXR, a mesh); a larger
/// one is unreadable here and its node's own read says why.
pub const MAX_DIGEST_BYTES: u64 = 16 << 30;

/// What a declared file contributes to a cache key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileDigest {
    /// blake3 of the file's bytes.
    Content(Hash),
    /// Missing, a folder, or unreadable: the node's evaluation reports why.
    Unreadable,
}

/// The digest of the file at `path` (already resolved), hashed as it streams so a large mesh
/// is never held whole for its key.
pub fn digest(path: &Path) -> FileDigest {
    // A FIFO or a device is unreadable, at once (a plain open of a FIFO blocks the run).
    let Ok(mut f) = open_limited(path, MAX_DIGEST_BYTES) else {
        return FileDigest::Unreadable;
    };
    let mut h = blake3::Hasher::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        match f.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => {
                h.update(&buf[..n]);
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(_) => return FileDigest::Unreadable,
        }
    }
    FileDigest::Content(Hash(*h.finalize().as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_digest_is_the_content_hash_and_missing_or_a_folder_is_unreadable() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.csv");
        // Larger than one read buffer, so the streaming path is exercised.
        let bytes: Vec<u8> = (0..200_000u32).map(|i| (i % 251) as u8).collect();
        std::fs::write(&p, &bytes).unwrap();
        assert_eq!(digest(&p), FileDigest::Content(Hash::of(&bytes)));
        assert_eq!(digest(&dir.path().join("none")), FileDigest::Unreadable);
        assert_eq!(digest(dir.path()), FileDigest::Unreadable);
    }
}
