//! Where each file of the disk cache lives (the module doc of [`super`] has the layout), and
//! what a file's name says it is.

use std::path::{Path, PathBuf};

use super::super::{Hash, Key};

/// The version folder this build reads and writes.
pub(super) const VERSION: &str = "v3";

/// The paths of one cache folder.
#[derive(Clone, Debug)]
pub(super) struct Layout {
    pub(super) root: PathBuf,
}

impl Layout {
    pub(super) fn version_dir(&self) -> PathBuf {
        self.root.join(VERSION)
    }

    pub(super) fn blobs_dir(&self) -> PathBuf {
        self.version_dir().join("blobs")
    }

    pub(super) fn ledger_path(&self) -> PathBuf {
        self.version_dir().join("size")
    }

    pub(super) fn entry_path(&self, key: &Key) -> PathBuf {
        let hex = key.hex();
        self.version_dir()
            .join(&hex[..2])
            .join(format!("{hex}.entry"))
    }

    pub(super) fn blob_path(&self, hash: &Hash) -> PathBuf {
        let hex = hash.hex();
        self.blobs_dir().join(&hex[..2]).join(format!("{hex}.blob"))
    }

    /// The folders of older formats, which this build never reads.
    pub(super) fn old_version_dirs(&self) -> Vec<PathBuf> {
        ["v1", "v2"]
            .iter()
            .map(|v| self.root.join(v))
            .filter(|p| std::fs::symlink_metadata(p).is_ok_and(|m| m.is_dir()))
            .collect()
    }
}

/// A two-digit shard folder name (`ab`), as entries and blobs are spread.
pub(super) fn is_shard_name(name: &str) -> bool {
    name.len() == 2
        && name
            .bytes()
            .all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase())
}

/// The hash a file named `<hex>.<ext>` in shard folder `shard` holds, if its name is one the
/// cache writes.
pub(super) fn named_hash(shard: &str, file: &str, ext: &str) -> Option<Hash> {
    let hex = file.strip_suffix(ext)?.strip_suffix('.')?;
    let h = Hash::from_hex(hex)?;
    (h.hex() == hex && hex.starts_with(shard)).then_some(h)
}

/// Whether a file name is a temporary file of the atomic writer (`.specgraph-….tmp`).
pub(super) fn is_temp_name(file: &str) -> bool {
    Path::new(file).extension().is_some_and(|e| e == "tmp")
}
