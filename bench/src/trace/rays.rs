//! The fraction-of-the-limit figure (issue 25): closest-hit and any-hit rays per second of our
//! traversal (`specgraph_render::accel::SceneGeometry`) against Embree 4 (PyPI `embreex`,
//! `bench/embree_worker.py`) on the same mesh and the same rays, in paired alternating jobs
//! gated on an idle machine like the renders. Two ray sets: incoherent (origins uniform in the
//! knot's bounding box grown by 20 %, directions uniform on the sphere) and camera rays (the
//! standard scene's pinhole camera, one ray through each pixel centre). `embreex` traces one
//! ray at a time holding the GIL, so Embree runs as one worker process per thread, each with
//! its slice of the rays; its time is the slowest worker's. Ours: the rays in chunks on a
//! rayon pool of as many threads. Our closest hit also resolves the hit for shading (point,
//! normals), which Embree's query does not do for the caller: if anything, that is against us.

use glam::Vec3;
use rayon::prelude::*;
use rayon::ThreadPool;

use specgraph_render::accel::SceneGeometry;
use specgraph_render::camera::PinholeCamera;
use specgraph_render::mesh::TriangleMesh;

use super::common::*;
use super::idle::*;
use super::options::PeerOptions;
use super::stats::{show, Spread};
use super::worker::*;

/// A ray: origin xyz, direction xyz (what the raw file holds, little-endian f32).
type Ray6 = [f32; 6];

/// splitmix64: a fixed, dependency-free stream, so every run traces the same rays.
fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

fn incoherent_rays(mesh: &TriangleMesh, n: usize, seed: u64) -> Vec<Ray6> {
    let (lo, hi) = mesh.positions.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(a, b), p| (a.min(*p), b.max(*p)),
    );
    let (c, half) = ((lo + hi) * 0.5, (hi - lo) * 0.6);
    let mut s = seed;
    (0..n)
        .map(|_| {
            let mut u = || splitmix(&mut s) as f32;
            let o = c + half * Vec3::new(2.0 * u() - 1.0, 2.0 * u() - 1.0, 2.0 * u() - 1.0);
            // Uniform on the sphere: z uniform in [−1, 1], φ uniform.
            let (z, phi) = (2.0 * u() - 1.0, std::f32::consts::TAU * u());
            let r = (1.0 - z * z).max(0.0).sqrt();
            [o.x, o.y, o.z, r * phi.cos(), r * phi.sin(), z]
        })
        .collect()
}

fn camera_rays(desc: &SceneDesc, w: u32, h: u32) -> Vec<Ray6> {
    let cam = PinholeCamera::new(&desc.camera, w, h);
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            let (o, d) = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
            [o.x, o.y, o.z, d.x, d.y, d.z]
        })
        .collect()
}

fn write_raw(path: &Path, values: impl Iterator<Item = [u8; 4]>) -> Result<(), String> {
    let bytes: Vec<u8> = values.flatten().collect();
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes)
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|e| format!("{}: {e}", path.display()))
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Query {
    Closest,
    Any,
}

impl Query {
    fn embree(self) -> &'static str {
        match self {
            Query::Closest => "INTERSECT",
            Query::Any => "OCCLUDED",
        }
    }
    fn word(self) -> &'static str {
        match self {
            Query::Closest => "closest hit",
            Query::Any => "any hit",
        }
    }
}

/// Our hits among `rays` (closest-hit or any-hit queries, t in [0, ∞)).
fn our_hits(geo: &SceneGeometry, rays: &[Ray6], q: Query) -> usize {
    rays.par_chunks(4096)
        .map(|c| {
            c.iter()
                .filter(|r| {
                    let (o, d) = (Vec3::new(r[0], r[1], r[2]), Vec3::new(r[3], r[4], r[5]));
                    match q {
                        Query::Closest => geo.intersect(o, d).is_some(),
                        Query::Any => !geo.unoccluded(o, d, f32::INFINITY),
                    }
                })
                .count()
        })
        .sum()
}

struct RaySet {
    name: &'static str,
    what: String,
    rays: Vec<Ray6>,
}

/// Rounds per ray set and query: (ours ÷ Embree per round, our hits, Embree's hits).
struct Tally {
    ratio: Vec<f64>,
    hits: Option<(usize, usize)>,
    dropped: Dropped,
}

/// The Embree workers, one per thread, each holding its slice of every ray set.
struct Embree {
    workers: Vec<Worker>,
}

impl Embree {
    fn trace(&mut self, set: &str, q: Query) -> Result<(f64, usize), String> {
        for w in &mut self.workers {
            w.send(&serde_json::json!({"cmd": "trace", "name": set, "query": q.embree()}))?;
        }
        let (mut secs, mut hits) = (0.0f64, 0usize);
        for w in &mut self.workers {
            let r = w.recv()?;
            secs = secs.max(num(&r, "secs")?);
            hits += num(&r, "hits")? as usize;
        }
        Ok((secs, hits))
    }
}

/// Ray counts: incoherent rays, camera side (the 2M and 512²).
pub(super) fn ray_counts(quick: bool) -> (usize, u32) {
    if quick {
        (20_000, 64)
    } else {
        (2_000_000, 512)
    }
}

/// Seconds the rounds should take on an idle machine: 8 jobs a round, each waiting ≥ 1 s for
/// idleness, at ~2 Mrays/s per thread for both.
pub(super) fn estimate_s(opts: &PeerOptions) -> f64 {
    let (n, side) = ray_counts(opts.quick);
    let rays = (n + (side * side) as usize) as f64;
    opts.rounds as f64 * (8.0 + 4.0 * rays / (2e6 * opts.threads as f64))
}

/// The README rows (markdown) of the traversal figure, or why it could not run.
pub(super) fn run(
    opts: &PeerOptions,
    gate: &mut Gate,
    pool: &ThreadPool,
    desc: &SceneDesc,
    mesh: &TriangleMesh,
    dir: &Path,
) -> Result<String, String> {
    let (n, side) = ray_counts(opts.quick);
    let sets = [
        RaySet {
            name: "incoherent",
            what: format!(
                "{n} incoherent rays (origins in the knot's box × 1.2, uniform directions)"
            ),
            rays: incoherent_rays(mesh, n, 25),
        },
        RaySet {
            name: "camera",
            what: format!("{side}² camera rays (the standard scene's camera, pixel centres)"),
            rays: camera_rays(desc, side, side),
        },
    ];
    let t = Instant::now();
    let geo = SceneGeometry::build(&[(mesh.clone(), 0)], BvhLayout::Cwbvh);
    let our_build = t.elapsed().as_secs_f64();
    let (vpath, ipath) = (
        dir.join("embree_vertices.f32"),
        dir.join("embree_indices.u32"),
    );
    write_raw(
        &vpath,
        mesh.positions
            .iter()
            .flat_map(|p| p.to_array())
            .map(f32::to_le_bytes),
    )?;
    write_raw(
        &ipath,
        mesh.indices.iter().flatten().map(|i| i.to_le_bytes()),
    )?;
    let mut embree = Embree {
        workers: Vec::new(),
    };
    for _ in 0..opts.threads {
        let w = Worker::start("embree_worker.py")?;
        gate.adopt(w.pid());
        embree.workers.push(w);
    }
    let mut build = 0.0f64;
    let mut version = String::new();
    for w in &mut embree.workers {
        let r = w.call(serde_json::json!({"cmd": "load", "vertices": vpath, "indices": ipath}))?;
        build = build.max(num(&r, "build_s")?);
        version = r
            .get("embree")
            .and_then(|v| v.as_str())
            .unwrap_or("?")
            .to_string();
    }
    for set in &sets {
        let path = dir.join(format!("rays_{}.f32", set.name));
        write_raw(&path, set.rays.iter().flatten().map(|v| v.to_le_bytes()))?;
        let per = set.rays.len().div_ceil(opts.threads);
        for (i, w) in embree.workers.iter_mut().enumerate() {
            let start = (i * per).min(set.rays.len());
            let count = per.min(set.rays.len() - start);
            w.call(serde_json::json!({"cmd": "rays", "name": set.name, "path": path, "start": start, "count": count}))?;
        }
    }
    println!(
        "traversal vs Embree 4 (embreex {version}, {} worker processes; {} triangles): BVH build ours {our_build:.2} s, Embree {build:.3} s (not compared: obvhs's build is issue 25's other part)",
        opts.threads,
        geo.triangle_count()
    );
    let queries = [Query::Closest, Query::Any];
    let mut tallies: Vec<Tally> = (0..sets.len() * queries.len())
        .map(|_| Tally {
            ratio: Vec::new(),
            hits: None,
            dropped: Dropped::default(),
        })
        .collect();
    for r in 0..opts.rounds {
        for (si, set) in sets.iter().enumerate() {
            for (qi, &q) in queries.iter().enumerate() {
                let tally = &mut tallies[si * queries.len() + qi];
                let ours = |gate: &Gate| {
                    gate.job(|| {
                        let t = Instant::now();
                        let hits = pool.install(|| our_hits(&geo, &set.rays, q));
                        (t.elapsed().as_secs_f64(), hits)
                    })
                };
                let (a, b) = if r % 2 == 0 {
                    let a = ours(&*gate);
                    (a, gate.job(|| embree.trace(set.name, q)))
                } else {
                    let b = gate.job(|| embree.trace(set.name, q));
                    (ours(&*gate), b)
                };
                match (a, b) {
                    (Ok(((os, oh), _)), Ok((e, _))) => {
                        let (es, eh) = e?;
                        tally.ratio.push(es / os);
                        tally.hits = Some((oh, eh));
                    }
                    (Err(why), _) | (_, Err(why)) => tally
                        .dropped
                        .add(why, &format!("{}, {}, round {}", set.name, q.word(), r + 1)),
                }
            }
        }
    }
    let mut rows = Vec::new();
    for (si, set) in sets.iter().enumerate() {
        for (qi, &q) in queries.iter().enumerate() {
            let t = &tallies[si * queries.len() + qi];
            let hits = match t.hits {
                Some((o, e)) if o == e => format!("{o} both"),
                Some((o, e)) => format!("ours {o}, Embree {e} (differ by {})", o.abs_diff(e)),
                None => "n/a".into(),
            };
            let line = format!(
                "| {} | {} | {} | {hits} | {} / {} / {} |",
                set.what,
                q.word(),
                show(Spread::of(&t.ratio)),
                t.ratio.len(),
                t.dropped.disturbed,
                t.dropped.not_idle
            );
            println!("{line}");
            rows.push(line);
        }
    }
    Ok(rows.join("\n"))
}

pub(super) const TABLE_HEADER: &str = "| rays | query | rays/s ours ÷ Embree 4 | hits | rounds kept / dropped as disturbed / not idle in time |\n|---|---|---|---|---|";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rays_hit_a_quad_as_its_area_says() {
        // A unit quad (two triangles) at z = 0 and rays straight down from random points of a
        // 2×2 square above it: a quarter of them hit, closest and any hit alike.
        let mesh = TriangleMesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            normals: None,
            indices: vec![[0, 1, 2], [0, 2, 3]],
        };
        let geo = SceneGeometry::build(&[(mesh, 0)], BvhLayout::Cwbvh);
        let mut s = 7;
        let rays: Vec<Ray6> = (0..4000)
            .map(|_| {
                [
                    2.0 * splitmix(&mut s) as f32 - 0.5,
                    2.0 * splitmix(&mut s) as f32 - 0.5,
                    1.0,
                    0.0,
                    0.0,
                    -1.0,
                ]
            })
            .collect();
        let want = rays
            .iter()
            .filter(|r| (0.0..=1.0).contains(&r[0]) && (0.0..=1.0).contains(&r[1]))
            .count();
        assert!((900..1100).contains(&want), "{want}");
        for q in [Query::Closest, Query::Any] {
            let got = our_hits(&geo, &rays, q);
            assert!(got.abs_diff(want) <= 2, "{}: {got} of {want}", q.word());
        }
    }

    #[test]
    fn incoherent_rays_start_in_the_grown_box_with_unit_directions() {
        let mesh = TriangleMesh {
            positions: vec![
                Vec3::ZERO,
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 4.0, 1.0),
            ],
            normals: None,
            indices: vec![[0, 1, 2]],
        };
        let rays = incoherent_rays(&mesh, 1000, 3);
        for r in &rays {
            assert!(
                (-0.2..=2.2).contains(&r[0])
                    && (-0.4..=4.4).contains(&r[1])
                    && (-0.1..=1.1).contains(&r[2]),
                "{r:?}"
            );
            let len = (r[3] * r[3] + r[4] * r[4] + r[5] * r[5]).sqrt();
            assert!((len - 1.0).abs() < 1e-5, "{len}");
        }
        // Directions spread over the sphere: the mean direction is near zero.
        let mz = rays.iter().map(|r| r[5] as f64).sum::<f64>() / 1000.0;
        assert!(mz.abs() < 0.1, "{mz}");
    }
}
