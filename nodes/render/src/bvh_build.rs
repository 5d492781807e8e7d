//! Building the BVH the tracer traverses (`accel.rs`): obvhs's PLOC builder, its reinsertion
//! pass and, for the wide layout, its BVH2 → CWBVH conversion, at a chosen quality; and the
//! in-process cache of built BVHs, keyed by the triangles' content, so a re-run of a scene with
//! other render settings (spp, size) does not build its BVH again.
//!
//! Where the time goes (100k-triangle knot, `medium_build`, one core): PLOC ≈ 30 %, reinsertion
//! ≈ 10 %, the BVH2 → CWBVH conversion ≈ 50 % (its cost table and node emission, both
//! sequential in obvhs 0.4), our triangle preparation and reordering ≈ 5 %. The knot's
//! traversal work (node and triangle tests per ray) is no worse with `very_fast_build` (search
//! distance 1, a little reinsertion) than with `medium_build`, so that is the default; the
//! trade-off is `cargo run --release -p specgraph-bench -- trace-bvh-build`.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::bvh2::Bvh2;
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::cwbvh::CwBvh;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;
use serde::{Deserialize, Serialize};

/// Which obvhs BVH to build and traverse (`accel.rs`). Measured on the standard scene
/// (`standard_scene.rs`), CWBVH is the default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum BvhLayout {
    #[default]
    Cwbvh,
    Bvh2,
}

/// How much build time obvhs spends on the tree's quality (its presets). Any of them gives the
/// same closest hits; they differ in build time and traversal cost.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BvhQuality {
    /// `medium_build`: PLOC search distance 14, reinsertion ratio 0.05 (the default until
    /// issue 25).
    Medium,
    /// `fast_build`: search distance 6, reinsertion 0.02.
    Fast,
    /// `very_fast_build`: search distance 1, reinsertion 0.01.
    #[default]
    VeryFast,
    /// `fastest_build`: search distance 1, no reinsertion, one triangle per leaf.
    Fastest,
}

impl BvhQuality {
    pub const ALL: [BvhQuality; 4] = [
        BvhQuality::Medium,
        BvhQuality::Fast,
        BvhQuality::VeryFast,
        BvhQuality::Fastest,
    ];

    fn params(self) -> BvhBuildParams {
        match self {
            BvhQuality::Medium => BvhBuildParams::medium_build(),
            BvhQuality::Fast => BvhBuildParams::fast_build(),
            BvhQuality::VeryFast => BvhBuildParams::very_fast_build(),
            BvhQuality::Fastest => BvhBuildParams::fastest_build(),
        }
    }
}

pub(crate) enum Bvh {
    Wide(CwBvh),
    Binary(Bvh2),
}

/// A built BVH and the triangle order its leaves index (`order[k]` = input triangle of leaf
/// slot k).
pub(crate) struct BuiltBvh {
    pub bvh: Bvh,
    pub order: Vec<u32>,
}

/// The BVH of `tris`, from the process's cache when the same triangles (bit for bit, in the
/// same order) were built with the same layout and quality lately. obvhs's build is a pure
/// function of those, so a cached tree is the tree a new build would give.
pub(crate) fn build_bvh(
    tris: &[Triangle],
    layout: BvhLayout,
    quality: BvhQuality,
) -> Arc<BuiltBvh> {
    let key = BvhKey {
        content: content_hash(tris),
        layout,
        quality,
    };
    if let Some(hit) = cache().get(&key) {
        return hit;
    }
    let built = Arc::new(build_uncached(tris, layout, quality));
    cache().put(key, built.clone());
    built
}

pub(crate) fn build_uncached(
    tris: &[Triangle],
    layout: BvhLayout,
    quality: BvhQuality,
) -> BuiltBvh {
    let params = quality.params();
    let mut t = Duration::default();
    match layout {
        BvhLayout::Cwbvh => {
            let b = build_cwbvh_from_tris(tris, params, &mut t);
            let order = b.primitive_indices.clone();
            BuiltBvh {
                bvh: Bvh::Wide(b),
                order,
            }
        }
        BvhLayout::Bvh2 => {
            let b = build_bvh2_from_tris(tris, params, &mut t);
            let order = b.primitive_indices.clone();
            BuiltBvh {
                bvh: Bvh::Binary(b),
                order,
            }
        }
    }
}

/// What a built BVH depends on.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
struct BvhKey {
    content: [u8; 32],
    layout: BvhLayout,
    quality: BvhQuality,
}

/// blake3 of every vertex coordinate's bits, triangle by triangle (≈ 1 % of a build).
fn content_hash(tris: &[Triangle]) -> [u8; 32] {
    let mut h = blake3::Hasher::new();
    h.update(&(tris.len() as u64).to_le_bytes());
    let mut buf = Vec::with_capacity(36 * 1024);
    for chunk in tris.chunks(1024) {
        buf.clear();
        for t in chunk {
            for v in [t.v0, t.v1, t.v2] {
                for c in v.to_array() {
                    buf.extend_from_slice(&c.to_bits().to_le_bytes());
                }
            }
        }
        h.update(&buf);
    }
    *h.finalize().as_bytes()
}

/// The last few BVHs built, most recent last. A 1M-triangle CWBVH with its order is ≈ 12 MB.
struct BvhCache {
    capacity: usize,
    entries: Vec<(BvhKey, Arc<BuiltBvh>)>,
}

impl BvhCache {
    const fn new(capacity: usize) -> Self {
        BvhCache {
            capacity,
            entries: Vec::new(),
        }
    }

    fn get(&mut self, key: &BvhKey) -> Option<Arc<BuiltBvh>> {
        let i = self.entries.iter().position(|(k, _)| k == key)?;
        let e = self.entries.remove(i);
        let hit = e.1.clone();
        self.entries.push(e);
        Some(hit)
    }

    fn put(&mut self, key: BvhKey, bvh: Arc<BuiltBvh>) {
        self.entries.retain(|(k, _)| *k != key);
        if self.entries.len() >= self.capacity {
            self.entries.remove(0);
        }
        self.entries.push((key, bvh));
    }
}

/// The process's cache (a poisoned lock only means another thread panicked mid-update of a
/// plain list; the list is still valid).
fn cache() -> std::sync::MutexGuard<'static, BvhCache> {
    static CACHE: Mutex<BvhCache> = Mutex::new(BvhCache::new(4));
    CACHE.lock().unwrap_or_else(|e| e.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;

    fn tris(shift: f32, n: usize) -> Vec<Triangle> {
        (0..n)
            .map(|i| {
                let o = Vec3A::new(i as f32 + shift, 0.0, 0.0);
                Triangle {
                    v0: o,
                    v1: o + Vec3A::X,
                    v2: o + Vec3A::Y,
                }
            })
            .collect()
    }

    fn key(t: &[Triangle], quality: BvhQuality) -> BvhKey {
        BvhKey {
            content: content_hash(t),
            layout: BvhLayout::Cwbvh,
            quality,
        }
    }

    #[test]
    fn the_key_changes_with_any_vertex_bit_the_count_or_the_quality() {
        let a = tris(0.0, 10);
        let mut b = a.clone();
        b[7].v2.z = f32::from_bits(1); // the smallest change a vertex can take
        assert_eq!(
            key(&a, BvhQuality::Medium),
            key(&a.clone(), BvhQuality::Medium)
        );
        assert_ne!(key(&a, BvhQuality::Medium), key(&b, BvhQuality::Medium));
        assert_ne!(
            key(&a, BvhQuality::Medium),
            key(&a[..9], BvhQuality::Medium)
        );
        assert_ne!(key(&a, BvhQuality::Medium), key(&a, BvhQuality::Fast));
    }

    #[test]
    fn the_cache_returns_the_same_tree_and_keeps_only_the_last_four() {
        // A private cache (the process's one is shared with every other test's builds).
        let mut c = BvhCache::new(4);
        let meshes: Vec<Vec<Triangle>> = (0..5).map(|i| tris(i as f32 * 0.5, 20)).collect();
        let built: Vec<Arc<BuiltBvh>> = meshes
            .iter()
            .map(|m| Arc::new(build_uncached(m, BvhLayout::Cwbvh, BvhQuality::VeryFast)))
            .collect();
        for i in 0..4 {
            c.put(key(&meshes[i], BvhQuality::VeryFast), built[i].clone());
        }
        let hit = c.get(&key(&meshes[0], BvhQuality::VeryFast)).unwrap();
        assert!(Arc::ptr_eq(&hit, &built[0]));
        assert!(c.get(&key(&meshes[0], BvhQuality::Medium)).is_none());
        // Mesh 0 was just used, so a fifth entry evicts mesh 1, the least recently used.
        c.put(key(&meshes[4], BvhQuality::VeryFast), built[4].clone());
        assert!(c.get(&key(&meshes[1], BvhQuality::VeryFast)).is_none());
        for i in [0, 2, 3, 4] {
            let hit = c.get(&key(&meshes[i], BvhQuality::VeryFast)).unwrap();
            assert!(Arc::ptr_eq(&hit, &built[i]), "mesh {i}");
        }
    }

    #[test]
    fn a_build_through_the_cache_is_the_tree_an_uncached_build_gives() {
        let m = tris(0.25, 300);
        let fresh = build_uncached(&m, BvhLayout::Cwbvh, BvhQuality::VeryFast);
        let first = build_bvh(&m, BvhLayout::Cwbvh, BvhQuality::VeryFast);
        let again = build_bvh(&m, BvhLayout::Cwbvh, BvhQuality::VeryFast);
        assert!(Arc::ptr_eq(&first, &again));
        assert_eq!(first.order, fresh.order);
        let (Bvh::Wide(a), Bvh::Wide(b)) = (&first.bvh, &fresh.bvh) else {
            panic!("a CWBVH")
        };
        assert_eq!(a.nodes.len(), b.nodes.len());
        for (x, y) in a.nodes.iter().zip(&b.nodes) {
            assert_eq!(
                (
                    x.p.to_array(),
                    x.e,
                    x.imask,
                    x.child_base_idx,
                    x.primitive_base_idx
                ),
                (
                    y.p.to_array(),
                    y.e,
                    y.imask,
                    y.child_base_idx,
                    y.primitive_base_idx
                )
            );
            assert_eq!(
                (x.child_meta, x.child_min_x, x.child_max_x, x.child_min_y),
                (y.child_meta, y.child_min_x, y.child_max_x, y.child_min_y)
            );
            assert_eq!(
                (x.child_max_y, x.child_min_z, x.child_max_z),
                (y.child_max_y, y.child_min_z, y.child_max_z)
            );
        }
    }
}
