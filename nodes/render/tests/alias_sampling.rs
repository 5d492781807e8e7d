//! The alias-table environment sampler (`EnvironmentSampling::AliasTable`, issue 25) keeps the
//! estimator unbiased: renders whose value is known without it — the white furnace, and a
//! sky with a sun against BSDF sampling, which never draws from the environment's
//! distribution — agree with it as the inversion sampler's renders do.

mod common;

use common::{env, mats, render_scene, sphere_scene, Run};
use specgraph_render::distribution::EnvironmentSampling;
use specgraph_render::settings::Strategy;

const RHO: [f64; 6] = [0.2, 0.5, 0.8, 0.95, 0.35, 0.65];

fn object_mean(image: &[f32], mask: &[f32], n: usize) -> (Vec<f64>, usize) {
    let mut mean = vec![0.0f64; n];
    let mut count = 0;
    for (p, m) in mask.iter().enumerate() {
        if *m < 1.0 {
            continue;
        }
        count += 1;
        for b in 0..n {
            mean[b] += image[p * n + b] as f64;
        }
    }
    (
        mean.iter().map(|s| s / count.max(1) as f64).collect(),
        count,
    )
}

#[test]
fn white_furnace_with_alias_light_sampling_reflects_the_albedo() {
    // Analytic: a convex Lambertian object under L = 1 has radiance ρ in every direction;
    // light sampling alone makes every estimate go through the alias table.
    let env = env(6, 16, 8, |_, _, _| 1.0);
    let mats = mats(6, &[("grey", RHO.to_vec())]);
    let scene = sphere_scene("Diffuse(reflectance: Sample(\"grey\"))", "");
    for strategy in [Strategy::LightOnly, Strategy::Mis] {
        let mut run = Run::new(16, 16, 256, 4);
        run.settings.strategy = strategy;
        run.env_sampling = EnvironmentSampling::AliasTable;
        let r = render_scene(&scene, &env, Some(&mats), run);
        let (mean, count) = object_mean(&r.image, &r.mask, 6);
        assert!(count > 100, "the sphere should cover most of the image");
        for b in 0..6 {
            assert!(
                (mean[b] - RHO[b]).abs() < 0.015,
                "{strategy:?}: band {b} mean {} vs ρ = {}",
                mean[b],
                RHO[b]
            );
        }
    }
}

#[test]
fn a_sunlit_sphere_sampled_by_alias_table_matches_bsdf_sampling() {
    // A sky with a small bright sun (200× the rest over 2 of 32×16 texels) on a diffuse sphere:
    // BSDF sampling alone is an estimator that never reads the environment's distribution, so
    // its mean is the independent expectation. Light sampling by alias table must agree with
    // it within the noise, as light sampling by inversion does.
    let env = env(3, 32, 16, |x, y, b| {
        if (x == 9 || x == 10) && y == 4 {
            200.0
        } else {
            0.2 + 0.05 * b as f32 + 0.02 * y as f32
        }
    });
    let mats = mats(3, &[("grey", vec![0.4, 0.6, 0.8])]);
    let scene = sphere_scene("Diffuse(reflectance: Sample(\"grey\"))", "");
    let render = |strategy, sampling, spp| {
        let mut run = Run::new(24, 24, spp, 3);
        run.settings.strategy = strategy;
        run.env_sampling = sampling;
        let r = render_scene(&scene, &env, Some(&mats), run);
        object_mean(&r.image, &r.mask, 3).0
    };
    let reference = render(Strategy::BsdfOnly, EnvironmentSampling::Inversion, 2048);
    let alias = render(Strategy::LightOnly, EnvironmentSampling::AliasTable, 256);
    let inversion = render(Strategy::LightOnly, EnvironmentSampling::Inversion, 256);
    for b in 0..3 {
        let tol = 0.03 * reference[b];
        assert!(
            (alias[b] - reference[b]).abs() < tol,
            "band {b}: alias {} vs BSDF sampling {}",
            alias[b],
            reference[b]
        );
        assert!(
            (inversion[b] - reference[b]).abs() < tol,
            "band {b}: inversion {} vs BSDF sampling {}",
            inversion[b],
            reference[b]
        );
    }
}
