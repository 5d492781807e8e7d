//! [`DiskCache`]: the [`Store`] over a cache folder (the module doc of [`super`] has the
//! layout, the LRU and the ledger).

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, SystemTime};

use super::super::blob::BlobRef;
use super::super::entry::MAX_ENTRY_BYTES;
use super::super::{CacheError, CacheStats, Cleared, Hash, Key, Store};
use super::evict::{clear, evict, last_use, EVICTION};
use super::file::{open_regular, own_folder, read_bounded, read_exact_len, Refused};
use super::layout::Layout;
use super::ledger::{lock_ledger, Ledger, LockedLedger};
use super::scan::{scan, Scan};

/// The default size cap, as sccache's: 10 GiB.
pub const DEFAULT_CAP: u64 = 10 << 30;

/// Entries at least this large are fsynced (see [`DiskCache::write_file`]).
const SYNC_MIN_BYTES: usize = super::super::blob::BLOB_MIN_BYTES;

pub struct DiskCache {
    layout: Layout,
    cap: u64,
    /// The size ledger, opened on the first write; its mutex also keeps this process's
    /// threads from interleaving their updates, which a file lock does not.
    ledger: Mutex<Ledger>,
}

/// A refused file as the cache's error: a link or special file where the cache keeps its own
/// is corrupt (it is removed, as a link, by the caller).
fn refused(path: &Path, r: Refused) -> CacheError {
    match r {
        Refused::Absent => CacheError::Io {
            path: path.to_path_buf(),
            source: std::io::ErrorKind::NotFound.into(),
        },
        Refused::NotRegular(what) => CacheError::Corrupt {
            location: path.display().to_string(),
            reason: format!("{what}, not a regular file (the cache never follows one)"),
        },
        Refused::Io(source) => CacheError::Io {
            path: path.to_path_buf(),
            source,
        },
    }
}

/// The folder of `path` must be the cache's own (not a symlink to elsewhere) for the cache to
/// read or write in it; `Ok(false)` when it does not exist.
fn check_folder(path: &Path) -> Result<bool, CacheError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    own_folder(dir).map_err(|r| match r {
        Refused::NotRegular(what) => CacheError::Corrupt {
            location: dir.display().to_string(),
            reason: format!(
                "{what}, not a folder of the cache (the cache never follows one; \
                 `specgraph cache verify --repair` removes it)"
            ),
        },
        r => refused(dir, r),
    })
}

impl DiskCache {
    /// Open (creating if needed) a cache rooted at `root`, with the default cap.
    pub fn open(root: &Path) -> Result<DiskCache, CacheError> {
        Self::open_with_cap(root, DEFAULT_CAP)
    }

    /// Open with a size cap in bytes.
    ///
    /// A folder this process cannot write (read-only, another user's) opens all the same, as
    /// long as it exists: its entries are read, and each write fails with the folder's error,
    /// which the run reports. Whether `v3/tmp/` exists makes no difference (nothing is written
    /// there since the atomic writer puts its temporary files beside their targets).
    pub fn open_with_cap(root: &Path, cap: u64) -> Result<DiskCache, CacheError> {
        let c = DiskCache {
            layout: Layout {
                root: root.to_path_buf(),
            },
            cap,
            ledger: Mutex::new(Ledger::default()),
        };
        let v = c.layout.version_dir();
        for dir in [v.clone(), c.layout.blobs_dir()] {
            if let Err(Refused::NotRegular(what)) = own_folder(&dir) {
                return Err(CacheError::Corrupt {
                    location: dir.display().to_string(),
                    reason: format!(
                        "{what}, not a folder of the cache (the cache never follows one; \
                         remove it)"
                    ),
                });
            }
        }
        if let Err(source) = std::fs::create_dir_all(&v) {
            let read_only = matches!(
                source.kind(),
                std::io::ErrorKind::PermissionDenied | std::io::ErrorKind::ReadOnlyFilesystem
            );
            if !(read_only && root.is_dir()) {
                return Err(CacheError::Io { path: v, source });
            }
            return Ok(c);
        }
        let tag = root.join("CACHEDIR.TAG");
        // The standard marker that tells backup tools to skip this folder; best effort, and
        // created new only (never written through a link of that name).
        if let Ok(mut f) = std::fs::File::options()
            .write(true)
            .create_new(true)
            .open(&tag)
        {
            use std::io::Write;
            let _ =
                f.write_all(b"Signature: 8a477f597d28d172789f06886806bc55\n# specgraph cache\n");
        }
        Ok(c)
    }

    pub fn root(&self) -> &Path {
        &self.layout.root
    }

    pub fn cap(&self) -> u64 {
        self.cap
    }

    /// The file holding `key`'s entry.
    pub fn entry_path(&self, key: &Key) -> PathBuf {
        self.layout.entry_path(key)
    }

    /// The file holding blob `hash`.
    pub fn blob_path(&self, hash: &Hash) -> PathBuf {
        self.layout.blob_path(hash)
    }

    /// Write `bytes` to `path` through a temporary file and a rename: the only place a cache
    /// file (entry or blob) is written.
    ///
    /// Blobs and large entries are durable (the shared atomic writer: temp file in the file's
    /// folder, fsync, rename, fsync the folder, the umask's mode; crate::atomic). A small
    /// entry (under [`SYNC_MIN_BYTES`]: every entry whose pixels are blobs) skips the two
    /// fsyncs, which cost milliseconds each on a real disk and were most of a relight run's
    /// cache writes: it stays crash safe because it is checksummed — after a power loss it
    /// may be missing, empty or torn, and is then a miss (reported, deleted, recomputed),
    /// never a wrong result — and the blobs it refers to were made durable before it was
    /// written, so a durable entry never outlives its blobs. A killed process (not a power
    /// loss) loses nothing either way.
    fn write_file(&self, path: &Path, bytes: &[u8], blob: bool) -> Result<(), CacheError> {
        check_folder(path)?;
        // What is there under the file's name and is not a regular file (a link planted in
        // the folder) is replaced, as a link: the rename never writes through it.
        let r = if blob || bytes.len() >= SYNC_MIN_BYTES {
            crate::atomic::write_atomic(path, bytes)
        } else {
            crate::atomic::write_atomic_unsynced(path, bytes)
        };
        r.map_err(|source| CacheError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Every entry, blob and temporary file, and what else is there, never through a link.
    fn scan(&self) -> Scan {
        scan(&self.layout)
    }

    fn lock_ledger(&self) -> LockedLedger<'_> {
        lock_ledger(&self.ledger, &self.layout.ledger_path())
    }

    /// Count `bytes` just written into the ledger, and evict when the total passes the cap.
    fn grew(&self, bytes: u64) {
        let mut l = self.lock_ledger();
        let total = match l.0.read() {
            Some(s) => s.saturating_add(bytes),
            // The ledger's first use, or one found torn: count the folder (the scan includes
            // what was just written).
            None => self.scan().bytes(),
        };
        let total = if total > self.cap {
            // A poisoned lock only means a panic elsewhere; the listing is taken afresh.
            let _one = EVICTION.lock().unwrap_or_else(|e| e.into_inner());
            evict(self.scan(), self.cap, SystemTime::now())
        } else {
            total
        };
        l.0.write(total);
    }

    /// Remove one entry or blob file (a link itself, never its target) and take its bytes off
    /// the ledger; an absent file is already removed.
    fn remove_counted(&self, path: PathBuf) -> Result<(), CacheError> {
        let (len, counted) = match std::fs::symlink_metadata(&path) {
            Ok(m) => (m.len(), m.is_file()),
            Err(_) => (0, false),
        };
        match std::fs::remove_file(&path) {
            Ok(()) => {
                if counted {
                    let mut l = self.lock_ledger();
                    if let Some(s) = l.0.read() {
                        l.0.write(s.saturating_sub(len));
                    }
                }
                Ok(())
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(source) => Err(CacheError::Io { path, source }),
        }
    }

    /// Open a cache file as the cache's own: `Ok(None)` when absent; a link or special file
    /// there is removed (the link, not its target) and reported corrupt.
    fn open_own(&self, path: &Path) -> Result<Option<std::fs::File>, CacheError> {
        if !check_folder(path)? {
            return Ok(None);
        }
        match open_regular(path, false) {
            Ok(f) => Ok(Some(f)),
            Err(Refused::Absent) => Ok(None),
            Err(Refused::NotRegular(what)) => {
                let removed = std::fs::remove_file(path).is_ok();
                Err(CacheError::Corrupt {
                    location: path.display().to_string(),
                    reason: format!(
                        "{what}, not a regular file (the cache never follows one){}",
                        if removed { "; removed" } else { "" }
                    ),
                })
            }
            Err(r) => Err(refused(path, r)),
        }
    }

    /// Set a file's modification time to now (its last use); `Ok(false)` when it is absent or
    /// not the cache's own regular file.
    fn touch(path: &Path) -> std::io::Result<bool> {
        match open_regular(path, false) {
            Ok(f) => {
                f.set_modified(SystemTime::now())?;
                Ok(true)
            }
            Err(Refused::Absent | Refused::NotRegular(_)) => Ok(false),
            Err(Refused::Io(e)) => Err(e),
        }
    }

    /// The scan's figure as the ledger's (after a `clear`, a repair).
    pub(super) fn recount(&self) {
        let mut l = self.lock_ledger();
        let left = self.scan().bytes();
        l.0.write(left);
    }

    pub(super) fn layout(&self) -> &Layout {
        &self.layout
    }
}

impl Store for DiskCache {
    fn location(&self) -> String {
        self.layout.root.display().to_string()
    }

    fn location_of(&self, key: &Key) -> String {
        self.entry_path(key).display().to_string()
    }

    fn blob_location(&self, hash: &Hash) -> String {
        self.blob_path(hash).display().to_string()
    }

    fn get(&self, key: &Key) -> Result<Option<Vec<u8>>, CacheError> {
        let path = self.entry_path(key);
        let Some(f) = self.open_own(&path)? else {
            return Ok(None);
        };
        let bytes = read_bounded(&f, MAX_ENTRY_BYTES).map_err(|source| CacheError::Io {
            path: path.clone(),
            source,
        })?;
        let Some(bytes) = bytes else {
            let _ = self.remove_counted(path.clone());
            return Err(CacheError::Corrupt {
                location: path.display().to_string(),
                reason: "entry is larger than any value specgraph writes (deleted)".into(),
            });
        };
        // Touch the entry: its modification time is its last use, for the LRU and for
        // `cache clear --older-than` (its blobs are touched after it, by Layers).
        let _ = f.set_modified(SystemTime::now());
        Ok(Some(bytes))
    }

    fn put(&self, key: &Key, entry: &[u8], blobs: &[BlobRef]) -> Result<(), CacheError> {
        let path = self.entry_path(key);
        // Put-if-absent: a present entry holds the same bytes (content addressing), and a
        // corrupt one was deleted by the read that found it. Only a regular file counts as
        // present: a link there is replaced (as a link) by the write.
        let present = std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_file());
        let written = if present {
            0
        } else {
            self.write_file(&path, entry, false)?;
            entry.len() as u64
        };
        // The blobs' last use after the entry's, before any eviction looks at them.
        for r in blobs {
            let _ = Self::touch(&self.blob_path(&r.hash));
        }
        if written > 0 {
            self.grew(written);
        }
        Ok(())
    }

    fn remove(&self, key: &Key) -> Result<(), CacheError> {
        self.remove_counted(self.entry_path(key))
    }

    fn get_blob(&self, hash: &Hash, out: &mut [u8]) -> Result<bool, CacheError> {
        let path = self.blob_path(hash);
        let Some(f) = self.open_own(&path)? else {
            return Ok(false);
        };
        // Straight into the caller's buffer: the pixels are copied once, from the page cache.
        // The length is what is read, not what the metadata says.
        let whole = read_exact_len(&f, out).map_err(|source| CacheError::Io {
            path: path.clone(),
            source,
        })?;
        if !whole {
            let _ = self.remove_counted(path.clone());
            return Err(CacheError::Corrupt {
                location: path.display().to_string(),
                reason: format!(
                    "blob does not hold the {} bytes its entry says (deleted)",
                    out.len()
                ),
            });
        }
        Ok(true)
    }

    fn put_blob(&self, hash: &Hash, bytes: &[u8]) -> Result<(), CacheError> {
        let path = self.blob_path(hash);
        // Present: the same bytes (it is named by their hash; a corrupt one is caught when
        // read). Touched, so an eviction the coming entry's write may start keeps it.
        if Self::touch(&path).map_err(|source| CacheError::Io {
            path: path.clone(),
            source,
        })? {
            return Ok(());
        }
        self.write_file(&path, bytes, true)?;
        self.grew(bytes.len() as u64);
        Ok(())
    }

    fn touch_blob(&self, hash: &Hash) -> Result<bool, CacheError> {
        let path = self.blob_path(hash);
        if !check_folder(&path)? {
            return Ok(false);
        }
        Self::touch(&path).map_err(|source| CacheError::Io { path, source })
    }

    fn remove_blob(&self, hash: &Hash) -> Result<(), CacheError> {
        self.remove_counted(self.blob_path(hash))
    }

    fn used_in_order(&self, entries: &[(Key, Vec<BlobRef>)]) {
        // Strictly increasing times, a microsecond apart (a clock's tick may be coarser than
        // the touches), the blobs after every entry that refers to them.
        let mut t = SystemTime::now();
        let mut set = |p: &Path| {
            t += Duration::from_micros(1);
            if let Ok(f) = open_regular(p, false) {
                let _ = f.set_modified(t);
            }
        };
        let mut blobs = Vec::new();
        for (k, refs) in entries {
            set(&self.entry_path(k));
            blobs.extend(refs.iter().map(|r| r.hash));
        }
        let mut seen = std::collections::HashSet::new();
        for h in blobs {
            if seen.insert(h) {
                set(&self.blob_path(&h));
            }
        }
    }

    fn stats(&self) -> Result<CacheStats, CacheError> {
        let mut s = CacheStats {
            cap: Some(self.cap),
            ..CacheStats::default()
        };
        let now = SystemTime::now();
        let scan = self.scan();
        for (_, (_, m)) in &scan.entries {
            s.entries += 1;
            s.bytes += m.len();
            let t = last_use(m, now);
            s.oldest = Some(s.oldest.map_or(t, |o| o.min(t)));
            s.newest = Some(s.newest.map_or(t, |n| n.max(t)));
        }
        for (_, (_, m)) in &scan.blobs {
            s.blobs += 1;
            s.blob_bytes += m.len();
            s.bytes += m.len();
        }
        for (_, m) in &scan.temps {
            s.temps += 1;
            s.temp_bytes += m.len();
            s.bytes += m.len();
        }
        s.junk = scan.junk.len() as u64;
        Ok(s)
    }

    fn clear(&self, older_than: Option<Duration>) -> Result<Cleared, CacheError> {
        let c = clear(&self.scan(), older_than, SystemTime::now());
        if older_than.is_none() {
            for d in self.layout.old_version_dirs() {
                // remove_dir_all removes a link inside as a link, never what it points to.
                let _ = std::fs::remove_dir_all(d);
            }
        }
        self.recount();
        Ok(c)
    }
}
