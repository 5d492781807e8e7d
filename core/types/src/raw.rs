//! Serde helpers that store pixel buffers as one raw little-endian byte string instead of a
//! sequence of numbers, so that a cache entry of an image is read at close to memory speed.
//!
//! The cache (in `specgraph-core`) stores large buffers once, by content; while it encodes or
//! decodes a value it needs to see each buffer. It installs its two hooks here ([`install`])
//! before its first encoding or decoding; until then, and outside those calls, the hooks
//! answer `None` and a buffer is its plain raw bytes. The values' crate so knows nothing of
//! the cache, and the cache's encoding is unchanged.

use std::sync::{Arc, OnceLock};

/// A decoded pixel buffer, or why its bytes are not one.
pub type DecodedBuffer = Result<Arc<Vec<f32>>, String>;

/// The cache's two hooks on pixel buffers (`core::cache::blob`).
#[derive(Clone, Copy)]
pub struct BufferHooks {
    /// `Some(bytes to serialize)` while the cache encodes a value.
    pub serialize: fn(&Arc<Vec<f32>>) -> Option<Vec<u8>>,
    /// `Some(buffer)` while the cache decodes a value.
    pub deserialize: fn(&[u8]) -> Option<DecodedBuffer>,
}

static HOOKS: OnceLock<BufferHooks> = OnceLock::new();

fn no_serialize(_: &Arc<Vec<f32>>) -> Option<Vec<u8>> {
    None
}

fn no_deserialize(_: &[u8]) -> Option<DecodedBuffer> {
    None
}

const PLAIN: BufferHooks = BufferHooks {
    serialize: no_serialize,
    deserialize: no_deserialize,
};

/// Install the cache's hooks; the first installation wins (there is one cache encoding).
pub fn install(hooks: BufferHooks) {
    let _ = HOOKS.set(hooks);
}

fn hooks() -> BufferHooks {
    HOOKS.get().copied().unwrap_or(PLAIN)
}

/// `Arc<Vec<f32>>` as raw little-endian bytes.
pub mod arc_f32 {
    use std::sync::Arc;

    use serde::de::{self, Visitor};
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer>(data: &Arc<Vec<f32>>, s: S) -> Result<S::Ok, S::Error> {
        // Encoding for the cache: tagged, a large buffer as a blob reference (cache::blob).
        if let Some(bytes) = (super::hooks().serialize)(data) {
            return s.serialize_bytes(&bytes);
        }
        if cfg!(target_endian = "little") {
            s.serialize_bytes(bytemuck::cast_slice(data.as_slice()))
        } else {
            let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
            s.serialize_bytes(&bytes)
        }
    }

    struct BytesVisitor;

    /// Decodes a cache encoding's tagged buffer (cache::blob), or a plain one.
    struct ArcVisitor;

    impl<'de> Visitor<'de> for ArcVisitor {
        type Value = Arc<Vec<f32>>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a byte string of little-endian f32 values")
        }
        fn visit_bytes<E: de::Error>(self, v: &[u8]) -> Result<Arc<Vec<f32>>, E> {
            match (super::hooks().deserialize)(v) {
                Some(r) => r.map_err(E::custom),
                None => BytesVisitor.visit_bytes(v).map(Arc::new),
            }
        }
        fn visit_borrowed_bytes<E: de::Error>(self, v: &'de [u8]) -> Result<Arc<Vec<f32>>, E> {
            self.visit_bytes(v)
        }
        fn visit_byte_buf<E: de::Error>(self, v: Vec<u8>) -> Result<Arc<Vec<f32>>, E> {
            self.visit_bytes(&v)
        }
        fn visit_seq<A: de::SeqAccess<'de>>(self, seq: A) -> Result<Arc<Vec<f32>>, A::Error> {
            BytesVisitor.visit_seq(seq).map(Arc::new)
        }
    }

    impl<'de> Visitor<'de> for BytesVisitor {
        type Value = Vec<f32>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a byte string of little-endian f32 values")
        }
        fn visit_bytes<E: de::Error>(self, v: &[u8]) -> Result<Vec<f32>, E> {
            super::f32_from_le(v).map_err(E::custom)
        }
        fn visit_borrowed_bytes<E: de::Error>(self, v: &'de [u8]) -> Result<Vec<f32>, E> {
            self.visit_bytes(v)
        }
        fn visit_byte_buf<E: de::Error>(self, v: Vec<u8>) -> Result<Vec<f32>, E> {
            self.visit_bytes(&v)
        }
        fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<f32>, A::Error> {
            // Self-describing formats (RON, JSON) hand bytes over as a sequence.
            let mut bytes = Vec::new();
            while let Some(b) = seq.next_element::<u8>()? {
                bytes.push(b);
            }
            self.visit_bytes(&bytes)
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Arc<Vec<f32>>, D::Error> {
        d.deserialize_bytes(ArcVisitor)
    }
}

/// Little-endian f32 values from their bytes; an error when the length is not a multiple of 4.
pub fn f32_from_le(v: &[u8]) -> Result<Vec<f32>, String> {
    if !v.len().is_multiple_of(4) {
        return Err(format!(
            "pixel buffer of {} bytes is not a whole number of f32 values",
            v.len()
        ));
    }
    Ok(v.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect())
}
