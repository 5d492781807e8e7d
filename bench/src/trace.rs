//! Tracer figures (issue 5), each beside its baseline measured in the same run:
//!
//! - **peer**: the standard scene (100k-triangle torus knot, glossy paint, synthetic sky) at
//!   equal resolution, spp and depth in specgraph (6 bands per path) and in Mitsuba 3
//!   (`llvm_ad_spectral`, `scalar_spectral`; 4 wavelengths per path), from the same OBJ and
//!   environment EXR, via `bench/mitsuba_trace.py`: samples/s of each and the ratio; the mean
//!   object radiance of a grey Lambertian knot under a grey sky in both (must agree to 1%);
//! - **cost per illuminant**: 10 illuminants, Mitsuba re-rendering each, specgraph rendering
//!   once and relighting 10 times (Step B: `wiener_estimate` with the virtual camera's Wiener
//!   matrix, `illuminant`, `display` → 8-bit sRGB);
//! - **scaling**: samples/s for N = 3, 6, 12, 81 bands and 10k, 100k, 1M triangles, as a ratio to
//!   the N = 6, 100k row; also written to `docs/trace_scaling.md`.
//!
//! `cargo run --release -p specgraph-bench -- trace` (all three), `trace-peer`, `trace-scaling`.
//! Files (meshes, EXRs, Mitsuba's images) go to `out/bench_trace/`. If Mitsuba cannot be
//! installed the peer rows say why and the rest still runs.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use specgraph_core::{EvalContext, Image, Inputs, Node, SampleSet, SpectralGrid, Value};
use specgraph_nodes::colour::observer::Observer;
use specgraph_nodes::colour::xyz::TristimulusWeights;
use specgraph_nodes::display::to_display::Display;
use specgraph_nodes::estimation::sensitivity::SensitivityNode;
use specgraph_nodes::estimation::wiener_estimate::WienerEstimate;
use specgraph_nodes::estimation::wiener_matrix::WienerMatrixNode;
use specgraph_nodes::spectral::illuminant::Illuminant as IlluminantNode;
use specgraph_nodes::spectral::spectra::Spectra;
use specgraph_nodes::trace::accel::{BvhLayout, NodeKernel};
use specgraph_nodes::trace::integrator::{render, RenderSettings, Rendered};
use specgraph_nodes::trace::prepare::prepare;
use specgraph_nodes::trace::scene::{MaterialDesc, Reflectance, SceneDesc};
use specgraph_nodes::trace::shapes::Shape;
use specgraph_nodes::trace::standard::{
    standard_scene_with, synthetic_environment, synthetic_paint, write_environment_exr,
    write_standard_mesh_obj,
};

use crate::timing::repo;

/// The peer comparison's settings: equal in both renderers.
const W: u32 = 256;
const H: u32 = 192;
const SPP: u32 = 16;
/// Surface bounces (Mitsuba's `max_depth` = 9).
const DEPTH: u32 = 8;
/// Mitsuba's scalar variant is far slower; fewer samples keep the run short (samples/s is
/// per sample, so the figure is comparable).
const SCALAR_SPP: u32 = 4;
/// The agreement renders (grey sky, grey Lambertian knot): enough samples for a 0.1% mean.
const AGREE_SPP: u32 = 64;
const ALBEDO: f32 = 0.5;

/// The illuminants of the cost-per-illuminant comparison.
const ILLUMINANTS: [&str; 10] = [
    "D65", "D50", "D75", "A", "FL2", "FL7", "FL11", "LED-B3", "LED-V1", "HP1",
];

fn grid() -> SpectralGrid {
    SpectralGrid::DEFAULT
}

/// Evaluate a node standalone and take its first (default) output.
fn eval<N: Node>(node: &N, inputs: Inputs, port: &str) -> Value {
    let ctx = EvalContext::standalone(grid(), &repo());
    match node.evaluate(&ctx, &inputs) {
        Ok(mut o) => match o.take(port) {
            Some(v) => v,
            None => panic!("{}: no output `{port}`", N::TYPE),
        },
        Err(e) => panic!("{}: {e}", N::TYPE),
    }
}

/// The standard scene with its object read from `obj` (the very file Mitsuba reads) and the
/// given material.
fn scene_from_obj(obj: &Path, material: MaterialDesc) -> SceneDesc {
    let mut s = standard_scene_with(100_000, Reflectance::Sample("paint".into()));
    s.objects[0].shape = Shape::Obj {
        path: obj.to_string_lossy().into_owned(),
    };
    s.materials.insert("paint".into(), material);
    s
}

/// CPU seconds used so far by every thread of this process (Linux `/proc/self/stat` utime +
/// stime, in USER_HZ = 100 ticks/s), or `None` elsewhere. On a machine shared with other work
/// this is steadier than wall time, and Mitsuba's figure is taken the same way
/// (`time.process_time()`).
pub fn process_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name: state is field 3, utime 14, stime 15.
    let rest = s.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Render and time (BVH build excluded, as Mitsuba's scene load is): (image, wall s, CPU s).
fn timed_render(
    desc: &SceneDesc,
    env: &Image,
    paint: Option<&SampleSet>,
    spp: u32,
    seed: u64,
) -> (Rendered, f64, f64) {
    timed_render_with(
        desc,
        env,
        paint,
        RenderSettings::uniform(W, H, spp, DEPTH, seed),
    )
}

/// [`timed_render`] with any settings.
fn timed_render_with(
    desc: &SceneDesc,
    env: &Image,
    paint: Option<&SampleSet>,
    settings: RenderSettings,
) -> (Rendered, f64, f64) {
    let (w, h) = (settings.width, settings.height);
    let scene = prepare(desc, Path::new("."), env, paint, w, h, BvhLayout::Cwbvh)
        .unwrap_or_else(|e| panic!("prepare: {e}"));
    let (t, c) = (Instant::now(), process_cpu_seconds());
    let r = render(&scene, settings, &|| false).unwrap_or_else(|| panic!("render cancelled"));
    let wall = t.elapsed().as_secs_f64();
    let cpu = match (c, process_cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => f64::NAN,
    };
    (r, wall, cpu)
}

/// An environment whose every band is the band mean of `env` (spectrally flat, so Mitsuba's
/// sRGB → spectrum upsampling of it is exact), with `n` bands.
fn grey_of(env: &Image, n: usize) -> Image {
    let c = env.channels();
    let data = env
        .data
        .chunks_exact(c)
        .flat_map(|p| {
            let m = p.iter().sum::<f32>() / c as f32;
            std::iter::repeat_n(m, n)
        })
        .collect();
    let names = (0..n).map(|b| format!("band{b:03}")).collect();
    Image::new(
        env.width,
        env.height,
        specgraph_core::ChannelLayout::Named(names),
        data,
    )
}

/// A 3-band image with its bands in reverse order: specgraph's band 0 is the short-wavelength
/// end, an RGB file's first channel is red.
fn as_rgb(env: &Image) -> Image {
    let data = env
        .data
        .chunks_exact(3)
        .flat_map(|p| [p[2], p[1], p[0]])
        .collect();
    Image::new(env.width, env.height, env.layout.clone(), data)
}

/// Linear sRGB of the perfect white under `e`, relative to D65's (sRGB white = 1, 1, 1): the RGB
/// scale an RGB renderer can apply to an environment for "illuminant `e`".
fn illuminant_rgb(e: &[f64], d65: &[f64]) -> [f64; 3] {
    let cmfs = match Observer::CIE1931_2.cmfs(&grid()) {
        Ok(c) => c,
        Err(err) => panic!("CMFs: {err}"),
    };
    // IEC 61966-2-1 XYZ → linear sRGB.
    const M: [[f64; 3]; 3] = [
        [3.2406, -1.5372, -0.4986],
        [-0.9689, 1.8758, 0.0415],
        [0.0557, -0.2040, 1.0570],
    ];
    let rgb = |spd: &[f64]| {
        let w = TristimulusWeights::new(&cmfs, spd).white;
        M.map(|r| (r[0] * w[0] + r[1] * w[1] + r[2] * w[2]) / 100.0)
    };
    let (a, b) = (rgb(e), rgb(d65));
    [a[0] / b[0], a[1] / b[1], a[2] / b[2]]
}

/// What `mitsuba_trace.py` reported, or why it could not run.
struct Peer {
    json: serde_json::Value,
}

impl Peer {
    fn variant(&self, v: &str) -> Option<&serde_json::Value> {
        self.json.get("variants")?.get(v)
    }
    fn num(&self, v: &str, key: &str) -> Option<f64> {
        self.variant(v)?.get(key)?.as_f64()
    }
}

fn run_mitsuba(config: &Path) -> Result<Peer, String> {
    let script = repo().join("bench/mitsuba_trace.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(config)
        .stderr(std::process::Stdio::inherit())
        .output()
        .map_err(|e| format!("cannot run python3 {}: {e}", script.display()))?;
    if !out.status.success() {
        return Err(format!(
            "{} exited with {} (see its message above)",
            script.display(),
            out.status
        ));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap_or_default();
    serde_json::from_str(last)
        .map(|json| Peer { json })
        .map_err(|e| format!("unreadable output from the script ({e}): {last}"))
}

/// Mean over pixels with `mask == 1` (and, separately, `mask == 0`) of the channel mean.
fn masked_means(data: &[f32], channels: usize, mask: &[f32]) -> (f64, f64, usize) {
    let (mut obj, mut bg, mut no, mut nb) = (0.0f64, 0.0f64, 0usize, 0usize);
    for (p, m) in data.chunks_exact(channels).zip(mask) {
        let v = p.iter().map(|&x| x as f64).sum::<f64>() / channels as f64;
        if *m == 1.0 {
            obj += v;
            no += 1;
        } else if *m == 0.0 {
            bg += v;
            nb += 1;
        }
    }
    (obj / no.max(1) as f64, bg / nb.max(1) as f64, no)
}

fn read_f32(path: &Path) -> Result<Vec<f32>, String> {
    let b = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(b.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect())
}

/// Step B for one illuminant: the 6-band image → 8-bit sRGB, through the shipped nodes.
fn relight(estimated: &Value, spec: &str) -> Value {
    let e = eval(
        &IlluminantNode {
            spec: spec.into(),
            ..Default::default()
        },
        Inputs::new(),
        "out",
    );
    let shown = eval(
        &Display::default(),
        Inputs::new()
            .with("colours", estimated.clone())
            .with("illuminant", e),
        "out",
    );
    // `display` defers the per-pixel work to the writer (display/deferred.rs): run it here, as
    // `write_image` would, so the relight's time includes every pixel's encoding.
    match shown {
        Value::Image(img) => {
            let enc = specgraph_nodes::display::deferred::DisplayEncoding::of(&img)
                .expect("display encoding parses")
                .expect("a display image carries its encoding");
            Value::Image(
                specgraph_nodes::display::deferred::encoded_image(&img, &enc).expect("encodes"),
            )
        }
        other => other,
    }
}

fn illuminant_values(spec: &str) -> Vec<f64> {
    match eval(
        &IlluminantNode {
            spec: spec.into(),
            ..Default::default()
        },
        Inputs::new(),
        "out",
    ) {
        Value::Illuminant(i) => i.values,
        _ => panic!("illuminant `{spec}`: not an Illuminant"),
    }
}

pub fn run_peer() {
    println!("== trace: specgraph vs Mitsuba 3 (standard scene) ==");
    let dir = repo().join("out/bench_trace");
    if let Err(e) = std::fs::create_dir_all(&dir) {
        panic!("{}: {e}", dir.display());
    }
    let obj = dir.join("standard_knot.obj");
    let env_rgb_path = dir.join("env_rgb.exr");
    let env_grey_path = dir.join("env_grey.exr");
    if let Err(e) = write_standard_mesh_obj(&obj, 100_000) {
        panic!("{e}");
    }
    let env6 = synthetic_environment(6, 512, 256);
    let env3 = synthetic_environment(3, 512, 256);
    let grey6 = grey_of(&env6, 6);
    for (p, img) in [
        (&env_rgb_path, as_rgb(&env3)),
        (&env_grey_path, grey_of(&env6, 3)),
    ] {
        if let Err(e) = write_environment_exr(p, &img) {
            panic!("{e}");
        }
    }
    let paint6 = synthetic_paint(6);
    let paint3 = synthetic_paint(3);
    let glossy = MaterialDesc::GlossyPaint {
        reflectance: Reflectance::Sample("paint".into()),
        roughness: 0.05,
        ior: 1.5,
    };
    let desc = scene_from_obj(&obj, glossy);
    let cam = &desc.camera;

    // specgraph, standard scene, 6 bands per path.
    let (ours_img, ours_s, ours_cpu) = timed_render(&desc, &env6, Some(&paint6), SPP, 0);
    let ours_sps = (W * H * SPP) as f64 / ours_s;
    // The agreement render: grey sky, grey Lambertian knot.
    let grey_desc = scene_from_obj(
        &obj,
        MaterialDesc::Diffuse {
            reflectance: Reflectance::Flat(ALBEDO),
        },
    );
    let (agree, _, _) = timed_render(&grey_desc, &grey6, None, AGREE_SPP, 7);

    // Step B inputs for the relight, built once (they do not depend on the illuminant).
    let virtual_cam = eval(
        &SensitivityNode {
            camera: "gaussian:6:420-680:60".into(),
        },
        Inputs::new(),
        "out",
    );
    let training = eval(
        &Spectra {
            source: "builtin:ces99".into(),
            ..Default::default()
        },
        Inputs::new(),
        "out",
    );
    let wiener = eval(
        &WienerMatrixNode::default(),
        Inputs::new()
            .with("sensitivity", virtual_cam.clone())
            .with("training", training),
        "out",
    );
    // The traced bands carry the virtual camera's layout, as `band_project` would give them.
    let bands_layout = match &virtual_cam {
        Value::Sensitivity(s) => s.output.clone(),
        _ => panic!("sensitivity: not a Sensitivity"),
    };
    let traced = Image::new(W as usize, H as usize, bands_layout, ours_img.image.clone());

    let d65 = illuminant_values("D65");
    let ill_rgb: Vec<[f64; 3]> = ILLUMINANTS
        .iter()
        .map(|s| illuminant_rgb(&illuminant_values(s), &d65))
        .collect();
    let t = Instant::now();
    let mut relit_bytes = 0usize;
    for spec in ILLUMINANTS {
        let estimated = eval(
            &WienerEstimate::default(),
            Inputs::new()
                .with("image", Value::Image(traced.clone()))
                .with("matrix", wiener.clone()),
            "out",
        );
        if let Value::Image(i) = relight(&estimated, spec) {
            relit_bytes += i.data.len();
        }
    }
    let relight_s = t.elapsed().as_secs_f64();
    assert_eq!(relit_bytes, ILLUMINANTS.len() * (W * H * 3) as usize);

    let config = serde_json::json!({
        "width": W, "height": H, "spp": SPP, "scalar_spp": SCALAR_SPP, "agree_spp": AGREE_SPP,
        "max_depth": DEPTH, "rr_depth": 4,
        "camera": {"look_from": cam.look_from, "look_at": cam.look_at, "up": cam.up,
                    "vfov_deg": cam.vfov_deg},
        "mesh": obj, "env_rgb": env_rgb_path, "env_grey": env_grey_path,
        "paint_rgb": [paint3.row(0)[2], paint3.row(0)[1], paint3.row(0)[0]],
        "roughness": 0.05, "ior": 1.5, "albedo": ALBEDO,
        "variants": ["llvm_ad_spectral", "scalar_spectral"],
        "relight_variants": ["llvm_ad_spectral"],
        "illuminant_rgb": ill_rgb,
        "out_dir": dir,
        "convergence": {
            "resolutions": CONV_RES, "ref_spp": CONV_REF_SPP, "ref_seeds": CONV_REF_SEEDS,
            "ref_sampler": CONV_REF_SAMPLER, "spp": CONV_SPP, "samplers": CONV_SAMPLERS,
            "bands": CONV_BANDS,
        },
    });
    let config_path = dir.join("mitsuba_config.json");
    if let Err(e) = std::fs::write(&config_path, config.to_string()) {
        panic!("{}: {e}", config_path.display());
    }
    let peer = run_mitsuba(&config_path);
    // specgraph again after Mitsuba: the machine's load drifts, so show both.
    let (_, ours_s2, ours_cpu2) = timed_render(&desc, &env6, Some(&paint6), SPP, 2);
    let ours_sps2 = (W * H * SPP) as f64 / ours_s2;
    let ours_best = ours_sps.max(ours_sps2);
    let ours_cpu_sps = (W * H * SPP) as f64 / ours_cpu.min(ours_cpu2);

    println!(
        "settings: {W}×{H}, {SPP} spp, max_depth {DEPTH} bounces (Mitsuba max_depth {}), \
         100k triangles, rr after 3 bounces (Mitsuba rr_depth 4), box filter",
        DEPTH + 1
    );
    println!(
        "specgraph (6 bands/path, {} threads): {ours_sps:.3e} samples/s before, {ours_sps2:.3e} after Mitsuba (render {ours_s:.2} s / {ours_s2:.2} s wall); \
         {ours_cpu_sps:.3e} samples per CPU second",
        rayon::current_num_threads()
    );
    let (agree_ours, bg_ours, n_obj) = masked_means(&agree.image, 6, &agree.mask);
    match &peer {
        Err(why) => println!("Mitsuba 3: unavailable: {why}"),
        Ok(p) => {
            let ver = p.json.get("mitsuba_version").and_then(|v| v.as_str());
            println!("Mitsuba {}", ver.unwrap_or("?"));
            for v in ["llvm_ad_spectral", "scalar_spectral"] {
                if let Some(err) = p
                    .variant(v)
                    .and_then(|x| x.get("error"))
                    .and_then(|e| e.as_str())
                {
                    println!("  {v}: unavailable: {err}");
                    continue;
                }
                let (Some(sps), Some(first), Some(secs), Some(spp), Some(cps)) = (
                    p.num(v, "samples_per_second"),
                    p.num(v, "first_render_s"),
                    p.num(v, "render_s"),
                    p.num(v, "spp"),
                    p.num(v, "samples_per_cpu_second"),
                ) else {
                    println!("  {v}: no figures");
                    continue;
                };
                let jit = if v.starts_with("llvm") {
                    format!(
                        "steady state, JIT compile excluded (first render incl. compile: {first:.2} s)"
                    )
                } else {
                    "no JIT".to_string()
                };
                let threads = p
                    .variant(v)
                    .and_then(|x| x.get("threads"))
                    .and_then(|t| t.as_u64())
                    .unwrap_or(0);
                println!(
                    "  {v:<18} (4 λ/path, {threads} threads): {sps:.3e} samples/s ({spp} spp, render {secs:.2} s; {jit}); {cps:.3e} samples per CPU second\n\
                     {:<22} specgraph/Mitsuba: wall {:.2}× (best of specgraph's two: {:.2}×), per CPU second {:.2}×",
                    "",
                    ours_sps / sps,
                    ours_best / sps,
                    ours_cpu_sps / cps
                );
            }
            if let Some(path) = p
                .variant("llvm_ad_spectral")
                .and_then(|x| x.get("agree_image"))
                .and_then(|x| x.as_str())
            {
                match read_f32(Path::new(path)) {
                    Ok(m) if m.len() == (W * H * 3) as usize => {
                        let (agree_m, bg_m, _) = masked_means(&m, 3, &agree.mask);
                        let mut se = 0.0f64;
                        let mut count = 0usize;
                        for (p, (a, k)) in m
                            .chunks_exact(3)
                            .zip(agree.image.chunks_exact(6).zip(&agree.mask))
                        {
                            if *k == 1.0 {
                                let mv = (p[0] + p[1] + p[2]) as f64 / 3.0;
                                se += (mv - a[0] as f64).powi(2);
                                count += 1;
                            }
                        }
                        println!(
                            "agreement (grey sky, Lambertian ρ = {ALBEDO}, {AGREE_SPP} spp, {n_obj} object pixels): \
                             mean object radiance specgraph {agree_ours:.5}, Mitsuba llvm_ad_spectral {agree_m:.5}: \
                             {:+.2}% (goal within ±1%); background {bg_ours:.5} vs {bg_m:.5} ({:+.2}%); per-pixel RMS difference {:.4}",
                            100.0 * (agree_ours / agree_m - 1.0),
                            100.0 * (bg_ours / bg_m - 1.0),
                            (se / count.max(1) as f64).sqrt()
                        );
                    }
                    Ok(m) => println!("agreement: Mitsuba image has {} values", m.len()),
                    Err(e) => println!("agreement: {e}"),
                }
            }
            if let Some(c) = p.json.get("convergence") {
                print_convergence(c, &desc, &env6, &paint6);
            }
            if let (Some(total), Some(n)) = (
                p.num("llvm_ad_spectral", "relight_total_s"),
                p.num("llvm_ad_spectral", "relight_count"),
            ) {
                let ours_total = ours_s + relight_s;
                println!(
                    "cost per illuminant ({n} illuminants {}): Mitsuba llvm_ad_spectral re-renders: {total:.2} s total; \
                     specgraph renders once ({ours_s:.2} s) + relights {n} times ({relight_s:.3} s, {:.1} ms each) = {ours_total:.2} s; \
                     Mitsuba/specgraph = {:.1}×",
                    ILLUMINANTS.join(", "),
                    1e3 * relight_s / n,
                    total / ours_total
                );
            }
        }
    }
}

/// The convergence comparison: resolutions, spp of each half of a reference (each renderer's
/// reference is the mean of two independent halves, seeds [`CONV_REF_SEEDS`]), test spp.
/// Per size: width, height, spp of each reference half. The reference's own noise is
/// subtracted (see [`SplitReference`]), so a 512² reference of 2 × 64 spp still gives
/// unbiased relMSEs; it keeps the section to minutes on 2 cores.
const CONV_RES: [[u32; 3]; 2] = [[256, 192, 256], [512, 512, 64]];
/// The JSON config's nominal reference spp (part of Mitsuba's reference cache key).
const CONV_REF_SPP: u32 = 256;
const CONV_REF_SEEDS: [u64; 2] = [1000, 1001];
const CONV_SPP: [u32; 2] = [16, 64];
/// Mitsuba's samplers compared (its reference uses the first low-discrepancy one).
const CONV_SAMPLERS: [&str; 3] = ["independent", "ldsampler", "multijitter"];
const CONV_REF_SAMPLER: &str = "ldsampler";
/// Our renders for the time-vs-relMSE curve, per size of [`CONV_RES`] (shorter at 512², where
/// each spp costs 5× more).
const CONV_LADDERS: [&[u32]; 2] = [&[4, 8, 16, 32, 64, 128], &[8, 16, 32, 64]];
/// Mitsuba's `specfilm` channels: (centre, FWHM) nm of the bench's virtual camera
/// `gaussian:6:420-680:60`, each normalised to unit area.
const CONV_BANDS: [[f64; 2]; 6] = [
    [420.0, 60.0],
    [472.0, 60.0],
    [524.0, 60.0],
    [576.0, 60.0],
    [628.0, 60.0],
    [680.0, 60.0],
];
/// relMSE's ε (Rousselle et al. 2011): keeps near-black reference pixels from dominating.
const REL_MSE_EPS: f64 = 1e-2;

/// Mean over the selected pixels and every channel of (x − r)² / (d² + ε): relMSE of x against
/// r, weighted by the reference d (normally d = r).
fn rel_mse_weighted(
    x: &[f32],
    r: &[f32],
    d: &[f32],
    channels: usize,
    keep: &dyn Fn(usize) -> bool,
) -> f64 {
    let (mut s, mut n) = (0.0f64, 0usize);
    for (p, ((a, b), c)) in x
        .chunks_exact(channels)
        .zip(r.chunks_exact(channels))
        .zip(d.chunks_exact(channels))
        .enumerate()
    {
        if !keep(p) {
            continue;
        }
        for ((&a, &b), &c) in a.iter().zip(b).zip(c) {
            let (a, b, c) = (a as f64, b as f64, c as f64);
            s += (a - b) * (a - b) / (c * c + REL_MSE_EPS);
            n += 1;
        }
    }
    s / n.max(1) as f64
}

/// relMSE of x against r (ε = [`REL_MSE_EPS`]).
fn rel_mse(x: &[f32], r: &[f32], channels: usize, keep: impl Fn(usize) -> bool) -> f64 {
    rel_mse_weighted(x, r, r, channels, &keep)
}

/// A reference made of two independent half renders r₁, r₂: its mean r̄ and the means of the
/// pixel sets' relMSE of r̄ itself. A render x independent of r̄ has
/// E[(x − r̄)²] = E[(x − μ)²] + Var r̄ and Var r̄ = E[(r₁ − r₂)²] / 4, so subtracting the
/// halves' term removes the reference's own noise from x's relMSE (what remains estimates
/// x's error against the true image μ).
struct SplitReference {
    mean: Vec<f32>,
    halves: [Vec<f32>; 2],
    channels: usize,
}

impl SplitReference {
    fn new(a: Vec<f32>, b: Vec<f32>, channels: usize) -> Self {
        let mean = a.iter().zip(&b).map(|(x, y)| 0.5 * (x + y)).collect();
        SplitReference {
            mean,
            halves: [a, b],
            channels,
        }
    }

    /// The reference's own noise in relMSE units over the selected pixels.
    fn floor(&self, keep: &dyn Fn(usize) -> bool) -> f64 {
        rel_mse_weighted(
            &self.halves[0],
            &self.halves[1],
            &self.mean,
            self.channels,
            keep,
        ) / 4.0
    }

    /// x's relMSE against the true image: against r̄, less the reference's own noise.
    fn rel_mse(&self, x: &[f32], keep: &dyn Fn(usize) -> bool) -> f64 {
        rel_mse_weighted(x, &self.mean, &self.mean, self.channels, keep) - self.floor(keep)
    }
}

/// The time at which a curve of (seconds, relMSE) points (increasing time) reaches `target`,
/// interpolated linearly in log–log (relMSE ∝ t^−k between neighbours); beyond the ends, the
/// nearest segment is extended (flagged `true`).
fn time_to_reach(curve: &[(f64, f64)], target: f64) -> (f64, bool) {
    let ln = |v: f64| v.max(1e-300).ln();
    let seg = |i: usize| {
        let ((t0, e0), (t1, e1)) = (curve[i], curve[i + 1]);
        let f = (ln(target) - ln(e0)) / (ln(e1) - ln(e0));
        (ln(t0) + f * (ln(t1) - ln(t0))).exp()
    };
    for i in 0..curve.len() - 1 {
        let (hi, lo) = (curve[i].1, curve[i + 1].1);
        if target <= hi && target >= lo {
            return (seg(i), false);
        }
    }
    if target > curve[0].1 {
        (seg(0), true)
    } else {
        (seg(curve.len() - 2), true)
    }
}

/// Our render at `settings`, read from `out/bench_trace/` when an earlier run stored the same
/// settings (the key names every setting that changes the image, and the tracer's node
/// version), else rendered and stored: (image, mask).
fn cached_render(
    desc: &SceneDesc,
    env: &Image,
    paint: &SampleSet,
    settings: RenderSettings,
) -> (Vec<f32>, Vec<f32>) {
    use specgraph_core::Node as _;
    let key = format!(
        "ours_v{}_{}x{}_{}spp_d{}_seed{}_n{}",
        specgraph_nodes::trace::NBandTrace::VERSION,
        settings.width,
        settings.height,
        settings.spp,
        settings.max_depth,
        settings.seed,
        env.channels()
    );
    let dir = repo().join("out/bench_trace");
    let (img_path, mask_path) = (
        dir.join(format!("{key}.f32")),
        dir.join(format!("{key}_mask.f32")),
    );
    let px = (settings.width * settings.height) as usize;
    if let (Ok(i), Ok(m)) = (read_f32(&img_path), read_f32(&mask_path)) {
        if i.len() == px * env.channels() && m.len() == px {
            return (i, m);
        }
    }
    let (r, _, _) = timed_render_with(desc, env, Some(paint), settings);
    let bytes = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    for (p, v) in [(&img_path, &r.image), (&mask_path, &r.mask)] {
        // Written whole then renamed, so an interrupted run leaves no truncated cache file.
        let tmp = p.with_extension("tmp");
        if std::fs::write(&tmp, bytes(v)).is_err() || std::fs::rename(&tmp, p).is_err() {
            println!("(cannot cache {})", p.display());
        }
    }
    (r.image, r.mask)
}

/// One row of the convergence table: a renderer at one spp.
struct ConvRow {
    who: String,
    spp: u32,
    wall_s: f64,
    cpu_s: f64,
    err_object: f64,
    err_image: f64,
}

/// Time to equal relMSE, each renderer against its own reference, and samples/s with
/// Mitsuba's 6-band `specfilm`; printed, and written into README.md (`trace-peer` markers).
fn print_convergence(c: &serde_json::Value, desc: &SceneDesc, env: &Image, paint: &SampleSet) {
    let Some(entries) = c.as_array() else {
        println!("convergence: no figures");
        return;
    };
    let intro = format!(
        "Time to equal relMSE (ε = {REL_MSE_EPS}) and samples/s, the standard scene, max_depth {DEPTH}, \
         2 threads each. Each renderer is measured against its own reference: the mean of two \
         independent halves of the spp listed (ours: uniform Sobol, seeds {:?}; Mitsuba: \
         `llvm_ad_spectral` with `{CONV_REF_SAMPLER}`), with the reference's own noise \
         (¼ relMSE between the halves) subtracted. Bands: ours carries the 6 band values of the \
         band-projected scene on every path; Mitsuba's `specfilm` has 6 channels, unit-area \
         Gaussians at 420, 472, …, 680 nm with FWHM 60 nm (the bench's virtual camera \
         `gaussian:6:420-680:60`), integrated over its own spectra (the RGB sky and paint \
         upsampled by Jakob–Hanika), with 4 wavelengths per path (hero wavelength sampling): \
         the same number of bands, but Mitsuba's carry spectral-sampling noise and its spectra \
         are smooth upsamplings where ours are the bands themselves. Times are CPU seconds of \
         each process (this machine is shared; wall-clock samples/s beside them); a time ratio \
         = our CPU time to reach the Mitsuba row's relMSE (log–log interpolation along our \
         spp ladder {:?}, by size) ÷ Mitsuba's CPU time.",
        CONV_REF_SEEDS,
        CONV_LADDERS
    );
    println!("{intro}");
    let header = "| size | renderer, sampler | spp | samples/s (wall) | samples per CPU s | ours ÷ it, per CPU s | relMSE object | relMSE image | our time ÷ its, object | our time ÷ its, image |\n|---|---|---|---|---|---|---|---|---|---|";
    let mut lines: Vec<String> = Vec::new();
    let mut summary: Vec<String> = Vec::new();
    for (e, ([_, _, ref_spp], ladder)) in entries.iter().zip(CONV_RES.iter().zip(CONV_LADDERS)) {
        let ref_spp = *ref_spp;
        let (Some(w), Some(h), Some(refs), Some(runs)) = (
            e.get("width").and_then(|v| v.as_u64()),
            e.get("height").and_then(|v| v.as_u64()),
            e.get("references").and_then(|v| v.as_array()),
            e.get("runs").and_then(|v| v.as_array()),
        ) else {
            continue;
        };
        let (w, h) = (w as u32, h as u32);
        let px = (w * h) as usize;
        let halves: Vec<Vec<f32>> = refs
            .iter()
            .filter_map(|r| r.as_str())
            .filter_map(|p| read_f32(Path::new(p)).ok())
            .filter(|v| v.len() == px * 6)
            .collect();
        let Ok([m1, m2]) = <[Vec<f32>; 2]>::try_from(halves) else {
            println!(
                "convergence {w}×{h}: Mitsuba's two reference halves are missing or mis-sized"
            );
            continue;
        };
        let mref = SplitReference::new(m1, m2, 6);
        // Ours: the two reference halves (cached on disk by settings) and the ladder.
        let ours_half = |seed| {
            cached_render(
                desc,
                env,
                paint,
                RenderSettings::uniform(w, h, ref_spp, DEPTH, seed),
            )
        };
        let ((o1, mask), (o2, _)) = (ours_half(CONV_REF_SEEDS[0]), ours_half(CONV_REF_SEEDS[1]));
        let oref = SplitReference::new(o1, o2, 6);
        let object = |p: usize| mask[p] == 1.0;
        let all = |_: usize| true;
        let mut ours: Vec<ConvRow> = Vec::new();
        for &spp in ladder {
            let (r, wall_s, cpu_s) = timed_render_with(
                desc,
                env,
                Some(paint),
                RenderSettings::uniform(w, h, spp, DEPTH, 2),
            );
            ours.push(ConvRow {
                who: "specgraph, Sobol (6 bands/path)".into(),
                spp,
                wall_s,
                cpu_s,
                err_object: oref.rel_mse(&r.image, &object),
                err_image: oref.rel_mse(&r.image, &all),
            });
        }
        let curve_o: Vec<(f64, f64)> = ours.iter().map(|r| (r.cpu_s, r.err_object)).collect();
        let curve_i: Vec<(f64, f64)> = ours.iter().map(|r| (r.cpu_s, r.err_image)).collect();
        let mut theirs: Vec<ConvRow> = Vec::new();
        for run in runs {
            let (Some(sampler), Some(spp), Some(wall_s), Some(cpu_s), Some(img)) = (
                run.get("sampler").and_then(|v| v.as_str()),
                run.get("spp").and_then(|v| v.as_u64()),
                run.get("render_s").and_then(|v| v.as_f64()),
                run.get("cpu_s").and_then(|v| v.as_f64()),
                run.get("image").and_then(|v| v.as_str()),
            ) else {
                continue;
            };
            match read_f32(Path::new(img)) {
                Ok(m) if m.len() == px * 6 => theirs.push(ConvRow {
                    who: format!("Mitsuba llvm_ad_spectral, `{sampler}`"),
                    spp: spp as u32,
                    wall_s,
                    cpu_s,
                    err_object: mref.rel_mse(&m, &object),
                    err_image: mref.rel_mse(&m, &all),
                }),
                Ok(m) => println!("convergence {w}×{h}: {img} has {} values", m.len()),
                Err(e) => println!("convergence {w}×{h}: {e}"),
            }
        }
        let samples = |r: &ConvRow| px as f64 * r.spp as f64;
        let ours_at = |spp: u32| ours.iter().find(|r| r.spp == spp);
        lines.push(format!(
            "| {w}×{h} | reference noise floor (relMSE object / image), ours | 2 × {ref_spp} | | | | {:.2e} | {:.2e} | | |",
            oref.floor(&object),
            oref.floor(&all)
        ));
        lines.push(format!(
            "| {w}×{h} | reference noise floor, Mitsuba | 2 × {ref_spp} | | | | {:.2e} | {:.2e} | | |",
            mref.floor(&object),
            mref.floor(&all)
        ));
        for r in &ours {
            lines.push(format!(
                "| {w}×{h} | {} | {} | {:.3e} | {:.3e} | | {:.3e} | {:.3e} | | |",
                r.who,
                r.spp,
                samples(r) / r.wall_s,
                samples(r) / r.cpu_s,
                r.err_object,
                r.err_image
            ));
        }
        // Per spp, the time ratios against each sampler, and which sampler converges best.
        for spp in CONV_SPP {
            let mut best: Option<(&ConvRow, f64)> = None;
            for m in theirs.iter().filter(|m| m.spp == spp) {
                let (to, xo) = time_to_reach(&curve_o, m.err_object);
                let (ti, xi) = time_to_reach(&curve_i, m.err_image);
                let flag = |x: bool| if x { " (extrapolated)" } else { "" };
                let per_cpu = ours_at(spp)
                    .map(|o| (samples(o) / o.cpu_s) / (samples(m) / m.cpu_s))
                    .unwrap_or(f64::NAN);
                lines.push(format!(
                    "| {w}×{h} | {} | {spp} | {:.3e} | {:.3e} | {per_cpu:.2} | {:.3e} | {:.3e} | {:.2}{} | {:.2}{} |",
                    m.who,
                    samples(m) / m.wall_s,
                    samples(m) / m.cpu_s,
                    m.err_object,
                    m.err_image,
                    to / m.cpu_s,
                    flag(xo),
                    ti / m.cpu_s,
                    flag(xi)
                ));
                if best.is_none_or(|(b, _)| m.err_object < b.err_object) {
                    best = Some((m, per_cpu));
                }
            }
            if let Some((b, per_cpu)) = best {
                let (to, _) = time_to_reach(&curve_o, b.err_object);
                let (ti, _) = time_to_reach(&curve_i, b.err_image);
                summary.push(format!(
                    "{w}×{h}, {spp} spp: Mitsuba's best-converging sampler is {} (lowest object relMSE at this spp); \
                     ours ÷ it: samples per CPU s {per_cpu:.2} (goal ≥ 1.0), time to its object relMSE {:.2}, \
                     whole image {:.2} (goal ≤ 0.5)",
                    b.who.trim_start_matches("Mitsuba llvm_ad_spectral, "),
                    to / b.cpu_s,
                    ti / b.cpu_s
                ));
            }
        }
    }
    println!("{header}");
    for l in &lines {
        println!("{l}");
    }
    for l in &summary {
        println!("{l}");
    }
    super::timing::update_readme(
        "trace-peer",
        &format!(
            "{intro}\n\n{header}\n{}\n\n{}\n",
            lines.join("\n"),
            summary
                .iter()
                .map(|l| format!("- {l}"))
                .collect::<Vec<_>>()
                .join("\n")
        ),
    );
}

/// The adaptive run whose spp per pixel the heat map shows (at the 64-spp budget): the loosest
/// threshold, the one that beats uniform sampling at equal time.
const HEAT_MAP_THRESHOLD: f32 = 0.1;

/// Adaptive sampling against uniform spp at equal wall time (issue 10): the uniform render's
/// time is the adaptive render's `time_budget_s`; relMSE against a high-spp reference, object
/// pixels and whole image; a heat map of spp per pixel to docs/.
pub fn run_adaptive() {
    println!("== trace: adaptive sampling vs uniform spp at equal wall time (standard scene) ==");
    let env = synthetic_environment(6, 512, 256);
    let paint = synthetic_paint(6);
    let desc = standard_scene_with(100_000, Reflectance::Sample("paint".into()));
    let (w, h) = (W, H);
    // The reference is cached on disk by its settings (see `cached_render`).
    let (ref_image, ref_mask) = cached_render(
        &desc,
        &env,
        &paint,
        RenderSettings::uniform(w, h, 1024, DEPTH, 1000),
    );
    let object = |p: usize| ref_mask[p] == 1.0;
    println!("reference: {w}×{h}, 1024 spp uniform, seed 1000");
    println!("| run | spp (mean / max) | wall s | relMSE object | relMSE image | object ÷ uniform | image ÷ uniform |\n|---|---|---|---|---|---|---|");
    let mut lines = Vec::new();
    for uniform_spp in [16u32, 64] {
        let (u, us, _) = timed_render_with(
            &desc,
            &env,
            Some(&paint),
            RenderSettings::uniform(w, h, uniform_spp, DEPTH, 2),
        );
        let (uo, ui) = (
            rel_mse(&u.image, &ref_image, 6, object),
            rel_mse(&u.image, &ref_image, 6, |_| true),
        );
        let line = format!(
            "| uniform {uniform_spp} spp | {uniform_spp} / {uniform_spp} | {us:.2} | {uo:.3e} | {ui:.3e} | 1 | 1 |"
        );
        println!("{line}");
        lines.push(line);
        for threshold in [0.1f32, 0.05, 0.02] {
            let settings = RenderSettings {
                noise_threshold: threshold,
                time_budget_s: us as f32,
                ..RenderSettings::uniform(w, h, 16 * uniform_spp, DEPTH, 2)
            };
            let (a, secs, _) = timed_render_with(&desc, &env, Some(&paint), settings);
            let (ao, ai) = (
                rel_mse(&a.image, &ref_image, 6, object),
                rel_mse(&a.image, &ref_image, 6, |_| true),
            );
            let mean = a.spp.iter().map(|&s| s as f64).sum::<f64>() / a.spp.len() as f64;
            let max = a.spp.iter().copied().max().unwrap_or(0);
            let line = format!(
                "| adaptive, threshold {threshold}, budget {us:.2} s ({} passes) | {mean:.1} / {max} | {secs:.2} | {ao:.3e} | {ai:.3e} | {:.2} | {:.2} |",
                a.passes,
                ao / uo,
                ai / ui
            );
            println!("{line}");
            lines.push(line);
            if uniform_spp == 64 && threshold == HEAT_MAP_THRESHOLD {
                let png = repo().join("docs/trace_adaptive_spp.png");
                match write_heat_map(&png, &a.spp, w, h) {
                    Ok(()) => println!("written: {}", png.display()),
                    Err(e) => println!("cannot write {}: {e}", png.display()),
                }
            }
        }
    }
    let table = format!(
        "| run | spp (mean / max) | wall s | relMSE object | relMSE image | object ÷ uniform | image ÷ uniform |\n|---|---|---|---|---|---|---|\n{}",
        lines.join("\n")
    );
    let setup = format!(
        "The standard scene (100k-triangle knot, glossy paint, synthetic sky, 6 bands) at {w}×{h}, \
         max_depth {DEPTH}, on this machine's rayon pool ({} threads, shared with other work). Each \
         adaptive render gets the uniform render's wall time as its `time_budget_s`, at most 16× its \
         spp per pixel, `min_spp` 16; relMSE (ε = {REL_MSE_EPS}) against a 1024-spp uniform \
         reference at another seed. Ratios below 1 mean adaptive sampling wins.",
        rayon::current_num_threads()
    );
    let heat = format!(
        "The heat map: samples per pixel of the threshold-{HEAT_MAP_THRESHOLD} render at the 64-spp \
         uniform render's time, log2 scale, dark = the fewest any pixel took (`min_spp` 16), bright = \
         the most."
    );
    let md = format!(
        "# Adaptive sampling at equal wall time\n\n\
         Written by `cargo run --release -p specgraph-bench -- trace-adaptive` (do not edit by hand).\n\n\
         {setup}\n\n{table}\n\n\
         ![spp per pixel, threshold {HEAT_MAP_THRESHOLD} at the 64-spp budget](trace_adaptive_spp.png)\n\n\
         {heat}\n"
    );
    super::timing::update_readme(
        "trace-adaptive",
        &format!(
            "{setup}\n\n{table}\n\n\
             ![spp per pixel, threshold {HEAT_MAP_THRESHOLD} at the 64-spp budget](docs/trace_adaptive_spp.png)\n\n{heat}\n"
        ),
    );
    let path = repo().join("docs/trace_adaptive.md");
    match std::fs::write(&path, md) {
        Ok(()) => println!("written: {}", path.display()),
        Err(e) => println!("cannot write {}: {e}", path.display()),
    }
}

/// A PNG heat map of samples per pixel: log2 scale from the smallest to the largest count,
/// through a blue → yellow ramp (perceptually ordered enough to read).
fn write_heat_map(path: &Path, spp: &[u32], w: u32, h: u32) -> Result<(), String> {
    let lo = spp.iter().copied().min().unwrap_or(1).max(1) as f64;
    let hi = spp.iter().copied().max().unwrap_or(1).max(1) as f64;
    let span = (hi.log2() - lo.log2()).max(1e-9);
    let mut rgb = Vec::with_capacity(spp.len() * 3);
    for &s in spp {
        let t = ((s.max(1) as f64).log2() - lo.log2()) / span;
        // Dark blue (20, 30, 90) → teal → yellow (250, 230, 40).
        let (r, g, b) = if t < 0.5 {
            let u = t * 2.0;
            (20.0 + u * 10.0, 30.0 + u * 130.0, 90.0 + u * 40.0)
        } else {
            let u = (t - 0.5) * 2.0;
            (30.0 + u * 220.0, 160.0 + u * 70.0, 130.0 - u * 90.0)
        };
        rgb.extend([r as u8, g as u8, b as u8]);
    }
    image::RgbImage::from_raw(w, h, rgb)
        .ok_or_else(|| "heat map size mismatch".to_string())?
        .save(path)
        .map_err(|e| e.to_string())
}

/// One scaling row: the standard scene with ≈ `tris` triangles in `n` bands at w×h.
struct ScalingRow {
    n: usize,
    kernel: NodeKernel,
    triangles: usize,
    wall_sps: f64,
    cpu_sps: f64,
    render_s: f64,
    build_s: f64,
}

fn scaling_render(n: usize, tris: u64, w: u32, h: u32, spp: u32, kernel: NodeKernel) -> ScalingRow {
    let env = synthetic_environment(n, 512, 256);
    let paint = synthetic_paint(n);
    let desc = standard_scene_with(tris, Reflectance::Sample("paint".into()));
    let t0 = Instant::now();
    let mut scene = prepare(
        &desc,
        Path::new("."),
        &env,
        Some(&paint),
        w,
        h,
        BvhLayout::Cwbvh,
    )
    .unwrap_or_else(|e| panic!("N = {n}, {tris} triangles: {e}"));
    let build_s = t0.elapsed().as_secs_f64();
    scene.geometry.set_kernel(kernel);
    let settings = RenderSettings::uniform(w, h, spp, DEPTH, 0);
    let (t, c) = (Instant::now(), process_cpu_seconds());
    render(&scene, settings, &|| false).unwrap_or_else(|| panic!("render cancelled"));
    let render_s = t.elapsed().as_secs_f64();
    let cpu = match (c, process_cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => f64::NAN,
    };
    let samples = (w * h * spp) as f64;
    ScalingRow {
        n,
        kernel: scene.geometry.kernel(),
        triangles: scene.geometry.triangle_count(),
        wall_sps: samples / render_s,
        cpu_sps: samples / cpu,
        render_s,
        build_s,
    }
}

fn table_row(r: &ScalingRow, base: &ScalingRow) -> String {
    format!(
        "| {} | {} | {:?} | {:.3e} | {:.3e} | {:.2} | {:.2} | {:.2} |",
        r.n,
        r.triangles,
        r.kernel,
        r.wall_sps,
        r.cpu_sps,
        r.cpu_sps / base.cpu_sps,
        r.render_s,
        r.build_s
    )
}

pub fn run_scaling() {
    println!("== trace: scaling (standard scene, glossy paint) ==");
    let (w, h, spp, depth) = (320u32, 240u32, 8u32, DEPTH);
    let best = NodeKernel::detect();
    let base = scaling_render(6, 100_000, w, h, spp, best);
    let mut rows = Vec::new();
    for n in [3, 6, 12, 81] {
        rows.push(scaling_render(n, 100_000, w, h, spp, best));
    }
    for tris in [10_000, 1_000_000] {
        rows.push(scaling_render(6, tris, w, h, spp, best));
    }
    // The node-test kernels side by side (the image is the same bits either way).
    rows.push(scaling_render(6, 100_000, w, h, spp, NodeKernel::Sse));
    let per_cpu = |n: usize| {
        rows.iter()
            .find(|r| r.n == n && r.kernel == best && r.triangles > 50_000 && r.triangles < 500_000)
            .map(|r| r.cpu_sps)
            .unwrap_or(f64::NAN)
    };
    println!(
        "N = 12 per sample (CPU s) ÷ N = 6: {:.2} (goal ≤ 1.20 slower, i.e. ratio of rates ≥ 0.83: {:.2})",
        per_cpu(6) / per_cpu(12),
        per_cpu(12) / per_cpu(6)
    );
    let header = "| N bands | triangles | node test | samples/s (wall) | samples per CPU s | ÷ (N = 6, 100k), per CPU s | render s | BVH build s |\n|---|---|---|---|---|---|---|---|";
    let body: Vec<String> = rows.iter().map(|r| table_row(r, &base)).collect();
    println!("{header}");
    for l in &body {
        println!("{l}");
    }
    let md = format!(
        "# Tracer scaling\n\n\
         Written by `cargo run --release -p specgraph-bench -- trace-scaling` (do not edit by hand).\n\n\
         The standard scene (a (2, 3) torus knot in glossy paint on the synthetic sky, \
         `trace/standard.rs`) at {w}×{h}, {spp} spp, max_depth {depth}, MIS, CWBVH, on this \
         machine's rayon pool ({} threads, shared with other work: compare ratios, not absolutes). \
         Samples/s = camera paths per second of the render alone (wall clock, and per CPU second of \
         the process, which the load of other work disturbs less); the BVH build is listed apart. \
         The N = 6, 100k row is rendered twice (first as the ratio's base) to show the noise; the last row is the same render with obvhs's SSE node test instead of the AVX2 one (same image bits).\n\n\
         {header}\n{}\n",
        rayon::current_num_threads(),
        body.join("\n")
    );
    super::timing::update_readme("trace-scaling", &format!("{header}\n{}\n", body.join("\n")));
    let path: PathBuf = repo().join("docs/trace_scaling.md");
    match std::fs::write(&path, md) {
        Ok(()) => println!("written: {}", path.display()),
        Err(e) => println!("cannot write {}: {e}", path.display()),
    }
}
