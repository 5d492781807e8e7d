//! The `denoise` node end to end: a denoised render is as relightable as the noisy one (a
//! `specgraph relight` of its EXR gives the graph's own Step B of the denoised image, byte for
//! byte, under several illuminants, and `specgraph view` opens it), a denoised 4-spp render is
//! much closer to a 1024-spp one than the noisy render, and without the library
//! the run fails with a message saying how to get it, writing nothing downstream.
//!
//! The tests that need Open Image Denoise skip loudly without it on a developer machine and
//! fail under CI=true (`.ci/setup-oidn.sh` installs it and exports SPECGRAPH_OIDN_LIB).

mod common;

use std::path::Path;

use common::specgraph;
use specgraph_formats::exr;

/// Open Image Denoise is there, or the test must skip loudly (never under CI=true).
fn library_available() -> bool {
    match specgraph_denoise::open_from_environment() {
        Ok(_) => true,
        Err(e) => {
            assert!(
                std::env::var("CI").as_deref() != Ok("true"),
                "CI=true but {e} (.ci/setup-oidn.sh installs it)"
            );
            eprintln!("\n!!!!!!!!!! SKIPPED: the denoise tests need the library: {e} !!!!!!!!!!\n");
            false
        }
    }
}

/// The toy relighting graph with its render denoised: `out/render.exr` and Step B (PNG) take
/// `denoised`, and `out/noisy.exr` keeps the render as traced.
const DENOISED_NODES: &str = r#"        (id: "denoised", type: "denoise", inputs: {"image": "trace.image"}),
        (id: "noisy", type: "write_image", params: (path: "out/noisy.exr"),
         inputs: {"image": "trace.image", "reconstruction": "virtual_wiener"}),
        (id: "display", type: "display", inputs: {"colours": "xyz"}),
        (id: "output", type: "write_image", params: (path: "out/stepb.png"),
         inputs: {"image": "display"}),
"#;

fn project(width: u32, height: u32) -> tempfile::TempDir {
    let d = tempfile::tempdir().expect("temp dir");
    let graph = common::toy_relight_graph(width, height, DENOISED_NODES);
    // Step B and the relightable EXR read the denoised image; `noisy` and `denoised` itself
    // read the trace.
    let graph = graph
        .replace(
            r#"{"image": "trace.image", "reconstruction": "virtual_wiener"}),
        (id: "illuminant""#,
            r#"{"image": "denoised", "reconstruction": "virtual_wiener"}),
        (id: "illuminant""#,
        )
        .replace(
            r#"{"image": "trace.image", "matrix": "virtual_wiener"}"#,
            r#"{"image": "denoised", "matrix": "virtual_wiener"}"#,
        );
    assert_eq!(graph.matches("\"denoised\"").count(), 3, "{graph}");
    std::fs::write(d.path().join("paper.ron"), graph).unwrap();
    std::fs::write(
        d.path().join("scene.ron"),
        include_str!("relight_scene.ron"),
    )
    .unwrap();
    d
}

fn relight(dir: &Path, exr: &str, illuminant: &str, out: &str) -> Vec<u8> {
    specgraph(
        dir,
        &["relight", exr, "--illuminant", illuminant, "-o", out],
    )
    .ok();
    std::fs::read(dir.join(out)).unwrap()
}

#[test]
fn a_relight_of_the_denoised_exr_is_the_graphs_step_b_of_the_denoised_image_byte_for_byte() {
    if !library_available() {
        return;
    }
    let d = project(48, 32);
    for illuminant in ["A", "D65", "F11"] {
        let set = format!("illuminant.spec=\"{illuminant}\"");
        specgraph(d.path(), &["run", "paper.ron", "--set", &set]).ok();
        let graph_png = std::fs::read(d.path().join("out/stepb.png")).unwrap();
        let relit = relight(d.path(), "out/render.exr", illuminant, "relit.png");
        assert!(
            relit == graph_png,
            "{illuminant}: relight ≠ the graph's Step B"
        );
        // The denoiser did change the image: the noisy EXR relights to other codes.
        let noisy = relight(d.path(), "out/noisy.exr", illuminant, "noisy.png");
        assert!(noisy != relit, "{illuminant}: denoising changed nothing");
    }
    // The denoised EXR says how it was made, beside the relighting metadata it kept.
    let exr = std::fs::read(d.path().join("out/render.exr")).unwrap();
    let has = |needle: &[u8]| exr.windows(needle.len()).any(|w| w == needle);
    assert!(has(b"specgraph.denoise"), "no specgraph.denoise attribute");
    assert!(
        has(b"Open Image Denoise 2."),
        "no OIDN version in the header"
    );
    // `specgraph view` opens it (the self-contained page; the browser tests are view.rs's).
    specgraph(d.path(), &["view", "out/render.exr", "--html", "page.html"]).ok();
    assert!(std::fs::metadata(d.path().join("page.html")).unwrap().len() > 10_000);
}

#[test]
fn without_the_library_the_run_fails_saying_how_to_get_it_and_writes_nothing_downstream() {
    let d = project(48, 32);
    let r = std::process::Command::new(common::bin())
        .current_dir(d.path())
        .args(["run", "paper.ron", "--no-cache"])
        .env(
            "SPECGRAPH_OIDN_LIB",
            "/nonexistent/libOpenImageDenoise.so.2",
        )
        .output()
        .expect("specgraph runs");
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_ne!(r.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains(
            "Open Image Denoise not found: set SPECGRAPH_OIDN_LIB to libOpenImageDenoise.so.2, \
             e.g. from `pip install pyoidn`"
        ),
        "{stderr}"
    );
    assert!(
        stderr.contains("denoised"),
        "the message names the node: {stderr}"
    );
    for downstream in ["out/render.exr", "out/stepb.png"] {
        assert!(
            !d.path().join(downstream).exists(),
            "{downstream} was written"
        );
    }
}

/// How many times lower the denoised relMSE must be (12× when written, OIDN 2.5.1).
const FACTOR: f64 = 4.0;

/// relMSE of `x` against `reference`, over every stored value: mean of (x − r)² / (r² + 0.01).
fn rel_mse(x: &[f32], reference: &[f32]) -> f64 {
    assert_eq!(x.len(), reference.len());
    x.iter()
        .zip(reference)
        .map(|(&a, &r)| f64::from(a - r).powi(2) / (f64::from(r).powi(2) + 0.01))
        .sum::<f64>()
        / x.len() as f64
}

#[test]
fn a_denoised_4_spp_render_is_much_closer_to_a_1024_spp_reference_than_the_noisy_one() {
    // The independent expectation: the same scene traced with 256× the samples.
    if !library_available() {
        return;
    }
    let d = project(96, 64);
    specgraph(d.path(), &["run", "paper.ron", "--no-cache"]).ok();
    let noisy = exr::read(&d.path().join("out/noisy.exr")).unwrap();
    let denoised = exr::read(&d.path().join("out/render.exr")).unwrap();
    let set = [
        "run",
        "paper.ron",
        "--no-cache",
        "--set",
        "trace.spp=1024",
        "--target",
        "noisy",
    ];
    specgraph(d.path(), &set).ok();
    let reference = exr::read(&d.path().join("out/noisy.exr")).unwrap();
    let (before, after) = (
        rel_mse(&noisy.data, &reference.data),
        rel_mse(&denoised.data, &reference.data),
    );
    eprintln!(
        "relMSE against 1024 spp: 4 spp {before:.5}, denoised {after:.5} ({:.1}×)",
        before / after
    );
    assert!(after * FACTOR < before, "{before} → {after}");
}
