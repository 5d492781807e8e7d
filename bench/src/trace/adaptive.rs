//! Adaptive sampling against uniform spp at equal wall time (issue 10), with a heat map of
//! samples per pixel.

use super::common::*;
use super::convergence::*;
use super::error_metrics::*;

/// The adaptive run whose spp per pixel the heat map shows (at the 64-spp budget): the loosest
/// threshold, the one that beats uniform sampling at equal time.
pub(super) const HEAT_MAP_THRESHOLD: f32 = 0.1;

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
    crate::timing::update_readme(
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
pub(super) fn write_heat_map(path: &Path, spp: &[u32], w: u32, h: u32) -> Result<(), String> {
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
    let png = specgraph_formats::png::rgb8_png(w as usize, h as usize, &rgb)
        .map_err(|e| e.to_string())?;
    std::fs::write(path, png).map_err(|e| format!("{}: {e}", path.display()))
}
