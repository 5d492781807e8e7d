//! Capture-side figures (issue 4), each beside the baseline it is judged against:
//! - HDR merge of `synthetic_capture` brackets (512×256, 7 exposures 2 stops apart, knee
//!   response, shot + read noise): median / p95 relative error after one global scale with
//!   `Recover` and with the true response (`Csv`), and OpenCV's CalibrateDebevec + MergeDebevec
//!   on the same PNG files (`bench/opencv_hdr.py`, which installs opencv-python-headless into
//!   `bench/.venv`: benchmark only, never a runtime dependency) — error and time ratios;
//! - Wiener estimation of the ColorChecker from simulated Nikon D5100 RGB (Training vs Markov
//!   priors, ΔE00 under D65 and A);
//! - the N = 6, 9, 12 Gaussian-band table (ΔE00 under D65, A, FL11);
//! - Wiener + band projection of a 4096×2048 RGB image to 6 bands, as a ratio to memcpy of the
//!   output bytes, and the peak memory.
//!
//! The HDR comparison and the N-band table are also written to `docs/capture_tables.md`,
//! byte for byte what this section prints between the `--- docs/capture_tables.md ---` markers.

use std::process::Command;

use loo::loo_code_error;
use projection::projection_benchmark;
use specgraph_spectra::evaluation::estimation::{colorchecker_wiener_report, virtual_band_table};
use synthetic::{hdr_benchmark, HdrResult};

use crate::timing::repo;

mod loo;
mod projection;
mod synthetic;

/// The bracket size of the HDR comparison.
const HDR_WIDTH: usize = 512;

/// OpenCV's figures, parsed from the script's JSON line.
struct OpenCv {
    tool: String,
    median: f64,
    p95: f64,
    total_ms: f64,
}

/// Run bench/opencv_hdr.py with `args` and parse the JSON of its last output line.
fn opencv_script<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Result<serde_json::Value, String> {
    let script = repo().join("bench/opencv_hdr.py");
    let out = Command::new("python3")
        .arg(&script)
        .args(args)
        .output()
        .map_err(|e| format!("cannot run python3 {}: {e}", script.display()))?;
    if !out.status.success() {
        return Err(format!(
            "{} failed: {}",
            script.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().last().unwrap_or_default();
    serde_json::from_str(line).map_err(|e| format!("bad JSON from the script: {e}: {line}"))
}

fn opencv(folder: &std::path::Path) -> Result<OpenCv, String> {
    let v = opencv_script(&[folder])?;
    let num = |k: &str| {
        v[k].as_f64()
            .ok_or_else(|| format!("no `{k}` in the script's JSON"))
    };
    Ok(OpenCv {
        tool: v["tool"].as_str().unwrap_or("OpenCV").to_string(),
        median: num("median")?,
        p95: num("p95")?,
        total_ms: num("total_ms")?,
    })
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Three runs of the specgraph merge (read + calibrate + merge, median time) and of OpenCV.
fn hdr_figures() -> Result<(Vec<HdrResult>, Result<OpenCv, String>), String> {
    let tmp = tempfile::tempdir().map_err(|e| e.to_string())?;
    let runs: Vec<Vec<HdrResult>> = (0..3)
        .map(|_| hdr_benchmark(tmp.path(), HDR_WIDTH))
        .collect::<Result<_, _>>()?;
    let mut ours = runs[0].clone();
    for (i, r) in ours.iter_mut().enumerate() {
        r.ms = median(runs.iter().map(|run| run[i].ms).collect());
    }
    let cv: Result<Vec<OpenCv>, String> = (0..3).map(|_| opencv(tmp.path())).collect();
    let cv = cv.map(|mut v| {
        let t = median(v.iter().map(|o| o.total_ms).collect());
        let mut first = v.remove(0);
        first.total_ms = t;
        first
    });
    Ok((ours, cv))
}

fn hdr_markdown(ours: &[HdrResult], cv: &Result<OpenCv, String>) -> String {
    let mut s = format!(
        "### HDR merge\n\n`synthetic_capture` brackets, {HDR_WIDTH}×{}: 7 exposures 2 stops apart, \
         Nikon D5100 under D65, response with a knee, shot + read noise. Relative error of the \
         linear camera RGB after one global scale (the median ratio); time = reading the 7 PNGs + \
         response + merge (median of 3 runs, 2 threads). Issue 4's bounds for `Recover`: median \
         ≤ 1.5 %, p95 ≤ 5 %.\n\n\
         | method | median rel. error | p95 rel. error | ms | error ratio to OpenCV (median) | time ratio to OpenCV |\n\
         |---|---|---|---|---|---|\n",
        HDR_WIDTH / 2
    );
    for r in ours {
        let (er, tr) = match cv {
            Ok(c) => (
                format!("{:.2}", r.median / c.median),
                format!("{:.2}", r.ms / c.total_ms),
            ),
            Err(_) => ("n/a".into(), "n/a".into()),
        };
        s.push_str(&format!(
            "| specgraph `hdr_merge` {} | {:.2} % | {:.2} % | {:.1} | {er} | {tr} |\n",
            r.response,
            100.0 * r.median,
            100.0 * r.p95,
            r.ms
        ));
    }
    match cv {
        Ok(c) => s.push_str(&format!(
            "| {} | {:.2} % | {:.2} % | {:.1} | 1 | 1 |\n",
            c.tool,
            100.0 * c.median,
            100.0 * c.p95,
            c.total_ms
        )),
        Err(e) => s.push_str(&format!("| OpenCV | unavailable: {e} | | | | |\n")),
    }
    s
}

pub fn run() {
    println!("== capture ==");
    let (ours, cv) = match hdr_figures() {
        Ok(x) => x,
        Err(e) => {
            println!("HDR benchmark failed: {e}");
            return;
        }
    };
    let bands = match virtual_band_table() {
        Ok(t) => t,
        Err(e) => format!("N-band table failed: {e}\n"),
    };
    let mut hdr_md = hdr_markdown(&ours, &cv);
    if let Some(real) = run_real() {
        hdr_md.push_str(&format!(
            "\nReal photographs (no ground truth): leave-one-out prediction. For each of the 3 middle \
             exposures, merge the others with the default settings (times from the EXIF, the whole \
             series aligned once by each tool's aligner) and predict its 8-bit codes through the \
             recovered response with one fitted scale per channel; mean absolute code error over \
             codes 10–245, {LOO_MARGIN} px borders left out. Lower is better.\n\n{real}"
        ));
    }
    let md = format!(
        "# Capture-side tables\n\n\
         Regenerated by `cargo run --release -p specgraph-bench -- capture` (issue 4); do not edit \
         by hand.\n\n{hdr_md}\n### N virtual bands\n\n{bands}"
    );
    super::timing::update_readme(
        "capture-hdr",
        &hdr_md[hdr_md.find("| method").unwrap_or(0)..],
    );
    println!("--- docs/capture_tables.md ---\n{md}--- end ---");
    let path = repo().join("docs/capture_tables.md");
    match std::fs::write(&path, &md) {
        Ok(()) => println!("(written to {})", path.display()),
        Err(e) => println!("(could not write {}: {e})", path.display()),
    }

    super::timing::update_readme("capture-bands", &bands);

    match colorchecker_wiener_report() {
        Ok(t) => println!("\n{t}"),
        Err(e) => println!("Wiener report failed: {e}"),
    }

    match projection_benchmark(4096, 2048) {
        Ok(b) => println!(
            "Wiener + projection to {} bands of a {}×{} RGB image (composed into one {}×3 map, \
             applied once): {:.1} ms; memcpy of the {:.0} MiB output: {:.1} ms; ratio {:.2}; peak \
             RSS during the run {} MiB (input {:.0} MiB + output {:.0} MiB; the 81-band image it \
             never allocates would be {:.0} MiB)",
            b.bands,
            b.width,
            b.height,
            b.bands,
            b.ms,
            b.output_mib,
            b.memcpy_ms,
            b.ratio,
            b.peak_mib
                .map(|p| format!("{p:.0}"))
                .unwrap_or_else(|| "n/a".into()),
            b.input_mib,
            b.output_mib,
            b.input_mib / 3.0 * 81.0
        ),
        Err(e) => println!("projection benchmark failed: {e}"),
    }
}

// ---- Real photographs: leave-one-out (issue 14) ----

/// Where the shared real brackets are, if anywhere: `$SPECGRAPH_REAL_BRACKETS`, else
/// `../shared/data/real_brackets` from the project root (or from its parent, for a worktree).
fn real_brackets() -> Option<std::path::PathBuf> {
    let root = repo();
    std::env::var_os("SPECGRAPH_REAL_BRACKETS")
        .map(std::path::PathBuf::from)
        .into_iter()
        .chain([
            root.join("../shared/data/real_brackets"),
            root.join("../../shared/data/real_brackets"),
        ])
        .find(|p| p.is_dir())
}

/// A colour PFM (as bench/opencv_hdr.py writes it) as top-to-bottom RGB floats.
fn read_pfm(path: &std::path::Path) -> Result<(usize, usize, Vec<f32>), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut fields = Vec::new();
    let mut pos = 0;
    while fields.len() < 4 && pos < bytes.len() {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        fields.push(String::from_utf8_lossy(&bytes[start..pos]).to_string());
    }
    pos += 1;
    let bad = || format!("{}: not a colour PFM", path.display());
    if fields.len() < 4 || fields[0] != "PF" {
        return Err(bad());
    }
    let w: usize = fields[1].parse().map_err(|_| bad())?;
    let h: usize = fields[2].parse().map_err(|_| bad())?;
    let little = fields[3].starts_with('-');
    let body = bytes.get(pos..pos + w * h * 12).ok_or_else(bad)?;
    let vals: Vec<f32> = body
        .chunks_exact(4)
        .map(|b| {
            let a = [b[0], b[1], b[2], b[3]];
            if little {
                f32::from_le_bytes(a)
            } else {
                f32::from_be_bytes(a)
            }
        })
        .collect();
    let mut out = Vec::with_capacity(vals.len());
    for y in (0..h).rev() {
        out.extend_from_slice(&vals[y * w * 3..(y + 1) * w * 3]);
    }
    Ok((w, h, out))
}

/// ln of a `code,R,G,B` response table (ours or the script's).
fn ln_response_of(table: &specgraph_core::Table) -> Vec<Vec<f64>> {
    (1..table.columns.len())
        .map(|c| {
            table
                .rows
                .iter()
                .map(|r| match r[c] {
                    specgraph_core::Cell::Num(v) if v > 0.0 => v.ln(),
                    _ => f64::NEG_INFINITY,
                })
                .collect()
        })
        .collect()
}

fn ln_response_csv(path: &std::path::Path) -> Result<Vec<Vec<f64>>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut g = vec![Vec::new(); 3];
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line
            .split(',')
            .map(|f| f.trim().parse().unwrap_or(f64::NAN))
            .collect();
        if v.len() != 4 {
            return Err(format!("{}: bad row {line}", path.display()));
        }
        for (gc, &x) in g.iter_mut().zip(&v[1..]) {
            gc.push(if x > 0.0 { x.ln() } else { f64::NEG_INFINITY });
        }
    }
    Ok(g)
}

/// Border left out of the leave-one-out score (both tools): more than either aligner's largest
/// shift on the series, so every scored pixel was seen by every exposure.
const LOO_MARGIN: usize = 32;

/// The leave-one-out figures of one real series.
pub struct RealLoo {
    pub series: String,
    pub held: Vec<String>,
    pub ours: Vec<f64>,
    pub opencv: Result<(String, Vec<f64>), String>,
    pub shifts: Vec<(i64, i64)>,
    pub ours_ms: f64,
    pub known_shifts_exact: Option<bool>,
}

impl RealLoo {
    fn mean(v: &[f64]) -> f64 {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

fn real_loo(folder: &std::path::Path) -> Result<RealLoo, String> {
    use specgraph_core::{EvalContext, Inputs, Node, SpectralGrid, Value};
    use specgraph_nodes::capture::adapt::{apply_shifts, frames, shift_exposure};
    use specgraph_nodes::capture::hdr_merge::{Align, HdrMerge};
    use specgraph_nodes::capture::load_exposures::LoadExposures;
    use specgraph_nodes::capture::maths::align::{mtb_shifts, split_shift, subpixel_shifts};

    let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, folder);
    // Times from the EXIF: the graph gives none.
    let load = LoadExposures {
        paths: vec!["*.jpg".into()],
        ..Default::default()
    };
    let t0 = std::time::Instant::now();
    let mut o = load
        .evaluate(&ctx, &Inputs::new())
        .map_err(|e| e.to_string())?;
    let Some(Value::Exposures(stack)) = o.take("out") else {
        return Err("no stack".into());
    };
    let n = stack.exposures.len();
    if n < 5 {
        return Err(format!("{n} exposures; leave-one-out needs ≥ 5"));
    }
    let held: Vec<usize> = vec![n / 2 - 1, n / 2, n / 2 + 1];
    // `SPECGRAPH_LOO_PARAMS` (hdr_merge params in RON) tries other settings; the figures in
    // the docs are the defaults'.
    let defaults = match std::env::var("SPECGRAPH_LOO_PARAMS") {
        Ok(text) => {
            let p: HdrMerge = specgraph_core::node::params_from_ron(&text)
                .map_err(|e| format!("SPECGRAPH_LOO_PARAMS: {e}"))?;
            println!("(non-default settings: {p:?})");
            p
        }
        Err(_) => HdrMerge::default(),
    };
    // The aligner: the settings' own, or OpenCV's defaults when they align nothing.
    let aligner = match defaults.align {
        Align::None => Align::OPENCV_DEFAULTS,
        a => a,
    };
    let Align::Mtb {
        max_bits,
        exclude,
        subpixel,
    } = aligner
    else {
        return Err("no alignment".into());
    };
    // The whole series aligned once (as the OpenCV side aligns once with AlignMTB), then each
    // held-out exposure scored against the merge of the others with the settings given (the
    // shifts passed in: `run_shifted`). Frames MTB cannot measure (too dark or bright:
    // specgraph-capture `align::alignable`) stay in place, as `hdr_merge` keeps them. The held-out frame moves
    // by whole pixels only (its codes are scored as they are, never interpolated); the others
    // move by their shifts less the held-out frame's remainder, onto its pixel grid.
    let measured = mtb_shifts(&frames(&stack), max_bits, exclude);
    let totals: Vec<(f64, f64)> = if subpixel {
        subpixel_shifts(&frames(&stack), &measured)
    } else {
        measured
            .iter()
            .map(|s| s.map_or((0.0, 0.0), |(x, y)| (x as f64, y as f64)))
            .collect()
    };
    let shifts: Vec<(i64, i64)> = measured.iter().map(|s| s.unwrap_or((0, 0))).collect();
    let aligned = apply_shifts(&stack, &shifts);
    let (w, h) = (stack.exposures[0].width, stack.exposures[0].height);
    let mut ours = Vec::new();
    for &k in &held {
        let mut others = stack.clone();
        others.exposures.remove(k);
        let (whole, rest) = split_shift(totals[k]);
        let heldout = shift_exposure(&stack.exposures[k], whole);
        let mut moves = totals.clone();
        moves.remove(k);
        let moves: Vec<(f64, f64)> = moves
            .iter()
            .map(|&(x, y)| (x - rest.0, y - rest.1))
            .collect();
        let (img, table, _) = defaults
            .run_shifted(&others, &moves, folder)
            .map_err(|e| e.to_string())?;
        if let Some(dir) = std::env::var_os("SPECGRAPH_LOO_DUMP") {
            dump_loo(std::path::Path::new(&dir), k, &heldout, &img, &table)?;
        }
        ours.push(loo_code_error(
            &heldout.data,
            &img.data,
            &ln_response_of(&table),
            heldout.time,
            (w, h),
            LOO_MARGIN,
        )?);
    }
    if subpixel {
        println!(
            "sub-pixel shifts: {}",
            totals
                .iter()
                .map(|(x, y)| format!("({x:.2}, {y:.2})"))
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
    let ours_ms = t0.elapsed().as_secs_f64() * 1e3;

    // Known offsets on the real photographs: moving the aligned frames by them again must be
    // measured back exactly. MTB is not idempotent (re-measuring an aligned frame can give a
    // 1 px residual, OpenCV's AlignMTB as well: exposure 1/60 s of canon_550d measures (0, 1)
    // in both), so the expectation is the residual minus the move.
    let moves = [(-20, 13), (17, -20), (0, 0), (20, 20), (-9, -4)];
    let residual = mtb_shifts(&frames(&aligned), max_bits, exclude);
    let mut moved = aligned.clone();
    let pivot = n / 2;
    let move_of = |j: usize| {
        if j == pivot {
            (0, 0)
        } else {
            moves[j % moves.len()]
        }
    };
    for (j, e) in moved.exposures.iter_mut().enumerate() {
        *e = shift_exposure(e, move_of(j));
    }
    let back = mtb_shifts(&frames(&moved), max_bits, exclude);
    // Over the frames MTB measures (both times: the move does not change that).
    // Exact to a pixel: MTB is not idempotent, and a frame already aligned may also be kept in
    // place (no shift clearly better than none: `None`, taken as no shift).
    let misses: Vec<String> = back
        .iter()
        .zip(&residual)
        .enumerate()
        .filter(|&(j, (s, r))| {
            let m = move_of(j);
            let r = r.unwrap_or((0, 0));
            match s {
                Some(s) => (s.0 - (r.0 - m.0)).abs() > 1 || (s.1 - (r.1 - m.1)).abs() > 1,
                None => m != (0, 0),
            }
        })
        .map(|(j, (s, r))| {
            format!(
                "exposure {j} moved by {:?}: measured {s:?}, residual before the move {r:?}",
                move_of(j)
            )
        })
        .collect();
    if !misses.is_empty() {
        println!("known offsets missed: {}", misses.join("; "));
    }
    let exact = misses.is_empty();

    if std::env::var_os("SPECGRAPH_LOO_NO_OPENCV").is_some() {
        let name = |k: usize| stack.exposures[k].path.display().to_string();
        return Ok(RealLoo {
            series: folder.display().to_string(),
            held: held.iter().map(|&k| name(k)).collect(),
            ours,
            opencv: Err("skipped (SPECGRAPH_LOO_NO_OPENCV)".into()),
            shifts,
            ours_ms,
            known_shifts_exact: Some(exact),
        });
    }
    let tmp = tempfile::tempdir().map_err(|e| e.to_string())?;
    let pairs: Vec<String> = stack
        .exposures
        .iter()
        .map(|e| format!("{}:{}", e.path.display(), e.time))
        .collect();
    let cv = opencv_loo(tmp.path(), &held, &pairs, &stack);
    let name = |k: usize| {
        stack.exposures[k]
            .path
            .file_name()
            .map(|f| f.to_string_lossy().to_string())
            .unwrap_or_default()
    };
    Ok(RealLoo {
        series: folder
            .file_name()
            .map(|f| f.to_string_lossy().to_string())
            .unwrap_or_default(),
        held: held.iter().map(|&k| name(k)).collect(),
        ours,
        opencv: cv,
        shifts,
        ours_ms,
        known_shifts_exact: Some(exact),
    })
}

/// `SPECGRAPH_LOO_DUMP=DIR`: the inputs of one held-out score, for error maps in a script:
/// `loo_K_held.u16` (the held-out codes), `loo_K_merge.f32` (the merge of the others), both
/// little-endian, row-major RGB, and `loo_K_response.csv`.
fn dump_loo(
    dir: &std::path::Path,
    k: usize,
    held: &specgraph_core::Exposure,
    img: &specgraph_core::Image,
    table: &specgraph_core::Table,
) -> Result<(), String> {
    let put = |name: String, bytes: Vec<u8>| {
        std::fs::write(dir.join(&name), bytes).map_err(|e| format!("{name}: {e}"))
    };
    put(
        format!("loo_{k}_held.u16"),
        held.data.iter().flat_map(|v| v.to_le_bytes()).collect(),
    )?;
    put(
        format!("loo_{k}_merge.f32"),
        img.data.iter().flat_map(|v| v.to_le_bytes()).collect(),
    )?;
    let csv = specgraph_nodes::io::write_table::table_csv(table)?;
    put(format!("loo_{k}_response.csv"), csv.into_bytes())
}

/// The OpenCV side of [`real_loo`]: bench/opencv_hdr.py --loo, scored by the same code.
fn opencv_loo(
    tmp: &std::path::Path,
    held: &[usize],
    pairs: &[String],
    stack: &specgraph_core::ExposureStack,
) -> Result<(String, Vec<f64>), String> {
    let held_list = held
        .iter()
        .map(|k| k.to_string())
        .collect::<Vec<_>>()
        .join(",");
    let mut args: Vec<std::ffi::OsString> = vec!["--loo".into(), tmp.into(), held_list.into()];
    args.extend(pairs.iter().map(std::ffi::OsString::from));
    let v = opencv_script(&args)?;
    let tool = v["tool"].as_str().unwrap_or("OpenCV").to_string();
    println!("OpenCV AlignMTB shifts: {}", v["shifts"]);
    let mut errs = Vec::new();
    for &k in held {
        let (pw, ph, rad) = read_pfm(&tmp.join(format!("cv_{k}.pfm")))?;
        let g = ln_response_csv(&tmp.join(format!("cv_{k}_response.csv")))?;
        let codes = specgraph_nodes::capture::maths::raster::read_codes(
            &tmp.join(format!("cv_{k}_held.png")),
        )
        .map_err(|e| e.to_string())?;
        errs.push(loo_code_error(
            &codes.data,
            &rad,
            &g,
            stack.exposures[k].time,
            (pw, ph),
            LOO_MARGIN,
        )?);
    }
    Ok((tool, errs))
}

/// Every series under the shared real brackets folder (each a folder of JPEGs with EXIF).
pub fn run_real() -> Option<String> {
    let Some(root) = real_brackets() else {
        println!(
            "real photographs: no real_brackets folder (set SPECGRAPH_REAL_BRACKETS); skipped"
        );
        return None;
    };
    let mut series: Vec<_> = std::fs::read_dir(&root)
        .map(|d| {
            d.filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.is_dir())
                .collect()
        })
        .unwrap_or_default();
    series.sort();
    let mut rows = String::new();
    for s in series {
        match real_loo(&s) {
            Ok(r) => {
                let ours = RealLoo::mean(&r.ours);
                println!(
                    "{}: held out {:?}; specgraph LOO code error per held-out exposure {:?} (mean {ours:.2}, {:.0} ms); MTB shifts {:?}; known ±20 px offsets measured exactly to a pixel: {:?}",
                    r.series, r.held, r.ours, r.ours_ms, r.shifts, r.known_shifts_exact
                );
                let (cv_cell, ratio) = match &r.opencv {
                    Ok((tool, e)) => {
                        let m = RealLoo::mean(e);
                        println!(
                            "{}: {tool}: {e:?} (mean {m:.2}); ratio specgraph/OpenCV {:.2}",
                            r.series,
                            ours / m
                        );
                        (format!("{m:.2}"), format!("{:.2}", ours / m))
                    }
                    Err(e) => {
                        println!("{}: OpenCV unavailable: {e}", r.series);
                        ("n/a".into(), "n/a".into())
                    }
                };
                rows.push_str(&format!(
                    "| real photographs `{}` ({} handheld JPEGs, held out {}) | {ours:.2} | {cv_cell} | {ratio} |\n",
                    r.series,
                    r.shifts.len(),
                    r.held.join(", ")
                ));
            }
            Err(e) => println!("{}: real-photograph LOO failed: {e}", s.display()),
        }
    }
    (!rows.is_empty()).then(|| {
        format!(
            "| series | specgraph LOO code error | OpenCV AlignMTB + Debevec | ratio |\n|---|---|---|---|\n{rows}"
        )
    })
}
