//! From a scene description and the node's inputs to a [`PreparedScene`]: read the scene file
//! and meshes, resolve every material's reflectance to N band values, check the environment.

use std::path::{Path, PathBuf};

use glam::Vec3;
use specgraph_core::{Image, NodeError, SampleSet};

use super::accel::{BvhLayout, SceneGeometry};
use super::camera::PinholeCamera;
use super::environment::EnvironmentMap;
use super::integrator::{MaterialBands, PreparedScene};
use super::mesh_io::load_mesh;
use super::scene::{IlluminationDesc, MaterialDesc, Reflectance, SceneDesc, SceneSource};

/// Supported band counts N (design.md: 3 to 128 at run time).
pub const MIN_BANDS: usize = 3;
pub const MAX_BANDS: usize = 128;

/// Scene files larger than this are refused (a scene is text; meshes live in their own files).
const MAX_SCENE_FILE_BYTES: u64 = 64 << 20;

/// The scene, and the folder its mesh paths are relative to: the graph's folder for an inline
/// scene, the scene file's own folder for a scene file.
pub fn load_scene(
    source: &SceneSource,
    graph_dir: &Path,
) -> Result<(SceneDesc, PathBuf), NodeError> {
    match source {
        SceneSource::Inline(d) => Ok(((**d).clone(), graph_dir.to_path_buf())),
        SceneSource::File(p) => {
            let path = specgraph_core::files::resolve(graph_dir, Path::new(p));
            let meta = std::fs::metadata(&path).map_err(|e| NodeError::file(&path, e))?;
            if meta.len() > MAX_SCENE_FILE_BYTES {
                return Err(NodeError::file(&path, "scene file is larger than 64 MiB"));
            }
            let text = std::fs::read_to_string(&path).map_err(|e| NodeError::file(&path, e))?;
            let desc: SceneDesc = ron::Options::default().from_str(&text).map_err(|e| {
                NodeError::file(
                    &path,
                    format!("{}:{}: {}", e.position.line, e.position.col, e.code),
                )
            })?;
            desc.check().map_err(|e| NodeError::file(&path, e))?;
            let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
            Ok((desc, base))
        }
    }
}

fn resolve_reflectance(
    material: &str,
    r: &Reflectance,
    n: usize,
    samples: Option<&SampleSet>,
) -> Result<Vec<f32>, NodeError> {
    match r {
        Reflectance::Flat(v) => Ok(vec![*v; n]),
        Reflectance::Bands(b) if b.len() == n => Ok(b.clone()),
        Reflectance::Bands(b) => Err(NodeError::invalid(format!(
            "material `{material}`: {} band values given, but the environment has {n} bands",
            b.len()
        ))),
        Reflectance::Sample(name) => {
            let set = samples.ok_or_else(|| {
                NodeError::invalid(format!(
                    "material `{material}` names sample `{name}`, but the `materials` input is not connected"
                ))
            })?;
            let row = set.find(name).ok_or_else(|| {
                let mut known: Vec<&str> = set.names.iter().take(12).map(|s| s.as_str()).collect();
                if set.names.len() > 12 {
                    known.push("…");
                }
                NodeError::invalid(format!(
                    "material `{material}`: unknown sample `{name}` (the `materials` input has: {})",
                    known.join(", ")
                ))
            })?;
            let v: Vec<f32> = row.iter().map(|&x| x as f32).collect();
            if let Some(bad) = v.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
                return Err(NodeError::invalid(format!(
                    "material `{material}`: sample `{name}` has a band value {bad} (must be finite, ≥ 0)"
                )));
            }
            Ok(v)
        }
    }
}

/// Everything but the pixels: geometry (BVH built), camera, environment, materials.
pub fn prepare(
    desc: &SceneDesc,
    mesh_dir: &Path,
    env: &Image,
    samples: Option<&SampleSet>,
    width: u32,
    height: u32,
    layout: BvhLayout,
) -> Result<PreparedScene, NodeError> {
    desc.check().map_err(NodeError::invalid)?;
    let env = env.materialize();
    let n = env.channels();
    if !(MIN_BANDS..=MAX_BANDS).contains(&n) {
        return Err(NodeError::invalid(format!(
            "input `env` has {n} bands ({}); the tracer supports {MIN_BANDS} to {MAX_BANDS}",
            env.layout.describe()
        )));
    }
    if env.width == 0 || env.height == 0 || env.data.len() != env.width * env.height * n {
        return Err(NodeError::invalid(format!(
            "input `env` is {}×{} with {} values, not a {n}-band image",
            env.width,
            env.height,
            env.data.len()
        )));
    }
    if let Some(i) = env.data.iter().position(|v| !v.is_finite()) {
        return Err(NodeError::invalid(format!(
            "input `env` has a non-finite value at pixel {} band {}",
            i / n,
            i % n
        )));
    }
    if let Some(s) = samples {
        if s.channels() != n {
            return Err(NodeError::invalid(format!(
                "input `materials` has {} bands ({}) but `env` has {n} ({}): project both with the same virtual camera",
                s.channels(),
                s.layout.describe(),
                env.layout.describe()
            )));
        }
    }

    let names: Vec<&String> = desc.materials.keys().collect();
    let mut materials = Vec::with_capacity(names.len());
    for (name, m) in &desc.materials {
        let bands = resolve_reflectance(name, m.reflectance(), n, samples)?;
        materials.push(match *m {
            MaterialDesc::Diffuse { .. } => MaterialBands::Diffuse { rho: bands },
            MaterialDesc::GlossyPaint { roughness, ior, .. } => MaterialBands::GlossyPaint {
                rho: bands,
                alpha: roughness,
                eta: ior,
            },
            MaterialDesc::Metal { roughness, .. } => MaterialBands::Metal {
                f0: bands,
                alpha: roughness,
            },
            MaterialDesc::PaperGloss { k, .. } => MaterialBands::PaperGloss { f: bands, k },
        });
    }

    let mut meshes = Vec::with_capacity(desc.objects.len());
    for (i, o) in desc.objects.iter().enumerate() {
        let mesh = match o.shape.file() {
            Some(p) => load_mesh(&specgraph_core::files::resolve(mesh_dir, Path::new(p)))?,
            None => o
                .shape
                .build()
                .map_err(|e| NodeError::invalid(format!("object {i}: {e}")))?,
        };
        let mesh = mesh.transformed(&o.transform.matrix());
        mesh.validate()
            .map_err(|e| NodeError::invalid(format!("object {i}: {e}")))?;
        // check() guarantees the material exists.
        let mi = names.iter().position(|k| **k == o.material).unwrap_or(0) as u32;
        meshes.push((mesh, mi));
    }
    let geometry = SceneGeometry::build(&meshes, layout);

    let (ambient, directional) = match desc.illumination {
        Some(IlluminationDesc::Ambient { k }) => (k, None),
        Some(IlluminationDesc::Directional { direction, k }) => {
            (0.0, Some((-Vec3::from(direction).normalize(), k)))
        }
        None => (0.0, None),
    };
    let environment = EnvironmentMap::new(
        env.width,
        env.height,
        n,
        &env.data,
        desc.environment.scale,
        desc.environment.rotation_deg,
        ambient,
    );
    Ok(PreparedScene {
        geometry,
        camera: PinholeCamera::new(&desc.camera, width, height),
        environment,
        materials,
        directional,
        n,
        crn: false,
    })
}
