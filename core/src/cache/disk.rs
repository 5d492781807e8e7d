//! The persistent, content-addressed cache on disk (default `.specgraph-cache/` beside the
//! graph).
//!
//! Layout: `<root>/v1/<kk>/<key>.entry`, where `<key>` is the node's cache key in hex and
//! `<kk>` its first two digits. An entry is
//!
//! ```text
//! "SGCACHE1" | key (32) | n_outputs u32 | { name_len u32 | name | hash (32) | len u64 | bytes }* | blake3 of all before (32)
//! ```
//!
//! **Architecture Invariant:** an entry is never trusted without its checksum. Writes go through
//! [`crate::atomic::write_atomic_with`] (a temporary file beside the entry, fsynced, renamed
//! into place), so a reader sees a whole entry
//! or none, and two processes writing the same key at once each rename a complete, identical
//! file. A corrupt or truncated entry is reported, deleted and recomputed by the scheduler.

use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use super::{decode, Hash, Key};
use crate::value::Value;

const MAGIC: &[u8; 8] = b"SGCACHE1";
/// Refuse entries larger than this before reading them (a corrupt length field must not make
/// us allocate terabytes).
const MAX_ENTRY_BYTES: u64 = 16 << 30;

/// What can go wrong with the disk cache.
#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    #[error("cache folder {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("corrupt cache entry {}: {reason}", path.display())]
    Corrupt { path: PathBuf, reason: String },
}

/// One output as stored: port name, content hash, decoded value.
pub struct StoredOutput {
    pub name: String,
    pub hash: Hash,
    pub value: Value,
}

/// Totals for `specgraph cache stats`.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct CacheStats {
    pub entries: u64,
    pub bytes: u64,
    pub oldest: Option<SystemTime>,
    pub newest: Option<SystemTime>,
}

pub struct DiskCache {
    root: PathBuf,
}

impl DiskCache {
    /// Open (creating if needed) a cache rooted at `root`.
    pub fn open(root: &Path) -> Result<DiskCache, CacheError> {
        let c = DiskCache {
            root: root.to_path_buf(),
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

    fn version_dir(&self) -> PathBuf {
        self.root.join("v1")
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

    /// Read `key`'s entry. `Ok(None)`: no entry. `Err(Corrupt)`: the caller reports it and calls
    /// [`DiskCache::remove`].
    pub fn get(&self, key: &Key) -> Result<Option<Vec<StoredOutput>>, CacheError> {
        let path = self.entry_path(key);
        let corrupt = |reason: &str| CacheError::Corrupt {
            path: path.clone(),
            reason: reason.to_string(),
        };
        let meta = match std::fs::metadata(&path) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(CacheError::Io { path, source }),
        };
        if meta.len() > MAX_ENTRY_BYTES {
            return Err(corrupt("entry is larger than any value specgraph writes"));
        }
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(CacheError::Io { path, source }),
        };
        let outputs = parse_entry(&bytes, key).map_err(|r| corrupt(&r))?;
        // Touch the entry so `cache clear --older-than` removes what was least recently used.
        if let Ok(f) = std::fs::File::options().append(true).open(&path) {
            let _ = f.set_modified(SystemTime::now());
        }
        Ok(Some(outputs))
    }

    /// Store `outputs` under `key`, atomically.
    pub fn put(&self, key: &Key, outputs: &[(&str, Hash, &[u8])]) -> Result<(), CacheError> {
        let path = self.entry_path(key);
        let io = |source| CacheError::Io {
            path: path.clone(),
            source,
        };
        // The shared atomic writer: temp file in the entry's folder, fsync, rename, fsync the
        // folder, the umask's mode (crate::atomic).
        crate::atomic::write_atomic_with(&path, |w| {
            let mut hasher = blake3::Hasher::new();
            let mut put = |b: &[u8]| -> std::io::Result<()> {
                hasher.update(b);
                w.write_all(b)
            };
            put(MAGIC)?;
            put(&key.0)?;
            put(&(outputs.len() as u32).to_le_bytes())?;
            for (name, hash, bytes) in outputs {
                put(&(name.len() as u32).to_le_bytes())?;
                put(name.as_bytes())?;
                put(&hash.0)?;
                put(&(bytes.len() as u64).to_le_bytes())?;
                put(bytes)?;
            }
            w.write_all(hasher.finalize().as_bytes())
        })
        .map_err(io)
    }

    /// Delete `key`'s entry (after it was found corrupt). Missing is fine.
    pub fn remove(&self, key: &Key) {
        let _ = std::fs::remove_file(self.entry_path(key));
    }

    fn entries(&self) -> Vec<(PathBuf, std::fs::Metadata)> {
        let mut out = Vec::new();
        let Ok(dirs) = std::fs::read_dir(self.version_dir()) else {
            return out;
        };
        for d in dirs.flatten() {
            if d.file_name() == "tmp" {
                continue;
            }
            let Ok(files) = std::fs::read_dir(d.path()) else {
                continue;
            };
            for f in files.flatten() {
                let p = f.path();
                if p.extension().is_some_and(|e| e == "entry") {
                    if let Ok(m) = f.metadata() {
                        out.push((p, m));
                    }
                }
            }
        }
        out
    }

    pub fn stats(&self) -> CacheStats {
        let mut s = CacheStats::default();
        for (_, m) in self.entries() {
            s.entries += 1;
            s.bytes += m.len();
            if let Ok(t) = m.modified() {
                s.oldest = Some(s.oldest.map_or(t, |o| o.min(t)));
                s.newest = Some(s.newest.map_or(t, |n| n.max(t)));
            }
        }
        s
    }

    /// Remove entries last used more than `older_than` ago (all when `None`), and stale
    /// temporary files. Returns (entries removed, bytes freed).
    pub fn clear(&self, older_than: Option<Duration>) -> (u64, u64) {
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
        // Temporary files older than an hour belong to a process that died mid-write.
        if let Ok(tmps) = std::fs::read_dir(self.tmp_dir()) {
            for t in tmps.flatten() {
                if let Ok(m) = t.metadata() {
                    let stale = m
                        .modified()
                        .ok()
                        .and_then(|t| now.duration_since(t).ok())
                        .is_some_and(|age| age > Duration::from_secs(3600));
                    if stale || older_than.is_none() && m.len() == 0 {
                        let _ = std::fs::remove_file(t.path());
                    }
                }
            }
        }
        (n, bytes)
    }
}

/// Parse and verify an entry; the error is a human reason.
fn parse_entry(bytes: &[u8], key: &Key) -> Result<Vec<StoredOutput>, String> {
    if bytes.len() > MAX_ENTRY_BYTES as usize {
        return Err("entry is larger than any value specgraph writes".into());
    }
    if bytes.len() < MAGIC.len() + 32 + 4 + 32 {
        return Err(format!("truncated ({} bytes)", bytes.len()));
    }
    let (body, sum) = bytes.split_at(bytes.len() - 32);
    // Large entries are hashed on all cores; blake3's tree hash gives the same digest.
    let mut hasher = blake3::Hasher::new();
    if body.len() > 1 << 20 {
        hasher.update_rayon(body);
    } else {
        hasher.update(body);
    }
    if hasher.finalize().as_bytes() != sum {
        return Err("checksum mismatch (truncated or modified)".into());
    }
    if &body[..8] != MAGIC {
        return Err("not a specgraph cache entry (bad magic)".into());
    }
    if body[8..40] != key.0 {
        return Err("entry holds a different key".into());
    }
    let mut r = Reader { b: body, at: 40 };
    let n = r.u32()? as usize;
    let mut out = Vec::with_capacity(n.min(64));
    for _ in 0..n {
        let name_len = r.u32()? as usize;
        let name = String::from_utf8(r.take(name_len)?.to_vec())
            .map_err(|_| "output name is not UTF-8".to_string())?;
        let mut hash = [0u8; 32];
        hash.copy_from_slice(r.take(32)?);
        let len = r.u64()? as usize;
        // The trailing checksum covers these bytes; a value that still fails to decode was
        // written by an incompatible build.
        let value =
            decode(r.take(len)?).map_err(|e| format!("output `{name}` does not decode: {e}"))?;
        out.push(StoredOutput {
            name,
            hash: Hash(hash),
            value,
        });
    }
    if r.at != body.len() {
        return Err("trailing bytes after the last output".into());
    }
    Ok(out)
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.b.len())
            .ok_or_else(|| "truncated".to_string())?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32, String> {
        let s = self.take(4)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn u64(&mut self) -> Result<u64, String> {
        let s = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(s);
        Ok(u64::from_le_bytes(a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> (Key, Vec<u8>) {
        let v = Value::Table(crate::value::Table {
            columns: vec!["a".into()],
            rows: vec![vec![crate::value::Cell::Num(1.5)]],
        });
        (Hash::of(b"key"), crate::cache::encode(&v).unwrap())
    }

    #[test]
    fn round_trip_and_every_truncation_is_detected() {
        let dir = tempfile::tempdir().unwrap();
        let c = DiskCache::open(dir.path()).unwrap();
        let (key, v) = sample();
        c.put(&key, &[("out", Hash::of(&v), &v)]).unwrap();
        let got = c.get(&key).unwrap().unwrap();
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].name, "out");
        assert_eq!(crate::cache::encode(&got[0].value).unwrap(), v);
        // Brute force: every truncation and every single-byte flip must be refused.
        let path = c.entry_path(&key);
        let full = std::fs::read(&path).unwrap();
        for cut in 0..full.len() {
            std::fs::write(&path, &full[..cut]).unwrap();
            assert!(
                matches!(c.get(&key), Err(CacheError::Corrupt { .. })),
                "cut at {cut}"
            );
        }
        for i in 0..full.len() {
            let mut b = full.clone();
            b[i] ^= 0x40;
            std::fs::write(&path, &b).unwrap();
            assert!(
                matches!(c.get(&key), Err(CacheError::Corrupt { .. })),
                "flip at {i}"
            );
        }
        c.remove(&key);
        assert!(c.get(&key).unwrap().is_none());
    }

    #[test]
    fn stats_and_clear_count_entries() {
        let dir = tempfile::tempdir().unwrap();
        let c = DiskCache::open(dir.path()).unwrap();
        let (_, v) = sample();
        for i in 0..5u8 {
            let k = Hash::of(&[i]);
            c.put(&k, &[("out", Hash::of(&v), &v)]).unwrap();
        }
        assert_eq!(c.stats().entries, 5);
        assert_eq!(c.clear(Some(Duration::from_secs(3600))), (0, 0));
        let (n, _) = c.clear(None);
        assert_eq!(n, 5);
        assert_eq!(c.stats().entries, 0);
    }
}
