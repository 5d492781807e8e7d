//! End-to-end tests of the N-band tracer (issue 5) through the real CLI: the shipped
//! `graphs/trace.ron` at a tiny size, relighting without re-rendering, the cache key of meshes
//! named inside a scene file, and bad scenes as clear errors with exit code ≠ 0.

mod common;

use common::*;

/// Tiny settings for the shipped graph: the same nodes and wiring, seconds not minutes.
const SMALL: [&str; 12] = [
    "--set",
    "trace.width=24",
    "--set",
    "trace.height=16",
    "--set",
    "trace.spp=2",
    "--set",
    "trace.max_depth=2",
    "--set",
    "capture.width=64",
    "--set",
    "capture.height=32",
];

#[test]
fn shipped_trace_graph_writes_a_six_band_exr_and_relights_without_re_rendering() {
    let d = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(d.path().join("graphs")).unwrap();
    std::fs::copy(
        repo().join("graphs/trace.ron"),
        d.path().join("graphs/trace.ron"),
    )
    .unwrap();
    let (r, st) = run_with_stats(d.path(), "graphs/trace.ron", &SMALL);
    r.ok();
    assert_eq!(status_of(&st, "trace"), "computed");

    // The N-band EXR: 24×16 (the `--set` sizes), 6 channels in band order carrying the
    // virtual camera (issue 5: "channel names zero-padded so that they sort in band order").
    let exr = d.path().join("out/trace.exr");
    let img = specgraph_formats::exr::read(&exr).unwrap();
    assert_eq!((img.width, img.height, img.channels()), (24, 16, 6));
    assert!(img.data.iter().all(|v| v.is_finite() && *v >= 0.0));
    let names = img.layout.channel_names();
    let mut sorted = names.clone();
    sorted.sort();
    assert_eq!(names, sorted, "channels must sort in band order: {names:?}");
    // The preview PNG has the same size (decoded by the `image` crate's reader in the engine).
    let png = std::fs::read(d.path().join("out/trace_preview.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert_eq!(u32::from_be_bytes([png[16], png[17], png[18], png[19]]), 24);
    assert_eq!(u32::from_be_bytes([png[20], png[21], png[22], png[23]]), 16);

    // Step B only: a new illuminant re-runs the display chain; Step A comes from the cache
    // (the seed paper's point: render once, relight in milliseconds).
    let first_png = png;
    let mut args: Vec<&str> = SMALL.to_vec();
    args.extend(["--set", "daylight.spec=A"]);
    let (r, st) = run_with_stats(d.path(), "graphs/trace.ron", &args);
    r.ok();
    assert_eq!(status_of(&st, "trace"), "cached", "{st:?}");
    assert_eq!(status_of(&st, "display"), "computed", "{st:?}");
    let under_a = std::fs::read(d.path().join("out/trace_preview.png")).unwrap();
    assert_ne!(first_png, under_a, "the preview under A differs from D65's");
}

/// A small graph around a scene: the synthetic sky through `bands` Gaussian bands, a flat
/// 6-band (or `mat_bands`) material set, the tracer and an EXR writer.
fn scene_graph(scene: &str, bands: usize, mat_bands: usize, size: &str) -> String {
    format!(
        r#"(
    grid: (start: 380, end: 780, step: 5),
    nodes: [
        (id: "capture", type: "synthetic_capture", params: (folder: "", width: 32, height: 16)),
        (id: "virtual", type: "sensitivity", params: (camera: "gaussian:{bands}:420-680:60")),
        (id: "mat_camera", type: "sensitivity", params: (camera: "gaussian:{mat_bands}:420-680:60")),
        (id: "env", type: "band_project", inputs: {{"image": "capture.reflectance", "sensitivity": "virtual"}}),
        (id: "chart", type: "spectra", params: (source: "builtin:colorchecker_n_ohta", select: ["red"])),
        (id: "paint", type: "band_project", inputs: {{"image": "chart", "sensitivity": "mat_camera"}}),
        (id: "trace", type: "nband_trace", params: ({size}, spp: 1, max_depth: 2, scene: {scene}),
         inputs: {{"env": "env", "materials": "paint"}}),
        (id: "write", type: "write_image", params: (path: "out/t.exr"), inputs: {{"image": "trace.image"}}),
    ],
)"#
    )
}

const CAMERA: &str = "camera: (look_from: (0, 0, 4), look_at: (0, 0, 0), vfov_deg: 30)";

fn obj_scene(path: &str) -> String {
    format!(
        "({CAMERA}, materials: {{\"m\": Diffuse(reflectance: Sample(\"red\"))}}, \
         objects: [(shape: Obj(path: \"{path}\"), material: \"m\")])"
    )
}

/// One triangle facing the camera.
const TRIANGLE_OBJ: &str = "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";

#[test]
fn a_missing_obj_fails_the_run_naming_the_file_and_writes_nothing() {
    let d = tempfile::tempdir().unwrap();
    let g = d.path().join("g.ron");
    std::fs::write(
        &g,
        scene_graph(&obj_scene("meshes/nope.obj"), 6, 6, "width: 8, height: 8"),
    )
    .unwrap();
    let r = specgraph(d.path(), &["run", "g.ron", "--no-cache"]);
    assert_ne!(r.code, 0, "{}", r.stdout);
    assert!(
        r.stderr.contains("nope.obj") && r.stderr.contains("trace"),
        "{}",
        r.stderr
    );
    assert!(
        !d.path().join("out/t.exr").exists(),
        "no half-written output"
    );
    // A malformed one names the file too (tobj's message, with the path).
    std::fs::create_dir_all(d.path().join("meshes")).unwrap();
    std::fs::write(d.path().join("meshes/nope.obj"), "v 1 2\nf 1 2 3 4 5\n").unwrap();
    let r = specgraph(d.path(), &["run", "g.ron", "--no-cache"]);
    assert_ne!(r.code, 0);
    assert!(r.stderr.contains("nope.obj"), "{}", r.stderr);
}

#[test]
fn absurd_and_empty_image_sizes_are_refused_when_the_graph_loads() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("tri.obj"), TRIANGLE_OBJ).unwrap();
    for (size, needle) in [
        ("width: 100000, height: 8", "too large"),
        ("width: 16384, height: 16384", "too large"),
        ("width: 0, height: 8", "empty"),
    ] {
        let g = d.path().join("g.ron");
        std::fs::write(&g, scene_graph(&obj_scene("tri.obj"), 6, 6, size)).unwrap();
        for args in [
            &["validate", "g.ron"][..],
            &["run", "g.ron", "--no-cache"][..],
        ] {
            let cmd = args[0];
            let r = specgraph(d.path(), args);
            assert_ne!(r.code, 0, "{size} ({cmd})");
            assert!(
                r.stderr.contains(needle) && r.stderr.contains("trace"),
                "{size} ({cmd}): {}",
                r.stderr
            );
        }
    }
    // And from the command line, with `--set` on a good graph.
    std::fs::write(
        d.path().join("g.ron"),
        scene_graph(&obj_scene("tri.obj"), 6, 6, "width: 8, height: 8"),
    )
    .unwrap();
    let r = specgraph(
        d.path(),
        &[
            "run",
            "g.ron",
            "--no-cache",
            "--set",
            "trace.height=1000000",
        ],
    );
    assert_ne!(r.code, 0);
    assert!(r.stderr.contains("too large"), "{}", r.stderr);
}

#[test]
fn an_environment_with_the_wrong_band_count_names_both_inputs() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("tri.obj"), TRIANGLE_OBJ).unwrap();
    std::fs::write(
        d.path().join("g.ron"),
        scene_graph(&obj_scene("tri.obj"), 3, 6, "width: 8, height: 8"),
    )
    .unwrap();
    let r = specgraph(d.path(), &["run", "g.ron", "--no-cache"]);
    assert_ne!(r.code, 0);
    assert!(
        r.stderr.contains("`materials` has 6 bands") && r.stderr.contains("`env` has 3"),
        "{}",
        r.stderr
    );
    // Fewer bands than the tracer supports.
    std::fs::write(
        d.path().join("g.ron"),
        scene_graph(&obj_scene("tri.obj"), 2, 2, "width: 8, height: 8"),
    )
    .unwrap();
    let r = specgraph(d.path(), &["run", "g.ron", "--no-cache"]);
    assert_ne!(r.code, 0);
    assert!(r.stderr.contains("3 to 128"), "{}", r.stderr);
}

#[test]
fn editing_a_mesh_named_in_a_scene_file_re_renders() {
    // The cache key holds the content of the scene file and of every mesh it names (relative
    // to the scene file's folder): editing the OBJ must re-run the tracer, not reuse a stale
    // image; an untouched rerun is cached.
    let d = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(d.path().join("scenes/meshes")).unwrap();
    std::fs::write(d.path().join("scenes/meshes/tri.obj"), TRIANGLE_OBJ).unwrap();
    std::fs::write(d.path().join("scenes/s.ron"), obj_scene("meshes/tri.obj")).unwrap();
    std::fs::write(
        d.path().join("g.ron"),
        scene_graph("\"scenes/s.ron\"", 6, 6, "width: 8, height: 8"),
    )
    .unwrap();
    let (r, st) = run_with_stats(d.path(), "g.ron", &[]);
    r.ok();
    assert_eq!(status_of(&st, "trace"), "computed");
    let first = std::fs::read(d.path().join("out/t.exr")).unwrap();
    let (r, st) = run_with_stats(d.path(), "g.ron", &[]);
    r.ok();
    assert_eq!(status_of(&st, "trace"), "cached");
    // Move the triangle's apex: a different mesh, so a different image.
    std::fs::write(
        d.path().join("scenes/meshes/tri.obj"),
        TRIANGLE_OBJ.replace("v 0 1 0", "v 0.9 1 0"),
    )
    .unwrap();
    let (r, st) = run_with_stats(d.path(), "g.ron", &[]);
    r.ok();
    assert_eq!(status_of(&st, "trace"), "computed", "{st:?}");
    let second = std::fs::read(d.path().join("out/t.exr")).unwrap();
    assert_ne!(first, second);
}
