//! Content hashes (blake3) and the cache keys made of them.

/// A 32-byte blake3 digest.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Hash(pub [u8; 32]);

impl Hash {
    /// blake3 of `bytes`. Large buffers (pixel blobs, entries) are hashed on all cores; the
    /// tree hash gives the same digest either way.
    pub fn of(bytes: &[u8]) -> Hash {
        let mut h = blake3::Hasher::new();
        if bytes.len() > 1 << 20 {
            h.update_rayon(bytes);
        } else {
            h.update(bytes);
        }
        Hash(*h.finalize().as_bytes())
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
    /// A key derived from this one with a tag (a shard's part, a shard plan): distinct from
    /// every node key, because node keys start with a different tag (see the scheduler).
    pub fn derive(&self, tag: &str, extra: &[u64]) -> Hash {
        let mut h = blake3::Hasher::new();
        h.update(b"specgraph-derived-key");
        h.update(&self.0);
        h.update(&(tag.len() as u64).to_le_bytes());
        h.update(tag.as_bytes());
        for x in extra {
            h.update(&x.to_le_bytes());
        }
        Hash(*h.finalize().as_bytes())
    }
}

impl std::fmt::Debug for Hash {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Hash({}…)", &self.hex()[..12])
    }
}

/// A node's cache key.
pub type Key = Hash;
