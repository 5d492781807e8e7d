//! Generated shapes: UV and ico spheres, a plane, a torus, a rounded box and a torus knot (the
//! standard scene's ~100k-triangle glossy object, so graphs need not ship a large mesh).
//!
//! Every shape is built deterministically in its own object space with smooth, analytic
//! normals, and its triangle count is computed and checked *before* anything is allocated.

use std::collections::HashMap;
use std::f32::consts::{PI, TAU};

use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::mesh::{MeshError, TriangleMesh, MAX_TRIANGLES};

/// An object's geometry, as written in a scene: a mesh file or a generated shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[serde(rename = "shape")]
pub enum Shape {
    /// A Wavefront OBJ file (relative to the graph, or to the scene file that names it).
    Obj { path: String },
    /// A PLY file, ASCII or binary.
    Ply { path: String },
    /// Latitude/longitude sphere about the origin.
    UvSphere {
        radius: f32,
        segments: u32,
        rings: u32,
    },
    /// Subdivided icosahedron: 20·4^subdivisions triangles.
    IcoSphere { radius: f32, subdivisions: u32 },
    /// A square of side `size` in the XZ plane, normal +Y.
    Plane { size: f32 },
    /// In the XZ plane, around +Y.
    Torus {
        major_radius: f32,
        minor_radius: f32,
        major_segments: u32,
        minor_segments: u32,
    },
    /// An axis-aligned box of full extents `size` whose edges are rounded with `radius`;
    /// `segments` grid cells per face side.
    RoundedBox {
        size: [f32; 3],
        radius: f32,
        segments: u32,
    },
    /// A (p, q) torus knot tube: 2·segments·sides triangles.
    TorusKnot {
        p: u32,
        q: u32,
        radius: f32,
        tube_radius: f32,
        segments: u32,
        sides: u32,
    },
}

fn check_count(n: u64) -> Result<(), MeshError> {
    if n > MAX_TRIANGLES as u64 {
        Err(MeshError::TooLarge(n.min(usize::MAX as u64) as usize))
    } else if n == 0 {
        Err(MeshError::NoTriangles)
    } else {
        Ok(())
    }
}

/// A (rows+1)×(cols+1) vertex grid stitched into 2·rows·cols triangles.
fn grid_indices(rows: u32, cols: u32, base: u32, out: &mut Vec<[u32; 3]>) {
    let w = cols + 1;
    for r in 0..rows {
        for c in 0..cols {
            let a = base + r * w + c;
            let (b, d, e) = (a + 1, a + w, a + w + 1);
            out.push([a, d, b]);
            out.push([b, d, e]);
        }
    }
}

impl Shape {
    /// Triangles this shape will have, computed without building it.
    pub fn triangle_count(&self) -> u64 {
        match *self {
            Shape::UvSphere {
                segments, rings, ..
            } => 2 * segments as u64 * rings as u64,
            Shape::IcoSphere { subdivisions, .. } => {
                20u64.saturating_mul(4u64.saturating_pow(subdivisions))
            }
            Shape::Plane { .. } => 2,
            // Unknown until the file is read; the loader checks it then.
            Shape::Obj { .. } | Shape::Ply { .. } => 1,
            Shape::Torus {
                major_segments,
                minor_segments,
                ..
            } => 2 * major_segments as u64 * minor_segments as u64,
            Shape::RoundedBox { segments, .. } => 12 * segments as u64 * segments as u64,
            Shape::TorusKnot {
                segments, sides, ..
            } => 2 * segments as u64 * sides as u64,
        }
    }

    /// The mesh files this shape reads.
    pub fn file(&self) -> Option<&str> {
        match self {
            Shape::Obj { path } | Shape::Ply { path } => Some(path),
            _ => None,
        }
    }

    /// Build a generated shape. File shapes are read by `mesh_io::load_mesh` instead;
    /// asking this for one is an error.
    pub fn build(&self) -> Result<TriangleMesh, MeshError> {
        check_count(self.triangle_count())?;
        let mesh = match *self {
            Shape::Obj { .. } | Shape::Ply { .. } => return Err(MeshError::NoTriangles),
            Shape::UvSphere {
                radius,
                segments,
                rings,
            } => uv_sphere(radius, segments, rings),
            Shape::IcoSphere {
                radius,
                subdivisions,
            } => ico_sphere(radius, subdivisions),
            Shape::Plane { size } => {
                let h = 0.5 * size;
                TriangleMesh {
                    positions: vec![
                        Vec3::new(-h, 0.0, -h),
                        Vec3::new(h, 0.0, -h),
                        Vec3::new(-h, 0.0, h),
                        Vec3::new(h, 0.0, h),
                    ],
                    normals: Some(vec![Vec3::Y; 4]),
                    // Counter-clockwise seen from +Y, so the geometric normal is +Y too.
                    indices: vec![[0, 2, 1], [1, 2, 3]],
                }
            }
            Shape::Torus {
                major_radius,
                minor_radius,
                major_segments,
                minor_segments,
            } => torus(major_radius, minor_radius, major_segments, minor_segments),
            Shape::RoundedBox {
                size,
                radius,
                segments,
            } => rounded_box(Vec3::from(size) * 0.5, radius, segments),
            Shape::TorusKnot {
                p,
                q,
                radius,
                tube_radius,
                segments,
                sides,
            } => torus_knot(p, q, radius, tube_radius, segments, sides),
        };
        mesh.validate()?;
        Ok(mesh)
    }
}

fn uv_sphere(radius: f32, segments: u32, rings: u32) -> TriangleMesh {
    let (mut pos, mut nrm) = (Vec::new(), Vec::new());
    for r in 0..=rings {
        let theta = PI * r as f32 / rings as f32;
        for s in 0..=segments {
            let phi = TAU * s as f32 / segments as f32;
            let n = Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                -theta.sin() * phi.sin(),
            );
            pos.push(n * radius);
            nrm.push(n);
        }
    }
    let mut indices = Vec::with_capacity(2 * (segments * rings) as usize);
    grid_indices(rings, segments, 0, &mut indices);
    TriangleMesh {
        positions: pos,
        normals: Some(nrm),
        indices,
    }
}

fn ico_sphere(radius: f32, subdivisions: u32) -> TriangleMesh {
    let t = (1.0 + 5.0f32.sqrt()) / 2.0;
    let mut pos: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        // Edge midpoints are shared between the two triangles of an edge, so the sphere stays
        // watertight; a sorted key makes the lookup independent of edge direction.
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut next = Vec::with_capacity(tris.len() * 4);
        let mut midpoint = |a: u32, b: u32, pos: &mut Vec<Vec3>| -> u32 {
            let key = (a.min(b), a.max(b));
            *mid.entry(key).or_insert_with(|| {
                pos.push(((pos[a as usize] + pos[b as usize]) * 0.5).normalize());
                pos.len() as u32 - 1
            })
        };
        for [a, b, c] in tris {
            let ab = midpoint(a, b, &mut pos);
            let bc = midpoint(b, c, &mut pos);
            let ca = midpoint(c, a, &mut pos);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    TriangleMesh {
        normals: Some(pos.clone()),
        positions: pos.into_iter().map(|p| p * radius).collect(),
        indices: tris,
    }
}

fn torus(big_r: f32, small_r: f32, major: u32, minor: u32) -> TriangleMesh {
    let (mut pos, mut nrm) = (Vec::new(), Vec::new());
    for i in 0..=major {
        let u = TAU * i as f32 / major as f32;
        let centre = Vec3::new(u.cos(), 0.0, -u.sin()) * big_r;
        for j in 0..=minor {
            let v = TAU * j as f32 / minor as f32;
            let radial = Vec3::new(u.cos(), 0.0, -u.sin());
            let n = radial * v.cos() + Vec3::Y * v.sin();
            pos.push(centre + n * small_r);
            nrm.push(n);
        }
    }
    let mut indices = Vec::new();
    grid_indices(major, minor, 0, &mut indices);
    TriangleMesh {
        positions: pos,
        normals: Some(nrm),
        indices,
    }
}

/// Each face of the cube [-h, h]³ is gridded; a grid point p is pulled onto the rounded box
/// by clamping to the inner box [-(h−r), h−r]³ and pushing out by r along p − clamp(p), so
/// flat faces, cylindrical edges and spherical corners all come from one formula.
fn rounded_box(h: Vec3, radius: f32, segments: u32) -> TriangleMesh {
    let r = radius.clamp(0.0, h.min_element());
    let inner = h - Vec3::splat(r);
    let (mut pos, mut nrm, mut indices) = (Vec::new(), Vec::new(), Vec::new());
    // (normal axis, u axis, v axis) with u × v = normal so every face winds outwards.
    let faces = [
        (Vec3::X, Vec3::NEG_Z, Vec3::Y),
        (Vec3::NEG_X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::X, Vec3::NEG_Z),
        (Vec3::NEG_Y, Vec3::X, Vec3::Z),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (Vec3::NEG_Z, Vec3::NEG_X, Vec3::Y),
    ];
    for (n, u, v) in faces {
        let base = pos.len() as u32;
        for j in 0..=segments {
            for i in 0..=segments {
                let a = 2.0 * i as f32 / segments as f32 - 1.0;
                let b = 2.0 * j as f32 / segments as f32 - 1.0;
                let p = (n + u * a + v * b) * h;
                let c = p.clamp(-inner, inner);
                let d = (p - c).normalize_or(n);
                pos.push(c + d * r);
                nrm.push(d);
            }
        }
        // grid_indices winds (row j, col i) with rows along v; flip to wind along u × v.
        let start = indices.len();
        grid_indices(segments, segments, base, &mut indices);
        for t in &mut indices[start..] {
            t.swap(1, 2);
        }
    }
    TriangleMesh {
        positions: pos,
        normals: Some(nrm),
        indices,
    }
}

/// The (p, q) torus knot c(t) = ((2 + cos qt) cos pt, −sin qt, (2 + cos qt) sin pt)·radius/3,
/// swept by a circle of `tube_radius` in a frame built from c′ and c(t) + c(t + δ) (the
/// three.js construction).
fn torus_knot(p: u32, q: u32, radius: f32, tube: f32, segments: u32, sides: u32) -> TriangleMesh {
    let (pf, qf) = (p as f32, q as f32);
    let curve = |t: f32| {
        let r = 2.0 + (qf * t).cos();
        Vec3::new(r * (pf * t).cos(), -(qf * t).sin(), r * (pf * t).sin()) * (radius / 3.0)
    };
    let (mut pos, mut nrm) = (Vec::new(), Vec::new());
    for i in 0..=segments {
        let t = TAU * i as f32 / segments as f32;
        let p1 = curve(t);
        let p2 = curve(t + 0.01);
        let tangent = (p2 - p1).normalize_or(Vec3::X);
        let bin = tangent.cross(p2 + p1).normalize_or(Vec3::Y);
        let norm = bin.cross(tangent);
        for j in 0..=sides {
            let v = TAU * j as f32 / sides as f32;
            let n = norm * v.cos() + bin * v.sin();
            pos.push(p1 + n * tube);
            nrm.push(n);
        }
    }
    let mut indices = Vec::new();
    grid_indices(segments, sides, 0, &mut indices);
    // The frame (norm, bin) turns the other way round the tangent from the torus's, so flip
    // the winding to keep it outward.
    for t in &mut indices {
        t.swap(1, 2);
    }
    TriangleMesh {
        positions: pos,
        normals: Some(nrm),
        indices,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Volume by the divergence theorem, V = Σ (a · (b × c)) / 6: checks closure and outward
    /// winding against the closed-form volume at once.
    fn volume(m: &TriangleMesh) -> f64 {
        m.indices
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| m.positions[i as usize].as_dvec3());
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    #[test]
    fn generated_solids_have_their_closed_form_volumes() {
        let pi = std::f64::consts::PI;
        let s = Shape::UvSphere {
            radius: 1.0,
            segments: 256,
            rings: 128,
        };
        let v = volume(&s.build().unwrap());
        assert!((v - 4.0 / 3.0 * pi).abs() < 2e-3, "uv sphere {v}");
        let s = Shape::IcoSphere {
            radius: 2.0,
            subdivisions: 5,
        };
        let v = volume(&s.build().unwrap());
        assert!((v - 32.0 / 3.0 * pi).abs() < 0.03, "ico sphere {v}");
        // Torus: V = 2π² R r².
        let s = Shape::Torus {
            major_radius: 2.0,
            minor_radius: 0.5,
            major_segments: 256,
            minor_segments: 128,
        };
        let v = volume(&s.build().unwrap());
        assert!((v - 2.0 * pi * pi * 2.0 * 0.25).abs() < 0.01, "torus {v}");
        // Rounded box: V = abc − (2−π/2)·r²·(a+b+c − 6r)·… — use the exact formula
        // V = (a−2r)(b−2r)(c−2r) + 2r[(a−2r)(b−2r)+(b−2r)(c−2r)+(a−2r)(c−2r)]
        //     + πr²[(a−2r)+(b−2r)+(c−2r)] + 4/3 π r³.
        let (a, b, c, r) = (2.0f64, 1.0, 0.6, 0.2);
        let (x, y, z) = (a - 2.0 * r, b - 2.0 * r, c - 2.0 * r);
        let exact = x * y * z
            + 2.0 * r * (x * y + y * z + x * z)
            + pi * r * r * (x + y + z)
            + 4.0 / 3.0 * pi * r.powi(3);
        let s = Shape::RoundedBox {
            size: [2.0, 1.0, 0.6],
            radius: 0.2,
            segments: 64,
        };
        let v = volume(&s.build().unwrap());
        assert!(
            (v - exact).abs() / exact < 2e-3,
            "rounded box {v} vs {exact}"
        );
    }

    #[test]
    fn torus_knot_has_the_announced_triangle_count_and_tube_radius() {
        let s = Shape::TorusKnot {
            p: 2,
            q: 3,
            radius: 1.0,
            tube_radius: 0.1,
            segments: 500,
            sides: 20,
        };
        let m = s.build().unwrap();
        assert_eq!(m.triangle_count() as u64, s.triangle_count());
        assert_eq!(m.triangle_count(), 20_000);
        // Each ring of `sides` vertices is a circle of radius tube_radius about its mean.
        let ring = 21;
        for i in (0..500).step_by(50) {
            let verts = &m.positions[i * ring..i * ring + 20];
            let c = verts.iter().copied().sum::<Vec3>() / 20.0;
            for v in verts {
                assert!(((*v - c).length() - 0.1).abs() < 1e-3);
            }
        }
        // Outward winding: the signed volume is the tube's π r² × curve length (Pappus).
        let curve = |t: f64| {
            let r = 2.0 + (3.0 * t).cos();
            glam::DVec3::new(r * (2.0 * t).cos(), -(3.0 * t).sin(), r * (2.0 * t).sin()) / 3.0
        };
        let k = 20_000;
        let len: f64 = (0..k)
            .map(|i| {
                let (a, b) = (i as f64 / k as f64, (i + 1) as f64 / k as f64);
                (curve(b * std::f64::consts::TAU) - curve(a * std::f64::consts::TAU)).length()
            })
            .sum();
        let expect = std::f64::consts::PI * 0.01 * len;
        let v = volume(&m);
        assert!(
            (v - expect).abs() / expect < 0.02,
            "knot volume {v} vs {expect}"
        );
    }

    #[test]
    fn absurd_subdivision_is_refused_before_allocating() {
        let s = Shape::IcoSphere {
            radius: 1.0,
            subdivisions: 30,
        };
        assert!(matches!(s.build(), Err(MeshError::TooLarge(_))));
        let s = Shape::UvSphere {
            radius: 1.0,
            segments: 0,
            rings: 4,
        };
        assert_eq!(s.build(), Err(MeshError::NoTriangles));
    }
}
