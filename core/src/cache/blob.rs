//! Pixel buffers stored once, by content: the blob layer under the cache, as git's objects and
//! Bazel's CAS store a file once however many trees refer to it.
//!
//! For the cache, a value is encoded by [`encode_refs`]: every image pixel buffer
//! (`Image.data`, through [`crate::raw::arc_f32`]) of at least [`BLOB_MIN_BYTES`] bytes is
//! replaced by a *reference* (its blake3 hash and length); smaller ones stay inline. The
//! reference encoding is what a value's content hash ([`super::Output::hash`], early cut-off,
//! downstream keys) is taken of, so hashing a value never copies its pixels, and a deferred
//! Step B node whose output shares its input's pixels and differs only in the pending map
//! writes an entry of a few hundred bytes: the blob is already stored.
//!
//! Two process-wide memos make this cheap:
//! - the hash of a buffer, keyed by the `Arc`'s address and validated by a `Weak` to it, so a
//!   buffer passed on through four nodes is hashed once. Sound: while the `Weak` lives the
//!   allocation is not freed (no other buffer can take its address), `Arc::get_mut` refuses
//!   to hand out a `&mut` and `Arc::make_mut` moves the value to a new allocation; a dead
//!   `Weak` (every `Arc` dropped) means the entry is stale and is pruned;
//! - decoded blobs by hash (`Weak` too), so several outputs that refer to one blob share one
//!   `Arc` (and the pointer memo knows its hash without hashing it again).
//!
//! Blob bytes are the buffer's f32 values, little-endian; a blob is named by the blake3 of
//! those bytes and verified against it whenever it is read.

use std::cell::RefCell;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, Weak};

use super::Hash;
use crate::value::Value;

/// Pixel buffers of at least this many bytes become blobs; smaller ones stay inline (a blob
/// costs a file and a lookup, which only pays for itself on a real image).
pub const BLOB_MIN_BYTES: usize = 64 << 10;

/// A blob an encoded value refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BlobRef {
    pub hash: Hash,
    /// Length in bytes.
    pub len: u64,
}

/// A blob with its content in hand, for writing.
pub type BlobData = (BlobRef, Arc<Vec<f32>>);

/// The buffer's bytes as stored: little-endian f32.
pub fn le_bytes(data: &[f32]) -> std::borrow::Cow<'_, [u8]> {
    if cfg!(target_endian = "little") {
        std::borrow::Cow::Borrowed(bytemuck::cast_slice(data))
    } else {
        std::borrow::Cow::Owned(data.iter().flat_map(|v| v.to_le_bytes()).collect())
    }
}

type Memo = HashMap<usize, (Weak<Vec<f32>>, Hash)>;

/// Address of a live buffer → (a `Weak` to it, its hash). See the module doc for soundness.
static BUFFER_HASHES: Mutex<Option<(Memo, usize)>> = Mutex::new(None);
/// Hash → a decoded blob that may still be alive.
static DECODED: Mutex<Option<HashMap<Hash, Weak<Vec<f32>>>>> = Mutex::new(None);

fn memo_insert(data: &Arc<Vec<f32>>, hash: Hash) {
    let mut g = BUFFER_HASHES.lock().unwrap_or_else(|e| e.into_inner());
    let (map, pruned_at) = g.get_or_insert_with(|| (HashMap::new(), 64));
    map.insert(Arc::as_ptr(data) as usize, (Arc::downgrade(data), hash));
    // Dead buffers are pruned whenever the table has doubled since the last pruning, so it
    // stays proportional to the live buffers at an amortised O(1) per insert.
    if map.len() > 2 * *pruned_at {
        map.retain(|_, (w, _)| w.strong_count() > 0);
        *pruned_at = map.len().max(64);
    }
}

/// The hash of `data`'s bytes, memoized per buffer.
pub fn buffer_hash(data: &Arc<Vec<f32>>) -> Hash {
    let addr = Arc::as_ptr(data) as usize;
    {
        let g = BUFFER_HASHES.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((w, h)) = g.as_ref().and_then(|(m, _)| m.get(&addr)) {
            if w.upgrade().is_some_and(|a| Arc::ptr_eq(&a, data)) {
                return *h;
            }
        }
    }
    let h = Hash::of(&le_bytes(data));
    memo_insert(data, h);
    h
}

/// A decoded blob of this hash still alive in the process.
pub fn decoded(hash: &Hash) -> Option<Arc<Vec<f32>>> {
    let g = DECODED.lock().unwrap_or_else(|e| e.into_inner());
    g.as_ref()?.get(hash)?.upgrade()
}

/// Record a verified, decoded blob: later decodes of the hash share it, and its hash is
/// known without hashing it again.
pub fn remember(hash: Hash, data: &Arc<Vec<f32>>) {
    memo_insert(data, hash);
    let mut g = DECODED.lock().unwrap_or_else(|e| e.into_inner());
    let map = g.get_or_insert_with(HashMap::new);
    if map.len() > 256 {
        map.retain(|_, w| w.strong_count() > 0);
    }
    map.insert(hash, Arc::downgrade(data));
}

/// How `raw::arc_f32` treats a pixel buffer on this thread.
enum Mode {
    /// The plain serde encoding: raw bytes (RON, JSON, [`super::encode`]).
    Plain,
    /// Encoding for the cache: tagged, large buffers as references, collected here.
    Collect(Vec<BlobData>),
    /// Decoding a cache encoding: references resolve to these buffers.
    Resolve(HashMap<Hash, Arc<Vec<f32>>>),
}

thread_local! {
    static MODE: RefCell<Mode> = const { RefCell::new(Mode::Plain) };
}

/// Restores [`Mode::Plain`] when dropped, also on an unwinding panic inside serde.
struct ModeGuard;
impl Drop for ModeGuard {
    fn drop(&mut self) {
        MODE.with(|m| *m.borrow_mut() = Mode::Plain);
    }
}

const TAG_INLINE: u8 = 0;
const TAG_BLOB: u8 = 1;

/// `arc_f32::serialize`'s hook: `Some(bytes to serialize)` while encoding for the cache.
pub(crate) fn serialize_hook(data: &Arc<Vec<f32>>) -> Option<Vec<u8>> {
    MODE.with(|m| {
        let mut m = m.borrow_mut();
        let Mode::Collect(blobs) = &mut *m else {
            return None;
        };
        let bytes = le_bytes(data);
        if bytes.len() < BLOB_MIN_BYTES {
            let mut out = Vec::with_capacity(1 + bytes.len());
            out.push(TAG_INLINE);
            out.extend_from_slice(&bytes);
            return Some(out);
        }
        let r = BlobRef {
            hash: buffer_hash(data),
            len: bytes.len() as u64,
        };
        let mut out = Vec::with_capacity(41);
        out.push(TAG_BLOB);
        out.extend_from_slice(&r.hash.0);
        out.extend_from_slice(&r.len.to_le_bytes());
        if !blobs.iter().any(|(b, _)| *b == r) {
            blobs.push((r, data.clone()));
        }
        Some(out)
    })
}

/// `arc_f32::deserialize`'s hook: `Some(buffer)` while decoding a cache encoding.
pub(crate) fn deserialize_hook(bytes: &[u8]) -> Option<Result<Arc<Vec<f32>>, String>> {
    MODE.with(|m| {
        let m = m.borrow();
        let Mode::Resolve(blobs) = &*m else {
            return None;
        };
        Some(match bytes.split_first() {
            // Decoded here as `crate::raw::f32_from_le` does (same message): `raw` calls into
            // this module, so the cache does not call back into it (no import circle).
            Some((&TAG_INLINE, raw)) if !raw.len().is_multiple_of(4) => Err(format!(
                "pixel buffer of {} bytes is not a whole number of f32 values",
                raw.len()
            )),
            Some((&TAG_INLINE, raw)) => Ok(Arc::new(
                raw.chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect(),
            )),
            Some((&TAG_BLOB, r)) if r.len() == 40 => {
                let mut h = [0u8; 32];
                h.copy_from_slice(&r[..32]);
                blobs.get(&Hash(h)).cloned().ok_or_else(|| {
                    format!("refers to blob {} the entry does not list", Hash(h).hex())
                })
            }
            _ => Err("pixel buffer reference is malformed".into()),
        })
    })
}

/// The cache encoding of a value, and the blobs it refers to (in first-use order).
pub fn encode_refs(value: &Value) -> Result<(Vec<u8>, Vec<BlobData>), postcard::Error> {
    MODE.with(|m| *m.borrow_mut() = Mode::Collect(Vec::new()));
    let _plain = ModeGuard;
    let bytes = postcard::to_allocvec(value)?;
    let blobs = MODE.with(
        |m| match std::mem::replace(&mut *m.borrow_mut(), Mode::Plain) {
            Mode::Collect(b) => b,
            _ => Vec::new(),
        },
    );
    Ok((bytes, blobs))
}

/// Decode a cache encoding whose blobs are `blobs`.
pub fn decode_refs(
    bytes: &[u8],
    blobs: HashMap<Hash, Arc<Vec<f32>>>,
) -> Result<Value, postcard::Error> {
    MODE.with(|m| *m.borrow_mut() = Mode::Resolve(blobs));
    let _plain = ModeGuard;
    postcard::from_bytes(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::value::{ChannelLayout, Image, LinearMap};

    fn image(px: usize) -> Image {
        let data: Vec<f32> = (0..px * 6).map(|i| (i % 1013) as f32 * 0.25).collect();
        Image::new(
            px,
            1,
            ChannelLayout::Named((0..6).map(|i| format!("b{i}")).collect()),
            data,
        )
    }

    #[test]
    fn large_buffers_become_one_blob_small_ones_stay_inline_and_both_round_trip() {
        let big = image(10_000); // 240 000 bytes
        let map = LinearMap {
            input: big.layout.clone(),
            output: ChannelLayout::Named(vec!["y".into()]),
            data: vec![1.0; 6],
        };
        let deferred = big.then_linear(&map);
        let (a, ba) = encode_refs(&Value::Image(big.clone())).unwrap();
        let (b, bb) = encode_refs(&Value::Image(deferred.clone())).unwrap();
        // One blob each, the same one, named by the blake3 of the little-endian bytes.
        let want = blake3::hash(bytemuck::cast_slice(big.data.as_slice()));
        assert_eq!(ba.len(), 1);
        assert_eq!(ba[0].0, bb[0].0);
        assert_eq!(ba[0].0.hash.0, *want.as_bytes());
        assert_eq!(ba[0].0.len, 240_000);
        // The encodings hold the reference, not the pixels.
        assert!(a.len() < 1000 && b.len() < 1000, "{} {}", a.len(), b.len());
        let blobs: HashMap<_, _> = ba.iter().map(|(r, d)| (r.hash, d.clone())).collect();
        assert_eq!(decode_refs(&b, blobs).unwrap(), Value::Image(deferred));

        let small = image(100); // 2 400 bytes: inline
        let (s, bs) = encode_refs(&Value::Image(small.clone())).unwrap();
        assert!(bs.is_empty());
        assert!(s.len() > 2400);
        assert_eq!(
            decode_refs(&s, HashMap::new()).unwrap(),
            Value::Image(small)
        );
        // Outside the cache encoding, serde sees the plain raw bytes as before.
        assert!(super::super::encode(&Value::Image(big)).unwrap().len() > 240_000);
    }

    #[test]
    fn a_reference_to_an_unlisted_blob_is_an_error_not_a_panic() {
        let (a, _) = encode_refs(&Value::Image(image(10_000))).unwrap();
        assert!(decode_refs(&a, HashMap::new()).is_err());
    }

    #[test]
    fn the_buffer_hash_is_memoized_per_allocation_and_a_new_buffer_is_hashed_afresh() {
        let a = Arc::new(vec![1.0f32; 100_000]);
        let h = buffer_hash(&a);
        assert_eq!(
            h.0,
            *blake3::hash(bytemuck::cast_slice(a.as_slice())).as_bytes()
        );
        assert_eq!(buffer_hash(&a.clone()), h);
        // make_mut on a buffer with a Weak (the memo's) moves it: the new one is hashed anew.
        let mut b = a.clone();
        drop(a);
        Arc::make_mut(&mut b)[0] = 2.0;
        let hb = buffer_hash(&b);
        assert_eq!(
            hb.0,
            *blake3::hash(bytemuck::cast_slice(b.as_slice())).as_bytes()
        );
        assert_ne!(hb, h);
    }
}
