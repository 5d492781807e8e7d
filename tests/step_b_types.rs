//! Issue 22, "types that reach Step B": a mis-wired Step B graph is refused when it is loaded,
//! with the file, line and column, before any node runs; not after Step A has run for minutes.

mod common;

use std::path::Path;

use common::*;

/// Writes `text` as `graphs/NAME.ron` in a fresh project, then checks that `validate` and
/// `run` both refuse it with exit code 2, that the report starts `NAME.ron:LINE:COL:
/// error[type-mismatch]: node `NODE`` and holds `message`, and that nothing ran: no stats
/// file and no `out/` folder, although the graph holds sinks that could have run on their own.
fn refused_before_anything_runs(
    name: &str,
    text: &str,
    at: (usize, usize),
    node: &str,
    message: &str,
) {
    let p = project();
    let file = format!("graphs/{name}.ron");
    std::fs::write(p.path().join(&file), text).unwrap();
    let stats = p.path().join("stats.json");
    let header = format!(
        "{name}.ron:{}:{}: error[type-mismatch]: node `{node}`",
        at.0, at.1
    );
    let validate = specgraph(p.path(), &["validate", &file]);
    let run = specgraph(
        p.path(),
        &["run", &file, "--stats-json", stats.to_str().unwrap()],
    );
    for (cmd, r) in [("validate", validate), ("run", run)] {
        assert_eq!(r.code, 2, "{name} {cmd}: {}", r.stderr);
        assert!(
            r.stderr.contains(&header),
            "{name} {cmd}: want `{header}` in\n{}",
            r.stderr
        );
        assert!(
            r.stderr.contains(message),
            "{name} {cmd}: want `{message}` in\n{}",
            r.stderr
        );
        assert!(r.stderr.contains("nothing was run"), "{}", r.stderr);
        assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    }
    assert!(!stats.exists(), "{name}: a run started");
    assert!(!p.path().join("out").exists(), "{name}: a sink ran");
}

#[test]
fn a_table_into_to_xyz_is_a_load_error_before_anything_runs() {
    // `cct` outputs a Table; `to_xyz.spectra` takes an Image or Samples. `early` is a sink
    // that does not depend on the mistake: it would run if the graph were checked only when
    // `xyz` runs.
    let text = r#"(
    nodes: [
        (id: "illuminant", type: "illuminant", params: (spec: "D65")),
        (id: "cct", type: "illuminant_cct", inputs: {"illuminant": "illuminant"}),
        (id: "early", type: "write_table", params: (path: "../out/cct.csv"), inputs: {"colours": "cct"}),
        (id: "xyz", type: "to_xyz", inputs: {"spectra": "cct", "illuminant": "illuminant"}),
        (id: "table", type: "write_table", params: (path: "../out/xyz.csv"), inputs: {"colours": "xyz"}),
    ],
)
"#;
    // Line 6, column 57: the `"cct"` after `"spectra": `.
    refused_before_anything_runs(
        "table_into_to_xyz",
        text,
        (6, 57),
        "xyz",
        "input `spectra` takes ImageOrSamples, but `cct.out` is Table",
    );
}

#[test]
fn an_image_through_step_b_into_a_csv_writer_is_a_load_error_before_step_a_runs() {
    // Each Step B node outputs the kind it is given, so `display.out` is an image here, and
    // `write_table` takes samples or a table: refused at load, not after the capture (Step A's
    // stand-in here) has run. By declared types alone the wire would pass: `display.out` is
    // `ImageOrSamples`.
    let text = r#"(
    nodes: [
        (id: "capture", type: "synthetic_capture", params: (width: 64, height: 32, folder: "../out/capture")),
        (id: "camera", type: "sensitivity", params: (camera: "builtin:nikon_d5100")),
        (id: "daylight", type: "illuminant", params: (spec: "D65")),
        (id: "training", type: "spectra", params: (source: "builtin:ces99")),
        (id: "wiener", type: "wiener_matrix",
         inputs: {"sensitivity": "camera", "illuminant": "daylight", "training": "training"}),
        (id: "estimate", type: "wiener_estimate",
         inputs: {"image": "capture.camera_rgb", "matrix": "wiener"}),
        (id: "radiance", type: "illuminant_multiply",
         inputs: {"image": "estimate", "illuminant": "daylight"}),
        (id: "xyz", type: "to_xyz", inputs: {"spectra": "radiance", "illuminant": "daylight"}),
        (id: "display", type: "display", inputs: {"colours": "xyz"}),
        (id: "csv", type: "write_table", params: (path: "../out/rgb.csv"), inputs: {"colours": "display"}),
    ],
)
"#;
    // Line 15, column 96: the `"display"` after `"colours": `.
    refused_before_anything_runs(
        "image_into_write_table",
        text,
        (15, 96),
        "csv",
        "input `colours` takes SamplesOrTable, but `display.out` carries Image here",
    );
}

#[test]
fn the_same_step_b_chain_on_samples_loads_and_runs() {
    // The rule is about the kinds on the wires, not about which nodes meet: Step B on
    // samples ends in samples, which `write_table` takes.
    let p = project();
    let text = r#"(
    nodes: [
        (id: "patches", type: "spectra", params: (source: "builtin:colorchecker")),
        (id: "daylight", type: "illuminant", params: (spec: "D65")),
        (id: "radiance", type: "illuminant_multiply",
         inputs: {"image": "patches", "illuminant": "daylight"}),
        (id: "xyz", type: "to_xyz", inputs: {"spectra": "radiance", "illuminant": "daylight"}),
        (id: "display", type: "display", inputs: {"colours": "xyz"}),
        (id: "csv", type: "write_table", params: (path: "../out/rgb.csv"), inputs: {"colours": "xyz"}),
        (id: "gamut", type: "write_table", params: (path: "../out/gamut.csv"), inputs: {"colours": "display.gamut"}),
    ],
)
"#;
    std::fs::write(p.path().join("graphs/samples.ron"), text).unwrap();
    specgraph(p.path(), &["validate", "graphs/samples.ron"]).ok();
    specgraph(p.path(), &["run", "graphs/samples.ron", "--no-cache"]).ok();
    assert!(p.path().join("out/rgb.csv").exists());
    assert!(p.path().join("out/gamut.csv").exists());
}

#[test]
fn every_shipped_graph_validates_with_the_cli() {
    // tests/loader_fuzz.rs loads every shipped graph through the library; this is the CLI's
    // `validate` on each, in place (their data files are beside them), which also checks the
    // files they read; plugins.ron, which needs its plugins, is left to tests/plugins.rs.
    let dir = repo().join("graphs");
    let mut graphs: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .filter(|p| !p.ends_with("plugins.ron"))
        .collect();
    graphs.sort();
    assert!(graphs.len() >= 8, "{graphs:?}");
    for g in graphs {
        let r = specgraph(Path::new(&repo()), &["validate", g.to_str().unwrap()]);
        // own_photos.ron reads the user's own brackets (`graphs/photos/*.jpg`), which are not
        // shipped: `validate` reports them missing, and must report nothing else.
        let others: Vec<&str> = r
            .stderr
            .lines()
            .filter(|l| l.contains("error[") && !l.contains("error[missing-file]"))
            .collect();
        assert!(others.is_empty(), "{}: {others:#?}", g.display());
        if !g.ends_with("own_photos.ron") {
            assert_eq!(r.code, 0, "{}: {}{}", g.display(), r.stdout, r.stderr);
        }
    }
}
