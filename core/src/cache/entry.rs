//! The bytes of one cache entry, the same in every store (disk, object store):
//!
//! ```text
//! "SGCACHE3" | key (32) | n_outputs u32
//!   | { name_len u32 | name | hash (32) | byte_size u64
//!       | n_blobs u32 | { blob hash (32) | blob len u64 }*
//!       | raw_len u64 (0: stored as is) | len u64 | encoded value }*
//!   | blake3 of all before (32)
//! ```
//!
//! The encoded value is the cache encoding of [`super::blob`]: pixel buffers of a real image
//! are blobs, stored beside the entries, and each output lists the blobs it refers to, so a
//! store can touch, check and evict them without decoding a value. An encoded value of at least
//! [`DEFLATE_MIN_BYTES`] is deflated when that makes it smaller (`raw_len` is then its length
//! before): what is left in an entry once the pixels are blobs is mostly matrices, band sets
//! and the JSON of the reconstruction matrix an image carries, repeated down Step B, which
//! deflate halves.
//!
//! **Architecture Invariant:** an entry is never trusted without its checksum and its key. The
//! values stay encoded here; [`super::Output`] decodes one when it is first needed.

use std::ops::Range;

use super::blob::BlobRef;
use super::{Hash, Key};

pub const MAGIC: &[u8; 8] = b"SGCACHE3";
/// Refuse entries larger than this before reading them (a corrupt length field or a foreign
/// object must not make us allocate terabytes).
pub const MAX_ENTRY_BYTES: u64 = 16 << 30;

/// Encoded values at least this long are deflated when that makes them smaller.
pub const DEFLATE_MIN_BYTES: usize = 2048;

/// One output to encode.
pub struct OutputRef<'a> {
    pub name: &'a str,
    pub hash: Hash,
    pub byte_size: u64,
    pub blobs: &'a [BlobRef],
    pub bytes: &'a [u8],
}

/// A verified entry: its bytes and where each output's encoded value lies in them.
pub struct Entry {
    pub bytes: Vec<u8>,
    pub outputs: Vec<EntryOutput>,
}

pub struct EntryOutput {
    pub name: String,
    pub hash: Hash,
    pub byte_size: u64,
    pub blobs: Vec<BlobRef>,
    pub range: Range<usize>,
    /// `Some(length before)` when the bytes in `range` are deflated.
    pub deflated: Option<u64>,
}

/// The encoded value of `o` in `bytes` (the entry's), inflated if it was deflated.
pub fn value_bytes<'a>(
    bytes: &'a [u8],
    range: Range<usize>,
    deflated: Option<u64>,
) -> Result<std::borrow::Cow<'a, [u8]>, String> {
    let stored = bytes
        .get(range)
        .ok_or_else(|| "value out of range".to_string())?;
    match deflated {
        None => Ok(std::borrow::Cow::Borrowed(stored)),
        Some(n) => {
            let limit = usize::try_from(n.min(MAX_ENTRY_BYTES)).unwrap_or(usize::MAX);
            let v = miniz_oxide::inflate::decompress_to_vec_with_limit(stored, limit)
                .map_err(|e| format!("deflated value does not inflate: {e:?}"))?;
            if v.len() as u64 != n {
                return Err(format!(
                    "deflated value inflates to {} bytes, not {n}",
                    v.len()
                ));
            }
            Ok(std::borrow::Cow::Owned(v))
        }
    }
}

impl Entry {
    /// Every blob the entry refers to, once each.
    pub fn blobs(&self) -> Vec<BlobRef> {
        let mut all: Vec<BlobRef> = self.outputs.iter().flat_map(|o| o.blobs.clone()).collect();
        all.sort();
        all.dedup();
        all
    }
}

/// Encode an entry.
pub fn encode(key: &Key, outputs: &[OutputRef]) -> Vec<u8> {
    let len: usize = outputs
        .iter()
        .map(|o| 4 + o.name.len() + 32 + 8 + 4 + 40 * o.blobs.len() + 8 + o.bytes.len())
        .sum();
    let mut b = Vec::with_capacity(8 + 32 + 4 + len + 32);
    // Level 1: the entries are written on the pool while the run goes on; the fastest level
    // already finds the repeats.
    let packed: Vec<Option<Vec<u8>>> = outputs
        .iter()
        .map(|o| {
            (o.bytes.len() >= DEFLATE_MIN_BYTES)
                .then(|| miniz_oxide::deflate::compress_to_vec(o.bytes, 1))
                .filter(|c| c.len() < o.bytes.len())
        })
        .collect();
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&key.0);
    b.extend_from_slice(&(outputs.len() as u32).to_le_bytes());
    for (o, packed) in outputs.iter().zip(&packed) {
        b.extend_from_slice(&(o.name.len() as u32).to_le_bytes());
        b.extend_from_slice(o.name.as_bytes());
        b.extend_from_slice(&o.hash.0);
        b.extend_from_slice(&o.byte_size.to_le_bytes());
        b.extend_from_slice(&(o.blobs.len() as u32).to_le_bytes());
        for r in o.blobs {
            b.extend_from_slice(&r.hash.0);
            b.extend_from_slice(&r.len.to_le_bytes());
        }
        let (raw_len, stored) = match packed {
            Some(c) => (o.bytes.len() as u64, c.as_slice()),
            None => (0, o.bytes),
        };
        b.extend_from_slice(&raw_len.to_le_bytes());
        b.extend_from_slice(&(stored.len() as u64).to_le_bytes());
        b.extend_from_slice(stored);
    }
    let sum = checksum(&b);
    b.extend_from_slice(&sum);
    b
}

fn checksum(body: &[u8]) -> [u8; 32] {
    Hash::of(body).0
}

/// Verify an entry of `key`; the error is a human reason.
pub fn parse(bytes: Vec<u8>, key: &Key) -> Result<Entry, String> {
    if bytes.len() as u64 > MAX_ENTRY_BYTES {
        return Err("entry is larger than any value specgraph writes".into());
    }
    if bytes.len() < MAGIC.len() + 32 + 4 + 32 {
        return Err(format!("truncated ({} bytes)", bytes.len()));
    }
    let body_len = bytes.len() - 32;
    if checksum(&bytes[..body_len]) != bytes[body_len..] {
        return Err("checksum mismatch (truncated or modified)".into());
    }
    let body = &bytes[..body_len];
    if &body[..8] != MAGIC {
        return Err("not a specgraph cache entry (bad magic)".into());
    }
    if body[8..40] != key.0 {
        return Err("entry holds a different key".into());
    }
    let mut r = Reader { b: body, at: 40 };
    let n = r.u32()? as usize;
    let mut outputs = Vec::with_capacity(n.min(64));
    for _ in 0..n {
        let name_len = r.u32()? as usize;
        let name = String::from_utf8(r.take(name_len)?.to_vec())
            .map_err(|_| "output name is not UTF-8".to_string())?;
        let mut hash = [0u8; 32];
        hash.copy_from_slice(r.take(32)?);
        let byte_size = r.u64()?;
        let n_blobs = r.u32()? as usize;
        let mut blobs = Vec::with_capacity(n_blobs.min(64));
        for _ in 0..n_blobs {
            let mut h = [0u8; 32];
            h.copy_from_slice(r.take(32)?);
            blobs.push(BlobRef {
                hash: Hash(h),
                len: r.u64()?,
            });
        }
        let raw_len = r.u64()?;
        let len = usize::try_from(r.u64()?).map_err(|_| "truncated".to_string())?;
        let start = r.at;
        r.take(len)?;
        outputs.push(EntryOutput {
            name,
            hash: Hash(hash),
            byte_size,
            blobs,
            range: start..start + len,
            deflated: (raw_len > 0).then_some(raw_len),
        });
    }
    if r.at != body.len() {
        return Err("trailing bytes after the last output".into());
    }
    Ok(Entry { bytes, outputs })
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.b.len())
            .ok_or_else(|| "truncated".to_string())?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32, String> {
        let s = self.take(4)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn u64(&mut self) -> Result<u64, String> {
        let mut a = [0u8; 8];
        a.copy_from_slice(self.take(8)?);
        Ok(u64::from_le_bytes(a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_every_truncation_and_flip_is_refused() {
        let key = Hash::of(b"key");
        let a = b"first value".to_vec();
        let b = vec![7u8; 3000];
        let blob_refs = [
            BlobRef {
                hash: Hash::of(b"pixels"),
                len: 400_000,
            },
            BlobRef {
                hash: Hash::of(b"more"),
                len: 80_000,
            },
        ];
        let outs = [
            OutputRef {
                name: "image",
                hash: Hash::of(&a),
                byte_size: 44,
                blobs: &[],
                bytes: &a,
            },
            OutputRef {
                name: "mask",
                hash: Hash::of(&b),
                byte_size: 12000,
                blobs: &blob_refs,
                bytes: &b,
            },
        ];
        let full = encode(&key, &outs);
        let e = parse(full.clone(), &key).unwrap();
        assert_eq!(e.outputs.len(), 2);
        assert_eq!(e.outputs[0].name, "image");
        assert_eq!(&e.bytes[e.outputs[0].range.clone()], &a[..]);
        // The second is long and repetitive: stored deflated, inflated to the same bytes.
        assert_eq!(e.outputs[0].deflated, None);
        assert_eq!(e.outputs[1].deflated, Some(3000));
        assert!(full.len() < 1000, "{} bytes", full.len());
        let v = value_bytes(&e.bytes, e.outputs[1].range.clone(), e.outputs[1].deflated);
        assert_eq!(&v.unwrap()[..], &b[..]);
        assert_eq!(e.outputs[1].byte_size, 12000);
        assert!(e.outputs[0].blobs.is_empty());
        assert_eq!(e.outputs[1].blobs, blob_refs);
        let mut sorted = blob_refs.to_vec();
        sorted.sort();
        assert_eq!(e.blobs(), sorted);
        assert!(parse(full.clone(), &Hash::of(b"other")).is_err());
        // Brute force: every truncation and every single-bit flip must be refused.
        for cut in 0..full.len() {
            assert!(parse(full[..cut].to_vec(), &key).is_err(), "cut at {cut}");
        }
        for i in 0..full.len() {
            let mut x = full.clone();
            x[i] ^= 0x40;
            assert!(parse(x, &key).is_err(), "flip at {i}");
        }
    }
}
