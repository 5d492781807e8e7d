//! A node's output: a value in hand or its encoded bytes, decoded the first time it is
//! needed; and the cache encoding of values (postcard, pixel buffers as blob references).

use std::collections::HashMap;
use std::ops::Range;
use std::sync::{Arc, Mutex, OnceLock};

use super::blob::{self, BlobData, BlobRef};
use super::entry;
use crate::value::Value;

use super::hash::Hash;
use super::store::{fetch_blob, Store};

/// One output value with its content hash. The value is either held or, after a cache hit,
/// still encoded: [`Output::value`] decodes it once, on first use.
#[derive(Clone)]
pub struct Output {
    pub hash: Hash,
    /// In-memory size of the value ([`Value::byte_size`]), known without decoding.
    pub byte_size: u64,
    pub(super) cell: Arc<LazyValue>,
}

pub(super) struct LazyValue {
    pub(super) value: OnceLock<Result<Arc<Value>, String>>,
    /// The encoded value until it is decoded.
    pub(super) raw: Mutex<Option<Encoded>>,
    /// The cache encoding of a value computed in this process (made once, for its hash), kept
    /// for its entry so that storing it does not encode it again.
    pub(super) fresh: Option<(Vec<u8>, Vec<BlobData>)>,
    /// The blobs the encoding refers to, kept after a decode (the stores' last-use order).
    pub(super) refs: Vec<BlobRef>,
}

/// An encoded value from a store: a range of a shared entry buffer, the blobs it refers to
/// and where to read them.
pub(super) struct Encoded {
    pub(super) buf: Arc<Vec<u8>>,
    pub(super) range: Range<usize>,
    /// The length before deflate, when `buf[range]` is deflated.
    pub(super) deflated: Option<u64>,
    pub(super) blobs: Vec<BlobRef>,
    /// Blobs already read (a hit copied into the faster stores read them to copy them).
    pub(super) held: HashMap<Hash, Arc<Vec<f32>>>,
    pub(super) source: Option<Arc<dyn Store>>,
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
                refs: Vec::new(),
            }),
        }
    }

    /// An output of a value in hand, its hash that of its cache encoding ([`content_hash`]),
    /// which is kept for the entry: the value is encoded once, its pixels never copied.
    pub fn of(value: Arc<Value>) -> Result<Output, postcard::Error> {
        let (bytes, blobs) = blob::encode_refs(&value)?;
        let refs = blobs.iter().map(|(r, _)| *r).collect();
        Ok(Output {
            hash: Hash::of(&bytes),
            byte_size: value.byte_size(),
            cell: Arc::new(LazyValue {
                value: OnceLock::from(Ok(value)),
                raw: Mutex::new(None),
                fresh: Some((bytes, blobs)),
                refs,
            }),
        })
    }

    /// An output still encoded (in an entry checksummed already), decoded on first use.
    pub(super) fn encoded(hash: Hash, byte_size: u64, enc: Encoded) -> Output {
        Output {
            hash,
            byte_size,
            cell: Arc::new(LazyValue {
                value: OnceLock::new(),
                refs: enc.blobs.clone(),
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

    /// The blobs the value's cache encoding refers to (none for a value never encoded).
    pub fn blob_refs(&self) -> &[BlobRef] {
        &self.cell.refs
    }

    /// Whether the value has been decoded (or was never encoded).
    pub fn is_decoded(&self) -> bool {
        self.cell.value.get().is_some()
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
