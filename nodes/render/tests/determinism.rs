//! design.md §3.2: the same inputs give the same bits whatever the thread count, with adaptive
//! sampling too; and a time-budgeted render is, bit for bit, the budget-free render of the
//! passes it completed. The references are other renders of this crate (round trips).

mod common;

use common::{bits, render_on, Env, Mats, Run};
use specgraph_render::firefly::FireflyControl;
use specgraph_render::integrator::Rendered;
use specgraph_render::scene::{Reflectance, SceneDesc};
use specgraph_render::standard_scene::{
    standard_scene_with, synthetic_environment, synthetic_paint,
};

fn inputs() -> (SceneDesc, Env, Mats) {
    let desc = standard_scene_with(20_000, Reflectance::Sample("paint".into()));
    let env = Env {
        width: 64,
        height: 32,
        bands: 6,
        data: synthetic_environment(6, 64, 32),
    };
    let mats = Mats {
        names: vec!["paint".into()],
        values: synthetic_paint(6),
        bands: 6,
    };
    (desc, env, mats)
}

/// The small standard render of these tests: 40×30, depth 8, `spp`, changed by `extra`.
fn small(spp: u32, extra: impl FnOnce(&mut Run)) -> Run {
    let mut run = Run::new(40, 30, spp, 8);
    extra(&mut run);
    run
}

fn on(threads: usize, run: Run) -> Rendered {
    let (desc, env, mats) = inputs();
    render_on(threads, &desc, &env, Some(&mats), run)
}

#[test]
fn image_is_bit_identical_for_one_and_two_threads() {
    let (a, b) = (on(1, small(8, |_| ())), on(2, small(8, |_| ())));
    assert_eq!(bits(&a.image), bits(&b.image));
    assert_eq!(bits(&a.mask), bits(&b.mask));
    assert!(a.mask.iter().any(|&m| m > 0.0), "the knot must be in view");
}

#[test]
fn firefly_controls_and_features_are_bit_identical_for_one_and_two_threads() {
    // Both biased controls on (the knot's paint has a glossy coat for regularisation to
    // roughen), adaptive too: image, features and tallies repeat on any pool.
    let run = small(16, |r| {
        r.settings.firefly = FireflyControl {
            clamp_indirect: Some(0.05),
            regularise: Some(0.3),
        };
        r.settings.noise_threshold = 0.05;
        r.settings.min_spp = 8;
    });
    let (a, b) = (on(1, run), on(2, run));
    assert_eq!(bits(&a.image), bits(&b.image));
    assert_eq!(bits(&a.albedo), bits(&b.albedo));
    assert_eq!(bits(&a.normal), bits(&b.normal));
    assert_eq!(a.spp, b.spp);
    assert_eq!(a.firefly, b.firefly);
    assert!(
        a.firefly.clamped > 0 && a.firefly.regularised > 0,
        "{:?}",
        a.firefly
    );
    // The default render's features repeat too.
    let (c, d) = (on(1, small(4, |_| ())), on(2, small(4, |_| ())));
    assert_eq!(bits(&c.albedo), bits(&d.albedo));
    assert_eq!(bits(&c.normal), bits(&d.normal));
}

#[test]
fn adaptive_image_is_bit_identical_for_one_and_two_threads() {
    // Each pixel's stop depends only on its own samples, so the image and the spp map repeat
    // bit for bit on any pool.
    let run = small(64, |r| r.settings.noise_threshold = 0.05);
    let (a, b) = (on(1, run), on(2, run));
    assert_eq!(bits(&a.image), bits(&b.image));
    assert_eq!(bits(&a.mask), bits(&b.mask));
    assert_eq!(a.spp, b.spp);
    // And it is adaptive: some pixels stopped early, some took every sample.
    assert!(a.spp.iter().any(|&s| s < 64), "no pixel stopped early");
    assert!(a.spp.contains(&64), "every pixel stopped early");
    assert!(a.spp.iter().all(|&s| (16..=64).contains(&s)));
}

#[test]
fn a_budgeted_image_is_the_budget_free_image_of_its_passes() {
    // The time budget's guarantee: whatever the number of passes that fit, the image is
    // bit for bit the budget-free render at spp = passes × 8 (cut at `spp`).
    // A budget no pass can exceed: all 3 passes of 24 spp.
    let a = on(2, small(24, |r| r.settings.time_budget_s = 1e6));
    assert_eq!(a.passes, 3);
    let u = on(1, small(24, |_| ()));
    assert_eq!(bits(&a.image), bits(&u.image));
    assert_eq!(bits(&a.mask), bits(&u.mask));
    assert!(a.spp.iter().all(|&s| s == 24));
    // A budget every pass exceeds: exactly one pass, the 8-spp image.
    let b = on(2, small(24, |r| r.settings.time_budget_s = 1e-9));
    assert_eq!(b.passes, 1);
    let u8 = on(1, small(8, |_| ()));
    assert_eq!(bits(&b.image), bits(&u8.image));
    assert!(b.spp.iter().all(|&s| s == 8));
    // Adaptive with a budget: still the same bits on one and two threads.
    let both = small(64, |r| {
        r.settings.noise_threshold = 0.05;
        r.settings.time_budget_s = 1e6;
    });
    let (c1, c2) = (on(1, both), on(2, both));
    assert_eq!(bits(&c1.image), bits(&c2.image));
    assert_eq!(c1.spp, c2.spp);
    // ... and equal to the same adaptive render without a budget (passes do not move stops).
    let c0 = on(2, small(64, |r| r.settings.noise_threshold = 0.05));
    assert_eq!(bits(&c1.image), bits(&c0.image));
    assert_eq!(c1.spp, c0.spp);
}
