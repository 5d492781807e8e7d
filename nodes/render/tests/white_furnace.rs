//! White furnace tests (pbrt-v4's manner): a convex object under a uniform environment L = 1,
//! whose every pixel has a value known without the path tracer.

mod common;

use common::{env, mats, render_on, render_scene, sphere_scene, Run};
use glam::Vec3;
use specgraph_render::bands::Bands;
use specgraph_render::bsdf::{fresnel_dielectric, Bsdf, DELTA_ALPHA};
use specgraph_render::camera::PinholeCamera;
use specgraph_render::scene::CameraDesc;
use specgraph_render::settings::Strategy;

const RHO: [f64; 6] = [0.2, 0.5, 0.8, 0.95, 0.35, 0.65];

#[test]
fn white_furnace_diffuse_sphere_reflects_its_albedo() {
    // Analytic: under a uniform environment L = 1, a convex Lambertian object of albedo ρ
    // has outgoing radiance ∫ ρ/π cos dω = ρ in every direction (the white furnace test).
    let env = env(6, 16, 8, |_, _, _| 1.0);
    let mats = mats(6, &[("grey", RHO.to_vec())]);
    // BSDF sampling alone is a zero-variance estimator here: every path carries exactly ρ.
    let scene = sphere_scene("Diffuse(reflectance: Sample(\"grey\"))", "");
    for (strategy, spp, tol_pixel, tol_mean) in [
        (Strategy::BsdfOnly, 16, 2e-3, 1e-3),
        (Strategy::Mis, 256, 0.08, 0.01),
        (Strategy::LightOnly, 256, 0.12, 0.015),
    ] {
        let mut run = Run::new(16, 16, spp, 4);
        run.settings.strategy = strategy;
        let r = render_scene(&scene, &env, Some(&mats), run);
        let mut mean = [0.0f64; 6];
        let mut count = 0;
        for (p, m) in r.mask.iter().enumerate() {
            if *m < 1.0 {
                continue;
            }
            count += 1;
            for b in 0..6 {
                let v = r.image[p * 6 + b] as f64;
                mean[b] += v;
                assert!(
                    (v - RHO[b]).abs() < tol_pixel * RHO[b].max(0.5) * 2.0,
                    "{strategy:?}: pixel {p} band {b}: {v} vs ρ = {}",
                    RHO[b]
                );
            }
        }
        assert!(count > 100, "the sphere should cover most of the image");
        for b in 0..6 {
            let m = mean[b] / count as f64;
            assert!(
                (m - RHO[b]).abs() < tol_mean,
                "{strategy:?}: band {b} mean {m} vs {}",
                RHO[b]
            );
        }
    }
}

/// The model's directional albedo ∫ f cos dωi at cos θo = `mu`, by quadrature (an
/// integrator independent of the path tracer's sampling, MIS and BVH).
fn paint_albedo(alpha: f32, mu: f32) -> f64 {
    let m: Bsdf<4> = Bsdf::GlossyPaint {
        rho: Bands::flat(1.0, 3),
        rho_mean: 1.0,
        alpha,
        eta: 1.5,
    };
    let wo = Vec3::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
    let (nt, np) = (128, 256);
    let mut s = 0.0f64;
    for i in 0..nt {
        let th = (i as f32 + 0.5) / nt as f32 * std::f32::consts::FRAC_PI_2;
        for j in 0..np {
            let ph = (j as f32 + 0.5) / np as f32 * std::f32::consts::TAU;
            let wi = Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
            s += m.eval(wo, wi, 3).0 .0[0] as f64 * th.sin() as f64;
        }
    }
    let mut a = s * (std::f64::consts::FRAC_PI_2 / nt as f64) * (std::f64::consts::TAU / np as f64);
    if alpha < DELTA_ALPHA {
        a += fresnel_dielectric(mu, 1.5) as f64;
    }
    a
}

#[test]
fn white_furnace_glossy_paint_never_exceeds_one_and_matches_its_model() {
    // Under L = 1, each pixel of a convex object equals the BSDF's directional albedo at
    // that pixel's view angle. The reference is quadrature of the model (above) at the
    // pixel centre's cos θo, from an analytic ray–sphere intersection.
    let env = env(3, 16, 8, |_, _, _| 1.0);
    for alpha in [0.0f32, 0.3] {
        let scene = sphere_scene(
            &format!("GlossyPaint(reflectance: Flat(1.0), roughness: {alpha}, ior: 1.5)"),
            "",
        );
        let r = render_scene(&scene, &env, None, Run::new(16, 16, 256, 6));
        let cam = PinholeCamera::new(
            &CameraDesc {
                look_from: [0.0, 0.0, 4.0],
                look_at: [0.0; 3],
                up: [0.0, 1.0, 0.0],
                vfov_deg: 30.0,
            },
            16,
            16,
        );
        let (mut sum_r, mut sum_e, mut count) = (0.0, 0.0, 0);
        for y in 0..16 {
            for x in 0..16 {
                let p = y * 16 + x;
                let (o, d) = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
                // |o + t d| = 1: t² + 2 (o·d) t + |o|² − 1 = 0.
                let b = o.dot(d);
                let disc = b * b - (o.length_squared() - 1.0);
                if r.mask[p] < 1.0 || disc <= 0.0 {
                    continue;
                }
                let hit = o + d * (-b - disc.sqrt());
                let mu = -d.dot(hit.normalize());
                if mu < 0.3 {
                    continue; // near the silhouette the pixel spans too many angles
                }
                let expect = paint_albedo(alpha, mu);
                assert!(expect <= 1.0);
                for c in 0..3 {
                    let v = r.image[p * 3 + c] as f64;
                    assert!(v <= 1.0 + 0.05, "α {alpha}: pixel {p} = {v} > 1");
                    assert!(
                        (v - expect).abs() < 0.06,
                        "α {alpha}: pixel {p}: {v} vs {expect}"
                    );
                    sum_r += v;
                    sum_e += expect;
                }
                count += 1;
            }
        }
        assert!(count > 80);
        let rel = (sum_r - sum_e).abs() / sum_e;
        assert!(
            rel < 0.01,
            "α {alpha}: mean {} vs model {}",
            sum_r / (3 * count) as f64,
            sum_e / (3 * count) as f64
        );
    }
}

#[test]
fn a_zero_variance_pixel_stops_at_min_spp() {
    // Analytic: in the white furnace, BSDF sampling of a Lambertian sphere returns exactly
    // ρ on every path, and a miss sees exactly L = 1: every pixel's sample variance is 0,
    // so every pixel stops at its first test, min_spp, with the exact value.
    let env = env(6, 16, 8, |_, _, _| 1.0);
    let mats = mats(6, &[("grey", RHO.to_vec())]);
    let scene = sphere_scene("Diffuse(reflectance: Sample(\"grey\"))", "");
    let mut run = Run::new(16, 16, 256, 4);
    run.settings.strategy = Strategy::BsdfOnly;
    run.settings.noise_threshold = 0.01;
    run.settings.min_spp = 24;
    let r = render_on(2, &scene, &env, Some(&mats), run);
    // Pixels wholly on the sphere or wholly on the sky; an edge pixel mixes ρ and 1, has a
    // real variance and keeps sampling.
    let mut pure = 0;
    for (p, m) in r.mask.iter().enumerate() {
        if *m == 1.0 || *m == 0.0 {
            pure += 1;
            assert_eq!(r.spp[p], 24, "pixel {p} (coverage {m})");
        }
        if *m == 1.0 {
            for (b, rho) in RHO.iter().enumerate() {
                let v = r.image[p * 6 + b] as f64;
                assert!((v - rho).abs() < 2e-3, "pixel {p} band {b}: {v}");
            }
        }
    }
    assert!(pure > 200, "{pure} pure pixels");
    assert!(
        r.spp.iter().any(|&s| s > 24),
        "edge pixels should sample on"
    );
    let mean = r.spp.iter().map(|&s| s as f64).sum::<f64>() / r.spp.len() as f64;
    assert!(mean > 24.0 && mean < 256.0, "{mean}");
}

#[test]
fn full_spectral_band_counts_render() {
    // N = L = 81 (the full-spectral reference) goes through the 128-lane path; with a
    // flat environment of 1 and BSDF sampling a Lambertian sphere reads ρ in every band
    // (the furnace argument above).
    let n = 81;
    let env = env(n, 8, 4, |_, _, _| 1.0);
    let rho: Vec<f64> = (0..n).map(|b| 0.1 + 0.8 * b as f64 / 80.0).collect();
    let mats = mats(n, &[("ramp", rho.clone())]);
    let scene = sphere_scene("Diffuse(reflectance: Sample(\"ramp\"))", "");
    let mut run = Run::new(8, 8, 4, 2);
    run.settings.strategy = Strategy::BsdfOnly;
    let r = render_scene(&scene, &env, Some(&mats), run);
    assert_eq!(r.image.len(), 8 * 8 * n);
    let p = r
        .mask
        .iter()
        .position(|&m| m == 1.0)
        .expect("a covered pixel");
    for (v, r) in r.image[p * n..(p + 1) * n].iter().zip(&rho) {
        assert!((*v as f64 - r).abs() < 2e-3, "{v} vs {r}");
    }
}
