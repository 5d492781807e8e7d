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

pub mod disk;
pub mod entry;
#[cfg(feature = "remote")]
pub mod object;

use std::collections::{BTreeMap, HashMap};
use std::ops::Range;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, SystemTime};

use crate::value::Value;

/// A 32-byte blake3 digest.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Hash(pub [u8; 32]);

impl Hash {
    pub fn of(bytes: &[u8]) -> Hash {
        Hash(*blake3::hash(bytes).as_bytes())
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
}

/// An encoded value: a range of a shared entry buffer.
type Encoded = (Arc<Vec<u8>>, Range<usize>);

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
            }),
        }
    }

    /// An output still encoded in `buf[range]` (checksummed by its entry already).
    pub fn encoded(buf: Arc<Vec<u8>>, range: Range<usize>, hash: Hash, byte_size: u64) -> Output {
        Output {
            hash,
            byte_size,
            cell: Arc::new(LazyValue {
                value: OnceLock::new(),
                raw: Mutex::new(Some((buf, range))),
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
                    Some((buf, range)) => decode(&buf[range])
                        .map(Arc::new)
                        .map_err(|e| format!("cached value does not decode: {e}")),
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

    /// Encode every output for a persistent store: one [`entry`].
    pub fn to_entry(&self, key: &Key) -> Result<Vec<u8>, String> {
        let mut list = Vec::with_capacity(self.outputs.len());
        for (name, o) in &self.outputs {
            let v = o.value().map_err(|e| format!("output `{name}`: {e}"))?;
            let bytes = encode(v).map_err(|e| format!("output `{name}` cannot be encoded: {e}"))?;
            list.push((name.as_str(), o.hash, o.byte_size, bytes));
        }
        let refs: Vec<entry::OutputRef> = list
            .iter()
            .map(|(n, h, s, b)| entry::OutputRef {
                name: n,
                hash: *h,
                byte_size: *s,
                bytes: b,
            })
            .collect();
        Ok(entry::encode(key, &refs))
    }

    /// The outputs of a verified entry, left encoded.
    pub fn from_entry(e: entry::Entry) -> NodeResult {
        let buf = Arc::new(e.bytes);
        let mut r = NodeResult::default();
        for o in e.outputs {
            r.outputs.insert(
                o.name,
                Output::encoded(buf.clone(), o.range, o.hash, o.byte_size),
            );
        }
        r
    }
}

/// The canonical encoding of a value: what is hashed and what the persistent stores hold.
pub fn encode(value: &Value) -> Result<Vec<u8>, postcard::Error> {
    postcard::to_allocvec(value)
}

pub fn decode(bytes: &[u8]) -> Result<Value, postcard::Error> {
    postcard::from_bytes(bytes)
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
    /// Store a whole entry, atomically. Put-if-absent: an existing entry of the key (the same
    /// bytes, by content addressing) is left as it is, so concurrent writers are harmless.
    fn put(&self, key: &Key, entry: &[u8]) -> Result<(), CacheError>;
    /// Delete `key`'s entry (found corrupt). Missing is fine.
    fn remove(&self, key: &Key) -> Result<(), CacheError>;
    fn stats(&self) -> Result<CacheStats, CacheError>;
    /// Remove entries last used more than `older_than` ago (all when `None`): (entries, bytes).
    fn clear(&self, older_than: Option<Duration>) -> Result<(u64, u64), CacheError>;
}

/// The persistent stores of a run, fastest first (local disk, then remote). A read tries each
/// in turn and copies a hit into the faster ones (read-through); a write goes to all.
#[derive(Default)]
pub struct Layers {
    stores: Vec<Box<dyn Store>>,
}

/// A verified hit: the result (outputs still encoded) and which store held it.
pub struct Hit {
    pub result: NodeResult,
    pub layer: usize,
}

impl Layers {
    pub fn new(stores: Vec<Box<dyn Store>>) -> Layers {
        Layers { stores }
    }

    pub fn is_empty(&self) -> bool {
        self.stores.is_empty()
    }

    pub fn stores(&self) -> &[Box<dyn Store>] {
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
            // Read-through: the faster stores get a copy.
            for faster in &self.stores[..layer] {
                if let Err(e) = faster.put(key, &e.bytes) {
                    warnings.push(format!("could not copy into {}: {e}", faster.location()));
                }
            }
            return Some(Hit {
                result: NodeResult::from_entry(e),
                layer,
            });
        }
        None
    }

    /// Write `entry` to every store; failures are warnings (the run goes on).
    pub fn put(&self, key: &Key, entry: &[u8], warnings: &mut Vec<String>) {
        for store in &self.stores {
            if let Err(e) = store.put(key, entry) {
                warnings.push(format!("could not write the cache: {e}"));
            }
        }
    }
}
