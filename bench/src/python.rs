//! `python`: the cost of driving the engine from Python (issue 13).
//!
//! - `g.run()` on a fully cached `graphs/colorimetry.ron` from Python (the graph's in-memory
//!   cache) against the same run in process in Rust (`Engine::run` on one engine, memory
//!   cache): the Python layer's overhead per run.
//! - Handing a 1920×1080×6 float32 output to numpy against a `memcpy` of it (goal ≤ 0.01: a
//!   view, not a copy), measured inside the extension module.
//!
//! The package is built into `target/pyvenv` (as `.ci/test-python.sh` does) when that venv
//! cannot import it yet: `python3 -m venv`, `pip install maturin numpy`, `maturin develop
//! --release`.

use std::path::{Path, PathBuf};
use std::process::Command;

use specgraph_core::exec::{Engine, Quiet, RunOptions};
use specgraph_core::graph;

use crate::timing::{median_ms, repo};

fn venv_python(root: &Path) -> PathBuf {
    root.join("target/pyvenv/bin/python")
}

fn ok(cmd: &mut Command) -> bool {
    cmd.output().map(|o| o.status.success()).unwrap_or(false)
}

/// A venv python that imports specgraph, built if needed; None (and why) if that fails.
fn ensure_package(root: &Path) -> Result<PathBuf, String> {
    let py = venv_python(root);
    if ok(Command::new(&py).args(["-c", "import specgraph"])) {
        return Ok(py);
    }
    println!("(building the Python package into target/pyvenv: maturin develop --release)");
    let venv = root.join("target/pyvenv");
    if !py.exists() && !ok(Command::new("python3").arg("-m").arg("venv").arg(&venv)) {
        return Err("python3 -m venv failed".into());
    }
    if !ok(Command::new(&py).args([
        "-m",
        "pip",
        "install",
        "--quiet",
        "maturin>=1.9.4,<2",
        "numpy",
    ])) {
        return Err("pip install maturin numpy failed".into());
    }
    let built = Command::new(venv.join("bin/maturin"))
        .args(["develop", "--release", "--manifest-path"])
        .arg(root.join("python/Cargo.toml"))
        .env("VIRTUAL_ENV", &venv)
        .output()
        .map_err(|e| e.to_string())?;
    if !built.status.success() {
        return Err(format!(
            "maturin develop failed:\n{}",
            String::from_utf8_lossy(&built.stderr)
        ));
    }
    Ok(py)
}

pub fn run() {
    println!("== python ==");
    let root = repo();
    let py = match ensure_package(&root) {
        Ok(p) => p,
        Err(e) => {
            println!("python section not run: {e}");
            return;
        }
    };
    // The Rust baseline: the same graph, fully cached in one engine's memory cache.
    let reg = specgraph_nodes::builtin_registry();
    let tmp = tempfile::tempdir().expect("temp dir");
    let gdir = tmp.path().join("graphs");
    std::fs::create_dir_all(&gdir).expect("graphs dir");
    let gpath = gdir.join("colorimetry.ron");
    std::fs::copy(root.join("graphs/colorimetry.ron"), &gpath).expect("copy graph");
    let g = graph::load_file(&gpath, &reg, &[]).expect("graph loads");
    let engine = Engine::new(None);
    let opts = RunOptions::default();
    // One run to fill the cache; every timed run after it is fully cached.
    engine.run(&g, &opts, &Quiet).expect("first run");
    let rust_ms = median_ms(50, || {
        let r = engine.run(&g, &opts, &Quiet).expect("run");
        assert!(r.nodes.iter().all(|n| n.status.word() == "cached"));
        r
    });

    let out = Command::new(&py)
        .arg(root.join("python/bench/bench_python.py"))
        .arg(&root)
        .arg("50")
        .output();
    let out = match out {
        Ok(o) if o.status.success() => o,
        Ok(o) => {
            println!(
                "python bench failed:\n{}",
                String::from_utf8_lossy(&o.stderr)
            );
            return;
        }
        Err(e) => {
            println!("python bench failed to start: {e}");
            return;
        }
    };
    let text = String::from_utf8_lossy(&out.stdout);
    let Some(v) = text
        .lines()
        .next_back()
        .and_then(|l| serde_json::from_str::<serde_json::Value>(l).ok())
    else {
        println!("python bench printed no figures: {text}");
        return;
    };
    let f = |k: &str| v.get(k).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
    let (py_ms, view_s, copy_s) = (f("run_ms"), f("handover_s"), f("memcpy_s"));
    println!(
        "colorimetry.ron fully cached run from Python: {py_ms:.3} ms  (same run in process in Rust: {rust_ms:.3} ms; ratio {:.2}, overhead {:.3} ms)",
        py_ms / rust_ms,
        py_ms - rust_ms
    );
    println!(
        "1920x1080x6 f32 output handed to numpy: {:.1} µs  (memcpy of its 47.5 MiB: {:.2} ms; ratio {:.5}, goal <= 0.01)",
        view_s * 1e6,
        copy_s * 1e3,
        view_s / copy_s
    );
}
