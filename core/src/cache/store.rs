//! A persistent store ([`Store`]): its errors, its totals, and reading a blob from it verified
//! by its hash.

use std::sync::Arc;
use std::time::{Duration, SystemTime};

use super::blob::{self, BlobRef};
use super::entry;

use super::hash::{Hash, Key};

/// What can go wrong with a persistent store.
#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    #[error("cache folder {}: {source}", path.display())]
    Io {
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("corrupt cache entry {location}: {reason}")]
    Corrupt { location: String, reason: String },
    /// A remote store that cannot be used (unreachable, credentials refused, no bucket).
    #[error("remote cache {location}: {reason}")]
    Remote { location: String, reason: String },
}

/// Totals for `specgraph cache stats`.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct CacheStats {
    pub entries: u64,
    /// Pixel blobs ([`blob`]), counted apart from the entries that refer to them.
    pub blobs: u64,
    pub blob_bytes: u64,
    /// Temporary files of writers (a killed writer's stay until an eviction or `cache clear`
    /// reclaims them), counted apart from the entries.
    pub temps: u64,
    pub temp_bytes: u64,
    /// Names in the folder that are not the cache's (symlinks, special files, files it never
    /// writes): never read, never counted as entries; `cache verify --repair` removes them.
    pub junk: u64,
    /// Entries, blobs and temporary files together (what the cap bounds).
    pub bytes: u64,
    /// The size cap of a bounded store (the disk cache's LRU).
    pub cap: Option<u64>,
    pub oldest: Option<SystemTime>,
    pub newest: Option<SystemTime>,
}

/// A persistent, content-addressed store of [`entry`] bytes by key. Stores do not interpret
/// the bytes; [`Layers`] verifies them.
pub trait Store: Send + Sync {
    /// Where the store is (a folder, a URL), for messages.
    fn location(&self) -> String;
    /// Where `key`'s entry is, for messages.
    fn location_of(&self, key: &Key) -> String;
    /// The entry's bytes, unverified; `Ok(None)` when there is none.
    fn get(&self, key: &Key) -> Result<Option<Vec<u8>>, CacheError>;
    /// Store a whole entry, atomically, whose `blobs` are stored already. Put-if-absent: an
    /// existing entry of the key (the same bytes, by content addressing) is left as it is, so
    /// concurrent writers are harmless. A store with an LRU records a use of the blobs after
    /// the entry's.
    fn put(&self, key: &Key, entry: &[u8], blobs: &[BlobRef]) -> Result<(), CacheError>;
    /// Delete `key`'s entry (found corrupt). Missing is fine.
    fn remove(&self, key: &Key) -> Result<(), CacheError>;
    fn stats(&self) -> Result<CacheStats, CacheError>;
    /// Remove entries and blobs last used more than `older_than` ago (all when `None`).
    fn clear(&self, older_than: Option<Duration>) -> Result<Cleared, CacheError>;

    /// Where blob `hash` is, for messages.
    fn blob_location(&self, hash: &Hash) -> String;
    /// Read blob `hash` into `out` (exactly its length), unverified; `Ok(false)` when absent
    /// (a blob of another length is reported corrupt).
    fn get_blob(&self, hash: &Hash, out: &mut [u8]) -> Result<bool, CacheError>;
    /// Store a blob, atomically; put-if-absent (a present blob of the hash holds these bytes),
    /// so a buffer already stored is not written again.
    fn put_blob(&self, hash: &Hash, bytes: &[u8]) -> Result<(), CacheError>;
    /// Record a use of a blob (after its entry's); `Ok(false)` when it is absent.
    fn touch_blob(&self, hash: &Hash) -> Result<bool, CacheError>;
    /// Delete a blob (found corrupt). Missing is fine.
    fn remove_blob(&self, hash: &Hash) -> Result<(), CacheError>;

    /// After a run: record a use of each of these entries, in this order (a run's downstream
    /// nodes first, so its upstream ones, which every downstream entry needs to be found
    /// again, are the more recent), then of their blobs. Best effort; a store without an LRU
    /// has nothing to do.
    fn used_in_order(&self, _entries: &[(Key, Vec<BlobRef>)]) {}
}

/// What [`Store::clear`] removed.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Cleared {
    pub entries: u64,
    pub blobs: u64,
    /// Temporary files of writers that died.
    pub temps: u64,
    /// Symlinks and special files found in the folder, removed as links (never their targets).
    pub links: u64,
    pub bytes: u64,
}

/// Read blob `r` from `store` and verify it against its hash; a corrupt one is deleted.
pub fn fetch_blob(store: &dyn Store, r: &BlobRef) -> Result<Arc<Vec<f32>>, String> {
    let at = || store.blob_location(&r.hash);
    if !r.len.is_multiple_of(4) || r.len > entry::MAX_ENTRY_BYTES {
        return Err(format!("blob {} has an impossible length {}", at(), r.len));
    }
    let mut data = vec![0f32; (r.len / 4) as usize];
    match store.get_blob(&r.hash, bytemuck::cast_slice_mut(&mut data)) {
        Ok(true) => {}
        Ok(false) => return Err(format!("blob {} is missing", at())),
        Err(e) => return Err(format!("blob {}: {e}", at())),
    }
    if Hash::of(bytemuck::cast_slice(&data)) != r.hash {
        let _ = store.remove_blob(&r.hash);
        return Err(format!(
            "corrupt cache blob {}: its content does not match its hash (deleted)",
            at()
        ));
    }
    if cfg!(target_endian = "big") {
        for v in &mut data {
            *v = f32::from_bits(u32::from_le(v.to_bits()));
        }
    }
    let data = Arc::new(data);
    blob::remember(r.hash, &data);
    Ok(data)
}
