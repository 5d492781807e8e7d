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

use specgraph_nodes::capture::evaluation::{hdr_benchmark, HdrResult};
use specgraph_nodes::estimation::evaluation::{
    colorchecker_wiener_report, projection_benchmark, virtual_band_table,
};

use crate::timing::repo;

/// The bracket size of the HDR comparison.
const HDR_WIDTH: usize = 512;

/// OpenCV's figures, parsed from the script's JSON line.
struct OpenCv {
    tool: String,
    median: f64,
    p95: f64,
    total_ms: f64,
}

fn opencv(folder: &std::path::Path) -> Result<OpenCv, String> {
    let script = repo().join("bench/opencv_hdr.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(folder)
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
    let v: serde_json::Value =
        serde_json::from_str(line).map_err(|e| format!("bad JSON from the script: {e}: {line}"))?;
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
    let hdr_md = hdr_markdown(&ours, &cv);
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
