//! Scene geometry behind an obvhs BVH: closest-hit for path rays, any-hit (`ray_traverse_miss`)
//! for shadow rays.
//!
//! Two layouts are available: obvhs's compressed wide BVH (CWBVH, 8-wide, Ylitie et al. 2017)
//! and its binary BVH2. Measured on the standard scene (see `standard.rs`), CWBVH is the default.
//! Triangles are stored in BVH leaf order so traversal reads them without an indirection.

use std::time::Duration;

use glam::{Vec3, Vec3A};
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::bvh2::Bvh2;
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::cwbvh::CwBvh;
use obvhs::ray::{Ray, RayHit};
use obvhs::rt_triangle::RtTriangle;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;
use serde::{Deserialize, Serialize};

use super::mesh::TriangleMesh;

/// Which obvhs BVH to traverse.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum BvhLayout {
    #[default]
    Cwbvh,
    Bvh2,
}

enum Bvh {
    Wide(CwBvh),
    Binary(Bvh2),
}

/// Per triangle, in BVH order: its vertex indices (for shading normals) and material.
#[derive(Clone, Copy)]
struct TriangleShading {
    vertices: [u32; 3],
    material: u32,
    smooth: bool,
}

pub struct SceneGeometry {
    bvh: Option<Bvh>,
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
                triangles: Vec::new(),
                shading,
                positions,
                normals,
                extent,
            };
        }
        let params = BvhBuildParams::medium_build();
        let mut t = Duration::default();
        let (bvh, order) = match layout {
            BvhLayout::Cwbvh => {
                let b = build_cwbvh_from_tris(&tris, params, &mut t);
                let order = b.primitive_indices.clone();
                (Bvh::Wide(b), order)
            }
            BvhLayout::Bvh2 => {
                let b = build_bvh2_from_tris(&tris, params, &mut t);
                let order = b.primitive_indices.clone();
                (Bvh::Binary(b), order)
            }
        };
        SceneGeometry {
            bvh: Some(bvh),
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

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The closest hit along `o + t d`, t ∈ [0, ∞).
    #[inline]
    pub fn intersect(&self, o: Vec3, d: Vec3) -> Option<SurfaceHit> {
        let bvh = self.bvh.as_ref()?;
        let ray = Ray::new_inf(o.into(), d.into());
        let mut hit = RayHit::none();
        let found = match bvh {
            Bvh::Wide(b) => b.ray_traverse(ray, &mut hit, |r, id| self.triangles[id].intersect(r)),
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
        let Some(bvh) = self.bvh.as_ref() else {
            return true;
        };
        let ray = Ray::new(o.into(), d.into(), 0.0, t_max);
        match bvh {
            Bvh::Wide(b) => b.ray_traverse_miss(ray, |r, id| self.triangles[id].intersect(r)),
            Bvh::Binary(b) => b.ray_traverse_miss(ray, |r, id| self.triangles[id].intersect(r)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::shapes::Shape;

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
}
