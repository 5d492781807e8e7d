//! Unbiasedness of each estimator (Veach 1997): light-only, BSDF-only and their MIS
//! combination estimate the same integral, so their images agree to within Monte Carlo noise,
//! measured here by two independent MIS renders.

mod common;

use common::{env, render_scene, scene, Run};
use specgraph_render::settings::Strategy;

#[test]
fn env_sampling_and_bsdf_sampling_converge_to_the_mis_image() {
    // A smooth, non-uniform sky: every strategy converges quickly, none is favoured.
    let env = env(3, 32, 16, |x, y, b| {
        let th = std::f32::consts::PI * (y as f32 + 0.5) / 16.0;
        let ph = std::f32::consts::TAU * (x as f32 + 0.5) / 32.0;
        (0.6 + 0.5 * th.cos() + 0.3 * th.sin() * ph.sin()) * (1.0 + 0.2 * b as f32)
    });
    let desc = scene(
        "(camera: (look_from: (0, 0.5, 5), look_at: (0, 0, 0), vfov_deg: 40), \
         materials: {\"d\": Diffuse(reflectance: Flat(0.6)), \
                     \"g\": GlossyPaint(reflectance: Bands([0.7, 0.3, 0.1]), roughness: 0.25), \
                     \"m\": Metal(reflectance: Flat(0.9), roughness: 0.35)}, \
         objects: [(shape: IcoSphere(radius: 0.8, subdivisions: 4), material: \"d\", transform: (translate: (-1.2, 0, 0))), \
                   (shape: IcoSphere(radius: 0.8, subdivisions: 4), material: \"g\", transform: (translate: (0.6, 0, 0))), \
                   (shape: Plane(size: 6), material: \"m\", transform: (translate: (0, -0.8, 0)))])",
    );
    let render = |strategy: Strategy, seed: u64| {
        let mut run = Run::new(24, 16, 512, 3);
        run.settings.seed = seed;
        run.settings.strategy = strategy;
        render_scene(&desc, &env, None, run).image
    };
    let mis = render(Strategy::Mis, 1);
    let mis2 = render(Strategy::Mis, 2);
    let light = render(Strategy::LightOnly, 3);
    let bsdf = render(Strategy::BsdfOnly, 4);
    let mean = |img: &[f32]| img.iter().map(|&v| v as f64).sum::<f64>() / img.len() as f64;
    // The spread between two independent MIS renders measures the per-pixel noise scale.
    let noise = mis
        .iter()
        .zip(mis2.iter())
        .map(|(a, b)| ((a - b) as f64).powi(2))
        .sum::<f64>()
        / mis.len() as f64;
    let noise = (noise / 2.0).sqrt();
    for (name, img) in [("light-only", &light), ("bsdf-only", &bsdf)] {
        let (a, b) = (mean(img), mean(&mis));
        assert!((a - b).abs() / b < 0.005, "{name}: mean {a} vs MIS {b}");
        let mut rms = 0.0f64;
        for (p, (x, y)) in img.iter().zip(mis.iter()).enumerate() {
            let d = (*x - *y) as f64;
            rms += d * d;
            assert!(
                d.abs() < 0.25 * y.max(0.5) as f64,
                "{name}: value {p}: {x} vs MIS {y}"
            );
        }
        let rms = (rms / img.len() as f64).sqrt();
        // The one-strategy estimators are noisier than MIS, but not wildly: a bias would
        // show as an RMS difference far above the noise scale.
        assert!(
            rms < 8.0 * noise + 1e-3,
            "{name}: rms diff {rms} vs MIS noise {noise}"
        );
    }
}
