//! Content-addressed caching (design.md §3.2).
//!
//! A node's [`Key`] is blake3 of (node type, version, origin, canonical params, the run's grid,
//! the *content hashes* of its inputs, the content of the files it declares). Because inputs
//! enter by content, an upstream node that re-runs and produces the same bytes leaves its
//! dependents' keys unchanged: early cut-off.
//!
//! Stores, fastest first: [`MemoryCache`] inside one process (watch mode, sweeps), then the
//! persistent [`Layers`]: a [`disk::DiskCache`] (a size-bounded LRU) and, optionally, a remote
//! object store ([`object::ObjectCache`], `--cache s3://bucket/prefix`). Every persistent store
//! implements [`Store`] and holds the same bytes: an [`entry`] with its own checksum, verified
//! by [`Layers`] whatever the store, so a corrupt entry anywhere is reported and recomputed.
//!
//! Values are decoded lazily: a cache hit keeps the entry's bytes and an [`Output`] decodes
//! them the first time someone asks for the value (a computed dependent, a sink's check, the
//! caller of the run). A fully cached run decodes only what its sinks need.
//!
//! Pixel buffers are stored once, by content ([`blob`]): an entry refers to the blobs of its
//! images by hash, every store keeps them beside its entries (written before the entries that
//! refer to them, put-if-absent, verified by their hash when read), and a value's content hash
//! is taken of its reference encoding, so hashing and storing a deferred Step B output costs
//! its pending map, not its pixels. A blob is read only when a value that refers to it is
//! decoded.

pub mod blob;
pub mod disk;
pub mod entry;
#[cfg(feature = "remote")]
pub mod object;

use std::collections::{BTreeMap, HashMap};
use std::ops::Range;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, SystemTime};

use crate::value::Value;
use blob::{BlobData, BlobRef};

/// A 32-byte blake3 digest.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Hash(pub [u8; 32]);

impl Hash {
    /// blake3 of `bytes`. Large buffers (pixel blobs, entries) are hashed on all cores; the
    /// tree hash gives the same digest either way.
    pub fn of(bytes: &[u8]) -> Hash {
        let mut h = blake3::Hasher::new();
        if bytes.len() > 1 << 20 {
            h.update_rayon(bytes);
        } else {
            h.update(bytes);
        }
        Hash(*h.finalize().as_bytes())
    }
    pub fn hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }
    pub fn from_hex(s: &str) -> Option<Hash> {
        if s.len() != 64 {
            return None;
        }
        let mut out = [0u8; 32];
        for (i, o) in out.iter_mut().enumerate() {
            *o = u8::from_str_radix(s.get(2 * i..2 * i + 2)?, 16).ok()?;
        }
        Some(Hash(out))
    }
    /// A key derived from this one with a tag (a shard's part, a shard plan): distinct from
    /// every node key, because node keys start with a different tag (see the scheduler).
    pub fn derive(&self, tag: &str, extra: &[u64]) -> Hash {
        let mut h = blake3::Hasher::new();
        h.update(b"specgraph-derived-key");
        h.update(&self.0);
        h.update(&(tag.len() as u64).to_le_bytes());
        h.update(tag.as_bytes());
        for x in extra {
            h.update(&x.to_le_bytes());
        }
        Hash(*h.finalize().as_bytes())
    }
}

impl std::fmt::Debug for Hash {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Hash({}…)", &self.hex()[..12])
    }
}

/// A node's cache key.
pub type Key = Hash;

/// One output value with its content hash. The value is either held or, after a cache hit,
/// still encoded: [`Output::value`] decodes it once, on first use.
#[derive(Clone)]
pub struct Output {
    pub hash: Hash,
    /// In-memory size of the value ([`Value::byte_size`]), known without decoding.
    pub byte_size: u64,
    cell: Arc<LazyValue>,
}

struct LazyValue {
    value: OnceLock<Result<Arc<Value>, String>>,
    /// The encoded value until it is decoded.
    raw: Mutex<Option<Encoded>>,
    /// The cache encoding of a value computed in this process (made once, for its hash), kept
    /// for its entry so that storing it does not encode it again.
    fresh: Option<(Vec<u8>, Vec<BlobData>)>,
}

/// An encoded value from a store: a range of a shared entry buffer, the blobs it refers to
/// and where to read them.
struct Encoded {
    buf: Arc<Vec<u8>>,
    range: Range<usize>,
    /// The length before deflate, when `buf[range]` is deflated.
    deflated: Option<u64>,
    blobs: Vec<BlobRef>,
    /// Blobs already read (a hit copied into the faster stores read them to copy them).
    held: HashMap<Hash, Arc<Vec<f32>>>,
    source: Option<Arc<dyn Store>>,
}

impl Output {
    /// An output whose value is in hand.
    pub fn new(value: Arc<Value>, hash: Hash) -> Output {
        let byte_size = value.byte_size();
        Output {
            hash,
            byte_size,
            cell: Arc::new(LazyValue {
                value: OnceLock::from(Ok(value)),
                raw: Mutex::new(None),
                fresh: None,
            }),
        }
    }

    /// An output of a value in hand, its hash that of its cache encoding ([`content_hash`]),
    /// which is kept for the entry: the value is encoded once, its pixels never copied.
    pub fn of(value: Arc<Value>) -> Result<Output, postcard::Error> {
        let (bytes, blobs) = blob::encode_refs(&value)?;
        Ok(Output {
            hash: Hash::of(&bytes),
            byte_size: value.byte_size(),
            cell: Arc::new(LazyValue {
                value: OnceLock::from(Ok(value)),
                raw: Mutex::new(None),
                fresh: Some((bytes, blobs)),
            }),
        })
    }

    /// An output still encoded (in an entry checksummed already), decoded on first use.
    fn encoded(hash: Hash, byte_size: u64, enc: Encoded) -> Output {
        Output {
            hash,
            byte_size,
            cell: Arc::new(LazyValue {
                value: OnceLock::new(),
                raw: Mutex::new(Some(enc)),
                fresh: None,
            }),
        }
    }

    /// The value, decoding it on first use. An error means the entry was written by an
    /// incompatible build (its checksum held).
    pub fn value(&self) -> Result<&Arc<Value>, String> {
        self.cell
            .value
            .get_or_init(|| {
                let raw = self.cell.raw.lock().ok().and_then(|mut r| r.take());
                match raw {
                    Some(enc) => {
                        let mut blobs = HashMap::with_capacity(enc.blobs.len());
                        for r in &enc.blobs {
                            // Held, or alive elsewhere in the process, or read (and verified).
                            let data = match enc
                                .held
                                .get(&r.hash)
                                .cloned()
                                .or_else(|| blob::decoded(&r.hash))
                            {
                                Some(d) => d,
                                None => match &enc.source {
                                    Some(store) => fetch_blob(store.as_ref(), r)?,
                                    None => {
                                        return Err(format!("blob {} has no store", r.hash.hex()))
                                    }
                                },
                            };
                            blobs.insert(r.hash, data);
                        }
                        let bytes = entry::value_bytes(&enc.buf, enc.range, enc.deflated)
                            .map_err(|e| format!("cached value does not decode: {e}"))?;
                        blob::decode_refs(&bytes, blobs)
                            .map(Arc::new)
                            .map_err(|e| format!("cached value does not decode: {e}"))
                    }
                    None => Err("cached value is gone".into()),
                }
            })
            .as_ref()
            .map_err(|e| e.clone())
    }

    /// Whether the value has been decoded (or was never encoded).
    pub fn is_decoded(&self) -> bool {
        self.cell.value.get().is_some()
    }
}

/// All outputs of one node evaluation, by port.
#[derive(Clone, Default)]
pub struct NodeResult {
    pub outputs: BTreeMap<String, Output>,
}

impl NodeResult {
    pub fn bytes(&self) -> u64 {
        self.outputs.values().map(|o| o.byte_size).sum()
    }

    /// Encode every output for a persistent store: one [`entry`], and the blobs it refers
    /// to (each once), which must be stored before it. A value computed in this process is
    /// not encoded again: its encoding was kept when it was hashed.
    pub fn to_entry(&self, key: &Key) -> Result<(Vec<u8>, Vec<BlobData>), String> {
        let mut list = Vec::with_capacity(self.outputs.len());
        for (name, o) in &self.outputs {
            let (bytes, blobs) = match &o.cell.fresh {
                Some((b, bl)) => (std::borrow::Cow::Borrowed(b), bl.clone()),
                None => {
                    let v = o.value().map_err(|e| format!("output `{name}`: {e}"))?;
                    let (b, bl) = blob::encode_refs(v)
                        .map_err(|e| format!("output `{name}` cannot be encoded: {e}"))?;
                    (std::borrow::Cow::Owned(b), bl)
                }
            };
            list.push((name.as_str(), o.hash, o.byte_size, bytes, blobs));
        }
        let refs: Vec<Vec<BlobRef>> = list
            .iter()
            .map(|l| l.4.iter().map(|(r, _)| *r).collect())
            .collect();
        let outs: Vec<entry::OutputRef> = list
            .iter()
            .zip(&refs)
            .map(|((n, h, s, b, _), r)| entry::OutputRef {
                name: n,
                hash: *h,
                byte_size: *s,
                blobs: r,
                bytes: b,
            })
            .collect();
        let bytes = entry::encode(key, &outs);
        let mut blobs: Vec<BlobData> = Vec::new();
        for (r, d) in list.into_iter().flat_map(|l| l.4) {
            if !blobs.iter().any(|(b, _)| *b == r) {
                blobs.push((r, d));
            }
        }
        Ok((bytes, blobs))
    }

    /// The outputs of a verified entry, left encoded; their blobs are read from `source`
    /// when they are decoded (or taken from `held`).
    pub fn from_entry(
        e: entry::Entry,
        source: Option<Arc<dyn Store>>,
        held: &HashMap<Hash, Arc<Vec<f32>>>,
    ) -> NodeResult {
        let buf = Arc::new(e.bytes);
        let mut r = NodeResult::default();
        for o in e.outputs {
            let held = o
                .blobs
                .iter()
                .filter_map(|b| Some((b.hash, held.get(&b.hash)?.clone())))
                .collect();
            let out = Output::encoded(
                o.hash,
                o.byte_size,
                Encoded {
                    buf: buf.clone(),
                    range: o.range,
                    deflated: o.deflated,
                    blobs: o.blobs,
                    held,
                    source: source.clone(),
                },
            );
            r.outputs.insert(o.name, out);
        }
        r
    }
}

/// The self-contained encoding of a value (every pixel inline). The stores hold the cache
/// encoding of [`blob::encode_refs`] instead.
pub fn encode(value: &Value) -> Result<Vec<u8>, postcard::Error> {
    postcard::to_allocvec(value)
}

pub fn decode(bytes: &[u8]) -> Result<Value, postcard::Error> {
    postcard::from_bytes(bytes)
}

/// A value's content hash: blake3 of its cache encoding, in which a large pixel buffer is its
/// blob's hash (memoized per buffer), so this never copies pixels. [`Output::of`] is the same.
pub fn content_hash(value: &Value) -> Result<Hash, postcard::Error> {
    Ok(Hash::of(&blob::encode_refs(value)?.0))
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

/// The in-process cache: key → result. Unbounded; a process lives for one run, a sweep or a
/// watch session.
#[derive(Default)]
pub struct MemoryCache {
    map: Mutex<HashMap<Key, Arc<NodeResult>>>,
}

impl MemoryCache {
    pub fn get(&self, key: &Key) -> Option<Arc<NodeResult>> {
        self.map.lock().ok()?.get(key).cloned()
    }
    pub fn put(&self, key: Key, r: Arc<NodeResult>) {
        if let Ok(mut m) = self.map.lock() {
            m.insert(key, r);
        }
    }
    /// Forget `key` (its cached value turned out not to decode).
    pub fn remove(&self, key: &Key) {
        if let Ok(mut m) = self.map.lock() {
            m.remove(key);
        }
    }
    pub fn len(&self) -> usize {
        self.map.lock().map(|m| m.len()).unwrap_or(0)
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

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
    /// Entries and blobs together (what the cap bounds).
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
}

/// What [`Store::clear`] removed.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Cleared {
    pub entries: u64,
    pub blobs: u64,
    pub bytes: u64,
}

/// The persistent stores of a run, fastest first (local disk, then remote). A read tries each
/// in turn and copies a hit into the faster ones (read-through); a write goes to all.
#[derive(Default)]
pub struct Layers {
    stores: Vec<Arc<dyn Store>>,
}

/// A verified hit: the result (outputs still encoded) and which store held it.
pub struct Hit {
    pub result: NodeResult,
    pub layer: usize,
}

impl Layers {
    pub fn new(stores: Vec<Box<dyn Store>>) -> Layers {
        Layers {
            stores: stores.into_iter().map(Arc::from).collect(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.stores.is_empty()
    }

    pub fn stores(&self) -> &[Arc<dyn Store>] {
        &self.stores
    }

    /// Look `key` up. Problems (a corrupt entry, deleted; an unreadable store) are appended to
    /// `warnings`; they never fail the lookup, the caller recomputes.
    pub fn get(&self, key: &Key, warnings: &mut Vec<String>) -> Option<Hit> {
        for (layer, store) in self.stores.iter().enumerate() {
            let bytes = match store.get(key) {
                Ok(Some(b)) => b,
                Ok(None) => continue,
                Err(e) => {
                    warnings.push(format!("{e}; trying the next store or recomputing"));
                    continue;
                }
            };
            let e = match entry::parse(bytes, key) {
                Ok(e) => e,
                Err(reason) => {
                    let err = CacheError::Corrupt {
                        location: store.location_of(key),
                        reason,
                    };
                    warnings.push(format!("{err}; deleted and recomputed"));
                    if let Err(e) = store.remove(key) {
                        warnings.push(format!("could not delete it: {e}"));
                    }
                    continue;
                }
            };
            // Its blobs are touched after it (so an LRU never evicts a blob before an entry
            // that refers to it); an entry whose blob is gone (a crash between an eviction's
            // deletions, a hand-deleted file) is a miss, never a half-decodable hit.
            let refs = e.blobs();
            let missing = refs.iter().find_map(|r| match store.touch_blob(&r.hash) {
                Ok(true) => None,
                Ok(false) => Some(format!("blob {} is missing", store.blob_location(&r.hash))),
                Err(e) => Some(e.to_string()),
            });
            if let Some(why) = missing {
                warnings.push(format!(
                    "cache entry {} refers to a blob it cannot have: {why}; deleted and recomputed",
                    store.location_of(key)
                ));
                if let Err(e) = store.remove(key) {
                    warnings.push(format!("could not delete it: {e}"));
                }
                continue;
            }
            // Read-through: the faster stores get a copy, blobs first. The blobs are read
            // (and verified) once for that, and kept for the decode.
            let mut held = HashMap::new();
            if layer > 0 {
                let mut blobs = Vec::with_capacity(refs.len());
                for r in &refs {
                    match fetch_blob(store.as_ref(), r) {
                        Ok(d) => blobs.push((*r, d)),
                        Err(why) => {
                            warnings.push(format!(
                                "cache entry {}: {why}; deleted and recomputed",
                                store.location_of(key)
                            ));
                            if let Err(e) = store.remove(key) {
                                warnings.push(format!("could not delete it: {e}"));
                            }
                            break;
                        }
                    }
                }
                if blobs.len() < refs.len() {
                    continue;
                }
                for faster in &self.stores[..layer] {
                    if let Err(e) = put_into(faster.as_ref(), key, &e.bytes, &blobs) {
                        warnings.push(format!("could not copy into {}: {e}", faster.location()));
                    }
                }
                held = blobs.into_iter().map(|(r, d)| (r.hash, d)).collect();
            }
            return Some(Hit {
                result: NodeResult::from_entry(e, Some(store.clone()), &held),
                layer,
            });
        }
        None
    }

    /// Write an entry and its blobs to every store; failures are warnings (the run goes on).
    /// Per store, whether it holds the entry now (a store may only drop the shards an
    /// assembly replaces if it took the assembled entry).
    pub fn put(
        &self,
        key: &Key,
        entry: &[u8],
        blobs: &[BlobData],
        warnings: &mut Vec<String>,
    ) -> Vec<bool> {
        self.stores
            .iter()
            .map(|store| match put_into(store.as_ref(), key, entry, blobs) {
                Ok(()) => true,
                Err(e) => {
                    warnings.push(format!("could not write the cache: {e}"));
                    false
                }
            })
            .collect()
    }

    /// Delete `key`'s entry from every store (its value did not decode).
    pub fn remove(&self, key: &Key, warnings: &mut Vec<String>) {
        for store in &self.stores {
            if let Err(e) = store.remove(key) {
                warnings.push(format!("could not delete a cache entry: {e}"));
            }
        }
    }
}

/// Blobs first, then the entry: killed at any moment, a store never holds an entry whose
/// blobs it lacks. A blob that cannot be written leaves the entry unwritten.
fn put_into(
    store: &dyn Store,
    key: &Key,
    entry: &[u8],
    blobs: &[BlobData],
) -> Result<(), CacheError> {
    for (r, data) in blobs {
        store.put_blob(&r.hash, &blob::le_bytes(data))?;
    }
    let refs: Vec<BlobRef> = blobs.iter().map(|(r, _)| *r).collect();
    store.put(key, entry, &refs)
}

#[cfg(test)]
mod tests {
    use super::disk::DiskCache;
    use super::*;
    use crate::value::{ChannelLayout, Image, LinearMap};

    fn named(n: usize) -> ChannelLayout {
        ChannelLayout::Named((0..n).map(|i| format!("c{i}")).collect())
    }

    /// A 6-channel image of `px` pixels (24·px bytes), its values made from `seed`.
    fn image(px: usize, seed: u32) -> Image {
        let data = (0..px * 6)
            .map(|i| ((i as u32).wrapping_mul(2654435761) ^ seed) as f32 * 1e-9)
            .collect();
        Image::new(px, 1, named(6), data)
    }

    fn result_of(values: Vec<(&str, Value)>) -> NodeResult {
        let mut r = NodeResult::default();
        for (port, v) in values {
            r.outputs
                .insert(port.into(), Output::of(Arc::new(v)).unwrap());
        }
        r
    }

    fn files(dir: &std::path::Path, ext: &str) -> Vec<std::path::PathBuf> {
        let mut out = Vec::new();
        for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(files(&p, ext));
            } else if p.extension().is_some_and(|x| x == ext) {
                out.push(p);
            }
        }
        out
    }

    fn disk_layers(dir: &std::path::Path) -> Layers {
        Layers::new(vec![Box::new(DiskCache::open(dir).unwrap())])
    }

    #[test]
    fn deferred_outputs_share_one_blob_and_their_entries_hold_only_the_map() {
        let dir = tempfile::tempdir().unwrap();
        let layers = disk_layers(dir.path());
        let base = image(20_000, 1); // 480 000 bytes of pixels
        let map = LinearMap {
            input: named(6),
            output: named(3),
            data: (0..18).map(f64::from).collect(),
        };
        let chain = [
            base.clone(),
            base.then_linear(&map),
            base.then_linear(&map).then_linear(&LinearMap {
                input: named(3),
                output: named(3),
                data: vec![2.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 2.0],
            }),
        ];
        let mut w = Vec::new();
        for (i, img) in chain.iter().enumerate() {
            let r = result_of(vec![("image", Value::Image(img.clone()))]);
            let key = Hash::of(&[i as u8]);
            let (entry, blobs) = r.to_entry(&key).unwrap();
            assert_eq!(blobs.len(), 1);
            // The pending map and the header, never the pixels.
            assert!(entry.len() < 2000, "entry {i}: {} bytes", entry.len());
            layers.put(&key, &entry, &blobs, &mut w);
        }
        assert!(w.is_empty(), "{w:?}");
        let blobs = files(dir.path(), "blob");
        assert_eq!(blobs.len(), 1, "one blob for the three outputs");
        assert_eq!(std::fs::metadata(&blobs[0]).unwrap().len(), 480_000);
        // Read back, by a fresh store: each value decodes to what was stored.
        let layers = disk_layers(dir.path());
        let mut decoded = Vec::new();
        for (i, img) in chain.iter().enumerate() {
            let hit = layers.get(&Hash::of(&[i as u8]), &mut w).unwrap();
            let out = &hit.result.outputs["image"];
            assert!(!out.is_decoded(), "lazy");
            let v = out.value().unwrap().clone();
            assert_eq!(*v, Value::Image(img.clone()));
            decoded.push(v);
        }
        // One buffer in memory for the three decoded outputs.
        let data = |v: &Value| match v {
            Value::Image(i) => i.data.clone(),
            _ => unreachable!(),
        };
        assert!(Arc::ptr_eq(&data(&decoded[0]), &data(&decoded[2])));
        assert!(w.is_empty(), "{w:?}");
    }

    #[test]
    fn an_entry_whose_blob_is_missing_is_a_reported_deleted_miss() {
        let dir = tempfile::tempdir().unwrap();
        let layers = disk_layers(dir.path());
        let r = result_of(vec![("image", Value::Image(image(10_000, 2)))]);
        let key = Hash::of(b"k");
        let (entry, blobs) = r.to_entry(&key).unwrap();
        let mut w = Vec::new();
        layers.put(&key, &entry, &blobs, &mut w);
        for b in files(dir.path(), "blob") {
            std::fs::remove_file(b).unwrap();
        }
        assert!(layers.get(&key, &mut w).is_none());
        assert!(
            w[0].contains("is missing") && w[0].contains("deleted"),
            "{w:?}"
        );
        assert!(
            files(dir.path(), "entry").is_empty(),
            "the entry is deleted"
        );
        // Recomputed and written again: whole.
        layers.put(&key, &entry, &blobs, &mut w);
        assert!(layers.get(&key, &mut w).is_some());
        assert_eq!(w.len(), 1, "{w:?}");
    }

    #[test]
    fn a_corrupt_blob_is_refused_when_decoded_and_deleted() {
        let dir = tempfile::tempdir().unwrap();
        let layers = disk_layers(dir.path());
        let img = image(10_000, 3);
        let r = result_of(vec![("image", Value::Image(img))]);
        let key = Hash::of(b"corrupt");
        let (entry, blobs) = r.to_entry(&key).unwrap();
        drop(r);
        let mut w = Vec::new();
        layers.put(&key, &entry, &blobs, &mut w);
        drop(blobs);
        let blob = files(dir.path(), "blob").remove(0);
        let mut b = std::fs::read(&blob).unwrap();
        b[1000] ^= 1;
        std::fs::write(&blob, &b).unwrap();
        let hit = layers.get(&key, &mut w).unwrap();
        let e = hit.result.outputs["image"].value().unwrap_err();
        assert!(e.contains("corrupt cache blob"), "{e}");
        assert!(!blob.exists(), "the corrupt blob is deleted");
        // Its entry is now a miss (its blob is gone), so the scheduler recomputes it.
        assert!(layers.get(&key, &mut w).is_none());
    }

    #[test]
    fn eviction_never_leaves_an_entry_whose_blob_is_gone() {
        let dir = tempfile::tempdir().unwrap();
        // Room for about three images: every put after that evicts.
        let cap = 3 * 240_000 + 50_000;
        let layers = Layers::new(vec![Box::new(
            DiskCache::open_with_cap(dir.path(), cap).unwrap(),
        )]);
        let map = LinearMap {
            input: named(6),
            output: named(1),
            data: vec![1.0; 6],
        };
        let mut w = Vec::new();
        let mut keys = Vec::new();
        for i in 0..12u32 {
            // Each image, and a deferred output of it (the same blob), as Step B writes them.
            let img = image(10_000, i);
            for (j, v) in [img.clone(), img.then_linear(&map)].into_iter().enumerate() {
                let key = Hash::of(&[i as u8, j as u8]);
                let r = result_of(vec![("image", Value::Image(v))]);
                let (entry, blobs) = r.to_entry(&key).unwrap();
                layers.put(&key, &entry, &blobs, &mut w);
                keys.push(key);
            }
            // Re-read an old one now and then: its blob becomes recent with it.
            if i % 3 == 2 {
                let _ = layers.get(&keys[keys.len() / 2], &mut w);
            }
            // Every entry left refers only to blobs that are there.
            let check = disk_layers(dir.path());
            for e in files(dir.path(), "entry") {
                let name = e.file_stem().unwrap().to_str().unwrap().to_string();
                let key = Hash::from_hex(&name).unwrap();
                let bytes = std::fs::read(&e).unwrap();
                let parsed = entry::parse(bytes, &key).unwrap();
                for b in parsed.blobs() {
                    assert!(
                        check.stores()[0].touch_blob(&b.hash).unwrap(),
                        "after image {i}: entry {name} lost its blob"
                    );
                }
            }
        }
        assert!(w.is_empty(), "{w:?}");
        let s = layers.stores()[0].stats().unwrap();
        assert!(s.bytes <= cap, "{} > {cap}", s.bytes);
        assert!(s.blobs >= 1 && s.entries >= 2, "{s:?}");
    }
}
