//! Results into the stores: the memory cache and every persistent layer, and an assembly's
//! shards removed once the whole result is held.

use std::sync::Arc;

use crate::cache::{Hash, Key, NodeResult};

use super::engine::Engine;

impl Engine {
    /// Put a result into the memory cache and every persistent layer; whether every
    /// persistent layer took it.
    pub(super) fn put(&self, key: &Key, r: Arc<NodeResult>, warnings: &mut Vec<String>) -> bool {
        let stored = self.persist(key, &r, &[], warnings, &mut Vec::new());
        self.memory.put(*key, r);
        stored
    }

    /// Put a result into every persistent layer (blobs, then the entry); then remove
    /// `superseded` (an assembly's shards and plan) from each store that took it, so that
    /// Step A is held once. A store that could not take the whole result keeps its shards,
    /// so whatever reads it next still finds Step A there. Returns whether every persistent
    /// layer took the result (a shard run fails when its shard was not stored).
    pub(super) fn persist(
        &self,
        key: &Key,
        r: &NodeResult,
        superseded: &[Key],
        warnings: &mut Vec<String>,
        notes: &mut Vec<String>,
    ) -> bool {
        if self.layers.is_empty() {
            return true;
        }
        let (stored, kept) = match r.to_entry(key) {
            Ok((entry, blobs)) => (
                self.layers.put(key, &entry, &blobs, warnings),
                blobs.iter().map(|(b, _)| b.hash).collect::<Vec<Hash>>(),
            ),
            Err(e) => {
                warnings.push(format!("could not encode for the cache: {e}"));
                return false;
            }
        };
        let everywhere = stored.iter().all(|&ok| ok);
        if superseded.is_empty() {
            return everywhere;
        }
        let mut cleaned = false;
        for (store, ok) in self.layers.stores().iter().zip(stored) {
            if !ok {
                continue;
            }
            cleaned = true;
            for k in superseded {
                // The shard's pixels go with it: its blobs are its own rows, which no other
                // entry holds (a blob removed that another entry did refer to would make that
                // entry a miss, recomputed, never a wrong result).
                let blobs: Vec<Hash> = match store.get(k) {
                    Ok(Some(bytes)) => crate::cache::entry::parse(bytes, k)
                        .map(|e| {
                            e.outputs
                                .iter()
                                .flat_map(|o| o.blobs.iter().map(|b| b.hash))
                                .collect()
                        })
                        .unwrap_or_default(),
                    _ => Vec::new(),
                };
                if let Err(e) = store.remove(k) {
                    warnings.push(format!(
                        "could not remove shard entry {} after the assembly: {e}",
                        store.location_of(k)
                    ));
                    continue;
                }
                // A one-shard plan's blob is the assembled entry's own.
                for b in blobs.iter().filter(|b| !kept.contains(b)) {
                    if let Err(e) = store.remove_blob(b) {
                        warnings.push(format!(
                            "could not remove shard blob {} after the assembly: {e}",
                            store.blob_location(b)
                        ));
                    }
                }
            }
        }
        if cleaned {
            notes.push(format!(
                "the shards and their plan are removed from the cache: the assembled result \
                 replaces them (key {})",
                key.hex()
            ));
        }
        everywhere
    }
}
