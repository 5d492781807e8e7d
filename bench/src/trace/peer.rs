//! The peer comparison: the standard scene in specgraph and in Mitsuba 3 from the same files,
//! their agreement on a grey scene, and the cost per illuminant (Mitsuba re-rendering each,
//! specgraph rendering once and relighting).

use super::common::*;
use super::convergence::*;
use super::export::*;
use super::mitsuba::*;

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
