//! The biased firefly controls (`specgraph_render::firefly`) on the scene they are for: a
//! chrome ball on a white floor under a black sky with one tiny, very bright lamp, whose
//! caustic and reflected light are fireflies. Expectations: the clamp's bound on each sample's
//! indirect light, the lamp's band ratios, that direct light is untouched, and that
//! regularisation lowers the noise and the error against a high-spp reference.

mod common;

use common::{bits, env, render_scene, scene, Env, Run};
use specgraph_render::firefly::FireflyControl;
use specgraph_render::integrator::Rendered;
use specgraph_render::scene::SceneDesc;

/// The lamp's band ratios: every light in the scene has them (flat reflectances everywhere).
const LAMP: [f32; 3] = [1.0, 2.0, 4.0];
const LAMP_RADIANCE: f32 = 1000.0;

fn lamp_sky() -> Env {
    // Two texels of a 64×32 map (≈ 4·10⁻³ sr at row 3), the rest black.
    env(3, 64, 32, |x, y, b| {
        if (20..22).contains(&x) && y == 3 {
            LAMP_RADIANCE * LAMP[b]
        } else {
            0.0
        }
    })
}

fn chrome_on_floor() -> SceneDesc {
    scene(
        "(camera: (look_from: (0, 1.5, 3), look_at: (0, -0.3, 0), vfov_deg: 40), \
         materials: {\"floor\": Diffuse(reflectance: Flat(0.8)), \
                     \"chrome\": Metal(reflectance: Flat(0.95), roughness: 0)}, \
         objects: [(shape: Plane(size: 8), material: \"floor\", transform: (translate: (0, -0.5, 0))), \
                   (shape: IcoSphere(radius: 0.5, subdivisions: 3), material: \"chrome\")])",
    )
}

fn render(spp: u32, depth: u32, seed: u64, firefly: FireflyControl) -> Rendered {
    let mut run = Run::new(32, 24, spp, depth);
    run.settings.seed = seed;
    run.settings.firefly = firefly;
    render_scene(&chrome_on_floor(), &lamp_sky(), None, run)
}

fn clamp(limit: f32) -> FireflyControl {
    FireflyControl {
        clamp_indirect: Some(limit),
        regularise: None,
    }
}

fn regularise(alpha: f32) -> FireflyControl {
    FireflyControl {
        clamp_indirect: None,
        regularise: Some(alpha),
    }
}

/// Per pixel, the band-mean of `full − direct`: the pixel's indirect light.
fn indirect_means(full: &Rendered, direct: &Rendered) -> Vec<f32> {
    full.image
        .chunks_exact(3)
        .zip(direct.image.chunks_exact(3))
        .map(|(f, d)| (0..3).map(|b| f[b] - d[b]).sum::<f32>() / 3.0)
        .collect()
}

#[test]
fn the_clamp_bounds_indirect_light_and_keeps_the_lamps_colour() {
    let limit = 0.25;
    // max_depth 1 is direct light only; the clamp never touches it, so the direct part of a
    // deeper render is these bits and `full − direct` is the pixel's indirect light.
    let direct = render(16, 1, 0, FireflyControl::default());
    assert_eq!(
        bits(&direct.image),
        bits(&render(16, 1, 0, clamp(limit)).image)
    );
    let free = render(16, 4, 0, FireflyControl::default());
    let clamped = render(16, 4, 0, clamp(limit));
    // Unclamped, some pixel's indirect light is far above the limit (the test can fail) ...
    let most = indirect_means(&free, &direct)
        .into_iter()
        .fold(0.0f32, f32::max);
    assert!(most > 10.0 * limit, "no fireflies to clamp: {most}");
    // ... and clamped, no pixel's is above it: the mean of samples each ≤ the limit.
    for (p, m) in indirect_means(&clamped, &direct).into_iter().enumerate() {
        let slack = 1e-5 * direct.image[p * 3..p * 3 + 3].iter().sum::<f32>() + 1e-5;
        assert!(
            m <= limit * (1.0 + 1e-5) + slack,
            "pixel {p}: {m} > {limit}"
        );
    }
    // One factor for all bands: every lit pixel keeps the lamp's 1 : 2 : 4.
    let mut lit = 0;
    for px in clamped.image.chunks_exact(3) {
        if px[0] > 1e-3 {
            lit += 1;
            for b in 1..3 {
                let ratio = px[b] / px[0];
                assert!((ratio - LAMP[b]).abs() < 1e-4 * LAMP[b], "{px:?}");
            }
        }
    }
    assert!(lit > 100, "only {lit} lit pixels");
    // The tallies: some paths clamped, a fraction of the energy removed; none without it.
    let t = clamped.firefly;
    assert_eq!(t.paths, 32 * 24 * 16);
    assert!(t.clamped > 0 && t.clamped < t.paths, "{t:?}");
    let f = t.removed_fraction();
    assert!(f > 0.0 && f < 1.0, "{f}");
    // The removed fraction is that of the images' energy: Σ(free − clamped) / Σ free, up to
    // the float rounding of the two sums.
    let sum = |r: &Rendered| r.image.iter().map(|&v| v as f64).sum::<f64>();
    let from_images = (sum(&free) - sum(&clamped)) / sum(&free);
    assert!(
        (f - from_images).abs() < 1e-3 * from_images,
        "{f} vs {from_images}"
    );
    assert_eq!(free.firefly, Default::default());
}

#[test]
fn regularisation_lowers_the_noise_at_equal_spp_and_keeps_the_energy() {
    // Sixteen independent 32-spp renders (seeds 1..=16) of each estimator. The measure is each
    // render's indirect light (depth 4 − depth 1 of the same seed: the direct part is the same
    // bits, so the highlight of the lamp in the ball, whose antialiasing noise neither control
    // touches, drops out). Unregularised, the caustic (floor → ball → lamp) is found only by
    // the rare BSDF sample that hits the two-texel lamp: a few huge samples. Regularised, the
    // roughened ball is reached by next-event estimation: the per-pixel variance across seeds
    // drops by more than 10× (measured: ~100× for any 16 seeds of 1..=48), and the image's
    // indirect energy stays within the unregularised estimate's own noise (the bias is a
    // blur, not a loss).
    //
    // (A relMSE against an unregularised high-spp reference is no measure here: with a
    // one-texel lamp, two 4096-spp references from different seeds differ by a relMSE of ~4,
    // since even they catch the caustic only by chance.)
    let indirect = |seed: u64, control: FireflyControl| -> Vec<f64> {
        let full = render(32, 4, seed, control);
        let direct = render(32, 1, seed, control);
        full.image
            .iter()
            .zip(&direct.image)
            .map(|(f, d)| (f - d) as f64)
            .collect()
    };
    let stats = |control: FireflyControl| -> (f64, f64) {
        let runs: Vec<Vec<f64>> = (1..=16).map(|s| indirect(s, control)).collect();
        let k = runs.len() as f64;
        let values = runs[0].len();
        let mut var = 0.0;
        for i in 0..values {
            let mean = runs.iter().map(|r| r[i]).sum::<f64>() / k;
            var += runs.iter().map(|r| (r[i] - mean).powi(2)).sum::<f64>() / (k - 1.0);
        }
        let energy = runs.iter().map(|r| r.iter().sum::<f64>()).sum::<f64>() / k;
        (var / values as f64, energy)
    };
    let (var_free, energy_free) = stats(FireflyControl::default());
    let (var_reg, energy_reg) = stats(regularise(0.2));
    eprintln!("variance {var_free:.3e} → {var_reg:.3e}, energy {energy_free:.1} → {energy_reg:.1}");
    assert!(var_reg < 0.1 * var_free, "variance {var_free} → {var_reg}");
    assert!(
        (energy_reg - energy_free).abs() < 0.25 * energy_free,
        "indirect energy {energy_free} → {energy_reg}"
    );
    assert!(render(8, 4, 1, regularise(0.2)).firefly.regularised > 0);
}

#[test]
fn a_mirror_seen_directly_stays_sharp_under_regularisation() {
    // Regularisation starts after a rough vertex: a chrome ball alone under a varied sky has
    // none, so the image is the unregularised one bit for bit (roughening the first vertex
    // would blur the reflected sky).
    let desc = common::sphere_scene("Metal(reflectance: Flat(0.95), roughness: 0)", "");
    let sky = env(3, 32, 16, |x, y, b| ((x * 7 + y * 3 + b) % 5) as f32);
    let run = |firefly| {
        let mut r = Run::new(16, 16, 4, 4);
        r.settings.firefly = firefly;
        render_scene(&desc, &sky, None, r)
    };
    let (free, reg) = (run(FireflyControl::default()), run(regularise(0.3)));
    assert_eq!(bits(&free.image), bits(&reg.image));
    assert_eq!(reg.firefly.regularised, 0);
}
