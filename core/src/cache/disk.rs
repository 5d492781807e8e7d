//! The persistent, content-addressed cache on disk (default `.specgraph-cache/` beside the
//! graph): a size-bounded LRU, as sccache's local cache.
//!
//! Layout: `<root>/v3/<kk>/<key>.entry`, where `<key>` is the node's cache key in hex and
//! `<kk>` its first two digits; the file holds one [`super::entry`]. Pixel blobs
//! ([`super::blob`]) are `<root>/v3/blobs/<hh>/<hash>.blob`, the raw bytes whose blake3 is
//! `<hash>`. Folders of older formats (`v1/`, `v2/`) are ignored; `cache clear` removes them.
//!
//! **Architecture Invariant:** an entry is never trusted without its checksum, nor a blob
//! without its hash. Writes go through [`crate::atomic::write_atomic`] (a temporary file beside
//! the file, fsynced, renamed into place; [`DiskCache::write_file`] is the one place a cache
//! file is written), so a reader sees a whole file or none, and two processes writing the same
//! key at once each rename a complete, identical file. A blob is written before the entry that
//! refers to it, so a killed process never leaves an entry whose blob is missing. A corrupt or
//! truncated entry or blob is reported, deleted and recomputed by the scheduler. Small
//! entries are written without fsync (see [`DiskCache::write_file`] for why that is safe).
//!
//! LRU: a read touches the entry's modification time, then its blobs'; a write touches its
//! blobs after the entry. So a blob is never older than an entry that refers to it, and
//! eviction — oldest first, entries before blobs on a tie — deletes a blob only after every
//! entry that refers to it. The size of the folder is kept as a running total in a ledger,
//! `<root>/v3/size` (as ccache keeps its size in counters rather than walking the cache): every
//! write adds its bytes and every removal subtracts them, read-modify-write under an exclusive
//! file lock, so processes writing at once count each other. When the total passes the cap an
//! eviction scans the folder and deletes down to a low-water mark of 90 % of the cap, holding
//! the lock, and the scan's figure replaces the ledger's. So no write walks the folder (a
//! relight that writes five entries costs the same with 10 entries or 100 000), and the
//! ledger's drift — a process killed between a write and its count, a file removed by hand —
//! lasts only until the next eviction. A missing or unreadable ledger is rebuilt by one scan.

use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, SystemTime};

use super::blob::BlobRef;
pub use super::CacheError;
use super::{entry::MAX_ENTRY_BYTES, CacheStats, Cleared, Hash, Key, Store};

/// Serialises evictions within a process: a file lock is held per open file, so two
/// `DiskCache`s of one folder in a process are kept apart by this instead.
static EVICTION: Mutex<()> = Mutex::new(());

/// A file of the cache folder with its metadata.
type FileMeta = (PathBuf, std::fs::Metadata);

/// The default size cap, as sccache's: 10 GiB.
pub const DEFAULT_CAP: u64 = 10 << 30;

/// Entries at least this large are fsynced (see [`DiskCache::write_file`]).
const SYNC_MIN_BYTES: usize = super::blob::BLOB_MIN_BYTES;

/// An eviction deletes down to this fraction of the cap (in percent).
const LOW_WATER_PERCENT: u64 = 90;

pub struct DiskCache {
    root: PathBuf,
    cap: u64,
    /// The size ledger (module doc), opened on the first write; its mutex also keeps this
    /// process's threads from interleaving their updates, which a file lock does not.
    ledger: Mutex<Ledger>,
}

/// The folder's running size, `v3/size`: a zero-padded decimal byte count and a newline,
/// rewritten in place (a torn write reads as garbage, which means "count again").
#[derive(Default)]
struct Ledger {
    file: Option<File>,
    /// Where the ledger cannot be opened (a read-only folder that still takes writes is
    /// unusual, but not an error): this process's own running total, scanned once.
    local: Option<u64>,
}

const LEDGER_WIDTH: usize = 20;

impl Ledger {
    fn read(&self) -> Option<u64> {
        let Some(f) = &self.file else {
            return self.local;
        };
        let mut buf = [0u8; LEDGER_WIDTH + 1];
        let n = f.read_at(&mut buf, 0).ok()?;
        std::str::from_utf8(&buf[..n]).ok()?.trim().parse().ok()
    }

    fn write(&mut self, total: u64) {
        match &self.file {
            Some(f) => {
                let text = format!("{total:0LEDGER_WIDTH$}\n");
                // Best effort: a failed update is drift, corrected at the next eviction. The
                // length is set too, in case a longer text was there (written by hand).
                let _ = f.write_all_at(text.as_bytes(), 0);
                let _ = f.set_len(text.len() as u64);
            }
            None => self.local = Some(total),
        }
    }
}

/// The ledger locked for this process (mutex) and against others (exclusive file lock, released
/// on drop).
struct LockedLedger<'a>(MutexGuard<'a, Ledger>);

impl Drop for LockedLedger<'_> {
    fn drop(&mut self) {
        if let Some(f) = &self.0.file {
            let _ = f.unlock();
        }
    }
}

/// What a scan of the folder found.
#[derive(Default)]
struct Scan {
    entries: Vec<FileMeta>,
    blobs: Vec<FileMeta>,
    temps: Vec<FileMeta>,
}

impl Scan {
    /// Bytes of the entries and blobs (what the cap bounds).
    fn bytes(&self) -> u64 {
        self.entries
            .iter()
            .chain(&self.blobs)
            .map(|(_, m)| m.len())
            .sum()
    }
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
            ledger: Mutex::new(Ledger::default()),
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
        self.root.join("v3")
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

    /// The file holding blob `hash`.
    pub fn blob_path(&self, hash: &Hash) -> PathBuf {
        let hex = hash.hex();
        self.version_dir()
            .join("blobs")
            .join(&hex[..2])
            .join(format!("{hex}.blob"))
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
    fn write_file(&self, path: &Path, bytes: &[u8], blob: bool) -> std::io::Result<()> {
        if blob || bytes.len() >= SYNC_MIN_BYTES {
            crate::atomic::write_atomic(path, bytes)
        } else {
            crate::atomic::write_atomic_unsynced(path, bytes)
        }
    }

    /// Every entry, blob and temporary file (the atomic writer's, beside the others, or in
    /// `v3/tmp/`), with their metadata.
    fn scan(&self) -> Scan {
        let mut s = Scan::default();
        let Ok(dirs) = std::fs::read_dir(self.version_dir()) else {
            return s;
        };
        let sub = |dir: &Path, in_tmp: bool, ext: &str, blobs: bool, s: &mut Scan| {
            let Ok(files) = std::fs::read_dir(dir) else {
                return;
            };
            for f in files.flatten() {
                let p = f.path();
                let Ok(m) = f.metadata() else { continue };
                if !m.is_file() {
                    continue;
                }
                if !in_tmp && p.extension().is_some_and(|e| e == ext) {
                    if blobs {
                        s.blobs.push((p, m));
                    } else {
                        s.entries.push((p, m));
                    }
                } else if in_tmp || p.extension().is_some_and(|e| e == "tmp") {
                    s.temps.push((p, m));
                }
            }
        };
        for d in dirs.flatten() {
            let name = d.file_name();
            if name == "blobs" {
                for b in std::fs::read_dir(d.path()).into_iter().flatten().flatten() {
                    sub(&b.path(), false, "blob", true, &mut s);
                }
            } else {
                sub(&d.path(), name == "tmp", "entry", false, &mut s);
            }
        }
        s
    }

    fn ledger_path(&self) -> PathBuf {
        self.version_dir().join("size")
    }

    /// The ledger, opened if need be and locked.
    fn lock_ledger(&self) -> LockedLedger<'_> {
        let mut g = self.ledger.lock().unwrap_or_else(|e| e.into_inner());
        if g.file.is_none() && g.local.is_none() {
            g.file = File::options()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(self.ledger_path())
                .ok();
        }
        // A lock that cannot be taken (a file system without locks) leaves the count racy
        // between processes, never the cache invalid.
        if let Some(f) = &g.file {
            let _ = f.lock();
        }
        LockedLedger(g)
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
            self.evict().2
        } else {
            total
        };
        l.0.write(total);
    }

    /// Remove one entry or blob file and take its bytes off the ledger; an absent file is
    /// already removed.
    fn remove_counted(&self, path: PathBuf) -> Result<(), CacheError> {
        let len = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        match std::fs::remove_file(&path) {
            Ok(()) => {
                let mut l = self.lock_ledger();
                if let Some(s) = l.0.read() {
                    l.0.write(s.saturating_sub(len));
                }
                Ok(())
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(source) => Err(CacheError::Io { path, source }),
        }
    }

    /// Delete least recently used entries and blobs until the cache is within its cap (down to
    /// the low-water mark): (files, bytes) removed, and the bytes left. Each deletion removes a
    /// whole file; an entry goes before any blob it refers to (see the module doc), so the
    /// cache stays valid at every step. Scans the folder rather than trusting the ledger (it
    /// drifts), and is called with the ledger locked.
    fn evict(&self) -> (u64, u64, u64) {
        // A poisoned lock only means a panic elsewhere; the listing below is taken afresh.
        let _one = EVICTION.lock().unwrap_or_else(|e| e.into_inner());
        let scan = self.scan();
        let mut files: Vec<(SystemTime, bool, PathBuf, u64)> = scan
            .entries
            .into_iter()
            .map(|(p, m)| (m, false, p))
            .chain(scan.blobs.into_iter().map(|(p, m)| (m, true, p)))
            .map(|(m, blob, p)| {
                let t = m.modified().unwrap_or(SystemTime::UNIX_EPOCH);
                (t, blob, p, m.len())
            })
            .collect();
        let mut total: u64 = files.iter().map(|f| f.3).sum();
        let (mut n, mut freed) = (0, 0);
        if total > self.cap {
            let low = (u128::from(self.cap) * u128::from(LOW_WATER_PERCENT) / 100) as u64;
            // Oldest first; on a tie an entry (false) before a blob (true).
            files.sort_by_key(|f| (f.0, f.1));
            for (_, _, p, len) in files {
                if total <= low {
                    break;
                }
                match std::fs::remove_file(&p) {
                    Ok(()) => {
                        total -= len;
                        n += 1;
                        freed += len;
                    }
                    // Another process evicted it first: it is gone all the same.
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => total -= len,
                    Err(_) => {}
                }
            }
        }
        (n, freed, total)
    }

    /// Set a file's modification time to now (its last use); `Ok(false)` when it is absent.
    fn touch(path: &Path) -> std::io::Result<bool> {
        match std::fs::File::options().append(true).open(path) {
            Ok(f) => {
                f.set_modified(SystemTime::now())?;
                Ok(true)
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
            Err(e) => Err(e),
        }
    }

    /// The folders of older formats, which this build never reads.
    fn old_version_dirs(&self) -> Vec<PathBuf> {
        ["v1", "v2"]
            .iter()
            .map(|v| self.root.join(v))
            .filter(|p| p.is_dir())
            .collect()
    }
}

impl Store for DiskCache {
    fn location(&self) -> String {
        self.root.display().to_string()
    }

    fn location_of(&self, key: &Key) -> String {
        self.entry_path(key).display().to_string()
    }

    fn blob_location(&self, hash: &Hash) -> String {
        self.blob_path(hash).display().to_string()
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
        // `cache clear --older-than` (its blobs are touched after it, by Layers).
        let _ = Self::touch(&path);
        Ok(Some(bytes))
    }

    fn put(&self, key: &Key, entry: &[u8], blobs: &[BlobRef]) -> Result<(), CacheError> {
        let path = self.entry_path(key);
        // Put-if-absent: a present entry holds the same bytes (content addressing), and a
        // corrupt one was deleted by the read that found it.
        let written = if path.exists() {
            0
        } else {
            self.write_file(&path, entry, false)
                .map_err(|source| CacheError::Io { path, source })?;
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
        use std::io::Read;
        let path = self.blob_path(hash);
        let mut f = match std::fs::File::open(&path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(false),
            Err(source) => return Err(CacheError::Io { path, source }),
        };
        let len = f
            .metadata()
            .map_err(|source| CacheError::Io {
                path: path.clone(),
                source,
            })?
            .len();
        if len != out.len() as u64 {
            return Err(CacheError::Corrupt {
                location: path.display().to_string(),
                reason: format!("blob holds {len} bytes, its entry says {}", out.len()),
            });
        }
        // Straight into the caller's buffer: the pixels are copied once, from the page cache.
        f.read_exact(out)
            .map_err(|source| CacheError::Io { path, source })?;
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
        self.write_file(&path, bytes, true)
            .map_err(|source| CacheError::Io { path, source })?;
        self.grew(bytes.len() as u64);
        Ok(())
    }

    fn touch_blob(&self, hash: &Hash) -> Result<bool, CacheError> {
        let path = self.blob_path(hash);
        Self::touch(&path).map_err(|source| CacheError::Io { path, source })
    }

    fn remove_blob(&self, hash: &Hash) -> Result<(), CacheError> {
        self.remove_counted(self.blob_path(hash))
    }

    fn stats(&self) -> Result<CacheStats, CacheError> {
        let mut s = CacheStats {
            cap: Some(self.cap),
            ..CacheStats::default()
        };
        let scan = self.scan();
        for (_, m) in &scan.entries {
            s.entries += 1;
            s.bytes += m.len();
            if let Ok(t) = m.modified() {
                s.oldest = Some(s.oldest.map_or(t, |o| o.min(t)));
                s.newest = Some(s.newest.map_or(t, |n| n.max(t)));
            }
        }
        for (_, m) in &scan.blobs {
            s.blobs += 1;
            s.blob_bytes += m.len();
            s.bytes += m.len();
        }
        Ok(s)
    }

    fn clear(&self, older_than: Option<Duration>) -> Result<Cleared, CacheError> {
        let now = SystemTime::now();
        let old = |m: &std::fs::Metadata| match older_than {
            None => true,
            Some(d) => m
                .modified()
                .ok()
                .and_then(|t| now.duration_since(t).ok())
                .is_some_and(|age| age > d),
        };
        let mut c = Cleared::default();
        let scan = self.scan();
        // Entries first: a blob is never older than an entry that refers to it, so every
        // entry of an old blob is old too and goes before it.
        for (p, m) in &scan.entries {
            if old(m) && std::fs::remove_file(p).is_ok() {
                c.entries += 1;
                c.bytes += m.len();
            }
        }
        for (p, m) in &scan.blobs {
            if old(m) && std::fs::remove_file(p).is_ok() {
                c.blobs += 1;
                c.bytes += m.len();
            }
        }
        // Temporary files older than an hour belong to a process that died mid-write (a
        // killed shard): never an entry, only space.
        for (p, m) in scan.temps {
            let stale = m
                .modified()
                .ok()
                .and_then(|t| now.duration_since(t).ok())
                .is_some_and(|age| age > Duration::from_secs(3600));
            if stale || older_than.is_none() && m.len() == 0 {
                let _ = std::fs::remove_file(p);
            }
        }
        if older_than.is_none() {
            for d in self.old_version_dirs() {
                let _ = std::fs::remove_dir_all(d);
            }
        }
        let mut l = self.lock_ledger();
        let left = self.scan().bytes();
        l.0.write(left);
        drop(l);
        Ok(c)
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
                blobs: &[],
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
        c.put(&key, &full, &[]).unwrap();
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
            c.put(&k, &entry_of(&k, 10), &[]).unwrap();
        }
        assert_eq!(c.stats().unwrap().entries, 5);
        assert_eq!(
            c.clear(Some(Duration::from_secs(3600))).unwrap(),
            Cleared::default()
        );
        assert_eq!(c.clear(None).unwrap().entries, 5);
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
            c.put(k, &entry_of(k, 1000), &[]).unwrap();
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
        c.put(&keys[3], &entry_of(&keys[3], 1000), &[]).unwrap();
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

    /// The ledger's figure, read as a later process would.
    fn ledger_of(c: &DiskCache) -> Option<u64> {
        std::fs::read_to_string(c.ledger_path())
            .ok()?
            .trim()
            .parse()
            .ok()
    }

    #[test]
    fn the_size_ledger_counts_every_writer_and_agrees_with_a_scan() {
        // Two handles on one folder stand for two processes (each has its own ledger file
        // handle and lock); the reference is a full scan (`stats`), which the ledger replaces.
        let dir = tempfile::tempdir().unwrap();
        let a = DiskCache::open(dir.path()).unwrap();
        let b = DiskCache::open(dir.path()).unwrap();
        let blob_bytes = vec![7u8; 4096];
        for i in 0..40u8 {
            let k = Hash::of(&[i]);
            let (c, other) = if i % 2 == 0 { (&a, &b) } else { (&b, &a) };
            if i % 5 == 0 {
                let h = Hash::of(&[i, 1]);
                c.put_blob(&h, &blob_bytes).unwrap();
                // The same blob again from the other writer: already there, not counted twice.
                other.put_blob(&h, &blob_bytes).unwrap();
            }
            c.put(&k, &entry_of(&k, 100 + i as usize), &[]).unwrap();
            // A put of a present entry writes nothing.
            other.put(&k, &entry_of(&k, 100 + i as usize), &[]).unwrap();
        }
        assert_eq!(ledger_of(&a), Some(a.stats().unwrap().bytes));
        // Removals are taken off, by whichever handle removes.
        a.remove(&Hash::of(&[3u8])).unwrap();
        b.remove_blob(&Hash::of(&[10u8, 1])).unwrap();
        a.remove(&Hash::of(&[200u8])).unwrap(); // absent: nothing to take off
        assert_eq!(ledger_of(&a), Some(a.stats().unwrap().bytes));
        // `cache clear` leaves the ledger at what is left.
        a.clear(None).unwrap();
        assert_eq!(ledger_of(&a), Some(0));
    }

    #[test]
    fn a_torn_or_missing_ledger_is_counted_again_by_a_scan() {
        let dir = tempfile::tempdir().unwrap();
        let c = DiskCache::open(dir.path()).unwrap();
        let k = Hash::of(b"k");
        c.put(&k, &entry_of(&k, 500), &[]).unwrap();
        let one = c.stats().unwrap().bytes;
        for torn in ["", "12x\n", "99999999999999999999999999\n"] {
            std::fs::write(c.ledger_path(), torn).unwrap();
            let d = DiskCache::open(dir.path()).unwrap();
            let k2 = Hash::of(torn.as_bytes());
            d.put(&k2, &entry_of(&k2, 300), &[]).unwrap();
            assert_eq!(ledger_of(&d), Some(d.stats().unwrap().bytes), "{torn:?}");
            d.remove(&k2).unwrap();
            assert_eq!(ledger_of(&d), Some(one));
        }
        std::fs::remove_file(c.ledger_path()).unwrap();
        let d = DiskCache::open(dir.path()).unwrap();
        let k3 = Hash::of(b"k3");
        d.put(&k3, &entry_of(&k3, 300), &[]).unwrap();
        assert_eq!(ledger_of(&d), Some(d.stats().unwrap().bytes));
    }

    #[test]
    fn a_ledger_that_undercounts_still_leaves_the_cache_within_its_cap() {
        // Drift (a process killed between its write and its count): the ledger says less than
        // the folder holds. The write that takes it past the cap scans, and the scan decides.
        let dir = tempfile::tempdir().unwrap();
        let one = entry_of(&Hash::of(b"x"), 1000).len() as u64;
        let c = DiskCache::open_with_cap(dir.path(), 3 * one + one / 2).unwrap();
        for i in 0..3u8 {
            let k = Hash::of(&[i]);
            c.put(&k, &entry_of(&k, 1000), &[]).unwrap();
        }
        std::fs::write(c.ledger_path(), format!("{:020}\n", 3 * one)).unwrap();
        // Two more entries written behind the ledger's back (another process, killed).
        for i in 3..5u8 {
            let k = Hash::of(&[i]);
            std::fs::write(c.entry_path(&k), entry_of(&k, 1000)).unwrap_or_else(|_| {
                std::fs::create_dir_all(c.entry_path(&k).parent().unwrap()).unwrap();
                std::fs::write(c.entry_path(&k), entry_of(&k, 1000)).unwrap()
            });
        }
        let k = Hash::of(&[9u8]);
        c.put(&k, &entry_of(&k, 1000), &[]).unwrap();
        let s = c.stats().unwrap();
        assert!(
            s.bytes <= s.cap.unwrap(),
            "{} > {}",
            s.bytes,
            s.cap.unwrap()
        );
        assert_eq!(ledger_of(&c), Some(s.bytes));
    }
}
