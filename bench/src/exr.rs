//! EXR writing speed (issue 15): an 81-band Wiener estimate (a `synthetic_capture` camera-RGB
//! environment through the Nikon D5100's Wiener matrix, materialised to 81 spectral samples)
//! written by specgraph (`io::exr::encode` + the file write, ZIP over 16 scan lines, the
//! `write_image` default) and by OpenImageIO (`bench/oiio_exr.py`, which installs OpenImageIO
//! into bench/.venv: benchmark only) from the same f32 pixels with the same channel names and
//! the same compression, to files in the same folder. Both use the machine's 2 cores (the exr
//! crate compresses blocks on rayon's pool; OpenImageIO's `threads` attribute is printed).
//! Throughput is the uncompressed payload (W × H × 81 × 4 bytes) over the median write time.
//!
//! Size: 2048×1024 by default (680 MB of f32); `SPECGRAPH_BENCH_EXR_FULL=1` runs the issue's
//! 4096×2048 (2.7 GB, three copies in memory at once: not for a shared machine).

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use specgraph_core::{EvalContext, Image, Inputs, Node, SpectralGrid, Value};
use specgraph_formats::exr::{encode, exr_channel_names, ExrCompression, SpectralKind};
use specgraph_nodes::capture::synthetic_capture::SyntheticCapture;
use specgraph_nodes::estimation::sensitivity::SensitivityNode;
use specgraph_nodes::estimation::wiener_estimate::WienerEstimate;
use specgraph_nodes::estimation::wiener_matrix::WienerMatrixNode;
use specgraph_nodes::spectral::illuminant::Illuminant;
use specgraph_nodes::spectral::spectra::Spectra;

use crate::timing::repo;

fn out(node: &impl Node, ctx: &EvalContext, inputs: Inputs, port: &str) -> Result<Value, String> {
    node.evaluate(ctx, &inputs)
        .map_err(|e| e.to_string())?
        .take(port)
        .ok_or_else(|| format!("no `{port}`"))
}

/// The 81-band estimate, materialised.
fn estimate(w: usize, h: usize) -> Result<Image, String> {
    let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, Path::new("."));
    let cap = SyntheticCapture {
        width: w,
        height: h,
        folder: "".into(),
        spectral_truth: false,
        ..Default::default()
    };
    let rgb = out(&cap, &ctx, Inputs::new(), "camera_rgb")?;
    let sens = out(&SensitivityNode::default(), &ctx, Inputs::new(), "out")?;
    let d65 = out(
        &Illuminant {
            spec: "D65".into(),
            ..Default::default()
        },
        &ctx,
        Inputs::new(),
        "out",
    )?;
    let training = out(
        &Spectra {
            source: "builtin:ces99".into(),
            ..Default::default()
        },
        &ctx,
        Inputs::new(),
        "out",
    )?;
    let matrix = out(
        &WienerMatrixNode::default(),
        &ctx,
        Inputs::new()
            .with("sensitivity", sens)
            .with("illuminant", d65)
            .with("training", training),
        "out",
    )?;
    let est = out(
        &WienerEstimate {},
        &ctx,
        Inputs::new().with("image", rgb).with("matrix", matrix),
        "out",
    )?;
    match est {
        Value::Image(i) => Ok(i.materialize()),
        _ => Err("the estimate is not an image".into()),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn run_inner() -> Result<(), String> {
    let full = std::env::var("SPECGRAPH_BENCH_EXR_FULL").is_ok_and(|v| v == "1");
    let (w, h) = if full { (4096, 2048) } else { (2048, 1024) };
    let reps = 3;
    let img = estimate(w, h)?;
    let c = img.stored_channels();
    let payload = (w * h * c * 4) as f64;
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    let ours = dir.path().join("specgraph.exr");
    let mut times = Vec::new();
    let mut size = 0;
    for rep in 0..=reps {
        let t0 = Instant::now();
        let bytes = encode(&img, ExrCompression::Zip).map_err(|e| e.to_string())?;
        std::fs::write(&ours, &bytes).map_err(|e| e.to_string())?;
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        size = bytes.len();
        if rep > 0 {
            times.push(ms);
        }
    }
    let ours_ms = median(times);
    // The same pixels and channel names for OpenImageIO.
    let raw = dir.path().join("pixels.f32");
    let bytes: Vec<u8> = img.data.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&raw, bytes).map_err(|e| e.to_string())?;
    let names = dir.path().join("names.txt");
    let list = exr_channel_names(&img.layout, SpectralKind::of(&img.attrs)).join("\n");
    std::fs::write(&names, list).map_err(|e| e.to_string())?;
    let theirs = dir.path().join("oiio.exr");
    let script = repo().join("bench/oiio_exr.py");
    let o = Command::new("python3")
        .arg(&script)
        .arg(&raw)
        .arg(w.to_string())
        .arg(h.to_string())
        .arg(&names)
        .arg("zip")
        .arg(&theirs)
        .arg(reps.to_string())
        .output()
        .map_err(|e| format!("cannot run python3 {}: {e}", script.display()))?;
    if !o.status.success() {
        return Err(format!(
            "{} failed: {}",
            script.display(),
            String::from_utf8_lossy(&o.stderr).trim()
        ));
    }
    let text = String::from_utf8_lossy(&o.stdout);
    let line = text.lines().last().unwrap_or_default();
    let v: serde_json::Value =
        serde_json::from_str(line).map_err(|e| format!("bad JSON from the script: {e}: {line}"))?;
    let their_ms = v["ms"].as_f64().ok_or("no `ms` in the script's JSON")?;
    let their_size = v["bytes"].as_f64().unwrap_or(f64::NAN);
    let tool = v["tool"].as_str().unwrap_or("OpenImageIO");
    let mbs = |ms: f64| payload / 1e6 / (ms / 1e3);
    println!(
        "EXR write, {w}×{h} × {c} f32 bands (a Wiener estimate, {:.0} MB), ZIP (16 scan lines), \
         median of {reps}:",
        payload / 1e6
    );
    println!("| writer | ms | MB/s | file MB |\n|---|---|---|---|");
    println!(
        "| specgraph (exr crate, parallel blocks) | {ours_ms:.0} | {:.0} | {:.0} |",
        mbs(ours_ms),
        size as f64 / 1e6
    );
    println!(
        "| {tool} ({} threads) | {their_ms:.0} | {:.0} | {:.0} |",
        v["threads"],
        mbs(their_ms),
        their_size / 1e6
    );
    println!(
        "specgraph / OpenImageIO throughput: {:.2} (goal ≥ 1.0)",
        their_ms / ours_ms
    );
    Ok(())
}

pub fn run() {
    if let Err(e) = run_inner() {
        println!("exr: {e}");
    }
}
