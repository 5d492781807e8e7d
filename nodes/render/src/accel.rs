//! Scene geometry behind an obvhs BVH: closest-hit for path rays, any-hit (`ray_traverse_miss`)
//! for shadow rays.
//!
//! Two layouts are available: obvhs's compressed wide BVH (CWBVH, 8-wide, Ylitie et al. 2017)
//! and its binary BVH2. Measured on the standard scene (see `standard_scene.rs`), CWBVH is the default.
//! Triangles are stored in BVH leaf order so traversal reads them without an indirection.
//!
//! CWBVH traversal is obvhs's own `traverse!` loop with one of two node tests, picked once at
//! run time ([`NodeKernel`]): obvhs's SSE test (two 4-wide halves, each child plane converted
//! from its quantised byte one lane at a time) or ours in AVX2, which widens all eight children's
//! bytes with one `vpmovzxbd` per plane and tests them in one 8-wide pass. Both compute the same
//! IEEE operations in the same order (q·(e/d) + (p − o)/d, max/min with the same operand order,
//! no FMA), so they return the same child mask bit for bit, and the image does not depend on the
//! CPU (tested below against obvhs's test and brute force).

use std::sync::Arc;

use glam::{Vec3, Vec3A};
use obvhs::cwbvh::node::CwBvhNode;
use obvhs::cwbvh::CwBvh;
use obvhs::ray::{Ray, RayHit};
use obvhs::rt_triangle::RtTriangle;
use obvhs::triangle::Triangle;

pub use super::bvh_build::BvhLayout;
use super::bvh_build::{build_bvh, build_uncached, BuiltBvh, Bvh, BvhQuality};
use super::mesh::TriangleMesh;

/// The CWBVH node test used by traversal: the same child masks either way (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeKernel {
    /// obvhs's `CwBvhNode::intersect_ray` (SSE2, any x86-64).
    Sse,
    /// Eight children at once in AVX2 (x86-64 CPUs that have it).
    Avx2,
}

impl NodeKernel {
    /// The fastest kernel this CPU runs.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return NodeKernel::Avx2;
        }
        NodeKernel::Sse
    }

    /// Every kernel this CPU runs (for the tests that compare them).
    pub fn available() -> Vec<Self> {
        let mut v = vec![NodeKernel::Sse];
        if Self::detect() == NodeKernel::Avx2 {
            v.push(NodeKernel::Avx2);
        }
        v
    }
}

/// obvhs's node-test lower bound on t (its `cwbvh::node::EPSILON`, crate-private there): the same
/// constant keeps the AVX2 mask identical to obvhs's.
const NODE_T_MIN: f32 = 0.0001;

/// Which children of `node` the ray's [tmin, tmax] slab interval overlaps, as obvhs's
/// `intersect_ray_simd` encodes it (child bits shifted to their traversal-order slots), computed
/// for all 8 children in one AVX2 pass.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn node_hits_avx2(node: &CwBvhNode, ray: &Ray, oct_inv4: u32) -> u32 {
    use std::arch::x86_64::*;
    // The ray in the node's quantised frame: plane t = q·(extent/d) + (p − o)/d, exactly as
    // obvhs computes it (the same Vec3A products).
    let dir_inv = node.compute_extent() * ray.inv_direction;
    let orig = (Vec3A::from(node.p) - ray.origin) * ray.inv_direction;
    // SAFETY (all intrinsics below): AVX2 is enabled for this function; each load reads
    // exactly the 8 bytes of one `[u8; 8]` plane array.
    let planes = |b: &[u8; 8]| unsafe {
        _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(_mm_loadl_epi64(
            b.as_ptr() as *const __m128i
        )))
    };
    let slab = |lo: &[u8; 8], hi: &[u8; 8], neg: bool, s: f32, o: f32| {
        let (near, far) = if neg { (hi, lo) } else { (lo, hi) };
        let (s, o) = (_mm256_set1_ps(s), _mm256_set1_ps(o));
        (
            _mm256_add_ps(_mm256_mul_ps(planes(near), s), o),
            _mm256_add_ps(_mm256_mul_ps(planes(far), s), o),
        )
    };
    let (tmin_x, tmax_x) = slab(
        &node.child_min_x,
        &node.child_max_x,
        ray.direction.x < 0.0,
        dir_inv.x,
        orig.x,
    );
    let (tmin_y, tmax_y) = slab(
        &node.child_min_y,
        &node.child_max_y,
        ray.direction.y < 0.0,
        dir_inv.y,
        orig.y,
    );
    let (tmin_z, tmax_z) = slab(
        &node.child_min_z,
        &node.child_max_z,
        ray.direction.z < 0.0,
        dir_inv.z,
        orig.z,
    );
    // Operand order as obvhs's: max(x, max(y, z)), then max(·, ε); min likewise, then tmax.
    let tmin = _mm256_max_ps(tmin_x, _mm256_max_ps(tmin_y, tmin_z));
    let tmax = _mm256_min_ps(tmax_x, _mm256_min_ps(tmax_y, tmax_z));
    let tmin = _mm256_max_ps(tmin, _mm256_set1_ps(NODE_T_MIN));
    let tmax = _mm256_min_ps(tmax, _mm256_set1_ps(ray.tmax));
    // `_mm_cmple_ps` is the ordered, signalling ≤: predicate LE_OS.
    let mut mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OS>(tmin, tmax)) as u32;
    let (child_bits8, bit_index8) = node.get_child_and_index_bits(oct_inv4);
    let mut hits = 0u32;
    while mask != 0 {
        let j = mask.trailing_zeros() * 8;
        let child_bits = ((child_bits8 >> j) as u32) & 0xff;
        let bit_index = ((bit_index8 >> j) as u32) & 0xff;
        hits |= child_bits << bit_index;
        mask &= mask - 1;
    }
    hits
}

/// Closest hit of `ray` in a CWBVH whose leaves index `tris` directly: (primitive, t), or
/// (u32::MAX, tmax) when nothing is hit. `$node_test` is a function (node, ray, oct_inv4) → mask.
macro_rules! cwbvh_closest {
    ($bvh:expr, $tris:expr, $ray:expr, $node_test:expr) => {{
        use glam::UVec2;
        let bvh: &CwBvh = $bvh;
        let tris: &[RtTriangle] = $tris;
        let mut ray: Ray = $ray;
        let mut best = u32::MAX;
        let mut state = bvh.new_traversal(ray.direction);
        let mut node;
        obvhs::traverse!(bvh, node, state, $node_test(node, &ray, state.oct_inv4), {
            let t = tris[state.primitive_id as usize].intersect(&ray);
            if t < ray.tmax {
                best = state.primitive_id;
                ray.tmax = t;
            }
        });
        (best, ray.tmax)
    }};
}

/// True when nothing in the CWBVH intersects `ray` within [tmin, tmax] (any-hit, first hit ends).
macro_rules! cwbvh_unoccluded {
    ($bvh:expr, $tris:expr, $ray:expr, $node_test:expr) => {{
        use glam::UVec2;
        let bvh: &CwBvh = $bvh;
        let tris: &[RtTriangle] = $tris;
        let ray: Ray = $ray;
        let mut state = bvh.new_traversal(ray.direction);
        let mut node;
        let mut miss = true;
        'outer: {
            obvhs::traverse!(bvh, node, state, $node_test(node, &ray, state.oct_inv4), {
                if tris[state.primitive_id as usize].intersect(&ray) < ray.tmax {
                    miss = false;
                    break 'outer;
                }
            });
        }
        miss
    }};
}

#[inline]
fn node_hits_sse(node: &CwBvhNode, ray: &Ray, oct_inv4: u32) -> u32 {
    node.intersect_ray(ray, oct_inv4)
}

#[inline]
fn closest_sse(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> (u32, f32) {
    cwbvh_closest!(bvh, tris, ray, node_hits_sse)
}

#[inline]
fn unoccluded_sse(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> bool {
    cwbvh_unoccluded!(bvh, tris, ray, node_hits_sse)
}

/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn closest_avx2(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> (u32, f32) {
    cwbvh_closest!(bvh, tris, ray, node_hits_avx2)
}

/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn unoccluded_avx2(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> bool {
    cwbvh_unoccluded!(bvh, tris, ray, node_hits_avx2)
}

/// Per triangle, in BVH order: its vertex indices (for shading normals) and material.
#[derive(Clone, Copy)]
struct TriangleShading {
    vertices: [u32; 3],
    material: u32,
    smooth: bool,
}

pub struct SceneGeometry {
    /// The tree and the triangle order its leaves index (shared with the build cache).
    bvh: Option<Arc<BuiltBvh>>,
    kernel: NodeKernel,
    triangles: Vec<RtTriangle>,
    shading: Vec<TriangleShading>,
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    /// A length scale for ray offsets: the largest absolute coordinate in the scene.
    pub extent: f32,
}

/// What a closest-hit query found, resolved for shading.
pub struct SurfaceHit {
    pub t: f32,
    pub p: Vec3,
    /// Geometric normal, unit length, facing the incoming ray.
    pub ng: Vec3,
    /// Interpolated shading normal, unit, on the same side as `ng`.
    pub ns: Vec3,
    pub material: u32,
}

impl SceneGeometry {
    /// Meshes (already in world space and validated) with one material index each.
    pub fn build(meshes: &[(TriangleMesh, u32)], layout: BvhLayout) -> Self {
        Self::build_with(meshes, layout, BvhQuality::default())
    }

    /// [`SceneGeometry::build`] at a chosen build quality (the same hits; build time against
    /// traversal time). The tree comes from the process's BVH cache when these triangles were
    /// built lately with this layout and quality (`bvh_build.rs`).
    pub fn build_with(
        meshes: &[(TriangleMesh, u32)],
        layout: BvhLayout,
        quality: BvhQuality,
    ) -> Self {
        Self::assemble(meshes, layout, quality, true)
    }

    /// [`SceneGeometry::build_with`], always building the tree (for timing the build).
    pub fn build_uncached(
        meshes: &[(TriangleMesh, u32)],
        layout: BvhLayout,
        quality: BvhQuality,
    ) -> Self {
        Self::assemble(meshes, layout, quality, false)
    }

    fn assemble(
        meshes: &[(TriangleMesh, u32)],
        layout: BvhLayout,
        quality: BvhQuality,
        cached: bool,
    ) -> Self {
        let total: usize = meshes.iter().map(|(m, _)| m.indices.len()).sum();
        let mut tris = Vec::with_capacity(total);
        let mut shading = Vec::with_capacity(total);
        let mut positions = Vec::new();
        let mut normals = Vec::new();
        for (m, material) in meshes {
            let base = positions.len() as u32;
            positions.extend_from_slice(&m.positions);
            match &m.normals {
                Some(ns) => normals.extend_from_slice(ns),
                None => normals.extend(std::iter::repeat_n(Vec3::ZERO, m.positions.len())),
            }
            for t in &m.indices {
                let [a, b, c] = t.map(|i| Vec3A::from(m.positions[i as usize]));
                tris.push(Triangle {
                    v0: a,
                    v1: b,
                    v2: c,
                });
                shading.push(TriangleShading {
                    vertices: t.map(|i| i + base),
                    material: *material,
                    smooth: m.normals.is_some(),
                });
            }
        }
        let extent = positions
            .iter()
            .fold(0.0f32, |e, p| e.max(p.abs().max_element()));
        if tris.is_empty() {
            return SceneGeometry {
                bvh: None,
                kernel: NodeKernel::detect(),
                triangles: Vec::new(),
                shading,
                positions,
                normals,
                extent,
            };
        }
        let built = if cached {
            build_bvh(&tris, layout, quality)
        } else {
            Arc::new(build_uncached(&tris, layout, quality))
        };
        let order = &built.order;
        SceneGeometry {
            bvh: Some(built.clone()),
            kernel: NodeKernel::detect(),
            triangles: order
                .iter()
                .map(|&i| RtTriangle::from(&tris[i as usize]))
                .collect(),
            shading: order.iter().map(|&i| shading[i as usize]).collect(),
            positions,
            normals,
            extent,
        }
    }

    /// The same geometry traversed with `kernel` (which must be in [`NodeKernel::available`]; an
    /// unavailable one falls back to SSE).
    pub fn with_kernel(mut self, kernel: NodeKernel) -> Self {
        self.set_kernel(kernel);
        self
    }

    /// In place: [`SceneGeometry::with_kernel`].
    pub fn set_kernel(&mut self, kernel: NodeKernel) {
        self.kernel = if NodeKernel::available().contains(&kernel) {
            kernel
        } else {
            NodeKernel::Sse
        };
    }

    pub fn kernel(&self) -> NodeKernel {
        self.kernel
    }

    #[inline]
    fn cwbvh_closest(&self, b: &CwBvh, ray: Ray) -> (u32, f32) {
        #[cfg(target_arch = "x86_64")]
        if self.kernel == NodeKernel::Avx2 {
            // SAFETY: `kernel` is Avx2 only when the CPU has AVX2 (detect / with_kernel).
            return unsafe { closest_avx2(b, &self.triangles, ray) };
        }
        closest_sse(b, &self.triangles, ray)
    }

    #[inline]
    fn cwbvh_unoccluded(&self, b: &CwBvh, ray: Ray) -> bool {
        #[cfg(target_arch = "x86_64")]
        if self.kernel == NodeKernel::Avx2 {
            // SAFETY: as in `cwbvh_closest`.
            return unsafe { unoccluded_avx2(b, &self.triangles, ray) };
        }
        unoccluded_sse(b, &self.triangles, ray)
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The closest hit along `o + t d`, t ∈ [0, ∞).
    #[inline]
    pub fn intersect(&self, o: Vec3, d: Vec3) -> Option<SurfaceHit> {
        let bvh = &self.bvh.as_ref()?.bvh;
        let ray = Ray::new_inf(o.into(), d.into());
        let mut hit = RayHit::none();
        let found = match bvh {
            Bvh::Wide(b) => {
                (hit.primitive_id, hit.t) = self.cwbvh_closest(b, ray);
                hit.primitive_id != u32::MAX
            }
            Bvh::Binary(b) => {
                b.ray_traverse(ray, &mut hit, |r, id| self.triangles[id].intersect(r))
            }
        };
        if !found {
            return None;
        }
        let id = hit.primitive_id as usize;
        let tri = &self.triangles[id];
        let sh = self.shading[id];
        // obvhs's barycentrics (u, v) weight v1 and v2: P = (1 − u − v) v0 + u v1 + v v2.
        let bc = tri.compute_barycentric(&ray);
        let [i0, i1, i2] = sh.vertices.map(|i| i as usize);
        let w = 1.0 - bc.x - bc.y;
        let p = self.positions[i0] * w + self.positions[i1] * bc.x + self.positions[i2] * bc.y;
        let mut ng = Vec3::from(tri.compute_normal());
        if ng.dot(d) > 0.0 {
            ng = -ng;
        }
        let mut ns = ng;
        if sh.smooth {
            let n = self.normals[i0] * w + self.normals[i1] * bc.x + self.normals[i2] * bc.y;
            let n = n.normalize_or_zero();
            if n != Vec3::ZERO {
                ns = if n.dot(ng) < 0.0 { -n } else { n };
            }
        }
        Some(SurfaceHit {
            t: hit.t,
            p,
            ng,
            ns,
            material: sh.material,
        })
    }

    /// True when nothing lies along `o + t d` for t ∈ [0, t_max).
    #[inline]
    pub fn unoccluded(&self, o: Vec3, d: Vec3, t_max: f32) -> bool {
        let Some(built) = self.bvh.as_ref() else {
            return true;
        };
        let bvh = &built.bvh;
        let ray = Ray::new(o.into(), d.into(), 0.0, t_max);
        match bvh {
            Bvh::Wide(b) => self.cwbvh_unoccluded(b, ray),
            Bvh::Binary(b) => b.ray_traverse_miss(ray, |r, id| self.triangles[id].intersect(r)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::Shape;

    fn single() -> TriangleMesh {
        TriangleMesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            normals: Some(vec![Vec3::Z, Vec3::X, Vec3::Y]),
            indices: vec![[0, 1, 2]],
        }
    }

    #[test]
    fn hit_point_and_normal_interpolation_use_the_right_barycentrics() {
        // Ray straight down onto (0.2, 0.3, 0): hand-computed P, and the shading normal is the
        // barycentric blend 0.5·Z + 0.2·X + 0.3·Y, normalised.
        for layout in [BvhLayout::Cwbvh, BvhLayout::Bvh2] {
            let g = SceneGeometry::build(&[(single(), 7)], layout);
            let h = g.intersect(Vec3::new(0.2, 0.3, 1.0), Vec3::NEG_Z).unwrap();
            assert!((h.p - Vec3::new(0.2, 0.3, 0.0)).length() < 1e-6);
            assert!((h.t - 1.0).abs() < 1e-6);
            assert_eq!(h.ng, Vec3::Z);
            let expect = Vec3::new(0.2, 0.3, 0.5).normalize();
            assert!((h.ns - expect).length() < 1e-5, "{}", h.ns);
            assert_eq!(h.material, 7);
            assert!(!g.unoccluded(Vec3::new(0.2, 0.3, 1.0), Vec3::NEG_Z, 2.0));
            assert!(g.unoccluded(Vec3::new(0.2, 0.3, 1.0), Vec3::NEG_Z, 0.5));
            assert!(g.unoccluded(Vec3::new(0.8, 0.8, 1.0), Vec3::NEG_Z, 2.0));
        }
    }

    #[test]
    fn both_layouts_find_the_same_hits_as_brute_force() {
        // Brute force over every triangle is the reference for the closest hit.
        let m = Shape::Torus {
            major_radius: 1.0,
            minor_radius: 0.3,
            major_segments: 24,
            minor_segments: 12,
        }
        .build()
        .unwrap();
        let tris: Vec<RtTriangle> = m
            .indices
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| Vec3A::from(m.positions[i as usize]));
                RtTriangle::new(a, b, c)
            })
            .collect();
        let w = SceneGeometry::build(&[(m.clone(), 0)], BvhLayout::Cwbvh);
        let b = SceneGeometry::build(&[(m, 0)], BvhLayout::Bvh2);
        for i in 0..200 {
            let a = i as f32 * 0.731;
            let o = Vec3::new(3.0 * a.cos(), 0.7 * (a * 1.3).sin(), 3.0 * a.sin());
            let d = (Vec3::new(0.3 * (a * 2.1).sin(), 0.0, 0.2) - o).normalize();
            let ray = Ray::new_inf(o.into(), d.into());
            let brute = tris
                .iter()
                .map(|t| t.intersect(&ray))
                .fold(f32::INFINITY, f32::min);
            for g in [&w, &b] {
                let t = g.intersect(o, d).map(|h| h.t).unwrap_or(f32::INFINITY);
                assert!(
                    t == brute || (t - brute).abs() < 1e-5,
                    "ray {i}: {t} vs {brute}"
                );
            }
        }
    }

    #[test]
    fn avx2_node_test_returns_obvhs_masks_bit_for_bit() {
        // The reference is obvhs's own SSE node test, on every node of a real CWBVH, for rays
        // in every octant (including axis-parallel ones, whose 1/d is huge) and short tmax.
        let m = Shape::Torus {
            major_radius: 1.0,
            minor_radius: 0.3,
            major_segments: 48,
            minor_segments: 24,
        }
        .build()
        .unwrap();
        let g = SceneGeometry::build(&[(m, 0)], BvhLayout::Cwbvh);
        let Some(Bvh::Wide(b)) = g.bvh.as_ref().map(|b| &b.bvh) else {
            panic!("a CWBVH")
        };
        if !NodeKernel::available().contains(&NodeKernel::Avx2) {
            eprintln!("SKIPPED: this CPU has no AVX2; only the SSE kernel can run here");
            return;
        }
        let mut checked = 0;
        for i in 0..300 {
            let a = i as f32 * 0.917;
            let o = Vec3::new(2.5 * a.cos(), 1.5 * (a * 0.7).sin(), 2.5 * (a * 1.1).sin());
            let mut d = (Vec3::new((a * 3.1).sin(), (a * 1.7).cos(), (a * 2.3).sin()) - o * 0.3)
                .normalize();
            if i % 10 == 0 {
                d = [Vec3::X, Vec3::NEG_Y, Vec3::Z][i / 10 % 3];
            }
            let tmax = if i % 3 == 0 { 1.5 } else { f32::INFINITY };
            let ray = Ray::new(o.into(), d.into(), 0.0, tmax);
            let oct = (if d.x < 0.0 { 0 } else { 0x0404_0404 })
                | (if d.y < 0.0 { 0 } else { 0x0202_0202 })
                | (if d.z < 0.0 { 0 } else { 0x0101_0101 });
            for node in &b.nodes {
                let want = node.intersect_ray(&ray, oct);
                // SAFETY: AVX2 is available (checked above).
                let got = unsafe { node_hits_avx2(node, &ray, oct) };
                assert_eq!(got, want, "ray {i}");
                checked += (want != 0) as usize;
            }
        }
        // Most (ray, node) pairs miss every child (mask 0, also compared); this many hit some
        // (231 with this torus and these rays): enough to exercise the child-bit encoding.
        assert!(
            checked > 150,
            "too few non-empty masks to mean anything: {checked}"
        );
        // And whole traversals: the same hit, bit for bit, with either kernel.
        let m = Shape::Torus {
            major_radius: 1.0,
            minor_radius: 0.3,
            major_segments: 48,
            minor_segments: 24,
        }
        .build()
        .unwrap();
        let sse = SceneGeometry::build(&[(m, 0)], BvhLayout::Cwbvh).with_kernel(NodeKernel::Sse);
        for i in 0..500 {
            let a = i as f32 * 0.37;
            let o = Vec3::new(3.0 * a.cos(), 0.9 * (a * 1.9).sin(), 3.0 * a.sin());
            let d = (Vec3::new(0.5 * (a * 2.1).sin(), 0.2 * a.cos(), 0.1) - o).normalize();
            let x = g.intersect(o, d).map(|h| (h.t.to_bits(), h.p.to_array()));
            let y = sse.intersect(o, d).map(|h| (h.t.to_bits(), h.p.to_array()));
            assert_eq!(x, y, "ray {i}");
            assert_eq!(
                g.unoccluded(o, d, 2.0),
                sse.unoccluded(o, d, 2.0),
                "ray {i}"
            );
        }
    }
}
