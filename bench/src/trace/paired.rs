//! The paired benchmark against Mitsuba 3 (issue 25): the render alone of both renderers, in
//! alternating jobs (ours, Mitsuba's samplers, then at the next spp; the order reversed every
//! other round), each started only when the machine is idle and dropped with its round if
//! others disturbed it. Both renderers stay loaded between jobs: our scene prepared once per
//! size and rendered on a rayon pool of `--threads` threads; Mitsuba a persistent worker
//! (`bench/mitsuba_worker.py`) whose scenes are loaded and warmed up (kernels compiled) before
//! the first round. Per round: samples per wall second ours ÷ Mitsuba at each spp and sampler,
//! and the time to equal object relMSE, each renderer against its own two-half reference: our
//! time to reach Mitsuba's relMSE (log–log between our spp in the same round) ÷ Mitsuba's
//! time. Printed as the median of the per-round ratios with their range.

use rayon::ThreadPool;

use super::common::*;
use super::convergence::{cached_render, CONV_BANDS, CONV_REF_SEEDS};
use super::error_metrics::*;
use super::idle::*;
use super::mitsuba::read_f32;
use super::options::PeerOptions;
use super::stats::{show, Spread};
use super::worker::*;

/// One image size: its test spp and the spp of each half of both references.
pub(super) struct SizePlan {
    pub(super) w: u32,
    pub(super) h: u32,
    pub(super) spps: [u32; 2],
    pub(super) ref_spp: u32,
}

impl SizePlan {
    fn px(&self) -> f64 {
        (self.w * self.h) as f64
    }
}

/// Mitsuba's best-converging samplers (issue 25: `independent` converges slower, so it is not
/// the baseline).
pub(super) const SAMPLERS: [&str; 2] = ["ldsampler", "multijitter"];
/// The sampler of Mitsuba's reference.
const REF_SAMPLER: &str = "ldsampler";

pub(super) fn plans(quick: bool) -> Vec<SizePlan> {
    if quick {
        // Mitsuba's `ldsampler` rounds a sample count to a square power of two: 64 for both.
        vec![
            SizePlan {
                w: 48,
                h: 36,
                spps: [4, 16],
                ref_spp: 64,
            },
            SizePlan {
                w: 64,
                h: 64,
                spps: [4, 16],
                ref_spp: 64,
            },
        ]
    } else {
        vec![
            SizePlan {
                w: 256,
                h: 192,
                spps: [16, 64],
                ref_spp: 256,
            },
            SizePlan {
                w: 512,
                h: 512,
                spps: [16, 64],
                ref_spp: 64,
            },
        ]
    }
}

/// Samples per wall second assumed for the duration estimate, 2 threads on an idle machine:
/// the README's earlier single-render figures (ours 1.43e6; Mitsuba 5.10e6 with an RGB film,
/// taken lower for its 6-band `specfilm`).
const OURS_ASSUMED_SPS: f64 = 1.2e6;
const MITSUBA_ASSUMED_SPS: f64 = 2.5e6;

/// Seconds the rounds should take on an idle machine (each job waits ≥ 1 s for idleness),
/// and the references and warm-ups on top when they are not cached yet.
pub(super) fn estimate_s(plans: &[SizePlan], rounds: usize) -> (f64, f64) {
    let s = SAMPLERS.len() as f64;
    let mut per_round = 0.0;
    let mut once = 0.0;
    for p in plans {
        for spp in p.spps {
            let samples = p.px() * spp as f64;
            per_round += samples / OURS_ASSUMED_SPS + s * samples / MITSUBA_ASSUMED_SPS + 1.0 + s;
            once += s * samples / MITSUBA_ASSUMED_SPS;
        }
        once +=
            2.0 * p.px() * p.ref_spp as f64 * (1.0 / OURS_ASSUMED_SPS + 1.0 / MITSUBA_ASSUMED_SPS);
    }
    (per_round * rounds as f64, once)
}

/// What the paired rounds need of the run: the files Mitsuba reads and our scene's inputs.
pub(super) struct PeerScene<'a> {
    pub(super) desc: &'a SceneDesc,
    pub(super) env: &'a Image,
    pub(super) paint: &'a SampleSet,
    pub(super) mitsuba_config: serde_json::Value,
    pub(super) dir: &'a Path,
}

/// One timed job: wall seconds of the render and the object relMSE of its image.
#[derive(Clone, Copy)]
struct Job {
    secs: f64,
    err: f64,
}

/// A kept round of one size: ours per spp, Mitsuba per spp and sampler.
struct Round {
    ours: [Job; 2],
    theirs: [[Job; SAMPLERS.len()]; 2],
}

enum Who {
    Ours(usize),
    Theirs(usize, usize),
}

fn scene_name(p: &SizePlan, k: usize, s: usize) -> String {
    format!("{}x{}_{}_{}", p.w, p.h, SAMPLERS[s], p.spps[k])
}

/// Everything one size keeps between rounds.
struct Sized<'p> {
    plan: &'p SizePlan,
    scene: specgraph_render::integrator::PreparedScene,
    ours_ref: SplitReference,
    theirs_ref: SplitReference,
    mask: Vec<f32>,
}

fn prepare_size<'p>(
    plan: &'p SizePlan,
    s: &PeerScene,
    mitsuba: &mut Worker,
    pool: &ThreadPool,
) -> Result<Sized<'p>, String> {
    let (w, h) = (plan.w, plan.h);
    let scene = prepare(
        s.desc,
        Path::new("."),
        s.env,
        Some(s.paint),
        w,
        h,
        BvhLayout::Cwbvh,
    )
    .map_err(|e| format!("prepare {w}×{h}: {e}"))?;
    // References: ours cached on disk by settings, Mitsuba's by the worker under a hash.
    let half = |seed| {
        pool.install(|| {
            cached_render(
                s.desc,
                s.env,
                s.paint,
                RenderSettings::uniform(w, h, plan.ref_spp, DEPTH, seed),
            )
        })
    };
    let ((o1, mask), (o2, _)) = (half(CONV_REF_SEEDS[0]), half(CONV_REF_SEEDS[1]));
    let r = mitsuba.call(serde_json::json!({
        "cmd": "reference", "width": w, "height": h, "spp": plan.ref_spp,
        "sampler": REF_SAMPLER, "seeds": CONV_REF_SEEDS, "out_dir": s.dir,
    }))?;
    let px = (w * h) as usize * CONV_BANDS.len();
    let halves: Vec<Vec<f32>> = r
        .get("paths")
        .and_then(|p| p.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|p| p.as_str())
                .map(|p| read_f32(Path::new(p)))
                .collect::<Result<Vec<_>, String>>()
        })
        .unwrap_or_else(|| Ok(Vec::new()))?;
    let Ok([m1, m2]) = <[Vec<f32>; 2]>::try_from(halves) else {
        return Err(format!("Mitsuba's {w}×{h} reference: not two halves: {r}"));
    };
    if m1.len() != px || m2.len() != px {
        return Err(format!(
            "Mitsuba's {w}×{h} reference halves have {} and {} values, not {px}",
            m1.len(),
            m2.len()
        ));
    }
    // Warm-ups: every Mitsuba scene compiles its kernels; ours pages the scene in.
    for (k, &spp) in plan.spps.iter().enumerate() {
        for (s, sampler) in SAMPLERS.iter().enumerate() {
            let r = mitsuba.call(serde_json::json!({
                "cmd": "load", "name": scene_name(plan, k, s), "width": w, "height": h,
                "sampler": sampler, "spp": spp,
            }))?;
            println!(
                "  Mitsuba {w}×{h} `{sampler}` {spp} spp loaded; warm-up render incl. kernel compile {:.2} s",
                num(&r, "warmup_s")?
            );
        }
    }
    pool.install(|| {
        render(
            &scene,
            RenderSettings::uniform(w, h, plan.spps[0], DEPTH, 0xFFFF),
            &|| false,
        )
    });
    Ok(Sized {
        plan,
        scene,
        ours_ref: SplitReference::new(o1, o2, CONV_BANDS.len()),
        theirs_ref: SplitReference::new(m1, m2, CONV_BANDS.len()),
        mask,
    })
}

/// One round of one size; Ok(None) if a job was not fit to count (the reason added to
/// `dropped`), Err if a renderer failed.
fn round(
    sz: &Sized,
    r: usize,
    gate: &Gate,
    mitsuba: &mut Worker,
    pool: &ThreadPool,
    out: &Path,
    dropped: &mut Dropped,
) -> Result<Option<Round>, String> {
    let p = sz.plan;
    let seed = 100 + r as u64;
    let object = |i: usize| sz.mask[i] == 1.0;
    let nan = Job {
        secs: f64::NAN,
        err: f64::NAN,
    };
    let mut kept = Round {
        ours: [nan; 2],
        theirs: [[nan; SAMPLERS.len()]; 2],
    };
    for k in 0..2 {
        let mut order = vec![Who::Ours(k)];
        order.extend((0..SAMPLERS.len()).map(|s| Who::Theirs(k, s)));
        if r % 2 == 1 {
            order.reverse();
        }
        for who in order {
            match who {
                Who::Ours(k) => {
                    let settings = RenderSettings::uniform(p.w, p.h, p.spps[k], DEPTH, seed);
                    let timed = gate.job(|| {
                        let t = Instant::now();
                        let img = pool.install(|| render(&sz.scene, settings, &|| false));
                        (img, t.elapsed().as_secs_f64())
                    });
                    match timed {
                        Err(why) => {
                            dropped.add(why, &format!("{}×{} round {}", p.w, p.h, r + 1));
                            return Ok(None);
                        }
                        Ok(((img, secs), _)) => {
                            let img = img.ok_or("our render was cancelled")?;
                            kept.ours[k] = Job {
                                secs,
                                err: sz.ours_ref.rel_mse(&img.image, &object),
                            };
                        }
                    }
                }
                Who::Theirs(k, s) => {
                    let req = serde_json::json!({
                        "cmd": "render", "name": scene_name(p, k, s), "seed": seed, "out": out,
                    });
                    match gate.job(|| mitsuba.call(req)) {
                        Err(why) => {
                            dropped.add(why, &format!("{}×{} round {}", p.w, p.h, r + 1));
                            return Ok(None);
                        }
                        Ok((reply, _)) => {
                            let secs = num(&reply?, "render_s")?;
                            let img = read_f32(out)?;
                            kept.theirs[k][s] = Job {
                                secs,
                                err: sz.theirs_ref.rel_mse(&img, &object),
                            };
                        }
                    }
                }
            }
        }
    }
    let line: Vec<String> = (0..2)
        .map(|k| {
            let theirs: Vec<String> = SAMPLERS
                .iter()
                .zip(&kept.theirs[k])
                .map(|(s, j)| format!("{s} {:.2} s", j.secs))
                .collect();
            format!(
                "{} spp ours {:.2} s, {}",
                p.spps[k],
                kept.ours[k].secs,
                theirs.join(", ")
            )
        })
        .collect();
    println!("  {}×{} round {}: {}", p.w, p.h, r + 1, line.join("; "));
    Ok(Some(kept))
}

/// The rounds' figures, printed, as the README's markdown.
fn report(sz: &Sized, rounds: &[Round], dropped: Dropped) -> (String, Vec<String>) {
    let p = sz.plan;
    let mut rows = Vec::new();
    let mut summary = Vec::new();
    for k in 0..2 {
        let spp = p.spps[k];
        let mut best: Option<(usize, f64)> = None;
        for (s, sampler) in SAMPLERS.iter().enumerate() {
            let speed: Vec<f64> = rounds
                .iter()
                .map(|r| r.theirs[k][s].secs / r.ours[k].secs)
                .collect();
            let mut extrapolated = 0;
            let to_equal: Vec<f64> = rounds
                .iter()
                .map(|r| {
                    let curve = [
                        (r.ours[0].secs, r.ours[0].err),
                        (r.ours[1].secs, r.ours[1].err),
                    ];
                    let (t, x) = time_to_reach(&curve, r.theirs[k][s].err);
                    extrapolated += x as usize;
                    t / r.theirs[k][s].secs
                })
                .collect();
            let err_ratio: Vec<f64> = rounds
                .iter()
                .map(|r| r.ours[k].err / r.theirs[k][s].err)
                .collect();
            let their_err = Spread::of(
                &rounds
                    .iter()
                    .map(|r| r.theirs[k][s].err)
                    .collect::<Vec<_>>(),
            );
            if let Some(e) = their_err {
                if best.is_none_or(|(_, b)| e.median < b) {
                    best = Some((s, e.median));
                }
            }
            let (sp, te) = (Spread::of(&speed), Spread::of(&to_equal));
            let extra = if extrapolated > 0 {
                format!(" ({extrapolated} extrapolated)")
            } else {
                String::new()
            };
            rows.push(format!(
                "| {}×{} | {spp} | `{sampler}` | {} | {}{extra} | {} | {} / {} / {} |",
                p.w,
                p.h,
                show(sp),
                show(te),
                show(Spread::of(&err_ratio)),
                rounds.len(),
                dropped.disturbed,
                dropped.not_idle
            ));
        }
        if let Some((s, _)) = best {
            let speed: Vec<f64> = rounds
                .iter()
                .map(|r| r.theirs[k][s].secs / r.ours[k].secs)
                .collect();
            let to_equal: Vec<f64> = rounds
                .iter()
                .map(|r| {
                    let curve = [
                        (r.ours[0].secs, r.ours[0].err),
                        (r.ours[1].secs, r.ours[1].err),
                    ];
                    time_to_reach(&curve, r.theirs[k][s].err).0 / r.theirs[k][s].secs
                })
                .collect();
            summary.push(format!(
                "{}×{}, {spp} spp, against Mitsuba's best-converging sampler here, `{}` (lowest median object relMSE): \
                 samples per wall second ours ÷ Mitsuba {} (goal ≥ 1.0), time to equal object relMSE {} (goal ≤ 0.5)",
                p.w, p.h, SAMPLERS[s], show(Spread::of(&speed)), show(Spread::of(&to_equal))
            ));
        }
    }
    (rows.join("\n"), summary)
}

pub(super) const TABLE_HEADER: &str = "| size | spp | Mitsuba sampler | samples per wall s, ours ÷ Mitsuba | time to equal object relMSE, ours ÷ Mitsuba | object relMSE at equal spp, ours ÷ Mitsuba | rounds kept / dropped as disturbed / not idle in time |\n|---|---|---|---|---|---|---|";

/// The paired rounds against Mitsuba: the README's table rows and summary lines, or why not.
pub(super) fn run(
    opts: &PeerOptions,
    gate: &mut Gate,
    pool: &ThreadPool,
    s: &PeerScene,
) -> Result<(String, Vec<String>), String> {
    let plans = plans(opts.quick);
    let mut mitsuba = Worker::start("mitsuba_worker.py")?;
    gate.adopt(mitsuba.pid());
    let mut config = s.mitsuba_config.clone();
    config["threads"] = serde_json::json!(opts.threads);
    config["bands"] = serde_json::json!(CONV_BANDS);
    let v = mitsuba.call(serde_json::json!({"cmd": "setup", "config": config}))?;
    println!(
        "Mitsuba {} llvm_ad_spectral, {} threads; specgraph {} threads",
        v.get("mitsuba_version")
            .and_then(|x| x.as_str())
            .unwrap_or("?"),
        v.get("threads").and_then(|x| x.as_u64()).unwrap_or(0),
        pool.current_num_threads()
    );
    let mut sized = Vec::new();
    for p in &plans {
        println!(
            "preparing {}×{} (references 2 × {} spp each, cached; warm-ups)",
            p.w, p.h, p.ref_spp
        );
        sized.push(prepare_size(p, s, &mut mitsuba, pool)?);
    }
    let out = s.dir.join("peer_job.f32");
    let mut kept: Vec<Vec<Round>> = sized.iter().map(|_| Vec::new()).collect();
    let mut dropped = vec![Dropped::default(); sized.len()];
    let start = Instant::now();
    for r in 0..opts.rounds {
        for (i, sz) in sized.iter().enumerate() {
            if let Some(k) = round(sz, r, gate, &mut mitsuba, pool, &out, &mut dropped[i])? {
                kept[i].push(k);
            }
        }
        let done = start.elapsed().as_secs_f64();
        println!(
            "  round {}/{} done ({done:.0} s so far, ~{:.0} s to go)",
            r + 1,
            opts.rounds,
            done / (r + 1) as f64 * (opts.rounds - r - 1) as f64
        );
    }
    let mut rows = Vec::new();
    let mut summary = Vec::new();
    for (i, sz) in sized.iter().enumerate() {
        let (r, s) = report(sz, &kept[i], dropped[i]);
        rows.push(r);
        summary.extend(s);
    }
    Ok((rows.join("\n"), summary))
}
