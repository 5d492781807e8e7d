//! Wall time of the BVH build of the standard knot (100k and 1M triangles) at each obvhs
//! preset, always built (the process's BVH cache bypassed), presets alternated in each of
//! ROUNDS rounds (default 5); prints the median and range per preset and size, and the ratio
//! to `medium_build`, the default before issue 25.
//!
//!   cargo run --release -p specgraph-render --example bvh_build_time [ROUNDS]

use std::time::Instant;

use specgraph_render::accel::SceneGeometry;
use specgraph_render::bvh_build::{BvhLayout, BvhQuality};
use specgraph_render::standard_scene::knot;

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(5);
    for tris in [100_000u64, 1_000_000] {
        let mesh = knot(tris).build().expect("the knot builds");
        let meshes = [(mesh, 0u32)];
        let mut times = vec![Vec::new(); BvhQuality::ALL.len()];
        for _ in 0..rounds {
            for (q, t) in BvhQuality::ALL.iter().zip(times.iter_mut()) {
                let t0 = Instant::now();
                let g = SceneGeometry::build_uncached(&meshes, BvhLayout::Cwbvh, *q);
                t.push(t0.elapsed().as_secs_f64());
                std::hint::black_box(&g);
            }
        }
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let medium = median(&mut times[0].clone());
        for (q, t) in BvhQuality::ALL.iter().zip(times.iter_mut()) {
            let m = median(t);
            println!(
                "{tris:>8} triangles, {q:?}: median {m:.3} s (range {:.3}–{:.3} s, {rounds} rounds), {:.2}× medium_build",
                t[0],
                t[t.len() - 1],
                m / medium
            );
        }
    }
}
