//! From a scene description, its environment and its named reflectances to a
//! [`PreparedScene`]: resolve every material's reflectance to N band values, read or generate
//! the meshes, build the BVH, the camera and the environment's sampling.
//!
//! Plain data in: the environment as texels ([`EnvironmentData`]), the named reflectances as
//! rows ([`NamedSamples`]), mesh paths through the caller's `mesh_path` (the node adapter
//! resolves them against the graph's or the scene file's folder).

use std::path::PathBuf;

use glam::Vec3;

use super::accel::{BvhLayout, SceneGeometry};
use super::camera::PinholeCamera;
use super::environment::EnvironmentMap;
use super::error::RenderError;
use super::integrator::{MaterialBands, PreparedScene};
use super::mesh_io::load_mesh;
use super::scene::{IlluminationDesc, MaterialDesc, Reflectance, SceneDesc};

/// Supported band counts N (design.md: 3 to 128 at run time).
pub const MIN_BANDS: usize = 3;
pub const MAX_BANDS: usize = 128;

/// An N-band equirectangular environment: `width × height` texels of `bands` values each, row
/// 0 = +Y (Mitsuba 3's `envmap` mapping).
#[derive(Clone, Copy, Debug)]
pub struct EnvironmentData<'a> {
    pub width: usize,
    pub height: usize,
    pub bands: usize,
    pub data: &'a [f32],
}

impl EnvironmentData<'_> {
    /// A band count the tracer supports, a size that matches the data, every value finite.
    pub fn check(&self) -> Result<(), RenderError> {
        let n = self.bands;
        if !(MIN_BANDS..=MAX_BANDS).contains(&n) {
            return Err(RenderError::invalid(format!(
                "the environment has {n} bands; the tracer supports {MIN_BANDS} to {MAX_BANDS}"
            )));
        }
        if self.width == 0 || self.height == 0 || self.data.len() != self.width * self.height * n {
            return Err(RenderError::invalid(format!(
                "the environment is {}×{} with {} values, not a {n}-band image",
                self.width,
                self.height,
                self.data.len()
            )));
        }
        if let Some(i) = self.data.iter().position(|v| !v.is_finite()) {
            return Err(RenderError::invalid(format!(
                "the environment has a non-finite value at pixel {} band {}",
                i / n,
                i % n
            )));
        }
        Ok(())
    }
}

/// Named N-band reflectances (the node's `materials` input): row i of `values`, `bands`
/// values wide, is named `names[i]`.
#[derive(Clone, Copy, Debug)]
pub struct NamedSamples<'a> {
    pub names: &'a [String],
    pub values: &'a [f64],
    pub bands: usize,
}

impl NamedSamples<'_> {
    /// The first row named `name`.
    pub fn find(&self, name: &str) -> Option<&[f64]> {
        let i = self.names.iter().position(|n| n == name)?;
        self.values.get(i * self.bands..(i + 1) * self.bands)
    }
}

fn resolve_reflectance(
    material: &str,
    r: &Reflectance,
    n: usize,
    samples: Option<&NamedSamples>,
) -> Result<Vec<f32>, RenderError> {
    match r {
        Reflectance::Flat(v) => Ok(vec![*v; n]),
        Reflectance::Bands(b) if b.len() == n => Ok(b.clone()),
        Reflectance::Bands(b) => Err(RenderError::invalid(format!(
            "material `{material}`: {} band values given, but the environment has {n} bands",
            b.len()
        ))),
        Reflectance::Sample(name) => {
            let set = samples.ok_or_else(|| {
                RenderError::invalid(format!(
                    "material `{material}` names sample `{name}`, but the `materials` input is not connected"
                ))
            })?;
            let row = set.find(name).ok_or_else(|| {
                let mut known: Vec<&str> = set.names.iter().take(12).map(|s| s.as_str()).collect();
                if set.names.len() > 12 {
                    known.push("…");
                }
                RenderError::invalid(format!(
                    "material `{material}`: unknown sample `{name}` (the `materials` input has: {})",
                    known.join(", ")
                ))
            })?;
            let v: Vec<f32> = row.iter().map(|&x| x as f32).collect();
            if let Some(bad) = v.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
                return Err(RenderError::invalid(format!(
                    "material `{material}`: sample `{name}` has a band value {bad} (must be finite, ≥ 0)"
                )));
            }
            Ok(v)
        }
    }
}

/// Everything but the pixels: geometry (BVH built), camera, environment, materials. Mesh
/// files are read from `mesh_path(path as written in the scene)`.
pub fn prepare(
    desc: &SceneDesc,
    mesh_path: &dyn Fn(&str) -> PathBuf,
    env: EnvironmentData,
    samples: Option<&NamedSamples>,
    width: u32,
    height: u32,
    layout: BvhLayout,
) -> Result<PreparedScene, RenderError> {
    desc.check().map_err(RenderError::Invalid)?;
    env.check()?;
    let n = env.bands;
    if let Some(s) = samples {
        if s.bands != n {
            return Err(RenderError::invalid(format!(
                "the materials have {} bands but the environment has {n}",
                s.bands
            )));
        }
        if s.values.len() != s.names.len() * s.bands {
            return Err(RenderError::invalid(format!(
                "the materials have {} values for {} samples of {} bands",
                s.values.len(),
                s.names.len(),
                s.bands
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
            Some(p) => load_mesh(&mesh_path(p))?,
            None => o
                .shape
                .build()
                .map_err(|e| RenderError::invalid(format!("object {i}: {e}")))?,
        };
        let mesh = mesh.transformed(&o.transform.matrix());
        mesh.validate()
            .map_err(|e| RenderError::invalid(format!("object {i}: {e}")))?;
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
        env.data,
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
