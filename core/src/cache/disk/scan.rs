//! Listing the cache folder without ever following a symbolic link: the kind of every name
//! comes from the folder listing itself (`DirEntry::file_type`, `lstat`), so a link is listed
//! as a link — reported, and removed as a link, never descended into — and what it points to
//! is never listed, evicted or cleared.

use std::fs::Metadata;
use std::path::{Path, PathBuf};

use super::super::Hash;
use super::file::kind_of;
use super::layout::{is_shard_name, is_temp_name, named_hash, Layout};

/// A file of the cache folder with its metadata (the file's own, not a link target's).
pub(super) type FileMeta = (PathBuf, Metadata);

/// What a scan of the folder found.
#[derive(Default)]
pub(super) struct Scan {
    /// `<kk>/<key>.entry`, with the key its name gives.
    pub(super) entries: Vec<(Hash, FileMeta)>,
    /// `blobs/<hh>/<hash>.blob`, with the hash its name gives.
    pub(super) blobs: Vec<(Hash, FileMeta)>,
    /// Temporary files of the atomic writer (a killed writer leaves one).
    pub(super) temps: Vec<FileMeta>,
    /// Everything else: symlinks, FIFOs and devices, files and folders under names the cache
    /// never writes. Never read; `cache verify --repair` removes them.
    pub(super) junk: Vec<Junk>,
}

/// A name in the cache folder that is not the cache's.
pub(super) struct Junk {
    pub(super) path: PathBuf,
    /// What it is ("a symbolic link", "a FIFO", "a file the cache does not write", …).
    pub(super) what: String,
    /// A real folder (removed with what is in it, never through a link).
    pub(super) dir: bool,
    /// A symlink, FIFO, device or socket: what the cache must never open or follow.
    pub(super) special: bool,
}

impl Scan {
    /// Bytes of the entries, blobs and temporary files: what the folder holds for the cache,
    /// and what the cap bounds.
    pub(super) fn bytes(&self) -> u64 {
        let files = self
            .entries
            .iter()
            .chain(&self.blobs)
            .map(|(_, (_, m))| m.len());
        files.chain(self.temps.iter().map(|(_, m)| m.len())).sum()
    }
}

/// One name of a listed folder: its path, name and own metadata.
fn list(dir: &Path) -> Vec<(PathBuf, String, Metadata)> {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    rd.flatten()
        .filter_map(|d| {
            // On unix `DirEntry::metadata` is `fstatat(AT_SYMLINK_NOFOLLOW)`: the link's own.
            let m = d.metadata().ok()?;
            let name = d.file_name().to_string_lossy().into_owned();
            Some((d.path(), name, m))
        })
        .collect()
}

impl Scan {
    fn junk(&mut self, path: PathBuf, m: &Metadata, what: Option<&str>) {
        let t = m.file_type();
        let what = match what {
            Some(w) if t.is_file() || t.is_dir() => w.to_string(),
            _ => kind_of(&t).to_string(),
        };
        self.junk.push(Junk {
            path,
            what,
            dir: t.is_dir(),
            special: !t.is_file() && !t.is_dir(),
        });
    }

    /// The files of one shard folder (`<kk>/` or `blobs/<hh>/`).
    fn shard(&mut self, dir: &Path, shard: &str, blobs: bool) {
        let ext = if blobs { "blob" } else { "entry" };
        for (p, name, m) in list(dir) {
            if !m.is_file() {
                self.junk(p, &m, Some("a folder the cache does not write"));
            } else if is_temp_name(&name) {
                self.temps.push((p, m));
            } else if let Some(h) = named_hash(shard, &name, ext) {
                if blobs {
                    self.blobs.push((h, (p, m)));
                } else {
                    self.entries.push((h, (p, m)));
                }
            } else {
                self.junk(p, &m, Some("a file the cache does not write"));
            }
        }
    }
}

/// Every entry, blob and temporary file of the folder, and what else is there.
pub(super) fn scan(layout: &Layout) -> Scan {
    let mut s = Scan::default();
    let v = layout.version_dir();
    match std::fs::symlink_metadata(&v) {
        Ok(m) if m.is_dir() => {}
        Ok(m) => {
            s.junk(v, &m, None);
            return s;
        }
        Err(_) => return s,
    }
    for (p, name, m) in list(&v) {
        let dir = m.is_dir();
        match name.as_str() {
            "blobs" if dir => {
                for (bp, bname, bm) in list(&p) {
                    if bm.is_dir() && is_shard_name(&bname) {
                        s.shard(&bp, &bname, true);
                    } else {
                        s.junk(bp, &bm, Some("a name the cache does not write"));
                    }
                }
            }
            "tmp" if dir => {
                for (tp, _, tm) in list(&p) {
                    if tm.is_file() {
                        s.temps.push((tp, tm));
                    } else {
                        s.junk(tp, &tm, Some("a folder the cache does not write"));
                    }
                }
            }
            "size" if m.is_file() => {}
            n if dir && is_shard_name(n) => s.shard(&p, n, false),
            _ => s.junk(p, &m, Some("a name the cache does not write")),
        }
    }
    s
}
