//! What the tracer figures share: the peer comparison's settings, the synthetic scene's
//! inputs, evaluating one node, and timed renders.

pub(super) use std::path::{Path, PathBuf};
pub(super) use std::process::Command;
pub(super) use std::time::Instant;

pub(super) use specgraph_core::{
    ChannelLayout, EvalContext, Image, Inputs, Node, SampleSet, SpectralGrid, Value,
};
pub(super) use specgraph_nodes::colour::observer::Observer;
pub(super) use specgraph_nodes::colour::xyz::TristimulusWeights;
pub(super) use specgraph_nodes::display::to_display::Display;
pub(super) use specgraph_nodes::estimation::sensitivity::SensitivityNode;
pub(super) use specgraph_nodes::estimation::wiener_estimate::WienerEstimate;
pub(super) use specgraph_nodes::estimation::wiener_matrix::WienerMatrixNode;
pub(super) use specgraph_nodes::spectral::illuminant::Illuminant as IlluminantNode;
pub(super) use specgraph_nodes::spectral::spectra::Spectra;
pub(super) use specgraph_nodes::trace::prepare::prepare;
pub(super) use specgraph_render::accel::{BvhLayout, NodeKernel};
pub(super) use specgraph_render::integrator::{render, Rendered};
pub(super) use specgraph_render::scene::{MaterialDesc, Reflectance, SceneDesc};
pub(super) use specgraph_render::settings::RenderSettings;
pub(super) use specgraph_render::shapes::Shape;
pub(super) use specgraph_render::standard_scene::standard_scene_with;

pub(super) use crate::timing::repo;

/// The peer comparison's settings: equal in both renderers.
pub(super) const W: u32 = 256;
pub(super) const H: u32 = 192;
pub(super) const SPP: u32 = 16;
/// Surface bounces (Mitsuba's `max_depth` = 9).
pub(super) const DEPTH: u32 = 8;
/// Mitsuba's scalar variant is far slower; fewer samples keep the run short (samples/s is
/// per sample, so the figure is comparable).
pub(super) const SCALAR_SPP: u32 = 4;
/// The agreement renders (grey sky, grey Lambertian knot): enough samples for a 0.1% mean.
pub(super) const AGREE_SPP: u32 = 64;
pub(super) const ALBEDO: f32 = 0.5;

/// The illuminants of the cost-per-illuminant comparison.
pub(super) const ILLUMINANTS: [&str; 10] = [
    "D65", "D50", "D75", "A", "FL2", "FL7", "FL11", "LED-B3", "LED-V1", "HP1",
];

/// The standard scene's synthetic sky (`specgraph_render::standard_scene`) as the node input
/// `band_project` would give: `n` bands named `band000`, `band001`, …
pub(super) fn synthetic_environment(n: usize, width: usize, height: usize) -> Image {
    let data = specgraph_render::standard_scene::synthetic_environment(n, width, height);
    Image::new(width, height, band_names(n), data)
}

/// The `materials` input of the standard scene: one sample, `paint`, in `n` bands.
pub(super) fn synthetic_paint(n: usize) -> SampleSet {
    let data = specgraph_render::standard_scene::synthetic_paint(n);
    SampleSet::new(band_names(n), vec!["paint".into()], data)
}

pub(super) fn band_names(n: usize) -> ChannelLayout {
    ChannelLayout::Named((0..n).map(|b| format!("band{b:03}")).collect())
}

pub(super) fn grid() -> SpectralGrid {
    SpectralGrid::DEFAULT
}

/// Evaluate a node standalone and take its first (default) output.
pub(super) fn eval<N: Node>(node: &N, inputs: Inputs, port: &str) -> Value {
    let ctx = EvalContext::standalone(grid(), &repo());
    match node.evaluate(&ctx, &inputs) {
        Ok(mut o) => match o.take(port) {
            Some(v) => v,
            None => panic!("{}: no output `{port}`", N::TYPE),
        },
        Err(e) => panic!("{}: {e}", N::TYPE),
    }
}

/// The standard scene with its object read from `obj` (the very file Mitsuba reads) and the
/// given material.
pub(super) fn scene_from_obj(obj: &Path, material: MaterialDesc) -> SceneDesc {
    let mut s = standard_scene_with(100_000, Reflectance::Sample("paint".into()));
    s.objects[0].shape = Shape::Obj {
        path: obj.to_string_lossy().into_owned(),
    };
    s.materials.insert("paint".into(), material);
    s
}

/// CPU seconds used so far by every thread of this process (Linux `/proc/self/stat` utime +
/// stime, in USER_HZ = 100 ticks/s), or `None` elsewhere. On a machine shared with other work
/// this is steadier than wall time, and Mitsuba's figure is taken the same way
/// (`time.process_time()`).
pub fn process_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name: state is field 3, utime 14, stime 15.
    let rest = s.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Render and time (BVH build excluded, as Mitsuba's scene load is): (image, wall s, CPU s).
pub(super) fn timed_render(
    desc: &SceneDesc,
    env: &Image,
    paint: Option<&SampleSet>,
    spp: u32,
    seed: u64,
) -> (Rendered, f64, f64) {
    timed_render_with(
        desc,
        env,
        paint,
        RenderSettings::uniform(W, H, spp, DEPTH, seed),
    )
}

/// [`timed_render`] with any settings.
pub(super) fn timed_render_with(
    desc: &SceneDesc,
    env: &Image,
    paint: Option<&SampleSet>,
    settings: RenderSettings,
) -> (Rendered, f64, f64) {
    let (w, h) = (settings.width, settings.height);
    let scene = prepare(desc, Path::new("."), env, paint, w, h, BvhLayout::Cwbvh)
        .unwrap_or_else(|e| panic!("prepare: {e}"));
    let (t, c) = (Instant::now(), process_cpu_seconds());
    let r = render(&scene, settings, &|| false).unwrap_or_else(|| panic!("render cancelled"));
    let wall = t.elapsed().as_secs_f64();
    let cpu = match (c, process_cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => f64::NAN,
    };
    (r, wall, cpu)
}

/// Step B's inputs that do not depend on the frame: the virtual camera's Wiener matrix and its
/// band layout (the bench's `gaussian:6:420-680:60` camera, CES-99 training set), shared by
/// `trace-peer`'s cost per illuminant and the `denoise` section's relight.
pub(super) struct StepB {
    pub(super) wiener: Value,
    pub(super) bands: ChannelLayout,
}

impl StepB {
    pub(super) fn new() -> StepB {
        let camera = eval(
            &SensitivityNode {
                camera: "gaussian:6:420-680:60".into(),
            },
            Inputs::new(),
            "out",
        );
        let training = eval(
            &Spectra {
                source: "builtin:ces99".into(),
                ..Default::default()
            },
            Inputs::new(),
            "out",
        );
        let wiener = eval(
            &WienerMatrixNode::default(),
            Inputs::new()
                .with("sensitivity", camera.clone())
                .with("training", training),
            "out",
        );
        let bands = match &camera {
            Value::Sensitivity(s) => s.output.clone(),
            _ => panic!("sensitivity: not a Sensitivity"),
        };
        StepB { wiener, bands }
    }
}

/// The standard scene with ≈ `tris` triangles in `n` bands on the synthetic sky and paint,
/// prepared at w×h (its tree from the process's BVH cache when an earlier call built it).
pub(super) fn standard_prepared(
    n: usize,
    tris: u64,
    w: u32,
    h: u32,
) -> specgraph_render::integrator::PreparedScene {
    let env = synthetic_environment(n, 512, 256);
    let paint = synthetic_paint(n);
    let desc = standard_scene_with(tris, Reflectance::Sample("paint".into()));
    prepare(
        &desc,
        Path::new("."),
        &env,
        Some(&paint),
        w,
        h,
        BvhLayout::Cwbvh,
    )
    .unwrap_or_else(|e| panic!("N = {n}, {tris} triangles: {e}"))
}

/// The standard scene's geometry — the knot alone, untransformed, material 0 — built at
/// `quality` bypassing the BVH cache, and the build's wall time.
pub(super) fn knot_geometry_uncached(
    tris: u64,
    quality: specgraph_render::bvh_build::BvhQuality,
) -> (specgraph_render::accel::SceneGeometry, f64) {
    let mesh = specgraph_render::standard_scene::knot(tris)
        .build()
        .unwrap_or_else(|e| panic!("the knot: {e}"));
    let t = Instant::now();
    let g = specgraph_render::accel::SceneGeometry::build_uncached(
        &[(mesh, 0)],
        BvhLayout::Cwbvh,
        quality,
    );
    (g, t.elapsed().as_secs_f64())
}
