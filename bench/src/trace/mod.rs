//! Tracer figures (issue 5), each beside its baseline measured in the same run:
//!
//! - **peer**: the standard scene (100k-triangle torus knot, glossy paint, synthetic sky) at
//!   equal resolution, spp and depth in specgraph (6 bands per path) and in Mitsuba 3
//!   (`llvm_ad_spectral`, `scalar_spectral`; 4 wavelengths per path), from the same OBJ and
//!   environment EXR, via `bench/mitsuba_trace.py`: samples/s of each and the ratio; the mean
//!   object radiance of a grey Lambertian knot under a grey sky in both (must agree to 1%);
//! - **cost per illuminant**: 10 illuminants, Mitsuba re-rendering each, specgraph rendering
//!   once and relighting 10 times (Step B: `wiener_estimate` with the virtual camera's Wiener
//!   matrix, `illuminant`, `display` → 8-bit sRGB);
//! - **scaling**: samples/s for N = 3, 6, 12, 81 bands and 10k, 100k, 1M triangles, as a ratio to
//!   the N = 6, 100k row; also written to `docs/trace_scaling.md`.
//!
//! `cargo run --release -p specgraph-bench -- trace` (all three), `trace-peer`, `trace-scaling`.
//! One file per part: [`peer`] (the Mitsuba comparison and the cost per illuminant),
//! [`mitsuba`] (running `mitsuba_trace.py`, reading its output), [`export`] (the mesh and
//! environments both renderers read), [`convergence`] (time to equal relMSE) over
//! [`error_metrics`] (relMSE, split references), [`adaptive`], [`scaling`].
//! Files (meshes, EXRs, Mitsuba's images) go to `out/bench_trace/`. If Mitsuba cannot be
//! installed the peer rows say why and the rest still runs.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use specgraph_core::{
    ChannelLayout, EvalContext, Image, Inputs, Node, SampleSet, SpectralGrid, Value,
};
use specgraph_nodes::colour::observer::Observer;
use specgraph_nodes::colour::xyz::TristimulusWeights;
use specgraph_nodes::display::to_display::Display;
use specgraph_nodes::estimation::sensitivity::SensitivityNode;
use specgraph_nodes::estimation::wiener_estimate::WienerEstimate;
use specgraph_nodes::estimation::wiener_matrix::WienerMatrixNode;
use specgraph_nodes::spectral::illuminant::Illuminant as IlluminantNode;
use specgraph_nodes::spectral::spectra::Spectra;
use specgraph_nodes::trace::prepare::prepare;
use specgraph_render::accel::{BvhLayout, NodeKernel};
use specgraph_render::integrator::{render, Rendered};
use specgraph_render::scene::{MaterialDesc, Reflectance, SceneDesc};
use specgraph_render::settings::RenderSettings;
use specgraph_render::shapes::Shape;
use specgraph_render::standard_scene::standard_scene_with;

use crate::timing::repo;

mod adaptive;
mod convergence;
mod error_metrics;
mod export;
mod mitsuba;
mod peer;
mod scaling;

pub use adaptive::run_adaptive;
pub use peer::run_peer;
pub use scaling::run_scaling;

use convergence::*;
use error_metrics::*;
use export::*;
use mitsuba::*;

/// The peer comparison's settings: equal in both renderers.
const W: u32 = 256;
const H: u32 = 192;
const SPP: u32 = 16;
/// Surface bounces (Mitsuba's `max_depth` = 9).
const DEPTH: u32 = 8;
/// Mitsuba's scalar variant is far slower; fewer samples keep the run short (samples/s is
/// per sample, so the figure is comparable).
const SCALAR_SPP: u32 = 4;
/// The agreement renders (grey sky, grey Lambertian knot): enough samples for a 0.1% mean.
const AGREE_SPP: u32 = 64;
const ALBEDO: f32 = 0.5;

/// The illuminants of the cost-per-illuminant comparison.
const ILLUMINANTS: [&str; 10] = [
    "D65", "D50", "D75", "A", "FL2", "FL7", "FL11", "LED-B3", "LED-V1", "HP1",
];

/// The standard scene's synthetic sky (`specgraph_render::standard_scene`) as the node input
/// `band_project` would give: `n` bands named `band000`, `band001`, …
fn synthetic_environment(n: usize, width: usize, height: usize) -> Image {
    let data = specgraph_render::standard_scene::synthetic_environment(n, width, height);
    Image::new(width, height, band_names(n), data)
}

/// The `materials` input of the standard scene: one sample, `paint`, in `n` bands.
fn synthetic_paint(n: usize) -> SampleSet {
    let data = specgraph_render::standard_scene::synthetic_paint(n);
    SampleSet::new(band_names(n), vec!["paint".into()], data)
}

fn band_names(n: usize) -> ChannelLayout {
    ChannelLayout::Named((0..n).map(|b| format!("band{b:03}")).collect())
}

fn grid() -> SpectralGrid {
    SpectralGrid::DEFAULT
}

/// Evaluate a node standalone and take its first (default) output.
fn eval<N: Node>(node: &N, inputs: Inputs, port: &str) -> Value {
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
fn scene_from_obj(obj: &Path, material: MaterialDesc) -> SceneDesc {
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
fn timed_render(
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
fn timed_render_with(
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
