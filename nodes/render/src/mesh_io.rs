//! Reading triangle meshes from Wavefront OBJ (tobj) and PLY (ply-rs-bw, the maintained fork of
//! ply-rs), with errors that name the file.

use std::io::{BufReader, Read};
use std::path::Path;

use specgraph_types::excerpt::{excerpt, shorten_quotes};
use specgraph_types::files::{open_limited, LimitedFile, ReadError};

use crate::error::RenderError;
use glam::Vec3;
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};

use super::mesh::TriangleMesh;

/// Mesh files larger than this are refused before reading (4 GiB).
pub const MAX_MESH_FILE_BYTES: u64 = 4 << 30;

/// The first line of an OBJ text that is not a well-formed `v` or `f` statement: (1-based line,
/// problem).
fn obj_line_problem(text: &str) -> Result<(), (usize, String)> {
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("");
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let coords: Vec<&str> = words.collect();
                if coords.len() < 3 {
                    return Err((
                        i + 1,
                        format!("a vertex needs 3 coordinates, found {}", coords.len()),
                    ));
                }
                if let Some(bad) = coords.iter().find(|c| c.parse::<f32>().is_err()) {
                    return Err((
                        i + 1,
                        format!("vertex coordinate `{}` is not a number", excerpt(bad)),
                    ));
                }
            }
            Some("f") => {
                let n = words.count();
                if n < 3 {
                    return Err((
                        i + 1,
                        format!("a face needs at least 3 vertices, found {n}"),
                    ));
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// The mesh file, if it is a regular file (not a FIFO or a device), read at most to
/// [`MAX_MESH_FILE_BYTES`] whatever its metadata says (`specgraph_types::files`).
fn open_checked(path: &Path) -> Result<LimitedFile, RenderError> {
    open_limited(path, MAX_MESH_FILE_BYTES).map_err(|e| read_error(path, &e))
}

fn read_error(path: &Path, e: &ReadError) -> RenderError {
    RenderError::file(path, format!("cannot read: {}", e.reason()))
}

/// Load a mesh by extension (`.obj` or `.ply`, case-insensitive) and validate it.
pub fn load_mesh(path: &Path) -> Result<TriangleMesh, RenderError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    let mesh = match ext.as_deref() {
        Some("obj") => load_obj(path)?,
        Some("ply") => load_ply(path)?,
        _ => {
            return Err(RenderError::file(
                path,
                "unknown mesh format: expected a .obj or .ply file",
            ))
        }
    };
    mesh.validate().map_err(|e| RenderError::file(path, e))?;
    Ok(mesh)
}

/// All objects of an OBJ file, triangulated, as one mesh. Materials (.mtl) are ignored: the
/// scene assigns an N-band material to the whole mesh.
pub fn load_obj(path: &Path) -> Result<TriangleMesh, RenderError> {
    let mut file = open_checked(path)?;
    let mut text = String::new();
    if let Err(e) = file.read_to_string(&mut text) {
        return Err(match file.exceeded() {
            true => read_error(path, &file.too_large()),
            false => RenderError::file(path, format!("cannot read: {e}")),
        });
    }
    // tobj's errors carry no line number; check the lines it would reject first, so the
    // error says where (and a face with fewer than 3 vertices is an error, not skipped).
    obj_line_problem(&text).map_err(|(line, msg)| {
        RenderError::file(path, format!("malformed OBJ: line {line}: {msg}"))
    })?;
    let mut reader = BufReader::new(text.as_bytes());
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, _) = tobj::load_obj_buf(&mut reader, &opts, |_| {
        Err(tobj::LoadError::MaterialParseError)
    })
    .map_err(|e| RenderError::file(path, format!("malformed OBJ: {e}")))?;
    let mut mesh = TriangleMesh {
        normals: Some(Vec::new()),
        ..Default::default()
    };
    for m in models {
        let m = m.mesh;
        let base = mesh.positions.len() as u32;
        let nverts = m.positions.len() / 3;
        mesh.positions.extend(
            m.positions
                .chunks_exact(3)
                .map(|p| Vec3::new(p[0], p[1], p[2])),
        );
        // Smooth normals survive only if every object of the file has them.
        match (&mut mesh.normals, m.normals.len() == m.positions.len()) {
            (Some(ns), true) => ns.extend(
                m.normals
                    .chunks_exact(3)
                    .map(|n| Vec3::new(n[0], n[1], n[2]).normalize_or_zero()),
            ),
            (normals, _) => *normals = None,
        }
        for t in m.indices.chunks_exact(3) {
            if let Some(&bad) = t.iter().find(|&&i| i as usize >= nverts) {
                return Err(RenderError::file(
                    path,
                    format!("face refers to vertex {} of {nverts}", bad + 1),
                ));
            }
            mesh.indices.push([t[0] + base, t[1] + base, t[2] + base]);
        }
    }
    if mesh
        .normals
        .as_ref()
        .is_some_and(|n| n.is_empty() || n.contains(&Vec3::ZERO))
    {
        mesh.normals = None;
    }
    Ok(mesh)
}

fn scalar(e: &DefaultElement, key: &str) -> Option<f32> {
    e.get(key).and_then(|p| p.to_f32_lossy())
}

fn index_list(p: &Property) -> Option<Vec<i64>> {
    Some(match p {
        Property::ListChar(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUChar(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListShort(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUShort(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListInt(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUInt(v) => v.iter().map(|&x| x as i64).collect(),
        _ => return None,
    })
}

/// A PLY mesh (ASCII or binary): `vertex` elements with x, y, z (and optionally nx, ny, nz),
/// `face` elements with a `vertex_indices` (or `vertex_index`) list; polygons become fans.
pub fn load_ply(path: &Path) -> Result<TriangleMesh, RenderError> {
    let file = open_checked(path)?;
    let mut reader = BufReader::new(file);
    let ply = match Parser::<DefaultElement>::new().read_ply(&mut reader) {
        Ok(ply) => ply,
        Err(_) if reader.get_ref().exceeded() => {
            return Err(read_error(path, &reader.get_ref().too_large()))
        }
        Err(e) => {
            let e = e.to_string();
            return Err(RenderError::file(
                path,
                format!("malformed PLY: {}", shorten_quotes(&e, 1000)),
            ));
        }
    };
    let verts = ply
        .payload
        .get("vertex")
        .ok_or_else(|| RenderError::file(path, "PLY has no `vertex` element"))?;
    let mut positions = Vec::with_capacity(verts.len());
    let mut normals = Some(Vec::with_capacity(verts.len()));
    for (i, v) in verts.iter().enumerate() {
        let (Some(x), Some(y), Some(z)) = (scalar(v, "x"), scalar(v, "y"), scalar(v, "z")) else {
            return Err(RenderError::file(
                path,
                format!("PLY vertex {i} lacks a scalar x, y or z property"),
            ));
        };
        positions.push(Vec3::new(x, y, z));
        match (
            &mut normals,
            scalar(v, "nx"),
            scalar(v, "ny"),
            scalar(v, "nz"),
        ) {
            (Some(ns), Some(a), Some(b), Some(c)) => {
                ns.push(Vec3::new(a, b, c).normalize_or_zero())
            }
            (n, ..) => *n = None,
        }
    }
    let faces = ply
        .payload
        .get("face")
        .ok_or_else(|| RenderError::file(path, "PLY has no `face` element"))?;
    let mut indices = Vec::with_capacity(faces.len());
    for (f, face) in faces.iter().enumerate() {
        let list = face
            .get("vertex_indices")
            .or_else(|| face.get("vertex_index"))
            .and_then(index_list)
            .ok_or_else(|| {
                RenderError::file(
                    path,
                    format!("PLY face {f} has no integer `vertex_indices` list"),
                )
            })?;
        if let Some(&bad) = list
            .iter()
            .find(|&&i| i < 0 || i as usize >= positions.len())
        {
            return Err(RenderError::file(
                path,
                format!(
                    "PLY face {f} refers to vertex {bad}, but there are {}",
                    positions.len()
                ),
            ));
        }
        for k in 1..list.len().saturating_sub(1) {
            indices.push([list[0] as u32, list[k] as u32, list[k + 1] as u32]);
        }
    }
    if normals.as_ref().is_some_and(|n| n.contains(&Vec3::ZERO)) {
        normals = None;
    }
    Ok(TriangleMesh {
        positions,
        normals,
        indices,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn obj_and_ply_of_the_same_quad_load_to_the_same_triangles() {
        // Round trip through both formats: a unit quad as one polygon is two fan triangles.
        let dir = tempfile::tempdir().unwrap();
        let obj = write(
            dir.path(),
            "q.obj",
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n",
        );
        let ply = write(
            dir.path(),
            "q.ply",
            "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
             property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
             end_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n",
        );
        let a = load_mesh(&obj).unwrap();
        let b = load_mesh(&ply).unwrap();
        assert_eq!(a.triangle_count(), 2);
        let tri_pos = |m: &TriangleMesh| -> Vec<[Vec3; 3]> {
            m.indices
                .iter()
                .map(|t| t.map(|i| m.positions[i as usize]))
                .collect()
        };
        assert_eq!(tri_pos(&a), tri_pos(&b));
    }

    #[test]
    fn written_obj_reads_back_identically() {
        let m = super::super::shapes::Shape::Torus {
            major_radius: 1.0,
            minor_radius: 0.25,
            major_segments: 12,
            minor_segments: 6,
        }
        .build()
        .unwrap();
        let dir = tempfile::tempdir().unwrap();
        let p = write(dir.path(), "t.obj", &m.to_obj());
        let r = load_mesh(&p).unwrap();
        assert_eq!(r.triangle_count(), m.triangle_count());
        for (t, u) in m.indices.iter().zip(&r.indices) {
            for k in 0..3 {
                let d = m.positions[t[k] as usize] - r.positions[u[k] as usize];
                assert!(d.length() < 1e-6);
            }
        }
        assert!(r.normals.is_some());
    }

    #[test]
    fn bad_mesh_files_are_errors_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let cases = [
            ("missing.obj", None, "No such file"),
            ("broken.obj", Some("v 0 0 zero\nf 1 2 3\n"), "malformed OBJ"),
            (
                "nan.obj",
                Some("v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n"),
                "not finite",
            ),
            ("empty.obj", Some("v 0 0 0\nv 1 0 0\n"), "no triangles"),
            (
                "broken.ply",
                Some("ply\nformat ascii 1.0\nelement vertex 1\nend_header\nxyz\n"),
                "PLY",
            ),
            (
                "range.ply",
                Some(
                    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
                     property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
                     end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n",
                ),
                "refers to vertex 9",
            ),
            ("mesh.stl", Some("solid"), "unknown mesh format"),
        ];
        for (name, text, needle) in cases {
            let p = match text {
                Some(t) => write(dir.path(), name, t),
                None => dir.path().join(name),
            };
            let e = load_mesh(&p).unwrap_err().to_string();
            assert!(e.contains(name), "{name}: {e}");
            assert!(e.contains(needle), "{name}: expected `{needle}` in `{e}`");
        }
    }
}
