//! The node side of preparing a render: read the scene file (paths resolved by
//! `specgraph_core::files`), check the node's inputs (`env`, `materials`) and hand them to
//! `specgraph_render::prepare` as plain data; its errors become `NodeError`s, unchanged.

use std::path::{Path, PathBuf};

use specgraph_core::{Image, NodeError, SampleSet};
use specgraph_render::accel::BvhLayout;
use specgraph_render::integrator::PreparedScene;
use specgraph_render::prepare::{EnvironmentData, NamedSamples, MAX_BANDS, MIN_BANDS};
use specgraph_render::scene::{SceneDesc, SceneSource};
use specgraph_render::RenderError;

/// Scene files larger than this are refused (a scene is text; meshes live in their own files).
const MAX_SCENE_FILE_BYTES: u64 = 64 << 20;

/// A render error as the engine's error: the same kind, the same message.
pub fn node_error(e: RenderError) -> NodeError {
    match e {
        RenderError::File { path, message } => NodeError::File { path, message },
        RenderError::Invalid(m) => NodeError::Invalid(m),
    }
}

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
            let text = specgraph_core::files::read_text_limited(&path, MAX_SCENE_FILE_BYTES)
                .map_err(|e| NodeError::file(&path, e.reason()))?;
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

/// The files a scene reads: a scene file itself and the meshes it names (relative to the scene
/// file's own folder), or an inline scene's meshes (relative to the graph's). A scene file that
/// cannot be read or parsed here lists only itself: the evaluation then reports the error with
/// the file's name.
pub fn scene_files(scene: &SceneSource, base_dir: &Path) -> Vec<PathBuf> {
    let meshes = |d: &SceneDesc, dir: &Path| -> Vec<PathBuf> {
        d.objects
            .iter()
            .filter_map(|o| o.shape.file())
            .map(|p| specgraph_core::files::resolve(dir, Path::new(p)))
            .collect()
    };
    match scene {
        SceneSource::File(p) => {
            let mut out = vec![specgraph_core::files::resolve(base_dir, Path::new(p))];
            if let Ok((desc, dir)) = load_scene(scene, base_dir) {
                out.extend(meshes(&desc, &dir));
            }
            out
        }
        SceneSource::Inline(d) => meshes(d, base_dir),
    }
}

/// Sample the environment by the `guide` input's channel sum instead of its own (checked: the
/// size of `env`, every value finite).
pub fn set_guide(
    scene: &mut PreparedScene,
    guide: &Image,
    env: &Image,
    scale: f32,
) -> Result<(), NodeError> {
    let g = guide.materialize();
    let c = g.channels();
    if g.width != env.width
        || g.height != env.height
        || g.data.len() != g.width * g.height * c
        || c == 0
    {
        return Err(NodeError::invalid(format!(
            "input `guide` is {}×{} with {} values in {c} channels; it must be a {}×{} image like `env`",
            g.width, g.height, g.data.len(), env.width, env.height
        )));
    }
    if let Some(i) = g.data.iter().position(|v| !v.is_finite()) {
        return Err(NodeError::invalid(format!(
            "input `guide` has a non-finite value at pixel {} channel {}",
            i / c,
            i % c
        )));
    }
    scene.environment.set_sampling_guide(&g.data, c, scale);
    Ok(())
}

/// Everything but the pixels, from the node's inputs: `env` and `materials` checked here
/// (their messages name the ports and their channel layouts), meshes resolved against
/// `mesh_dir`, the rest by `specgraph_render::prepare`.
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
    let env_data = EnvironmentData {
        width: env.width,
        height: env.height,
        bands: n,
        data: &env.data,
    };
    let samples = samples.map(|s| NamedSamples {
        names: &s.names,
        values: &s.data,
        bands: s.channels(),
    });
    let mesh_path = |p: &str| specgraph_core::files::resolve(mesh_dir, Path::new(p));
    specgraph_render::prepare::prepare(
        desc,
        &mesh_path,
        env_data,
        samples.as_ref(),
        width,
        height,
        layout,
    )
    .map_err(node_error)
}
