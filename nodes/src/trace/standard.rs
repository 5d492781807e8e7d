//! The standard scene and the benchmark entry points.
//!
//! The standard scene is a (2, 3) torus knot of 100 000 triangles in glossy paint (GGX coat
//! α = 0.05, η = 1.5) whose base reflectance is the `materials` sample named `paint`, seen by
//! a 40° camera, lit only by the environment. It is generated, so graphs need not ship a mesh.
//!
//! For the peer comparison (Mitsuba 3, `bench/src/trace.rs` + `bench/mitsuba_trace.py`) both
//! renderers read the same geometry and sky:
//! [`write_standard_mesh_obj`] writes the knot (world space, with normals) as OBJ, and
//! [`write_environment_exr`] writes an environment as EXR. Mitsuba 3's `envmap` reads an RGB
//! EXR, so give it a 3-band environment (or a grey one), `fov_axis = "y"`, `max_depth` =
//! ours + 1, `rr_depth` = 4 (our roulette starts after 3 bounces), and a `diffuse`/`roughplastic`
//! (`alpha` = our roughness, `int_ior` = 1.5, `nonlinear = false`) BSDF.
//!
//! Benchmark (release build; samples/s for N = 3, 6, 12, 81 and 10k/100k/1M triangles, written to
//! `docs/trace_scaling.md`): `cargo run --release -p specgraph-bench -- trace-scaling`.

use std::f32::consts::PI;
use std::path::Path;
use std::time::Instant;

use specgraph_core::{ChannelLayout, Image, NodeError, SampleSet};

use super::accel::BvhLayout;
use super::integrator::{render, RenderSettings};
use super::prepare::prepare;
use super::scene::{CameraDesc, MaterialDesc, ObjectDesc, Reflectance, SceneDesc, TransformDesc};
use super::shapes::Shape;

/// Segments × sides of the standard knot for a triangle budget (2·segments·sides triangles,
/// segments = 20·sides/2 keeps the quads roughly square along the tube).
fn knot(triangles: u64) -> Shape {
    let sides = ((triangles as f64 / 40.0).sqrt().round() as u32).max(3);
    let segments = ((triangles as f64 / (2.0 * sides as f64)).round() as u32).max(3);
    Shape::TorusKnot {
        p: 2,
        q: 3,
        radius: 1.0,
        tube_radius: 0.28,
        segments,
        sides,
    }
}

/// The standard scene with a glossy-paint object of about `triangles` triangles.
pub fn standard_scene_with(triangles: u64, paint: Reflectance) -> SceneDesc {
    SceneDesc {
        camera: CameraDesc {
            look_from: [0.0, 0.9, 3.6],
            look_at: [0.0, 0.0, 0.0],
            up: [0.0, 1.0, 0.0],
            vfov_deg: 40.0,
        },
        materials: [(
            "paint".to_string(),
            MaterialDesc::GlossyPaint {
                reflectance: paint,
                roughness: 0.05,
                ior: 1.5,
            },
        )]
        .into_iter()
        .collect(),
        objects: vec![ObjectDesc {
            shape: knot(triangles),
            material: "paint".into(),
            transform: TransformDesc::default(),
        }],
        environment: Default::default(),
        illumination: None,
    }
}

/// The standard scene: 100k triangles (exactly: 1000 × 50 × 2), paint = sample `paint`.
pub fn standard_scene() -> SceneDesc {
    standard_scene_with(100_000, Reflectance::Sample("paint".into()))
}

/// A synthetic N-band sky, deterministic and smooth, with a small bright "sun" (value 40) at
/// θ = 40°, φ = 60°: a blue-ish gradient above the horizon, a warm ground below. Band b of N
/// stands for wavelength t = b/(N−1) across the visible range.
pub fn synthetic_environment(n: usize, width: usize, height: usize) -> Image {
    let mut data = vec![0.0f32; width * height * n];
    let (st, ct) = (40f32.to_radians().sin(), 40f32.to_radians().cos());
    let (sp, cp) = (60f32.to_radians().sin(), 60f32.to_radians().cos());
    let sun = glam::Vec3::new(st * sp, ct, -st * cp);
    for y in 0..height {
        let theta = PI * (y as f32 + 0.5) / height as f32;
        for x in 0..width {
            let phi = 2.0 * PI * (x as f32 + 0.5) / width as f32;
            let d = glam::Vec3::new(
                theta.sin() * phi.sin(),
                theta.cos(),
                -theta.sin() * phi.cos(),
            );
            let in_sun = d.dot(sun) > (3f32.to_radians()).cos();
            for b in 0..n {
                let t = if n > 1 {
                    b as f32 / (n - 1) as f32
                } else {
                    0.5
                };
                let v = if in_sun {
                    40.0
                } else if d.y >= 0.0 {
                    0.4 + 0.6 * (1.0 - d.y) * (1.0 - 0.5 * t) + 0.3 * d.y * (1.0 - t)
                } else {
                    0.15 + 0.2 * t + 0.05 * (4.0 * phi).sin().abs()
                };
                data[(y * width + x) * n + b] = v;
            }
        }
    }
    let names = (0..n).map(|b| format!("band{b:03}")).collect();
    Image::new(width, height, ChannelLayout::Named(names), data)
}

/// A `materials` input with one sample, `paint`, of a reddish N-band reflectance.
pub fn synthetic_paint(n: usize) -> SampleSet {
    let data = (0..n)
        .map(|b| {
            let t = if n > 1 {
                b as f64 / (n - 1) as f64
            } else {
                0.5
            };
            0.05 + 0.7 / (1.0 + (-(t - 0.6) * 12.0).exp())
        })
        .collect();
    let names = (0..n).map(|b| format!("band{b:03}")).collect();
    SampleSet::new(ChannelLayout::Named(names), vec!["paint".into()], data)
}

/// Write the standard knot (≈ `triangles` triangles, world space, with normals) as OBJ.
pub fn write_standard_mesh_obj(path: &Path, triangles: u64) -> Result<(), NodeError> {
    let mesh = knot(triangles)
        .build()
        .map_err(|e| NodeError::invalid(format!("standard mesh: {e}")))?;
    std::fs::write(path, mesh.to_obj()).map_err(|e| NodeError::file(path, e))
}

/// Write an environment image as a float EXR: channels `R`, `G`, `B` for 3 bands (what
/// Mitsuba 3's `envmap` reads), else `band000`, `band001`, … (zero-padded so they sort in band
/// order). Rows are written top (zenith) first, as the equirectangular convention expects.
pub fn write_environment_exr(path: &Path, env: &Image) -> Result<(), NodeError> {
    use exr::prelude as x;
    let env = env.materialize();
    let n = env.channels();
    let names: Vec<String> = if n == 3 {
        vec!["R".into(), "G".into(), "B".into()]
    } else {
        (0..n).map(|b| format!("band{b:03}")).collect()
    };
    let channels: Vec<x::AnyChannel<x::FlatSamples>> = names
        .iter()
        .enumerate()
        .map(|(c, name)| {
            let plane: Vec<f32> = env.data.iter().skip(c).step_by(n).copied().collect();
            x::AnyChannel::new(name.as_str(), x::FlatSamples::F32(plane))
        })
        .collect();
    let layer = x::Layer::new(
        (env.width, env.height),
        x::LayerAttributes::named("environment"),
        x::Encoding::FAST_LOSSLESS,
        x::AnyChannels::sort(channels.into()),
    );
    x::WritableImage::write(&x::Image::from_layer(layer))
        .to_file(path)
        .map_err(|e| NodeError::file(path, e))
}

/// What one benchmark render measured.
#[derive(Clone, Debug)]
pub struct BenchResult {
    pub bands: usize,
    pub triangles: usize,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    /// Wall-clock seconds of the render alone (BVH build excluded, reported separately).
    pub render_seconds: f64,
    pub build_seconds: f64,
    /// Camera samples (paths) per second: width·height·spp / render_seconds.
    pub samples_per_second: f64,
}

/// Render the standard scene (≈ `triangles` triangles, glossy paint, synthetic sky at
/// 512×256) in `n` bands on the current rayon pool and time it.
#[allow(clippy::too_many_arguments)]
pub fn benchmark_scene(
    n: usize,
    triangles: u64,
    width: u32,
    height: u32,
    spp: u32,
    max_depth: u32,
    layout: BvhLayout,
) -> Result<BenchResult, NodeError> {
    let env = synthetic_environment(n, 512, 256);
    let paint = synthetic_paint(n);
    let desc = standard_scene_with(triangles, Reflectance::Sample("paint".into()));
    let t0 = Instant::now();
    let scene = prepare(
        &desc,
        Path::new("."),
        &env,
        Some(&paint),
        width,
        height,
        layout,
    )?;
    let build_seconds = t0.elapsed().as_secs_f64();
    let settings = RenderSettings::uniform(width, height, spp, max_depth, 0);
    let t1 = Instant::now();
    render(&scene, settings, &|| false).ok_or(NodeError::Cancelled)?;
    let render_seconds = t1.elapsed().as_secs_f64();
    Ok(BenchResult {
        bands: n,
        triangles: scene.geometry.triangle_count(),
        width,
        height,
        spp,
        render_seconds,
        build_seconds,
        samples_per_second: (width as f64 * height as f64 * spp as f64) / render_seconds,
    })
}

/// The standard scene (100k triangles) at `n` bands: samples/s, wall clock.
pub fn benchmark_standard(
    n: usize,
    width: u32,
    height: u32,
    spp: u32,
    max_depth: u32,
) -> Result<BenchResult, NodeError> {
    benchmark_scene(n, 100_000, width, height, spp, max_depth, BvhLayout::Cwbvh)
}

/// 10k, 100k and 1M triangles at 6 bands.
pub fn benchmark_mesh_sweep(
    width: u32,
    height: u32,
    spp: u32,
    max_depth: u32,
) -> Result<Vec<BenchResult>, NodeError> {
    [10_000u64, 100_000, 1_000_000]
        .into_iter()
        .map(|t| benchmark_scene(6, t, width, height, spp, max_depth, BvhLayout::Cwbvh))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_scene_has_100k_triangles_and_passes_its_checks() {
        let s = standard_scene();
        s.check().unwrap();
        assert_eq!(s.objects[0].shape.triangle_count(), 100_000);
        let m = knot(1_000_000).triangle_count();
        assert!((990_000..=1_010_000).contains(&m), "{m}");
        let k = knot(10_000).triangle_count();
        assert!((9_000..=11_000).contains(&k), "{k}");
    }

    #[test]
    fn environment_exr_round_trips() {
        // Written with exr, read back with exr: same size, channels and values.
        let env = synthetic_environment(3, 16, 8);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("env.exr");
        write_environment_exr(&p, &env).unwrap();
        let img = exr::prelude::read_all_flat_layers_from_file(&p).unwrap();
        let layer = &img.layer_data[0];
        assert_eq!(layer.size.0, 16);
        let g = layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == "G")
            .unwrap();
        for (i, v) in g.sample_data.values_as_f32().enumerate() {
            assert_eq!(v, env.data[i * 3 + 1]);
        }
    }

    /// Not run by default: prints the samples/s table of the README.
    #[test]
    #[ignore]
    fn benchmark() {
        let (w, h, spp, depth) = (256, 192, 16, 8);
        println!("| N | triangles | samples/s | render s | build s |");
        for n in [3, 6, 12, 81] {
            let r = benchmark_standard(n, w, h, spp, depth).unwrap();
            println!(
                "| {} | {} | {:.3e} | {:.2} | {:.2} |",
                r.bands, r.triangles, r.samples_per_second, r.render_seconds, r.build_seconds
            );
        }
        for r in benchmark_mesh_sweep(w, h, spp, depth).unwrap() {
            println!(
                "| {} | {} | {:.3e} | {:.2} | {:.2} |",
                r.bands, r.triangles, r.samples_per_second, r.render_seconds, r.build_seconds
            );
        }
        for layout in [BvhLayout::Cwbvh, BvhLayout::Bvh2] {
            let r = benchmark_scene(6, 100_000, w, h, spp, depth, layout).unwrap();
            println!("{layout:?}: {:.3e} samples/s", r.samples_per_second);
        }
    }
}
