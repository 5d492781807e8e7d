//! Content-addressed caching (design.md §3.2).
//!
//! A node's [`Key`] is blake3 of (node type, version, origin, canonical params, the run's grid,
//! the *content hashes* of its inputs, the content of the files it declares). Because inputs
//! enter by content, an upstream node that re-runs and produces the same bytes leaves its
//! dependents' keys unchanged: early cut-off.
//!
//! Two stores share the key: [`MemoryCache`] inside one process (watch mode, sweeps) and
//! [`disk::DiskCache`] across processes.

pub mod disk;

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex};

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
}

impl std::fmt::Debug for Hash {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Hash({}…)", &self.hex()[..12])
    }
}

/// A node's cache key.
pub type Key = Hash;

/// One output value with its content hash and (lazily kept) encoded bytes.
#[derive(Clone)]
pub struct Output {
    pub value: Arc<Value>,
    pub hash: Hash,
}

/// All outputs of one node evaluation, by port.
#[derive(Clone, Default)]
pub struct NodeResult {
    pub outputs: BTreeMap<String, Output>,
}

impl NodeResult {
    pub fn bytes(&self) -> u64 {
        self.outputs.values().map(|o| o.value.byte_size()).sum()
    }
}

/// The canonical encoding of a value: what is hashed and what the disk cache stores.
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
