//! Issue 26's figures: the standard scene at 4, 16 and 64 spp (a) as traced, (b) with
//! `clamp_indirect`, (c) denoised by Open Image Denoise with the render's own albedo and normal
//! (`specgraph-denoise` called directly, as the `denoise` node does), each's relMSE against a
//! high-spp reference (two independent halves, their own noise subtracted: `error_metrics`) and
//! its wall time; the time each needs to reach the noisy 64-spp relMSE; the denoised and noisy
//! 16-spp frames relit under D65, A and F11 against the reference (mean ΔE00,
//! `denoise_relight`); and `docs/denoise_16spp.png`, the 16-spp frame noisy, clamped and
//! denoised side by side.
//!
//! `cargo run --release -p specgraph-bench -- denoise [--quick] [--max-busy PCT]
//! [--idle-timeout S]`: every timed job (render, denoise) starts only when the machine is idle
//! (`idle.rs`; `--quick` runs ungated at 128×96 with a 256-spp reference and touches neither
//! the README nor docs/). Without the library (`SPECGRAPH_OIDN_LIB`) the denoised column says
//! why and the rest still runs.

use std::time::Duration;

use specgraph_denoise::{band_groups, denoise_bands, BandImages, Oidn, OidnDenoiser};

use super::common::*;
use super::convergence::{cached_render, CONV_REF_SEEDS};
use super::denoise_relight::*;
use super::error_metrics::{time_to_reach, SplitReference};
use super::idle::Gate;
use super::options::PeerOptions;

/// The measured sample counts.
const SPPS: [u32; 3] = [4, 16, 64];
const REF_SPP: u32 = 4096;
const QUICK_REF_SPP: u32 = 256;
/// `clamp_indirect`'s band-mean radiance: about 1.4× the reference's 99th-percentile object
/// pixel (band-mean 0.35; median 0.18), so only paths far brighter than any pixel are capped.
/// The standard scene has few such paths (the table prints the share clamped).
const CLAMP_INDIRECT: f32 = 0.5;
const BANDS: usize = 6;

/// One frame: the render and its wall time.
struct Frame {
    render: Rendered,
    render_s: f64,
}

/// A timed job, started when the machine is idle; after 3 disturbed or refused tries it runs
/// anyway and says so (the figure is then marked by the message above it).
fn gated<T>(gate: &Gate, what: &str, f: impl Fn() -> T) -> T {
    for _ in 0..3 {
        match gate.job(&f) {
            Ok((v, _)) => return v,
            Err(why) => println!("  {what}: retried ({why:?})"),
        }
    }
    println!("  {what}: run on a busy machine (its time is not comparable)");
    f()
}

fn settings(w: u32, h: u32, spp: u32, seed: u64, clamp: Option<f32>) -> RenderSettings {
    let mut s = RenderSettings::uniform(w, h, spp, DEPTH, seed);
    s.firefly.clamp_indirect = clamp;
    s
}

/// The denoised frame and the denoise's wall time (device creation excluded: it is once per
/// process, as in the node).
fn denoise(oidn: &Oidn, r: &Rendered, w: u32, h: u32) -> Result<(Vec<f32>, f64), String> {
    let mut d = OidnDenoiser::new(oidn, false).map_err(|e| e.to_string())?;
    let images = BandImages {
        width: w as usize,
        height: h as usize,
        bands: BANDS,
        colour: &r.image,
        albedo: Some(&r.albedo),
        normal: Some(&r.normal),
    };
    let t = Instant::now();
    let out = denoise_bands(&images, &band_groups(BANDS), &mut d).map_err(|e| e.to_string())?;
    Ok((out, t.elapsed().as_secs_f64()))
}

/// One spp's figures: relMSE and wall seconds of each method (denoised: render + denoise).
struct Row {
    spp: u32,
    noisy: (f64, f64),
    clamped: (f64, f64),
    /// The clamp's tally: the share of paths it touched and of the light it removed.
    clamp_share: (f64, f64),
    denoised: Option<(f64, f64)>,
}

pub fn run_denoise(args: &[String]) {
    let opts = match PeerOptions::from_args(args) {
        Ok(o) => o,
        Err(e) => {
            println!("denoise: {e}");
            return;
        }
    };
    let (w, h, ref_spp) = if opts.quick {
        (W / 2, H / 2, QUICK_REF_SPP)
    } else {
        (W, H, REF_SPP)
    };
    let gate = if opts.quick {
        Gate::new(1.0, Duration::from_secs(1))
    } else {
        Gate::new(opts.max_busy, opts.idle_timeout)
    };
    println!(
        "== denoise (issue 26): standard scene, {w}×{h}, depth {DEPTH}, {BANDS} bands, reference {ref_spp} spp, {} threads ==",
        rayon::current_num_threads()
    );
    let oidn = specgraph_denoise::open_from_environment();
    if let Err(e) = &oidn {
        println!("  no denoised column: {e}");
    }
    let env = synthetic_environment(BANDS, 512, 256);
    let paint = synthetic_paint(BANDS);
    let desc = standard_scene_with(100_000, Reflectance::Sample("paint".into()));

    let t = Instant::now();
    if let Err(e) = std::fs::create_dir_all(repo().join("out/bench_trace")) {
        println!("  (cannot create out/bench_trace: {e}; the reference is not cached)");
    }
    let half = |seed| cached_render(&desc, &env, &paint, settings(w, h, ref_spp / 2, seed, None));
    let ((r1, mask), (r2, _)) = (half(CONV_REF_SEEDS[0]), half(CONV_REF_SEEDS[1]));
    let reference = SplitReference::new(r1.clone(), r2.clone(), BANDS);
    let ref_mean: Vec<f32> = r1.iter().zip(&r2).map(|(a, b)| 0.5 * (a + b)).collect();
    println!(
        "  reference: {:.1} s (cached in out/bench_trace/ by its settings)",
        t.elapsed().as_secs_f64()
    );
    let object = |i: usize| mask[i] == 1.0;

    let frame = |spp: u32, clamp: Option<f32>| {
        let s = settings(w, h, spp, 10 + spp as u64, clamp);
        let (render, render_s, _) = gated(&gate, &format!("{spp} spp render"), || {
            timed_render_with(&desc, &env, Some(&paint), s)
        });
        Frame { render, render_s }
    };
    let mut rows = Vec::new();
    let mut frames16 = None;
    for spp in SPPS {
        let noisy = frame(spp, None);
        let clamped = frame(spp, Some(CLAMP_INDIRECT));
        let denoised = match &oidn {
            Ok(o) => match gated(&gate, &format!("{spp} spp denoise"), || {
                denoise(o, &noisy.render, w, h)
            }) {
                Ok(d) => Some(d),
                Err(e) => {
                    println!("  {spp} spp: denoise failed: {e}");
                    None
                }
            },
            Err(_) => None,
        };
        let err = |x: &[f32]| reference.rel_mse(x, &object);
        let f = &clamped.render.firefly;
        let clamp_share = (
            f.clamped as f64 / f.paths.max(1) as f64,
            f.removed as f64 / f.energy.max(1) as f64,
        );
        let row = Row {
            spp,
            noisy: (err(&noisy.render.image), noisy.render_s),
            clamped: (err(&clamped.render.image), clamped.render_s),
            clamp_share,
            denoised: denoised
                .as_ref()
                .map(|(d, ds)| (err(d), noisy.render_s + ds)),
        };
        println!(
            "  {spp:>3} spp: noisy relMSE {:.5} ({:.2} s), clamped {:.5} ({:.2} s), denoised {}",
            row.noisy.0,
            row.noisy.1,
            row.clamped.0,
            row.clamped.1,
            row.denoised
                .map_or("–".into(), |(e, t)| format!("{e:.5} ({t:.2} s)"))
        );
        if spp == 16 {
            frames16 = Some((
                noisy.render.image,
                clamped.render.image,
                denoised.map(|d| d.0),
            ));
        }
        rows.push(row);
    }
    let mut md = table(&rows, w, h, ref_spp);
    md += &reach(&rows);
    if let Some((noisy, clamped, denoised)) = &frames16 {
        md += &relight_and_picture(
            &ref_mean,
            noisy,
            clamped,
            denoised.as_deref(),
            (w, h),
            &object,
            opts.quick,
        );
    }
    md += "\nPeer (Mitsuba 3 `llvm_ad_spectral`): not measured in this section yet; its worker \
           (`bench/mitsuba_worker.py`) renders this scene at any spp (`trace-peer`'s figures).\n";
    md += &format!(
        "\n`SPECGRAPH_OIDN_LIB=…/libOpenImageDenoise.so.2 cargo run --release -p specgraph-bench -- denoise` \
         (reference {REF_SPP} spp at {W}×{H}, cached in `out/bench_trace/`).\n"
    );
    println!("{md}");
    if opts.quick {
        println!("(--quick: README.md not updated)");
    } else {
        crate::timing::update_readme("denoise", &md);
    }
}

fn table(rows: &[Row], w: u32, h: u32, ref_spp: u32) -> String {
    let mut md = format!(
        "relMSE against a {ref_spp}-spp reference (object pixels, the reference's own noise \
         subtracted), {w}×{h}, and wall time (render; denoised: render + denoise). Clamped: \
         `clamp_indirect: Some({CLAMP_INDIRECT})`; denoised: OIDN \"RT\", the render's own \
         albedo and normal.\n\n\
         | spp | noisy relMSE | s | clamped relMSE | s | paths clamped | light removed | denoised relMSE | s |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|---:|\n"
    );
    for r in rows {
        let (dn, dt) = r.denoised.map_or(("–".into(), "–".into()), |(e, t)| {
            (format!("{e:.5}"), format!("{t:.2}"))
        });
        md += &format!(
            "| {} | {:.5} | {:.2} | {:.5} | {:.2} | {:.3} % | {:.3} % | {dn} | {dt} |\n",
            r.spp,
            r.noisy.0,
            r.noisy.1,
            r.clamped.0,
            r.clamped.1,
            100.0 * r.clamp_share.0,
            100.0 * r.clamp_share.1
        );
    }
    md
}

/// The time each method needs to reach the noisy 64-spp relMSE. Noisy and clamped: relMSE ∝
/// 1/spp from their 64-spp point (exact for the unbiased noisy render; for the clamp it ignores
/// its bias, so it is optimistic), time ∝ spp. Denoised: the spp needed interpolated in log–log
/// between the measured (spp, relMSE) points (extended beyond them, flagged), its render time ∝
/// spp at the noisy 64-spp rate, plus the mean denoise time.
fn reach(rows: &[Row]) -> String {
    let Some(last) = rows.last() else {
        return String::new();
    };
    let target = last.noisy.0;
    let s_per_spp = last.noisy.1 / last.spp as f64;
    let spp_clamped = last.spp as f64 * last.clamped.0 / target;
    let t_clamped = spp_clamped * last.clamped.1 / last.spp as f64;
    let mut md = format!(
        "\nTime to reach the noisy {}-spp relMSE ({target:.5}; noisy and clamped: relMSE ∝ 1/spp \
         from their {}-spp point; denoised: spp from the measured points in log–log, render \
         time ∝ spp plus the mean denoise time):\n\n\
         | method | spp needed | s | ÷ noisy |\n|---|---:|---:|---:|\n\
         | noisy | {} | {:.2} | 1.00 |\n\
         | clamped | {spp_clamped:.1} | {t_clamped:.2} | {:.2} |\n",
        last.spp,
        last.spp,
        last.spp,
        last.noisy.1,
        t_clamped / last.noisy.1
    );
    let curve: Option<Vec<(f64, f64)>> = rows
        .iter()
        .map(|r| r.denoised.map(|(e, _)| (r.spp as f64, e)))
        .collect();
    if let Some(curve) = curve {
        let (spp, extended) = time_to_reach(&curve, target);
        let denoise_s = rows
            .iter()
            .filter_map(|r| r.denoised.map(|(_, t)| t - r.noisy.1))
            .sum::<f64>()
            / rows.len() as f64;
        let t = spp * s_per_spp + denoise_s;
        md += &format!(
            "| denoised | {spp:.1}{} | {t:.2} | {:.2} |\n",
            if extended { " (extrapolated)" } else { "" },
            t / last.noisy.1
        );
        if let Some(r16) = rows.iter().find(|r| r.spp == 16) {
            if let Some((e16, t16)) = r16.denoised {
                md += &format!(
                    "\nDenoised 16 spp ÷ noisy {} spp, wall time: **{:.3}** (goal ≤ 0.25); its relMSE {e16:.5} vs {target:.5} ({}).\n",
                    last.spp,
                    t16 / last.noisy.1,
                    if e16 <= target { "reached" } else { "not reached" }
                );
            }
        }
    } else {
        md += "| denoised | – | – | – |\n";
    }
    md
}

/// The 16-spp frames relit under each illuminant against the reference (mean ΔE00 over the
/// object), and the picture (sRGB under D65; `docs/` in a full run, `out/bench_denoise/` with
/// `--quick`).
fn relight_and_picture(
    reference: &[f32],
    noisy: &[f32],
    clamped: &[f32],
    denoised: Option<&[f32]>,
    (w, h): (u32, u32),
    object: &dyn Fn(usize) -> bool,
    quick: bool,
) -> String {
    let step_b = StepB::new();
    let mut md = "\nThe 16-spp frames relit through Step B against the reference relit the same \
                  way: mean ΔE00 over the object (Lab white: the illuminant's perfect diffuser \
                  at the reference's 99th-percentile Y; goal ≤ 1.0 denoised):\n\n\
                  | illuminant | noisy | clamped | denoised |\n|---|---:|---:|---:|\n"
        .to_string();
    let mut picture = Vec::new();
    for (spec, name) in RELIGHT_ILLUMINANTS {
        let r = step_b.xyz(reference, w, h, spec);
        let white = lab_white(&r, spec);
        let n = step_b.xyz(noisy, w, h, spec);
        let c = step_b.xyz(clamped, w, h, spec);
        let d = denoised.map(|d| step_b.xyz(d, w, h, spec));
        let de = |x: &[f32]| mean_delta_e(x, &r, white, object);
        md += &format!(
            "| {name} | {:.2} | {:.2} | {} |\n",
            de(&n),
            de(&c),
            d.as_deref().map_or("–".into(), |d| format!("{:.2}", de(d)))
        );
        if spec == "D65" {
            picture.push(srgb8(&n, white));
            picture.push(srgb8(&c, white));
            if let Some(d) = &d {
                picture.push(srgb8(d, white));
            }
        }
    }
    let dir = if quick {
        repo().join("out/bench_denoise")
    } else {
        repo().join("docs")
    };
    let path = dir.join("denoise_16spp.png");
    let png = side_by_side_png(&picture, w, h, 4);
    match std::fs::create_dir_all(&dir).and_then(|_| std::fs::write(&path, png)) {
        Ok(()) => println!("  wrote {}", path.display()),
        Err(e) => println!("  cannot write {}: {e}", path.display()),
    }
    md += "\n![The standard scene at 16 spp under D65: noisy, clamped, denoised](docs/denoise_16spp.png)\n\n\
           *The standard scene at 16 spp relit under D65: as traced (left), `clamp_indirect` \
           (middle), denoised with albedo and normal (right).*\n";
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows whose noisy relMSE is exactly 1/spp at 0.01 s per spp; clamped the same; denoised
    /// 4× lower at 0.05 s of denoising.
    fn rows() -> Vec<Row> {
        SPPS.iter()
            .map(|&spp| {
                let (e, t) = (1.0 / spp as f64, 0.01 * spp as f64);
                Row {
                    spp,
                    noisy: (e, t),
                    clamped: (e, t),
                    clamp_share: (0.0, 0.0),
                    denoised: Some((e / 4.0, t + 0.05)),
                }
            })
            .collect()
    }

    #[test]
    fn time_to_reach_follows_the_stated_method() {
        let md = reach(&rows());
        // Noisy and clamped need their 64 spp (0.64 s); denoised reaches 1/64 at 16 spp:
        // 16 × 0.01 + 0.05 = 0.21 s, 0.328 of the noisy 64-spp time.
        assert!(md.contains("| clamped | 64.0 | 0.64 | 1.00 |"), "{md}");
        assert!(md.contains("| denoised | 16.0 | 0.21 | 0.33 |"), "{md}");
        assert!(md.contains("wall time: **0.328**"), "{md}");
        assert!(md.contains("(reached)"), "{md}");
    }

    #[test]
    fn without_the_denoiser_its_row_is_empty() {
        let mut r = rows();
        for row in &mut r {
            row.denoised = None;
        }
        let md = reach(&r);
        assert!(md.contains("| denoised | – | – | – |"), "{md}");
        assert!(!md.contains("goal ≤ 0.25"), "{md}");
    }
}
