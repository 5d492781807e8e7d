//! The persistent, content-addressed cache on disk (default `.specgraph-cache/` beside the
//! graph): a size-bounded LRU, as sccache's local cache.
//!
//! Layout: `<root>/v2/<kk>/<key>.entry`, where `<key>` is the node's cache key in hex and
//! `<kk>` its first two digits; the file holds one [`super::entry`].
//!
//! **Architecture Invariant:** an entry is never trusted without its checksum. Writes go through
//! [`crate::atomic::write_atomic`] (a temporary file beside the entry, fsynced, renamed into
//! place; [`DiskCache::write_entry_file`] is the one place an entry file is written), so a
//! reader sees a whole entry or none, and two processes writing the same key at once each
//! rename a complete, identical file. A corrupt or truncated entry is reported, deleted and
//! recomputed by the scheduler. A read touches the file's modification time, so it records the
//! last use; when a write takes the cache over its cap, the least recently used entries are
//! deleted, whole, until it fits.

use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

pub use super::CacheError;
use super::{entry::MAX_ENTRY_BYTES, CacheStats, Key, Store};

/// Serialises [`DiskCache::evict_to_cap`] within a process.
static EVICTION: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A file of the cache folder with its metadata.
type FileMeta = (PathBuf, std::fs::Metadata);

/// The default size cap, as sccache's: 10 GiB.
pub const DEFAULT_CAP: u64 = 10 << 30;

pub struct DiskCache {
    root: PathBuf,
    cap: u64,
}

impl DiskCache {
    /// Open (creating if needed) a cache rooted at `root`, with the default cap.
    pub fn open(root: &Path) -> Result<DiskCache, CacheError> {
        Self::open_with_cap(root, DEFAULT_CAP)
    }

    /// Open with a size cap in bytes.
    pub fn open_with_cap(root: &Path, cap: u64) -> Result<DiskCache, CacheError> {
        let c = DiskCache {
            root: root.to_path_buf(),
            cap,
        };
        let tmp = c.tmp_dir();
        std::fs::create_dir_all(&tmp).map_err(|source| CacheError::Io {
            path: tmp.clone(),
            source,
        })?;
        let tag = root.join("CACHEDIR.TAG");
        if !tag.exists() {
            // The standard marker that tells backup tools to skip this folder; best effort.
            let _ = std::fs::write(
                &tag,
                "Signature: 8a477f597d28d172789f06886806bc55\n# specgraph cache\n",
            );
        }
        Ok(c)
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    pub fn cap(&self) -> u64 {
        self.cap
    }

    fn version_dir(&self) -> PathBuf {
        self.root.join("v2")
    }

    fn tmp_dir(&self) -> PathBuf {
        self.version_dir().join("tmp")
    }

    /// The file holding `key`'s entry.
    pub fn entry_path(&self, key: &Key) -> PathBuf {
        let hex = key.hex();
        self.version_dir()
            .join(&hex[..2])
            .join(format!("{hex}.entry"))
    }

    /// Write `bytes` to `path` through a temporary file and a rename: the only place an entry
    /// file is written.
    fn write_entry_file(&self, path: &Path, bytes: &[u8]) -> std::io::Result<()> {
        // The shared atomic writer: temp file in the entry's folder, fsync, rename, fsync the
        // folder, the umask's mode (crate::atomic).
        crate::atomic::write_atomic(path, bytes)
    }

    fn entries(&self) -> Vec<FileMeta> {
        self.scan().0
    }

    /// Every entry file, and every temporary file (the atomic writer's, beside the entries, or
    /// an older build's in `v2/tmp/`), with their metadata.
    fn scan(&self) -> (Vec<FileMeta>, Vec<FileMeta>) {
        let (mut entries, mut temps) = (Vec::new(), Vec::new());
        let Ok(dirs) = std::fs::read_dir(self.version_dir()) else {
            return (entries, temps);
        };
        for d in dirs.flatten() {
            let in_tmp = d.file_name() == "tmp";
            let Ok(files) = std::fs::read_dir(d.path()) else {
                continue;
            };
            for f in files.flatten() {
                let p = f.path();
                let Ok(m) = f.metadata() else { continue };
                if !in_tmp && p.extension().is_some_and(|e| e == "entry") {
                    entries.push((p, m));
                } else if in_tmp || p.extension().is_some_and(|e| e == "tmp") {
                    temps.push((p, m));
                }
            }
        }
        (entries, temps)
    }

    /// Delete least recently used entries until the cache is within its cap: (entries, bytes)
    /// removed. Each deletion removes a whole file, so the cache stays valid at every step.
    pub fn evict_to_cap(&self) -> (u64, u64) {
        // One eviction at a time in a process: two threads that put at once would each list
        // the same entries and each delete down to the cap, together far below it (the cache
        // stayed valid, but a 60 % cap once lost every entry). A poisoned lock only means a
        // panic elsewhere; the listing below is taken afresh either way.
        let _one = EVICTION.lock().unwrap_or_else(|e| e.into_inner());
        let mut entries = self.entries();
        let mut total: u64 = entries.iter().map(|(_, m)| m.len()).sum();
        if total <= self.cap {
            return (0, 0);
        }
        entries.sort_by_key(|(_, m)| m.modified().unwrap_or(SystemTime::UNIX_EPOCH));
        let (mut n, mut freed) = (0, 0);
        for (p, m) in entries {
            if total <= self.cap {
                break;
            }
            match std::fs::remove_file(&p) {
                Ok(()) => {
                    total -= m.len();
                    n += 1;
                    freed += m.len();
                }
                // Another process evicted it first: it is gone all the same.
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => total -= m.len(),
                Err(_) => {}
            }
        }
        (n, freed)
    }
}

impl Store for DiskCache {
    fn location(&self) -> String {
        self.root.display().to_string()
    }

    fn location_of(&self, key: &Key) -> String {
        self.entry_path(key).display().to_string()
    }

    fn get(&self, key: &Key) -> Result<Option<Vec<u8>>, CacheError> {
        let path = self.entry_path(key);
        let meta = match std::fs::metadata(&path) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(CacheError::Io { path, source }),
        };
        if meta.len() > MAX_ENTRY_BYTES {
            return Err(CacheError::Corrupt {
                location: path.display().to_string(),
                reason: "entry is larger than any value specgraph writes".into(),
            });
        }
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(CacheError::Io { path, source }),
        };
        // Touch the entry: its modification time is its last use, for the LRU and for
        // `cache clear --older-than`.
        if let Ok(f) = std::fs::File::options().append(true).open(&path) {
            let _ = f.set_modified(SystemTime::now());
        }
        Ok(Some(bytes))
    }

    fn put(&self, key: &Key, entry: &[u8]) -> Result<(), CacheError> {
        let path = self.entry_path(key);
        // Put-if-absent: a present entry holds the same bytes (content addressing), and a
        // corrupt one was deleted by the read that found it.
        if path.exists() {
            return Ok(());
        }
        self.write_entry_file(&path, entry)
            .map_err(|source| CacheError::Io { path, source })?;
        self.evict_to_cap();
        Ok(())
    }

    fn remove(&self, key: &Key) -> Result<(), CacheError> {
        match std::fs::remove_file(self.entry_path(key)) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(source) => Err(CacheError::Io {
                path: self.entry_path(key),
                source,
            }),
        }
    }

    fn stats(&self) -> Result<CacheStats, CacheError> {
        let mut s = CacheStats {
            cap: Some(self.cap),
            ..CacheStats::default()
        };
        for (_, m) in self.entries() {
            s.entries += 1;
            s.bytes += m.len();
            if let Ok(t) = m.modified() {
                s.oldest = Some(s.oldest.map_or(t, |o| o.min(t)));
                s.newest = Some(s.newest.map_or(t, |n| n.max(t)));
            }
        }
        Ok(s)
    }

    fn clear(&self, older_than: Option<Duration>) -> Result<(u64, u64), CacheError> {
        let now = SystemTime::now();
        let old = |m: &std::fs::Metadata| match older_than {
            None => true,
            Some(d) => m
                .modified()
                .ok()
                .and_then(|t| now.duration_since(t).ok())
                .is_some_and(|age| age > d),
        };
        let (mut n, mut bytes) = (0, 0);
        for (p, m) in self.entries() {
            if old(&m) && std::fs::remove_file(&p).is_ok() {
                n += 1;
                bytes += m.len();
            }
        }
        // Temporary files older than an hour belong to a process that died mid-write (a
        // killed shard): never an entry, only space.
        for (p, m) in self.scan().1 {
            let stale = m
                .modified()
                .ok()
                .and_then(|t| now.duration_since(t).ok())
                .is_some_and(|age| age > Duration::from_secs(3600));
            if stale || older_than.is_none() && m.len() == 0 {
                let _ = std::fs::remove_file(p);
            }
        }
        Ok((n, bytes))
    }
}

#[cfg(test)]
mod tests {
    use super::super::{entry, Hash, Layers};
    use super::*;

    fn entry_of(key: &Key, len: usize) -> Vec<u8> {
        let v = vec![3u8; len];
        entry::encode(
            key,
            &[entry::OutputRef {
                name: "out",
                hash: Hash::of(&v),
                byte_size: len as u64,
                bytes: &v,
            }],
        )
    }

    #[test]
    fn a_truncated_entry_is_reported_deleted_and_missed() {
        let dir = tempfile::tempdir().unwrap();
        let c = DiskCache::open(dir.path()).unwrap();
        let key = Hash::of(b"key");
        let full = entry_of(&key, 100);
        c.put(&key, &full).unwrap();
        let layers = Layers::new(vec![Box::new(DiskCache::open(dir.path()).unwrap())]);
        let mut w = Vec::new();
        assert!(layers.get(&key, &mut w).is_some() && w.is_empty());
        std::fs::write(c.entry_path(&key), &full[..full.len() - 1]).unwrap();
        assert!(layers.get(&key, &mut w).is_none());
        assert!(w[0].contains("corrupt cache entry"), "{w:?}");
        assert!(!c.entry_path(&key).exists(), "the corrupt entry is deleted");
    }

    #[test]
    fn stats_and_clear_count_entries() {
        let dir = tempfile::tempdir().unwrap();
        let c = DiskCache::open(dir.path()).unwrap();
        for i in 0..5u8 {
            let k = Hash::of(&[i]);
            c.put(&k, &entry_of(&k, 10)).unwrap();
        }
        assert_eq!(c.stats().unwrap().entries, 5);
        assert_eq!(c.clear(Some(Duration::from_secs(3600))).unwrap(), (0, 0));
        let (n, _) = c.clear(None).unwrap();
        assert_eq!(n, 5);
        assert_eq!(c.stats().unwrap().entries, 0);
    }

    #[test]
    fn over_the_cap_the_least_recently_used_entries_go_first() {
        let dir = tempfile::tempdir().unwrap();
        let one = entry_of(&Hash::of(b"x"), 1000).len() as u64;
        // Room for three entries.
        let c = DiskCache::open_with_cap(dir.path(), 3 * one + one / 2).unwrap();
        let keys: Vec<Key> = (0..5u8).map(|i| Hash::of(&[i])).collect();
        let base = SystemTime::now() - Duration::from_secs(1000);
        for (i, k) in keys.iter().take(3).enumerate() {
            c.put(k, &entry_of(k, 1000)).unwrap();
            // Distinct, ordered last-use times (file systems may have coarse clocks).
            let f = std::fs::File::options()
                .append(true)
                .open(c.entry_path(k))
                .unwrap();
            f.set_modified(base + Duration::from_secs(10 * i as u64))
                .unwrap();
        }
        // Use key 0: it becomes the most recently used, so key 1 is now the oldest.
        assert!(c.get(&keys[0]).unwrap().is_some());
        c.put(&keys[3], &entry_of(&keys[3], 1000)).unwrap();
        let present: Vec<bool> = keys.iter().map(|k| c.entry_path(k).exists()).collect();
        assert_eq!(present, [true, false, true, true, false]);
        let s = c.stats().unwrap();
        assert_eq!(s.entries, 3);
        assert!(s.bytes <= s.cap.unwrap());
        // Whatever is left is whole.
        let layers = Layers::new(vec![Box::new(DiskCache::open(dir.path()).unwrap())]);
        let mut w = Vec::new();
        for (k, p) in keys.iter().zip(&present) {
            assert_eq!(layers.get(k, &mut w).is_some(), *p);
        }
        assert!(w.is_empty(), "{w:?}");
    }
}
