//! Common random numbers: with `crn` and a shared guide no sampling decision reads a band
//! value, so a band's result depends on that band's inputs alone; and a guide equal to the
//! environment is the default distribution. The references are other renders (round trips).

mod common;

use common::{bits, env, mats, scene, try_render_in, Env, Mats, Run};
use specgraph_render::scene::SceneDesc;

/// A knot of glossy paint over a diffuse floor (interreflections, so paths reach the
/// bounces where Russian roulette acts) under a sky with a bright sun.
fn crn_scene() -> SceneDesc {
    scene(
        "(camera: (look_from: (0, 1.2, 3.5), look_at: (0, 0, 0), vfov_deg: 40), \
         materials: {\"paint\": GlossyPaint(reflectance: Sample(\"paint\"), roughness: 0.05, ior: 1.5), \
                     \"floor\": Diffuse(reflectance: Sample(\"floor\"))}, \
         objects: [(shape: TorusKnot(p: 2, q: 3, radius: 1, tube_radius: 0.3, segments: 120, sides: 12), material: \"paint\", transform: (scale: (0.6, 0.6, 0.6))), \
                   (shape: Plane(size: 6), material: \"floor\", transform: (translate: (0, -0.9, 0)))])",
    )
}

fn crn_env(n: usize, band: impl Fn(usize) -> f32) -> Env {
    env(n, 32, 16, |x, y, b| {
        let sun = if (x, y) == (5, 3) { 200.0 } else { 0.0 };
        (0.2 + 0.6 * (y < 8) as u8 as f32 + sun + 0.02 * x as f32) * band(b)
    })
}

fn render(run: Run, env: &Env, mats: &Mats, guide: Option<&Env>) -> Vec<f32> {
    let guide = guide.map(|g| (g.data.as_slice(), g.bands));
    match try_render_in(
        std::path::Path::new("."),
        &crn_scene(),
        env,
        Some(mats),
        guide,
        run,
    ) {
        Ok(r) => r.image,
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn crn_band_values_do_not_depend_on_the_other_bands() {
    // Under common random numbers a band's value is a function of that band's inputs alone:
    // render three equal bands (N = 3, the tracer's minimum) and the same three beside a
    // very different fourth band (N = 4), with the same guide and seed; band 0 must be
    // bit-identical. Without CRN it is not: the environment distribution (band sum), the
    // coat/base lobe choice (mean ρ) and Russian roulette (max β) all read the other band.
    let guide = crn_env(1, |_| 1.0);
    let one_env = crn_env(3, |_| 1.0);
    // Band 3: a sky of another shape (brighter to the west, no sun), so that the band sum
    // that the default sampling uses is not proportional to band 0.
    let base = crn_env(1, |_| 1.0);
    let two_env = env(4, 32, 16, |x, y, b| {
        if b < 3 {
            base.data[y * 32 + x]
        } else {
            0.1 + 0.2 * (31 - x) as f32
        }
    });
    let one = mats(3, &[("paint", vec![0.8; 3]), ("floor", vec![0.7; 3])]);
    let two = mats(
        4,
        &[
            ("paint", vec![0.8, 0.8, 0.8, 0.05]),
            ("floor", vec![0.7, 0.7, 0.7, 0.1]),
        ],
    );
    let band0 = |img: &[f32], c: usize| -> Vec<f32> {
        img.chunks_exact(c).flat_map(|p| p[..3].to_vec()).collect()
    };
    let run = |crn: bool| {
        let mut r = Run::new(24, 16, 8, 6);
        r.crn = crn;
        r
    };
    let a = render(run(true), &one_env, &one, Some(&guide));
    let b = render(run(true), &two_env, &two, Some(&guide));
    assert_eq!(
        band0(&a, 3),
        band0(&b, 4),
        "CRN: bands 1-3 depend on band 4"
    );
    let a = render(run(false), &one_env, &one, None);
    let b = render(run(false), &two_env, &two, None);
    let differ = band0(&a, 3)
        .iter()
        .zip(band0(&b, 4))
        .filter(|(x, y)| **x != *y)
        .count();
    assert!(differ > 10, "without CRN only {differ} pixels differ");
}

#[test]
fn a_guide_equal_to_the_environment_changes_nothing() {
    // The guide replaces only the sampling distribution; built from the environment itself
    // it is the default distribution, so the render is bit-identical to one without it.
    let env = crn_env(3, |b| [1.0, 0.6, 0.3][b]);
    let mats = mats(
        3,
        &[
            ("paint", vec![0.8, 0.4, 0.1]),
            ("floor", vec![0.5, 0.5, 0.5]),
        ],
    );
    let run = Run::new(16, 12, 4, 4);
    let plain = render(run, &env, &mats, None);
    let guided = render(run, &env, &mats, Some(&env));
    assert_eq!(bits(&plain), bits(&guided));
}
