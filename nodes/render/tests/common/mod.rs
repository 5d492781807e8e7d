//! What the integration tests share: plain environments and reflectances, inline scenes, and
//! one render call that does what the node `nband_trace` does with them (defaults filled in,
//! prepared, guide set, every tile row rendered).
#![allow(dead_code)] // each test file uses its own part

use std::path::{Path, PathBuf};

use specgraph_render::accel::BvhLayout;
use specgraph_render::distribution::EnvironmentSampling;
use specgraph_render::integrator::{render, Rendered};
use specgraph_render::prepare::{prepare, EnvironmentData, NamedSamples};
use specgraph_render::scene::{SceneDesc, SceneSource};
use specgraph_render::settings::RenderSettings;
use specgraph_render::RenderError;

/// An N-band equirectangular environment.
#[derive(Clone, Debug)]
pub struct Env {
    pub width: usize,
    pub height: usize,
    pub bands: usize,
    pub data: Vec<f32>,
}

impl Env {
    pub fn view(&self) -> EnvironmentData<'_> {
        EnvironmentData {
            width: self.width,
            height: self.height,
            bands: self.bands,
            data: &self.data,
        }
    }
}

/// An N-band environment from a function of (column, row, band).
pub fn env(n: usize, w: usize, h: usize, f: impl Fn(usize, usize, usize) -> f32) -> Env {
    let mut data = Vec::with_capacity(w * h * n);
    for y in 0..h {
        for x in 0..w {
            for b in 0..n {
                data.push(f(x, y, b));
            }
        }
    }
    Env {
        width: w,
        height: h,
        bands: n,
        data,
    }
}

/// Named N-band reflectances (the node's `materials` input).
#[derive(Clone, Debug)]
pub struct Mats {
    pub names: Vec<String>,
    pub values: Vec<f64>,
    pub bands: usize,
}

impl Mats {
    pub fn view(&self) -> NamedSamples<'_> {
        NamedSamples {
            names: &self.names,
            values: &self.values,
            bands: self.bands,
        }
    }
}

pub fn mats(n: usize, rows: &[(&str, Vec<f64>)]) -> Mats {
    Mats {
        names: rows.iter().map(|r| r.0.to_string()).collect(),
        values: rows.iter().flat_map(|r| r.1.clone()).collect(),
        bands: n,
    }
}

/// An inline scene as a user writes it (`(camera: …, materials: {…}, objects: […])`).
pub fn scene(text: &str) -> SceneDesc {
    match ron::Options::default().from_str::<SceneSource>(text) {
        Ok(SceneSource::Inline(d)) => *d,
        Ok(SceneSource::File(p)) => panic!("{p}: the tests use inline scenes"),
        Err(e) => panic!("{text}\n{e}"),
    }
}

pub const SPHERE_CAMERA: &str = "camera: (look_from: (0, 0, 4), look_at: (0, 0, 0), vfov_deg: 30)";

/// A unit icosphere at the origin in material `material`, seen by [`SPHERE_CAMERA`].
pub fn sphere_scene(material: &str, extra: &str) -> SceneDesc {
    scene(&format!(
        "({SPHERE_CAMERA}, materials: {{\"m\": {material}}}, \
         objects: [(shape: IcoSphere(radius: 1, subdivisions: 5), material: \"m\")], {extra})"
    ))
}

/// What a render takes besides its scene and inputs.
#[derive(Clone, Copy, Debug)]
pub struct Run {
    pub settings: RenderSettings,
    pub crn: bool,
    /// How the environment's directions are drawn (the node's default unless a test says).
    pub env_sampling: EnvironmentSampling,
}

impl Run {
    pub fn new(width: u32, height: u32, spp: u32, max_depth: u32) -> Self {
        Run {
            settings: RenderSettings::uniform(width, height, spp, max_depth, 0),
            crn: false,
            env_sampling: EnvironmentSampling::default(),
        }
    }
}

/// Render as the node does: defaults filled in, prepared (meshes from `dir`), the guide (any
/// channel count, `env`'s size) set, CRN as asked, every tile row.
pub fn try_render_in(
    dir: &Path,
    desc: &SceneDesc,
    env: &Env,
    mats: Option<&Mats>,
    guide: Option<(&[f32], usize)>,
    run: Run,
) -> Result<Rendered, RenderError> {
    let desc = desc.clone().with_defaults();
    let mesh_path = |p: &str| -> PathBuf { dir.join(p) };
    let mats = mats.map(Mats::view);
    let mut scene = prepare(
        &desc,
        &mesh_path,
        env.view(),
        mats.as_ref(),
        run.settings.width,
        run.settings.height,
        BvhLayout::Cwbvh,
    )?;
    if let Some((g, c)) = guide {
        scene
            .environment
            .set_sampling_guide(g, c, desc.environment.scale);
    }
    scene.environment.set_sampling(run.env_sampling);
    scene.crn = run.crn;
    Ok(render(&scene, run.settings, &|| false).expect("not cancelled"))
}

pub fn render_scene(desc: &SceneDesc, env: &Env, mats: Option<&Mats>, run: Run) -> Rendered {
    match try_render_in(Path::new("."), desc, env, mats, None, run) {
        Ok(r) => r,
        Err(e) => panic!("{e}"),
    }
}

/// [`render_scene`] on a pool of `threads` rayon threads.
pub fn render_on(
    threads: usize,
    desc: &SceneDesc,
    env: &Env,
    mats: Option<&Mats>,
    run: Run,
) -> Rendered {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a rayon pool")
        .install(|| render_scene(desc, env, mats, run))
}

pub fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}
