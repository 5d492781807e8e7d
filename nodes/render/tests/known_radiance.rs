//! Renders whose every pixel is known exactly, without Monte Carlo noise: a perfect mirror
//! and the seed paper's gloss model reflect one known environment texel, a delta light on a
//! Lambertian floor gives ρ/π · k.

mod common;

use common::{env, render_scene, scene, sphere_scene, Env, Run};
use specgraph_render::settings::Strategy;

/// A 9×9 environment whose texel (x, y) band b holds 0.25·(1 + x + 9y) + b: exactly
/// representable, distinct everywhere, and with row 0 (the zenith) constant per band.
fn labelled_env(n: usize) -> Env {
    env(n, 9, 9, |x, y, b| {
        if y == 0 {
            7.5 + b as f32
        } else {
            0.25 * (1 + x + 9 * y) as f32 + b as f32
        }
    })
}

#[test]
fn mirror_reflects_a_known_environment_texel_exactly() {
    // A metal of reflectance 1 and roughness 0 is a perfect mirror (Schlick with F0 = 1
    // is exactly 1). Case 1: camera along −Z, mirror normal (1, 0, 1)/√2 (the plane's +Y
    // rotated 90° about X then 45° about Y), so r = d − 2(d·n)n = +X, which Mitsuba's
    // mapping puts at u = ¼, v = ½: texel (2.25 → 2, 4.5 → 4) of a 9×9 map.
    // Case 2: looking straight down at a horizontal mirror reflects the zenith, row 0.
    let env = labelled_env(4);
    let cases = [
        (
            "camera: (look_from: (0, 0, 0), look_at: (0, 0, -1), vfov_deg: 1)",
            "transform: (translate: (0, 0, -5), rotate_deg: (90, 45, 0))",
            2 + 9 * 4,
        ),
        (
            "camera: (look_from: (0, 5, 0), look_at: (0, 0, 0), up: (0, 0, -1), vfov_deg: 1)",
            "transform: ()",
            0,
        ),
    ];
    for (camera, transform, texel) in cases {
        let desc = scene(&format!(
            "({camera}, materials: {{\"mirror\": Metal(reflectance: Flat(1.0), roughness: 0)}}, \
             objects: [(shape: Plane(size: 4), material: \"mirror\", {transform})])"
        ));
        let r = render_scene(&desc, &env, None, Run::new(4, 4, 4, 3));
        assert!(r.mask.iter().all(|&m| m == 1.0));
        let expect = &env.data[texel * 4..texel * 4 + 4];
        for px in r.image.chunks_exact(4) {
            assert_eq!(px, expect, "texel {texel}");
        }
    }
}

#[test]
fn paper_gloss_is_f_times_k_plus_the_mirrored_background() {
    // Seed paper eq. 3: F = f·(u + f_back) with u = k = 1, f_back the mirrored texel (the
    // first mirror case above).
    let env = labelled_env(4);
    let f = [0.25, 0.5, 0.75, 1.0];
    let desc = scene(
        "(camera: (look_from: (0, 0, 0), look_at: (0, 0, -1), vfov_deg: 1), \
         materials: {\"car\": PaperGloss(reflectance: Bands([0.25, 0.5, 0.75, 1.0]), k: 1)}, \
         objects: [(shape: Plane(size: 4), material: \"car\", \
                    transform: (translate: (0, 0, -5), rotate_deg: (90, 45, 0)))])",
    );
    let r = render_scene(&desc, &env, None, Run::new(4, 4, 4, 3));
    let texel = 2 + 9 * 4;
    for px in r.image.chunks_exact(4) {
        for b in 0..4 {
            let expect = f[b] * (1.0 + env.data[texel * 4 + b]);
            assert!((px[b] - expect).abs() < 1e-5, "{} vs {expect}", px[b]);
        }
    }
}

#[test]
fn flat_illumination_k_adds_the_papers_first_term() {
    // Analytic: a directional light straight down on a Lambertian floor, black environment:
    // L = ρ/π · k · cos 0 exactly (a delta light has no sampling noise).
    let env = env(3, 8, 4, |_, _, _| 0.0);
    let desc = scene(
        "(camera: (look_from: (0, 5, 0), look_at: (0, 0, 0), up: (0, 0, -1), vfov_deg: 10), \
         materials: {\"floor\": Diffuse(reflectance: Bands([0.2, 0.4, 0.6]))}, \
         objects: [(shape: Plane(size: 10), material: \"floor\")], \
         illumination: Some(Directional(direction: (0, -1, 0), k: 3.0)))",
    );
    let r = render_scene(&desc, &env, None, Run::new(4, 4, 2, 2));
    for px in r.image.chunks_exact(3) {
        for (b, rho) in [0.2f32, 0.4, 0.6].iter().enumerate() {
            let expect = rho / std::f32::consts::PI * 3.0;
            assert!((px[b] - expect).abs() < 1e-5, "{} vs {expect}", px[b]);
        }
    }
    // Ambient k lights reflected rays but the camera still sees the black background:
    // a diffuse sphere reads ρ·k (furnace argument), the background reads 0.
    let desc = sphere_scene(
        "Diffuse(reflectance: Flat(0.5))",
        "illumination: Some(Ambient(k: 2.0))",
    );
    let mut run = Run::new(16, 16, 16, 3);
    run.settings.strategy = Strategy::BsdfOnly;
    let r = render_scene(&desc, &env, None, run);
    for (p, m) in r.mask.iter().enumerate() {
        let v = r.image[p * 3];
        if *m == 0.0 {
            assert_eq!(v, 0.0);
        } else if *m == 1.0 {
            assert!((v - 1.0).abs() < 3e-3, "{v}");
        }
    }
}
