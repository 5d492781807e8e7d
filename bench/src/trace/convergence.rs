//! Time to equal relMSE against each renderer's own reference, ours (cached by settings in
//! `out/bench_trace/`) and Mitsuba's samplers; printed and written into README.md.

use super::common::*;
use super::error_metrics::*;
use super::mitsuba::*;

/// The convergence comparison: resolutions, spp of each half of a reference (each renderer's
/// reference is the mean of two independent halves, seeds [`CONV_REF_SEEDS`]), test spp.
/// Per size: width, height, spp of each reference half. The reference's own noise is
/// subtracted (see [`SplitReference`]), so a 512² reference of 2 × 64 spp still gives
/// unbiased relMSEs; it keeps the section to minutes on 2 cores.
pub(super) const CONV_RES: [[u32; 3]; 2] = [[256, 192, 256], [512, 512, 64]];
/// The JSON config's nominal reference spp (part of Mitsuba's reference cache key).
pub(super) const CONV_REF_SPP: u32 = 256;
pub(super) const CONV_REF_SEEDS: [u64; 2] = [1000, 1001];
pub(super) const CONV_SPP: [u32; 2] = [16, 64];
/// Mitsuba's samplers compared (its reference uses the first low-discrepancy one).
pub(super) const CONV_SAMPLERS: [&str; 3] = ["independent", "ldsampler", "multijitter"];
pub(super) const CONV_REF_SAMPLER: &str = "ldsampler";
/// Our renders for the time-vs-relMSE curve, per size of [`CONV_RES`] (shorter at 512², where
/// each spp costs 5× more).
pub(super) const CONV_LADDERS: [&[u32]; 2] = [&[4, 8, 16, 32, 64, 128], &[8, 16, 32, 64]];
/// Mitsuba's `specfilm` channels: (centre, FWHM) nm of the bench's virtual camera
/// `gaussian:6:420-680:60`, each normalised to unit area.
pub(super) const CONV_BANDS: [[f64; 2]; 6] = [
    [420.0, 60.0],
    [472.0, 60.0],
    [524.0, 60.0],
    [576.0, 60.0],
    [628.0, 60.0],
    [680.0, 60.0],
];
/// Our render at `settings`, read from `out/bench_trace/` when an earlier run stored the same
/// settings (the key names every setting that changes the image, and the tracer's node
/// version), else rendered and stored: (image, mask).
pub(super) fn cached_render(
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
pub(super) struct ConvRow {
    who: String,
    spp: u32,
    wall_s: f64,
    cpu_s: f64,
    err_object: f64,
    err_image: f64,
}

/// Time to equal relMSE, each renderer against its own reference, and samples/s with
/// Mitsuba's 6-band `specfilm`; printed, and written into README.md (`trace-peer` markers).
pub(super) fn print_convergence(
    c: &serde_json::Value,
    desc: &SceneDesc,
    env: &Image,
    paint: &SampleSet,
) {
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
    crate::timing::update_readme(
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
