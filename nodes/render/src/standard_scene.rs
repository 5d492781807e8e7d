//! The standard scene: a (2, 3) torus knot of 100 000 triangles in glossy paint (GGX coat
//! α = 0.05, η = 1.5) whose base reflectance is the `materials` sample named `paint`, seen by
//! a 40° camera, lit only by the environment. It is generated, so graphs need not ship a mesh.
//! With it, the deterministic synthetic sky and paint the tests and benchmarks light it with.
//!
//! For the peer comparison (Mitsuba 3, `bench/src/trace/` + `bench/mitsuba_trace.py`) both
//! renderers read the same geometry and sky; the benchmark writes them (`bench/src/trace/export.rs`).
//! Mitsuba 3's `envmap` reads an RGB EXR, so give it a 3-band environment (or a grey one),
//! `fov_axis = "y"`, `max_depth` = ours + 1, `rr_depth` = 4 (our roulette starts after 3
//! bounces), and a `diffuse`/`roughplastic` (`alpha` = our roughness, `int_ior` = 1.5,
//! `nonlinear = false`) BSDF.
//!
//! Benchmark (release build; samples/s for N = 3, 6, 12, 81 and 10k/100k/1M triangles, written to
//! `docs/trace_scaling.md`): `cargo run --release -p specgraph-bench -- trace-scaling`.

use std::f32::consts::PI;

use super::scene::{CameraDesc, MaterialDesc, ObjectDesc, Reflectance, SceneDesc, TransformDesc};
use super::shapes::Shape;

/// Segments × sides of the standard knot for a triangle budget (2·segments·sides triangles,
/// segments = 20·sides/2 keeps the quads roughly square along the tube).
pub fn knot(triangles: u64) -> Shape {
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
/// Texels row by row, `n` values each (the `data` of a `prepare::EnvironmentData`).
pub fn synthetic_environment(n: usize, width: usize, height: usize) -> Vec<f32> {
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
    data
}

/// The N band values of a reddish reflectance: the sample `paint` of the standard scene.
pub fn synthetic_paint(n: usize) -> Vec<f64> {
    (0..n)
        .map(|b| {
            let t = if n > 1 {
                b as f64 / (n - 1) as f64
            } else {
                0.5
            };
            0.05 + 0.7 / (1.0 + (-(t - 0.6) * 12.0).exp())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_scene_has_100k_triangles_and_passes_its_checks() {
        // By construction: 1000 segments × 50 sides × 2 triangles; the budget rounds to within 1 %.
        let s = standard_scene();
        s.check().unwrap();
        assert_eq!(s.objects[0].shape.triangle_count(), 100_000);
        let m = knot(1_000_000).triangle_count();
        assert!((990_000..=1_010_000).contains(&m), "{m}");
        let k = knot(10_000).triangle_count();
        assert!((9_000..=11_000).contains(&k), "{k}");
    }

    #[test]
    fn the_synthetic_sky_has_its_sun_and_the_paint_is_a_reflectance() {
        let sky = synthetic_environment(6, 64, 32);
        assert_eq!(sky.len(), 64 * 32 * 6);
        assert!(sky.iter().all(|v| v.is_finite() && *v > 0.0));
        assert!(sky.contains(&40.0), "the sun is missing");
        let paint = synthetic_paint(6);
        assert!(paint.iter().all(|v| (0.0..=1.0).contains(v)));
        assert!(
            paint[5] > paint[0],
            "reddish: rising towards long wavelengths"
        );
    }
}
