//! The capture graphs' shipped bracket (`graphs/data/bracket/`) is exactly what
//! `synthetic_capture` makes: the bytes are the generator's, so the data's provenance is checked.
//! The graphs themselves run through the real CLI in `tests/capture.rs` (which also checks that
//! `graphs/data/hdr.exr` is what `graphs/hdr.ron` writes).
//! Regenerate the bracket with `SPECGRAPH_BLESS=1 cargo test -p specgraph-nodes --test capture_graphs`.

use std::path::{Path, PathBuf};

use specgraph_core::{EvalContext, Inputs, Node, SpectralGrid};
use specgraph_nodes::capture::synthetic_capture::SyntheticCapture;

fn graphs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../graphs")
}

#[test]
fn shipped_bracket_is_what_synthetic_capture_makes() {
    let shipped = graphs_dir().join("data");
    let fresh = tempfile::tempdir().unwrap();
    let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, fresh.path());
    SyntheticCapture {
        width: 128,
        height: 64,
        folder: "bracket".into(),
        spectral_truth: false,
        ..Default::default()
    }
    .evaluate(&ctx, &Inputs::new())
    .unwrap();
    let files = [
        "exposures.csv",
        "response.csv",
        "camera_rgb.exr",
        "camera_rgb.pfm",
    ]
    .into_iter()
    .map(String::from)
    .chain((1..=7).map(|k| format!("exposure_{k:02}.png")));
    for f in files {
        let a = std::fs::read(fresh.path().join("bracket").join(&f)).unwrap();
        let dest = shipped.join("bracket").join(&f);
        if std::env::var_os("SPECGRAPH_BLESS").is_some() {
            std::fs::write(&dest, &a).unwrap();
        }
        let b = std::fs::read(&dest).unwrap_or_else(|e| panic!("graphs/data/bracket/{f}: {e}"));
        assert!(
            a == b,
            "graphs/data/bracket/{f} differs from what synthetic_capture makes (re-bless?)"
        );
    }
}
