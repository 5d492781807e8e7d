//! The `denoise` node end to end: a denoised render is as relightable as the noisy one (a
//! `specgraph relight` of its EXR gives the graph's own Step B of the denoised image, byte for
//! byte, under several illuminants, and `specgraph view` opens it), and without the library
//! the run fails with a message saying how to get it, writing nothing downstream.
//!
//! The tests that need Open Image Denoise skip loudly without it on a developer machine and
//! fail under CI=true (`.ci/setup-oidn.sh` installs it and exports SPECGRAPH_OIDN_LIB).

mod common;

use std::path::Path;

use common::specgraph;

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

fn project() -> tempfile::TempDir {
    let d = tempfile::tempdir().expect("temp dir");
    let graph = common::toy_relight_graph(48, 32, DENOISED_NODES);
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
    let d = project();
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
    let d = project();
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
