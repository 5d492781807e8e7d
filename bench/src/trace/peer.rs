//! The peer comparison: the standard scene in specgraph and in Mitsuba 3 from the same files,
//! their agreement on a grey scene, and the cost per illuminant (Mitsuba re-rendering each,
//! specgraph rendering once and relighting).

use super::common::*;
use super::convergence::CONV_REF_SEEDS;
use super::error_metrics::REL_MSE_EPS;
use super::export::*;
use super::idle::Gate;
use super::mitsuba::*;
use super::options::PeerOptions;
use super::{paired, rays};

/// Linear sRGB of the perfect white under `e`, relative to D65's (sRGB white = 1, 1, 1): the RGB
/// scale an RGB renderer can apply to an environment for "illuminant `e`".
pub(super) fn illuminant_rgb(e: &[f64], d65: &[f64]) -> [f64; 3] {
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

/// Step B for one illuminant: the 6-band image → 8-bit sRGB, through the shipped nodes.
pub(super) fn relight(estimated: &Value, spec: &str) -> Value {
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

pub(super) fn illuminant_values(spec: &str) -> Vec<f64> {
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

pub fn run_peer(args: &[String]) {
    let opts = match PeerOptions::from_args(args) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("trace-peer: {e}");
            std::process::exit(2);
        }
    };
    println!("== trace: specgraph vs Mitsuba 3 (standard scene) ==");
    let dir = repo().join("out/bench_trace");
    if let Err(e) = std::fs::create_dir_all(&dir) {
        panic!("{}: {e}", dir.display());
    }
    let obj = dir.join("standard_knot.obj");
    let env_rgb_path = dir.join("env_rgb.exr");
    let env_grey_path = dir.join("env_grey.exr");
    let mesh = match specgraph_render::standard_scene::knot(100_000).build() {
        Ok(m) => m,
        Err(e) => panic!("standard mesh: {e}"),
    };
    if let Err(e) = write_mesh_obj(&obj, &mesh) {
        panic!("{e}");
    }
    let env6 = synthetic_environment(6, 512, 256);
    let env3 = synthetic_environment(3, 512, 256);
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
    let plans = paired::plans(opts.quick);
    let (rounds_s, once_s) = paired::estimate_s(&plans, opts.rounds);
    let rays_s = rays::estimate_s(&opts);
    // The agreement and cost-per-illuminant renders of `single_render_figures`.
    let single_s = if opts.quick { 0.0 } else { 60.0 };
    println!(
        "paired rounds: {} per size and ray set, {} threads each, a job starts when others use ≤ {:.0} % of the machine \
         (waiting up to {:.0} s); estimated duration on an idle 2-core machine: ~{:.1} min \
         (rounds {:.1} min, traversal {:.1} min, single-render figures {:.1} min, references and warm-ups when not cached ≤ {:.1} min)",
        opts.rounds,
        opts.threads,
        100.0 * opts.max_busy,
        opts.idle_timeout.as_secs_f64(),
        (rounds_s + rays_s + single_s + once_s) / 60.0,
        rounds_s / 60.0,
        rays_s / 60.0,
        single_s / 60.0,
        once_s / 60.0
    );
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
    {
        Ok(p) => p,
        Err(e) => panic!("a pool of {} threads: {e}", opts.threads),
    };
    if !opts.quick {
        single_render_figures(
            &dir,
            &obj,
            &desc,
            &env6,
            &paint6,
            &paint3,
            [&env_rgb_path, &env_grey_path],
        );
    }
    let mut gate = Gate::new(opts.max_busy, opts.idle_timeout);
    let config = serde_json::json!({
        "max_depth": DEPTH, "rr_depth": 4,
        "camera": {"look_from": cam.look_from, "look_at": cam.look_at, "up": cam.up,
                    "vfov_deg": cam.vfov_deg},
        "mesh": obj, "env_rgb": env_rgb_path,
        "paint_rgb": [paint3.row(0)[2], paint3.row(0)[1], paint3.row(0)[0]],
        "roughness": 0.05, "ior": 1.5,
    });
    let scene = paired::PeerScene {
        desc: &desc,
        env: &env6,
        paint: &paint6,
        mitsuba_config: config,
        dir: &dir,
    };
    let renders = paired::run(&opts, &mut gate, &pool, &scene);
    match &renders {
        Ok((rows, summary)) => {
            println!("{}\n{rows}", paired::TABLE_HEADER);
            for l in summary {
                println!("{l}");
            }
        }
        Err(e) => println!("paired renders against Mitsuba: not run: {e}"),
    }
    let traversal = rays::run(&opts, &mut gate, &pool, &desc, &mesh, &dir);
    if let Err(e) = &traversal {
        println!("traversal against Embree 4: not run: {e}");
    }
    if opts.quick {
        println!("(--quick: tiny sizes; README.md not updated)");
        return;
    }
    crate::timing::update_readme("trace-peer", &readme_body(&opts, &renders, &traversal));
}

/// The README's `trace-peer` block: the method, then both tables.
fn readme_body(
    opts: &PeerOptions,
    renders: &Result<(String, Vec<String>), String>,
    traversal: &Result<String, String>,
) -> String {
    let mut s = format!(
        "{} paired rounds per size and ray set, {} threads each; a job starts only when other processes use \
         ≤ {:.0} % of the machine (from /proc/stat less our own process tree, over 1 s), and a round any of whose jobs \
         others disturbed beyond that (measured during the job) is dropped and counted. Each figure is the median of \
         the per-round ratios, the range beside it. Samples per wall second: the render alone (ours: the `render` call \
         on a prepared scene; Mitsuba 3 `llvm_ad_spectral` with a 6-band `specfilm` of the virtual camera's Gaussians: \
         `mi.render` in a persistent worker, after a warm-up render that compiled its kernels), 6 bands per path against \
         4 wavelengths, max_depth {DEPTH}. Time to equal object relMSE (ε = {REL_MSE_EPS}): each renderer against its \
         own reference (two independent halves, seeds {:?}, its noise subtracted); our time to Mitsuba's relMSE is \
         interpolated log–log between our two spp of the same round.\n\n",
        opts.rounds,
        opts.threads,
        100.0 * opts.max_busy,
        CONV_REF_SEEDS
    );
    match renders {
        Ok((rows, summary)) => {
            s += &format!("{}\n{rows}\n\n", paired::TABLE_HEADER);
            for l in summary {
                s += &format!("- {l}\n");
            }
        }
        Err(e) => s += &format!("Paired renders against Mitsuba: not run: {e}\n"),
    }
    s += "\nThe fraction of the limit: our BVH traversal against Embree 4 (PyPI `embreex`, one worker process per \
          thread, one ray at a time) on the same mesh and rays, alternating in the same gated rounds.\n\n";
    match traversal {
        Ok(rows) => s += &format!("{}\n{rows}\n", rays::TABLE_HEADER),
        Err(e) => s += &format!("Traversal against Embree 4: not run: {e}\n"),
    }
    s
}

/// The single-render figures that compare no speed: agreement on a grey scene and the cost
/// per illuminant (Mitsuba re-rendering each, specgraph rendering once and relighting), run
/// through `bench/mitsuba_trace.py`.
fn single_render_figures(
    dir: &Path,
    obj: &Path,
    desc: &SceneDesc,
    env6: &Image,
    paint6: &SampleSet,
    paint3: &SampleSet,
    [env_rgb_path, env_grey_path]: [&Path; 2],
) {
    let cam = &desc.camera;
    let grey6 = grey_of(env6, 6);
    // specgraph, standard scene, 6 bands per path.
    let (ours_img, ours_s, _) = timed_render(desc, env6, Some(paint6), SPP, 0);
    // The agreement render: grey sky, grey Lambertian knot.
    let grey_desc = scene_from_obj(
        obj,
        MaterialDesc::Diffuse {
            reflectance: Reflectance::Flat(ALBEDO),
        },
    );
    let (agree, _, _) = timed_render(&grey_desc, &grey6, None, AGREE_SPP, 7);

    // Step B inputs for the relight, built once (they do not depend on the illuminant).
    // The traced bands carry the virtual camera's layout, as `band_project` would give them.
    let StepB {
        wiener,
        bands: bands_layout,
    } = StepB::new();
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
        "variants": ["llvm_ad_spectral"],
        "relight_variants": ["llvm_ad_spectral"],
        "illuminant_rgb": ill_rgb,
        "out_dir": dir,
    });
    let config_path = dir.join("mitsuba_config.json");
    if let Err(e) = std::fs::write(&config_path, config.to_string()) {
        panic!("{}: {e}", config_path.display());
    }
    let peer = run_mitsuba(&config_path);
    println!(
        "settings: {W}×{H}, {SPP} spp, max_depth {DEPTH} bounces (Mitsuba max_depth {}), \
         100k triangles, rr after 3 bounces (Mitsuba rr_depth 4), box filter",
        DEPTH + 1
    );
    let (agree_ours, bg_ours, n_obj) = masked_means(&agree.image, 6, &agree.mask);
    match &peer {
        Err(why) => println!("Mitsuba 3: unavailable: {why}"),
        Ok(p) => {
            let ver = p.json.get("mitsuba_version").and_then(|v| v.as_str());
            println!("Mitsuba {}", ver.unwrap_or("?"));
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
