//! The denoiser's features (`Rendered::albedo`, `Rendered::normal`), each against a value known
//! without rendering: a diffuse plane's reflectance, the analytic normal of a sphere, and the
//! documented background values.

mod common;

use common::{env, render_scene, scene, sphere_scene, Run};
use glam::Vec3;
use specgraph_render::integrator::BACKGROUND_ALBEDO;

#[test]
fn a_diffuse_planes_albedo_is_its_reflectance_under_any_environment() {
    // Looking straight down at a Lambertian plane that fills the view: every sample's first hit
    // is the plane, so the albedo is ρ in every band whatever lights it (two unlike skies).
    let rho = [0.2f32, 0.5, 0.8, 0.95];
    let desc = scene(
        "(camera: (look_from: (0, 5, 0), look_at: (0, 0, 0), up: (0, 0, -1), vfov_deg: 10), \
         materials: {\"floor\": Diffuse(reflectance: Bands([0.2, 0.5, 0.8, 0.95]))}, \
         objects: [(shape: Plane(size: 10), material: \"floor\")])",
    );
    for sky in [
        env(4, 16, 8, |x, y, b| 0.1 + (x * 3 + y * 5 + b) as f32 % 7.0),
        env(4, 16, 8, |_, y, _| if y < 2 { 50.0 } else { 0.0 }),
    ] {
        let r = render_scene(&desc, &sky, None, Run::new(8, 8, 4, 3));
        assert!(r.mask.iter().all(|&m| m == 1.0));
        for px in r.albedo.chunks_exact(4) {
            for b in 0..4 {
                assert!((px[b] - rho[b]).abs() <= 1e-6, "{px:?} vs {rho:?}");
            }
        }
        // The plane's normal is +Y everywhere.
        for n in r.normal.chunks_exact(3) {
            assert!((Vec3::from_slice(n) - Vec3::Y).length() < 1e-6, "{n:?}");
        }
    }
}

#[test]
fn a_spheres_normal_is_the_analytic_normal_of_the_hit_point() {
    // Camera at (0, 0, 4) looking at the unit sphere, up +Y, vfov 30° (common::SPHERE_CAMERA):
    // pixel centre (x + ½, y + ½) looks along (sx, sy, −1) with sx = (2(x + ½)/W − 1)·t·W/H,
    // sy = (1 − 2(y + ½)/H)·t, t = tan 15°. The ray meets |p| = 1 at the nearer root of
    // |o + s·d|² = 1, and the normal there is p itself. A pixel's normal is the mean over its
    // jittered samples: to first order the centre's, so pixels well inside the disc (every
    // sample a hit, the normal facing the camera by more than 60°) agree within 0.02.
    let (w, h) = (32usize, 24usize);
    let desc = sphere_scene("Diffuse(reflectance: Flat(0.5))", "");
    let sky = env(3, 16, 8, |_, _, _| 1.0);
    let r = render_scene(&desc, &sky, None, Run::new(w as u32, h as u32, 16, 2));
    let t = 15f32.to_radians().tan();
    let o = Vec3::new(0.0, 0.0, 4.0);
    let mut checked = 0;
    for y in 0..h {
        for x in 0..w {
            let p = y * w + x;
            let sx = (2.0 * (x as f32 + 0.5) / w as f32 - 1.0) * t * w as f32 / h as f32;
            let sy = (1.0 - 2.0 * (y as f32 + 0.5) / h as f32) * t;
            let d = Vec3::new(sx, sy, -1.0).normalize();
            let b = o.dot(d);
            let disc = b * b - (o.dot(o) - 1.0);
            let got = Vec3::from_slice(&r.normal[p * 3..p * 3 + 3]);
            if disc <= 0.0 {
                if r.mask[p] == 0.0 {
                    assert_eq!(got, Vec3::ZERO, "background pixel ({x}, {y})");
                }
                continue;
            }
            let want = o + d * (-b - disc.sqrt());
            if r.mask[p] < 1.0 || want.z < 0.5 {
                continue;
            }
            checked += 1;
            assert!(
                (got - want).length() < 0.02,
                "pixel ({x}, {y}): {got} vs analytic {want}"
            );
        }
    }
    assert!(checked > 100, "only {checked} pixels inside the disc");
}

#[test]
fn background_pixels_have_the_documented_albedo_and_no_normal() {
    // Nothing in view: every camera ray escapes.
    let desc = scene(
        "(camera: (look_from: (0, 0, 4), look_at: (0, 0, 0), vfov_deg: 10), \
         objects: [(shape: Plane(size: 1), transform: (translate: (0, 0, 8)))])",
    );
    let sky = env(5, 16, 8, |x, _, b| (x + b) as f32);
    let r = render_scene(&desc, &sky, None, Run::new(4, 4, 2, 2));
    assert!(r.mask.iter().all(|&m| m == 0.0));
    assert!(r.albedo.iter().all(|&a| a == BACKGROUND_ALBEDO));
    assert_eq!(r.albedo.len(), 4 * 4 * 5);
    assert!(r.normal.iter().all(|&n| n == 0.0));
}
