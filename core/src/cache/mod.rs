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
//!
//! One concept per file: [`hash`] (hashes and keys), [`output`] (a node's output, encoded
//! and lazily decoded, and the cache encoding of values), [`result`] (a node's outputs and
//! their entry), [`memory`] (the in-process cache), [`store`] (the persistent store trait and
//! verified blob reads), [`layers`] (the persistent stores of a run), [`blob`], [`entry`],
//! [`disk`], [`object`].

pub mod blob;
pub mod disk;
pub mod entry;
mod hash;
mod layers;
mod memory;
#[cfg(feature = "remote")]
pub mod object;
mod output;
mod result;
mod store;

pub use hash::{Hash, Key};
pub use layers::{Hit, Layers};
pub use memory::MemoryCache;
pub use output::{content_hash, decode, encode, Output};
pub use result::NodeResult;
pub use store::{fetch_blob, CacheError, CacheStats, Cleared, Store};

#[cfg(test)]
mod tests;
