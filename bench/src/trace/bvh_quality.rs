//! Issue 25's trade-off of the BVH build: render time of the standard scene through the tree
//! `very_fast_build` makes (the default since issue 25) against `medium_build` (the default
//! before it, "today's high-quality BVH"), 100k and 1M triangles, in paired jobs — medium,
//! very fast, medium, … — each started only when the machine is idle (`idle.rs`), the median
//! of the per-round ratios with their range; and each tree's build time, built uncached.
//!
//! `cargo run --release -p specgraph-bench -- trace-bvh-quality [--rounds K] [--max-busy %]`
//! (trace-peer's flags; default 8 rounds, others under 5 %).

use specgraph_render::bvh_build::BvhQuality;

use super::common::*;
use super::idle::{Dropped, Gate};
use super::stats::Spread;

/// The standard scene prepared with the knot's tree rebuilt (uncached) at `quality`, and the
/// build's wall time.
fn scene_at(tris: u64, quality: BvhQuality) -> (specgraph_render::integrator::PreparedScene, f64) {
    let mut scene = standard_prepared(6, tris, W, H);
    let (geometry, build_s) = knot_geometry_uncached(tris, quality);
    scene.geometry = geometry;
    (scene, build_s)
}

pub fn run_bvh_quality(args: &[String]) {
    let opts = match super::options::PeerOptions::from_args(args) {
        Ok(o) => o,
        Err(e) => {
            println!("trace-bvh-quality: {e}");
            return;
        }
    };
    let rounds = opts.rounds;
    println!(
        "== trace: BVH quality (render time, very_fast_build ÷ medium_build; {W}×{H}, {SPP} spp, depth {DEPTH}, {} threads) ==",
        rayon::current_num_threads()
    );
    let gate = Gate::new(opts.max_busy, opts.idle_timeout);
    let settings = RenderSettings::uniform(W, H, SPP, DEPTH, 0);
    for tris in [100_000u64, 1_000_000] {
        let (medium, build_medium) = scene_at(tris, BvhQuality::Medium);
        let (fast, build_fast) = scene_at(tris, BvhQuality::VeryFast);
        let timed = |scene: &specgraph_render::integrator::PreparedScene| {
            let t = Instant::now();
            let r = render(scene, settings, &|| false).unwrap_or_else(|| panic!("cancelled"));
            (r, t.elapsed().as_secs_f64())
        };
        let (mut ratios, mut dropped, mut same_bits) = (Vec::new(), Dropped::default(), true);
        for round in 0..rounds {
            let a = gate.job(|| timed(&medium));
            let b = gate.job(|| timed(&fast));
            match (a, b) {
                (Ok(((ra, ta), _)), Ok(((rb, tb), _))) => {
                    same_bits &= ra.image == rb.image;
                    ratios.push(tb / ta);
                    println!(
                        "  {tris} triangles, round {round}: medium {ta:.3} s, very fast {tb:.3} s"
                    );
                }
                (Err(why), _) | (_, Err(why)) => dropped.add(why, &format!("round {round}")),
            }
        }
        match Spread::of(&ratios) {
            Some(s) => println!(
                "{tris} triangles: render time very_fast ÷ medium = {:.3} (range {:.3}–{:.3}, {} rounds, {} disturbed, {} not idle; bound ≤ 1.05); same image bits: {same_bits}; build {build_fast:.3} s vs {build_medium:.3} s",
                s.median, s.min, s.max, ratios.len(), dropped.disturbed, dropped.not_idle
            ),
            None => println!("{tris} triangles: no round counted (the machine was never idle)"),
        }
    }
}
