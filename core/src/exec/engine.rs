//! The engine: the caches that outlive one run (watch mode, sweeps), and looking a key up in
//! them.

use std::sync::Arc;

use crate::cache::disk::DiskCache;
use crate::cache::{Key, Layers, MemoryCache, NodeResult, Store};

use super::report::NodeReport;

/// The engine: caches that outlive one run (watch mode, sweeps).
pub struct Engine {
    pub(super) memory: MemoryCache,
    pub(super) layers: Layers,
}

impl Engine {
    /// An engine over the memory cache and, optionally, a disk cache.
    pub fn new(disk: Option<DiskCache>) -> Self {
        let stores: Vec<Box<dyn Store>> = match disk {
            Some(d) => vec![Box::new(d)],
            None => Vec::new(),
        };
        Self::with_layers(Layers::new(stores))
    }

    /// An engine over the memory cache and these persistent stores, fastest first.
    pub fn with_layers(layers: Layers) -> Self {
        Engine {
            memory: MemoryCache::default(),
            layers,
        }
    }

    pub fn layers(&self) -> &Layers {
        &self.layers
    }

    /// Look `key` up in the memory cache, then the persistent layers (copying a persistent hit
    /// into memory). Problems become the report's warnings; a hit from a persistent store is
    /// recorded in `rep.cache_from`.
    pub(super) fn lookup(&self, key: &Key, rep: &mut NodeReport) -> Option<Arc<NodeResult>> {
        if let Some(hit) = self.memory.get(key) {
            return Some(hit);
        }
        let hit = self.layers.get(key, &mut rep.warnings)?;
        rep.cache_from = Some(self.layers.stores()[hit.layer].location());
        let r = Arc::new(hit.result);
        self.memory.put(*key, r.clone());
        Some(r)
    }

    /// As [`Engine::lookup`], but a persistent hit is not copied into the memory cache: for a
    /// shard about to be assembled, which nothing needs after its assembly.
    pub(super) fn lookup_part(&self, key: &Key, rep: &mut NodeReport) -> Option<Arc<NodeResult>> {
        if let Some(hit) = self.memory.get(key) {
            return Some(hit);
        }
        self.layers
            .get(key, &mut rep.warnings)
            .map(|hit| Arc::new(hit.result))
    }
}
