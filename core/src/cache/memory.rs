//! The in-process cache (watch mode, sweeps): results by key.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use super::hash::Key;
use super::result::NodeResult;

/// The in-process cache: key → result. Unbounded; a process lives for one run, a sweep or a
/// watch session.
#[derive(Default)]
pub struct MemoryCache {
    pub(super) map: Mutex<HashMap<Key, Arc<NodeResult>>>,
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
