//! Issue 21: the cache must never serve a stale result, however the graph's path is typed.
//!
//! The bug this pins: with the graph named `graphs/x.ron`, `nband_trace`'s scene file list was
//! already joined to the graph's folder and the scheduler joined the folder again, so the
//! mesh's key read a file that does not exist (`graphs/graphs/…`), and an edited mesh was
//! served from the cache; `validate` reported the same doubled path as missing.
//!
//! The matrix: each way of naming the graph (relative with a folder, absolute from another
//! folder, from inside its folder, through a symlinked folder) × each kind of file a node
//! reads (scene RON, OBJ, PLY, reflectance CSV, exposure JPEG, response CSV). Plugins read no
//! files (the plugin ABI declares none), so there is no plugin row. The expectation for each
//! edit is the graph's own structure: the reader and its descendants re-run, everything else
//! is a cache hit; restoring the file hits every entry again (only the sink, whose file on
//! disk was overwritten by the edited run, writes it back); an untouched run is a hit in every
//! naming form; `validate` finds no missing file.

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use common::{specgraph, statuses};

/// The graph, in `proj/graphs/x.ron`; every file it reads lives outside its folder, reached
/// with `..`, and the meshes are named relative to the scene file.
const GRAPH: &str = r#"(
    grid: (start: 380, end: 780, step: 10),
    nodes: [
        (id: "exposures", type: "load_exposures",
         params: (paths: ["../shots/*.jpg"], camera: "srgb", times: [0.01, 0.04, 0.16])),
        (id: "merge", type: "hdr_merge", params: (response: Csv("../data/response.csv")),
         inputs: {"exposures": "exposures"}),
        (id: "camera", type: "sensitivity", params: (camera: "builtin:srgb")),
        (id: "light", type: "illuminant", params: (spec: "D65")),
        (id: "training", type: "spectra", params: (source: "builtin:ces99")),
        (id: "capture_wiener", type: "wiener_matrix",
         inputs: {"sensitivity": "camera", "illuminant": "light", "training": "training"}),
        (id: "environment", type: "wiener_estimate",
         inputs: {"image": "merge", "matrix": "capture_wiener"}),
        (id: "virtual", type: "sensitivity", params: (camera: "gaussian:6:420-670:50")),
        (id: "env", type: "band_project", inputs: {"image": "environment", "sensitivity": "virtual"}),
        (id: "paint_spectra", type: "spectra", params: (source: "csv:../data/paint.csv")),
        (id: "paint", type: "band_project", inputs: {"image": "paint_spectra", "sensitivity": "virtual"}),
        (id: "trace", type: "nband_trace",
         params: (width: 16, height: 12, spp: 2, max_depth: 2, scene: "../scene/scene.ron"),
         inputs: {"env": "env", "materials": "paint"}),
        (id: "out", type: "write_image", params: (path: "out/x.exr"), inputs: {"image": "trace.image"}),
    ],
)"#;

/// Node → its inputs' nodes, as in [`GRAPH`]; the expected re-runs are computed from it.
const EDGES: &[(&str, &[&str])] = &[
    ("merge", &["exposures"]),
    ("capture_wiener", &["camera", "light", "training"]),
    ("environment", &["merge", "capture_wiener"]),
    ("env", &["environment", "virtual"]),
    ("paint", &["paint_spectra", "virtual"]),
    ("trace", &["env", "paint"]),
    ("out", &["trace"]),
];

const ALL: &[&str] = &[
    "exposures",
    "merge",
    "camera",
    "light",
    "training",
    "capture_wiener",
    "environment",
    "virtual",
    "env",
    "paint_spectra",
    "paint",
    "trace",
    "out",
];

/// `reader` and every node that depends on it.
fn descendants(reader: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::from([reader.to_string()]);
    loop {
        let before = out.len();
        for (node, inputs) in EDGES {
            if inputs.iter().any(|i| out.contains(*i)) {
                out.insert(node.to_string());
            }
        }
        if out.len() == before {
            return out;
        }
    }
}

fn scene(vfov: u32) -> String {
    format!(
        r#"(
    camera: (look_from: (0, 1, 4), look_at: (0, 0.3, 0), vfov_deg: {vfov}),
    materials: {{
        "paint": GlossyPaint(reflectance: Sample("paint"), roughness: 0.1, ior: 1.5),
        "grey": Diffuse(reflectance: Flat(0.5)),
    }},
    objects: [
        (shape: Obj(path: "meshes/quad.obj"), material: "paint"),
        (shape: Ply(path: "meshes/tri.ply"), material: "grey"),
    ],
)"#
    )
}

/// A quad facing the camera whose top edge is at height `top`.
fn obj(top: f32) -> String {
    format!("v -1.5 0 -1\nv 1.5 0 -1\nv 1.5 {top} -1\nv -1.5 {top} -1\nf 1 2 3\nf 1 3 4\n")
}

fn ply(y: f32) -> String {
    format!(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
         property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
         -2 0 1\n2 0 1\n0 {y} 1\n3 0 1 2\n"
    )
}

fn paint_csv(gain: f64) -> String {
    let mut s = String::from("wavelength_nm,paint\n");
    for k in 0..=40 {
        let wl = 380 + 10 * k;
        let v = (0.1 + 0.8 * f64::from(k) / 40.0) * gain;
        s.push_str(&format!("{wl},{v:.4}\n"));
    }
    s
}

fn response_csv(gamma: f64) -> String {
    let mut s = String::from("code,R,G,B\n");
    for c in 0..=255 {
        let v = (f64::from(c) / 255.0).powf(gamma).max(1e-6);
        s.push_str(&format!("{c},{v:.6},{v:.6},{v:.6}\n"));
    }
    s
}

/// One bracket frame: a horizontal gradient scaled by the frame's exposure, plus `tint`.
fn jpeg(frame: u32, tint: u8) -> Vec<u8> {
    let img = image::RgbImage::from_fn(16, 8, |x, y| {
        let base = (20 + 12 * x + 5 * y) as f32 * (1 << (2 * frame)) as f32 / 4.0;
        let v = base.min(250.0) as u8;
        image::Rgb([v, v.saturating_add(tint), v / 2 + 10])
    });
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 95)
        .encode_image(&img)
        .unwrap();
    out
}

/// A kind of file read: where it lives in the project, its reader, and its content for a
/// variant (0 = the original; each naming form edits to its own variant, so every edit is
/// content the cache has not seen).
struct FileKind {
    name: &'static str,
    path: &'static str,
    reader: &'static str,
    content: fn(u32) -> Vec<u8>,
}

const KINDS: &[FileKind] = &[
    FileKind {
        name: "scene RON",
        path: "scene/scene.ron",
        reader: "trace",
        content: |v| scene(35 + 3 * v).into_bytes(),
    },
    FileKind {
        name: "OBJ mesh",
        path: "scene/meshes/quad.obj",
        reader: "trace",
        content: |v| obj(1.6 - 0.3 * v as f32).into_bytes(),
    },
    FileKind {
        name: "PLY mesh",
        path: "scene/meshes/tri.ply",
        reader: "trace",
        content: |v| ply(1.2 - 0.25 * v as f32).into_bytes(),
    },
    FileKind {
        name: "reflectance CSV",
        path: "data/paint.csv",
        reader: "paint_spectra",
        content: |v| paint_csv(1.0 - 0.1 * f64::from(v)).into_bytes(),
    },
    FileKind {
        name: "exposure JPEG",
        path: "shots/b.jpg",
        reader: "exposures",
        content: |v| jpeg(1, (v * 20) as u8),
    },
    FileKind {
        name: "response CSV",
        path: "data/response.csv",
        reader: "merge",
        content: |v| response_csv(2.2 + 0.1 * f64::from(v)).into_bytes(),
    },
];

/// The project: `root/proj/` with the graph and its files, and `root/link` → `proj/graphs`.
fn project() -> (tempfile::TempDir, PathBuf) {
    let root = tempfile::tempdir().unwrap();
    let proj = root.path().join("proj");
    for d in ["graphs", "scene/meshes", "data", "shots"] {
        std::fs::create_dir_all(proj.join(d)).unwrap();
    }
    std::fs::write(proj.join("graphs/x.ron"), GRAPH).unwrap();
    for k in KINDS {
        std::fs::write(proj.join(k.path), (k.content)(0)).unwrap();
    }
    std::fs::write(proj.join("shots/a.jpg"), jpeg(0, 0)).unwrap();
    std::fs::write(proj.join("shots/c.jpg"), jpeg(2, 0)).unwrap();
    std::os::unix::fs::symlink(proj.join("graphs"), root.path().join("link")).unwrap();
    (root, proj)
}

/// A way of naming the graph: (label, working directory, graph argument).
fn forms(root: &Path) -> Vec<(&'static str, PathBuf, String)> {
    let proj = root.join("proj");
    vec![
        (
            "relative with a folder",
            proj.clone(),
            "graphs/x.ron".into(),
        ),
        (
            "absolute, from another folder",
            proj.join("shots"),
            proj.join("graphs/x.ron").display().to_string(),
        ),
        (
            "from inside its folder",
            proj.join("graphs"),
            "x.ron".into(),
        ),
        (
            "through a symlinked folder",
            root.to_path_buf(),
            "link/x.ron".into(),
        ),
    ]
}

/// Run in `cwd` and return the nodes that were computed (every node must be in the stats).
fn computed(cwd: &Path, graph: &str, what: &str) -> BTreeSet<String> {
    let stats = cwd.join("file-identity-stats.json");
    let r = specgraph(
        cwd,
        &["run", graph, "--stats-json", stats.to_str().unwrap()],
    );
    assert_eq!(r.code, 0, "{what}: run failed:\n{}\n{}", r.stdout, r.stderr);
    let st = statuses(&stats);
    std::fs::remove_file(&stats).unwrap();
    assert_eq!(st.len(), ALL.len(), "{what}: {st:?}");
    st.into_iter()
        .filter(|(_, s)| {
            assert!(s == "computed" || s == "cached", "{what}: status {s}");
            s == "computed"
        })
        .map(|(id, _)| id)
        .collect()
}

fn set(ids: &[&str]) -> BTreeSet<String> {
    ids.iter().map(|s| s.to_string()).collect()
}

#[test]
fn every_naming_form_and_every_file_kind_reruns_exactly_the_reader_and_never_serves_stale() {
    let (root, proj) = project();
    let forms = forms(root.path());
    let (_, cwd0, g0) = &forms[0];
    assert_eq!(computed(cwd0, g0, "first run"), set(ALL));

    // Untouched: a hit in every naming form, sinks included; validate finds every file.
    for (label, cwd, g) in &forms {
        assert_eq!(computed(cwd, g, label), set(&[]), "untouched, {label}");
        let v = specgraph(cwd, &["validate", g]);
        assert_eq!(v.code, 0, "validate, {label}:\n{}\n{}", v.stdout, v.stderr);
    }

    for kind in KINDS {
        let file = proj.join(kind.path);
        let expected = descendants(kind.reader);
        for (variant, (label, cwd, g)) in forms.iter().enumerate() {
            let what = format!("{} edited, graph named {label}", kind.name);
            std::fs::write(&file, (kind.content)(variant as u32 + 1)).unwrap();
            assert_eq!(computed(cwd, g, &what), expected, "{what}");
            assert_eq!(computed(cwd, g, &what), set(&[]), "{what}, run again");
            std::fs::write(&file, (kind.content)(0)).unwrap();
            // Every entry of the original content is still cached; only the sink writes its
            // file back (the edited run overwrote it).
            let what = format!("{} restored, graph named {label}", kind.name);
            assert_eq!(computed(cwd, g, &what), set(&["out"]), "{what}");
        }
    }
}

#[test]
fn a_render_of_an_edited_mesh_is_the_edited_meshs_render_in_every_naming_form() {
    // The stale result itself: run, edit the mesh, run again in the same naming form; the
    // written EXR must be the edited mesh's render, which a run without the cache gives.
    let (root, proj) = project();
    let out = proj.join("graphs/out/x.exr");
    let mesh = proj.join("scene/meshes/quad.obj");
    let mut seen = Vec::new();
    for (variant, (label, cwd, g)) in forms(root.path()).iter().enumerate() {
        let before = 1.6 - 0.2 * variant as f32;
        std::fs::write(&mesh, obj(before)).unwrap();
        specgraph(cwd, &["run", g]).ok();
        std::fs::write(&mesh, obj(before - 0.5)).unwrap();
        specgraph(cwd, &["run", g]).ok();
        let bytes = std::fs::read(&out).unwrap();
        specgraph(cwd, &["run", g, "--no-cache"]).ok();
        assert_eq!(
            bytes,
            std::fs::read(&out).unwrap(),
            "{label}: served a stale render"
        );
        assert!(
            !seen.contains(&bytes),
            "{label}: the edit did not change the render"
        );
        seen.push(bytes);
    }
}

#[test]
fn validate_resolves_each_declared_file_once_and_locates_a_missing_one() {
    let (root, proj) = project();
    std::fs::remove_file(proj.join("scene/meshes/tri.ply")).unwrap();
    for (label, cwd, g) in forms(root.path()) {
        let v = specgraph(&cwd, &["validate", &g]);
        assert_eq!(v.code, 2, "{label}: {}{}", v.stdout, v.stderr);
        // The one missing file, named once (never a doubled `graphs/graphs/` path), and
        // located at the node that reads it.
        let named: Vec<&str> = v
            .stderr
            .lines()
            .filter(|l| l.contains("cannot read"))
            .collect();
        assert_eq!(named.len(), 1, "{label}: {}", v.stderr);
        assert!(
            named[0].contains("tri.ply") && !named[0].contains("graphs/graphs"),
            "{label}: {}",
            v.stderr
        );
        assert!(v.stderr.contains("trace"), "{label}: {}", v.stderr);
    }
}

#[test]
fn the_same_graph_in_two_folders_shares_every_entry_but_each_writes_its_own_files() {
    // Content keys make a copy of the project a cache hit everywhere, but a sink's result is
    // where its files are: the copy must write its own, not trust the first folder's.
    let (a, proj_a) = project();
    let (b, proj_b) = project();
    let cache = a.path().join("shared-cache");
    let c = cache.to_str().unwrap();
    let stats = a.path().join("stats.json");
    let s = stats.to_str().unwrap();
    specgraph(&proj_a, &["run", "graphs/x.ron", "--cache", c]).ok();
    specgraph(
        &proj_b,
        &["run", "graphs/x.ron", "--cache", c, "--stats-json", s],
    )
    .ok();
    let computed: Vec<String> = statuses(&stats)
        .into_iter()
        .filter(|(_, st)| st == "computed")
        .map(|(id, _)| id)
        .collect();
    assert_eq!(computed, ["out"]);
    let out = |p: &Path| std::fs::read(p.join("graphs/out/x.exr")).unwrap();
    assert_eq!(out(&proj_a), out(&proj_b));
    drop(b);
}
