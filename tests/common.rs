//! Shared helpers for the end-to-end tests: run the real `specgraph` binary on graphs in
//! temporary folders.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_specgraph"))
}

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

pub struct Run {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

impl Run {
    pub fn ok(&self) -> &Self {
        assert_eq!(
            self.code, 0,
            "stdout:\n{}\nstderr:\n{}",
            self.stdout, self.stderr
        );
        self
    }
}

pub fn specgraph(dir: &Path, args: &[&str]) -> Run {
    let out: Output = Command::new(bin())
        .current_dir(dir)
        .args(args)
        .output()
        .expect("the specgraph binary runs");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// `specgraph run GRAPH --stats-json … EXTRA…` in `dir`: the run and each node's status (empty
/// when no stats were written, e.g. a graph that does not load).
pub fn run_with_stats(dir: &Path, graph: &str, extra: &[&str]) -> (Run, Vec<(String, String)>) {
    let stats = dir.join("stats.json");
    let mut args = vec!["run", graph, "--stats-json", stats.to_str().unwrap()];
    args.extend_from_slice(extra);
    let r = specgraph(dir, &args);
    let st = if stats.exists() {
        statuses(&stats)
    } else {
        Vec::new()
    };
    let _ = std::fs::remove_file(&stats);
    (r, st)
}

/// Status of each node from a stats file.
pub fn statuses(stats: &Path) -> Vec<(String, String)> {
    let text = std::fs::read_to_string(stats).expect("stats file written");
    let v: serde_json::Value = serde_json::from_str(&text).expect("stats are JSON");
    v["nodes"]
        .as_array()
        .expect("nodes array")
        .iter()
        .map(|n| {
            (
                n["id"].as_str().unwrap_or("").to_string(),
                n["status"].as_str().unwrap_or("").to_string(),
            )
        })
        .collect()
}

pub fn status_of(st: &[(String, String)], id: &str) -> String {
    st.iter()
        .find(|(i, _)| i == id)
        .map(|(_, s)| s.clone())
        .unwrap_or_else(|| panic!("node {id} not in stats {st:?}"))
}

/// graphs/paper.ron's capture at test size: 128×64, with the white patch of `merge` moved to
/// where the chart's `white 9.5` lies at that size (see graphs/hdr.ron, same scene).
pub const PAPER_SMALL_CAPTURE: &[&str] = &[
    "--set",
    "capture.width=128",
    "--set",
    "capture.height=64",
    "--set",
    "merge.white=Patch(x: 0, y: 31, width: 3, height: 3, reflectance: 0.8866)",
];

/// A temporary project folder with `graphs/` holding a copy of the shipped colorimetry graph.
pub fn project() -> tempfile::TempDir {
    project_with("colorimetry.ron")
}

/// A temporary project folder with `graphs/` holding a copy of the shipped graph `name`.
pub fn project_with(name: &str) -> tempfile::TempDir {
    let d = tempfile::tempdir().expect("temp dir");
    std::fs::create_dir_all(d.path().join("graphs")).unwrap();
    std::fs::copy(
        repo().join("graphs").join(name),
        d.path().join("graphs").join(name),
    )
    .unwrap();
    d
}

/// A toy relighting graph (tests/relight.rs, tests/view.rs): Step A at toy size (synthetic
/// environment → Wiener → 6 bands → N-band trace of `scene.ron` at `width`×`height`, 4 spp)
/// writing the relightable EXR `out/render.exr`, and Step B under illuminant A up to `xyz`;
/// `extra` holds the test's own nodes. The virtual camera's Wiener matrix is the affine
/// (mean-centred) one, so the relighting's constant column is exercised.
pub fn toy_relight_graph(width: u32, height: u32, extra: &str) -> String {
    let trace = format!(
        r#"        (id: "trace", type: "nband_trace",
         params: (width: {width}, height: {height}, spp: 4, scene: "scene.ron"),
         inputs: {{"env": "env", "materials": "paint_bands"}}),
"#
    );
    format!("({TOY_RELIGHT_HEAD}{trace}{TOY_RELIGHT_TAIL}{extra}    ],\n)")
}

const TOY_RELIGHT_HEAD: &str = r#"
    grid: (start: 380, end: 780, step: 5),
    nodes: [
        (id: "capture", type: "synthetic_capture",
         params: (width: 64, height: 32, folder: "", spectral_truth: false)),
        (id: "camera", type: "sensitivity", params: (camera: "builtin:nikon_d5100")),
        (id: "daylight", type: "illuminant", params: (spec: "D65")),
        (id: "training", type: "spectra", params: (source: "builtin:ces99")),
        (id: "wiener", type: "wiener_matrix",
         inputs: {"sensitivity": "camera", "illuminant": "daylight", "training": "training"}),
        (id: "estimate", type: "wiener_estimate",
         inputs: {"image": "capture.camera_rgb", "matrix": "wiener"}),
        (id: "virtual", type: "sensitivity", params: (camera: "gaussian:6:420-680:60")),
        (id: "virtual_wiener", type: "wiener_matrix", params: (prior: Training(centred: true)),
         inputs: {"sensitivity": "virtual", "training": "training"}),
        (id: "env", type: "band_project", inputs: {"image": "estimate", "sensitivity": "virtual"}),
        (id: "paint_spectra", type: "spectra", params: (source: "builtin:colorchecker", select: ["red"])),
        (id: "paint_bands", type: "band_project",
         inputs: {"image": "paint_spectra", "sensitivity": "virtual"}),
"#;

const TOY_RELIGHT_TAIL: &str = r#"        (id: "relightable", type: "write_image", params: (path: "out/render.exr"),
         inputs: {"image": "trace.image", "reconstruction": "virtual_wiener"}),
        (id: "illuminant", type: "illuminant", params: (spec: "A")),
        (id: "reconstruct", type: "wiener_estimate",
         inputs: {"image": "trace.image", "matrix": "virtual_wiener"}),
        (id: "radiance", type: "illuminant_multiply",
         inputs: {"image": "reconstruct", "illuminant": "illuminant"}),
        (id: "xyz", type: "to_xyz", inputs: {"spectra": "radiance", "illuminant": "illuminant"}),
"#;

/// Every file below `dir` (full paths), sorted.
pub fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The render nodes of graphs/evaluate.ron (the tests set their size).
pub const EVALUATE_TRACES: &[&str] = &[
    "trace_reference",
    "trace_reference_seed1",
    "trace_estimated_env",
    "trace_n3",
    "trace_n6",
    "trace_n9",
    "trace_n12",
    "trace_n16",
    "trace_opt4",
    "trace_opt6",
    "trace_opt8",
    "trace_rgb",
];

/// The optimised virtual cameras of graphs/evaluate.ron.
pub const EVALUATE_OPTIMISED: &[&str] = &["opt_n4", "opt_n6", "opt_n8"];

/// graphs/paper.ron's render at a test size: 64×48 is 3 tile rows (so it splits into 3
/// shards), and its 6-band image (73 728 bytes) is large enough to be a cache blob.
pub const PAPER_SMALL_TRACE: &[&str] = &[
    "--set",
    "trace.width=64",
    "--set",
    "trace.height=48",
    "--set",
    "trace.spp=8",
];
