//! Triangle meshes: the one geometric primitive of the tracer, whether read from OBJ/PLY
//! (`mesh_io`) or generated (`shapes`).

use glam::{Mat3, Mat4, Vec3};

/// An indexed triangle mesh. `normals`, when present, has one entry per position (smooth
/// shading); without it the geometric normal is used.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    pub positions: Vec<Vec3>,
    pub normals: Option<Vec<Vec3>>,
    pub indices: Vec<[u32; 3]>,
}

/// Why a mesh cannot be rendered; the caller adds the file or object name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    #[error("the mesh has no triangles")]
    NoTriangles,
    #[error("vertex {0} is not finite (NaN or infinite coordinate)")]
    NonFiniteVertex(usize),
    #[error("triangle {tri} refers to vertex {index}, but the mesh has {count} vertices")]
    IndexOutOfRange {
        tri: usize,
        index: u32,
        count: usize,
    },
    #[error("normal count {normals} differs from vertex count {vertices}")]
    NormalCount { normals: usize, vertices: usize },
    #[error("the mesh has {0} triangles; at most {MAX_TRIANGLES} are supported")]
    TooLarge(usize),
}

/// 2^27 triangles: ~13 GB of BVH and shading data; anything larger is refused up front.
pub const MAX_TRIANGLES: usize = 1 << 27;

impl TriangleMesh {
    /// Everything the BVH builder and the shading code assume: finite vertices, in-range
    /// indices, at least one triangle.
    pub fn validate(&self) -> Result<(), MeshError> {
        if self.indices.is_empty() {
            return Err(MeshError::NoTriangles);
        }
        if self.indices.len() > MAX_TRIANGLES {
            return Err(MeshError::TooLarge(self.indices.len()));
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(MeshError::NonFiniteVertex(i));
        }
        let count = self.positions.len();
        for (tri, t) in self.indices.iter().enumerate() {
            if let Some(&index) = t.iter().find(|&&i| i as usize >= count) {
                return Err(MeshError::IndexOutOfRange { tri, index, count });
            }
        }
        if let Some(n) = &self.normals {
            if n.len() != count {
                return Err(MeshError::NormalCount {
                    normals: n.len(),
                    vertices: count,
                });
            }
        }
        Ok(())
    }

    /// Positions by `m`, normals by its inverse transpose (normals are covectors).
    pub fn transformed(mut self, m: &Mat4) -> Self {
        for p in &mut self.positions {
            *p = m.transform_point3(*p);
        }
        let nm = Mat3::from_mat4(*m).inverse().transpose();
        if let Some(ns) = &mut self.normals {
            for n in ns.iter_mut() {
                *n = (nm * *n).normalize_or_zero();
            }
        }
        // A mirroring transform (negative determinant) flips the winding; shading is two-sided,
        // but keep geometric and shading normals on the same side.
        if m.determinant() < 0.0 {
            for t in &mut self.indices {
                t.swap(1, 2);
            }
        }
        self
    }

    pub fn triangle_count(&self) -> usize {
        self.indices.len()
    }

    /// The mesh as Wavefront OBJ text (positions, normals, 1-based faces), so the peer renderer
    /// (Mitsuba 3's `obj` shape) can load exactly the geometry specgraph traced.
    pub fn to_obj(&self) -> String {
        use std::fmt::Write;
        let mut s = String::with_capacity(self.positions.len() * 64 + self.indices.len() * 32);
        s.push_str("# written by specgraph nband_trace\n");
        for p in &self.positions {
            let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
        }
        if let Some(ns) = &self.normals {
            for n in ns {
                let _ = writeln!(s, "vn {} {} {}", n.x, n.y, n.z);
            }
            for t in &self.indices {
                let (a, b, c) = (t[0] + 1, t[1] + 1, t[2] + 1);
                let _ = writeln!(s, "f {a}//{a} {b}//{b} {c}//{c}");
            }
        } else {
            for t in &self.indices {
                let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> TriangleMesh {
        TriangleMesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            normals: None,
            indices: vec![[0, 1, 2]],
        }
    }

    #[test]
    fn validation_catches_each_defect() {
        assert_eq!(tri().validate(), Ok(()));
        let mut m = tri();
        m.positions[1].y = f32::NAN;
        assert_eq!(m.validate(), Err(MeshError::NonFiniteVertex(1)));
        let mut m = tri();
        m.indices[0][2] = 7;
        assert_eq!(
            m.validate(),
            Err(MeshError::IndexOutOfRange {
                tri: 0,
                index: 7,
                count: 3
            })
        );
        let mut m = tri();
        m.indices.clear();
        assert_eq!(m.validate(), Err(MeshError::NoTriangles));
    }

    #[test]
    fn normals_follow_the_inverse_transpose() {
        // A non-uniform scale (2, 1, 1) of the plane x = y (normal (1,-1,0)/√2) gives the plane
        // x = 2y, whose normal is (1, -2, 0)/√5: checked by hand.
        let mut m = tri();
        m.normals = Some(vec![Vec3::new(1.0, -1.0, 0.0).normalize(); 3]);
        let t = m.transformed(&Mat4::from_scale(Vec3::new(2.0, 1.0, 1.0)));
        let n = t.normals.unwrap()[0];
        assert!((n - Vec3::new(1.0, -2.0, 0.0).normalize()).length() < 1e-6);
    }
}
