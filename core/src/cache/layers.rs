//! The persistent stores of a run, fastest first: read-through, each entry and blob verified.

use std::collections::HashMap;
use std::sync::Arc;

use super::blob::{self, BlobData, BlobRef};
use super::entry;

use super::hash::Key;
use super::result::NodeResult;
use super::store::{fetch_blob, CacheError, Store};

/// The persistent stores of a run, fastest first (local disk, then remote). A read tries each
/// in turn and copies a hit into the faster ones (read-through); a write goes to all.
#[derive(Default)]
pub struct Layers {
    pub(super) stores: Vec<Arc<dyn Store>>,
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

    /// After a run, its entries downstream first: see [`Store::used_in_order`].
    pub fn used_in_order(&self, entries: &[(Key, Vec<BlobRef>)]) {
        for store in &self.stores {
            store.used_in_order(entries);
        }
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
pub(super) fn put_into(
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
