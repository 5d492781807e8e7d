//! End-to-end tests of third-party node plugins (issue: plugins): the example plugins and the
//! misbehaving fixtures are built by cargo, loaded by the real `specgraph` binary, and run in
//! graphs. Every failure must be a clear error naming the plugin file (and node), never a crash.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use common::*;

/// Build the plugin crates once per test binary (a no-op when `cargo build --workspace` has
/// already built them) and return the folder holding the libraries.
fn plugin_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let status = Command::new(cargo)
            .current_dir(repo())
            .args([
                "build",
                "--release",
                "-p",
                "specgraph-plugin-filmic",
                "-p",
                "specgraph-plugin-led",
                "-p",
                "specgraph-fixture-misbehaving",
                "-p",
                "specgraph-fixture-duplicate",
                "-p",
                "specgraph-fixture-wrong-abi",
                "-p",
                "specgraph-fixture-no-entry",
                "-p",
                "specgraph-fixture-drift",
            ])
            .status()
            .expect("cargo runs");
        assert!(status.success(), "building the plugin crates failed");
        // The test binary lives in target/release/deps; the libraries one folder up.
        let exe = std::env::current_exe().expect("test binary path");
        exe.parent()
            .and_then(|d| d.parent())
            .expect("target/release")
            .to_path_buf()
    })
}

fn lib(name: &str) -> String {
    let file = format!(
        "{}{name}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    plugin_dir().join(file).to_string_lossy().into_owned()
}

fn examples() -> Vec<String> {
    vec![
        "--plugin".into(),
        lib("specgraph_plugin_led"),
        "--plugin".into(),
        lib("specgraph_plugin_filmic"),
    ]
}

/// A project folder with the shipped plugin graph and the bracket it reads.
fn plugin_project() -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    let g = d.path().join("graphs");
    std::fs::create_dir_all(g.join("data/bracket")).unwrap();
    std::fs::copy(repo().join("graphs/plugins.ron"), g.join("plugins.ron")).unwrap();
    for e in std::fs::read_dir(repo().join("graphs/data/bracket"))
        .unwrap()
        .flatten()
    {
        std::fs::copy(e.path(), g.join("data/bracket").join(e.file_name())).unwrap();
    }
    d
}

fn run_plugins(dir: &Path, extra: &[&str]) -> (Run, Vec<(String, String)>) {
    let stats = dir.join("stats.json");
    let mut args: Vec<String> = vec![
        "run".into(),
        "graphs/plugins.ron".into(),
        "--stats-json".into(),
        stats.to_string_lossy().into_owned(),
    ];
    args.extend(examples());
    args.extend(extra.iter().map(|s| s.to_string()));
    let refs: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    let r = specgraph(dir, &refs);
    let st = if stats.exists() {
        statuses(&stats)
    } else {
        Vec::new()
    };
    (r, st)
}

#[test]
fn a_graph_using_both_example_plugins_runs_caches_and_reruns_only_what_changed() {
    let p = plugin_project();
    let (r, st) = run_plugins(p.path(), &[]);
    r.ok();
    assert!(st.iter().all(|(_, s)| s == "computed"), "{st:?}");
    assert!(p.path().join("out/plugins_filmic.png").exists());
    let table = std::fs::read_to_string(p.path().join("out/plugins_led.csv")).unwrap();
    assert!(table.starts_with("name,X,Y,Z"), "{table}");

    let (r, st) = run_plugins(p.path(), &[]);
    r.ok();
    assert!(st.iter().all(|(_, s)| s == "cached"), "{st:?}");

    // A filmic param: only the filmic branch's tail re-runs.
    let (r, st) = run_plugins(p.path(), &["--set", "filmic.exposure=1.5"]);
    r.ok();
    for (id, want) in [
        ("filmic", "computed"),
        ("write", "computed"),
        ("merge", "cached"),
        ("led", "cached"),
        ("table", "cached"),
    ] {
        assert_eq!(status_of(&st, id), want, "{id}: {st:?}");
    }
    // An LED param: only the illuminant's branch re-runs.
    let (r, st) = run_plugins(p.path(), &["--set", "led.peak_nm=465"]);
    r.ok();
    for (id, want) in [
        ("led", "computed"),
        ("xyz", "computed"),
        ("table", "computed"),
        ("spectra", "cached"),
        ("filmic", "cached"),
    ] {
        assert_eq!(status_of(&st, id), want, "{id}: {st:?}");
    }
}

#[test]
fn plugin_nodes_are_listed_with_their_origin() {
    let args: Vec<String> = ["nodes".to_string(), "--json".to_string()]
        .into_iter()
        .chain(examples())
        .collect();
    let refs: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    let r = specgraph(&repo(), &refs);
    r.ok();
    let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    let led = v
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["type_name"] == "led_illuminant")
        .expect("led_illuminant listed");
    assert_eq!(led["origin"]["Plugin"]["plugin"], "led");
    assert_eq!(led["origin"]["Plugin"]["version"], "0.1.0");
    assert_eq!(led["outputs"][0]["ty"], "Illuminant");
}

#[test]
fn plugins_are_found_on_specgraph_plugin_path() {
    let d = tempfile::tempdir().unwrap();
    for name in ["specgraph_plugin_led", "specgraph_plugin_filmic"] {
        let src = PathBuf::from(lib(name));
        std::fs::copy(&src, d.path().join(src.file_name().unwrap())).unwrap();
    }
    let out = Command::new(bin())
        .args(["nodes"])
        .env("SPECGRAPH_PLUGIN_PATH", d.path())
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("led_illuminant (v1)  [plugin led 0.1.0]"),
        "{text}"
    );
    assert!(
        text.contains("filmic_tone (v1)  [plugin filmic 0.1.0]"),
        "{text}"
    );
}

/// Each broken library: exit code 2 (a normal exit, not a signal) and a message naming the file.
#[test]
fn broken_plugin_libraries_are_clear_errors_naming_the_file() {
    let not_a_library = tempfile::Builder::new().suffix(".so").tempfile().unwrap();
    std::fs::write(
        not_a_library.path(),
        "this is a text file, not an ELF object",
    )
    .unwrap();
    let nal = not_a_library.path().to_string_lossy().into_owned();
    let cases: Vec<(String, &str)> = vec![
        (
            lib("specgraph_fixture_wrong_abi"),
            "built against plugin ABI 99.0",
        ),
        (
            lib("specgraph_fixture_no_entry"),
            "no `specgraph_plugin_entry` symbol",
        ),
        (nal.clone(), "cannot be loaded as a library"),
        (lib("specgraph_fixture_drift"), "layout fingerprint"),
    ];
    for (path, want) in &cases {
        let r = specgraph(&repo(), &["nodes", "--plugin", path]);
        assert_eq!(r.code, 2, "{path}: {}", r.stderr);
        assert!(
            r.stderr.contains(path.as_str()),
            "{path} not named: {}",
            r.stderr
        );
        assert!(r.stderr.contains(want), "want `{want}`: {}", r.stderr);
    }
    // Two plugins registering the same node type: both files are named.
    let dup = lib("specgraph_fixture_duplicate");
    let filmic = lib("specgraph_plugin_filmic");
    let r = specgraph(&repo(), &["nodes", "--plugin", &filmic, "--plugin", &dup]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("`filmic_tone` is registered twice"),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr.contains(&filmic) && r.stderr.contains(&dup),
        "{}",
        r.stderr
    );
}

/// A panicking plugin node and one returning a wrongly shaped output: each fails with the plugin
/// file and node named; the independent branch finishes and is cached.
#[test]
fn a_panicking_or_misshapen_plugin_node_fails_alone() {
    let p = project();
    std::fs::write(
        p.path().join("graphs/bad.ron"),
        r#"(
    nodes: [
        (id: "boom", type: "always_panics"),
        (id: "shape", type: "wrong_shape"),
        (id: "xyz_boom", type: "to_xyz", inputs: {"spectra": "spectra", "illuminant": "boom"}),
        (id: "boom_table", type: "write_table", params: (path: "boom.csv"), inputs: {"colours": "xyz_boom"}),
        (id: "shape_png", type: "write_image", params: (path: "shape.png"), inputs: {"image": "shape"}),
        (id: "spectra", type: "spectra"),
        (id: "d65", type: "illuminant"),
        (id: "xyz", type: "to_xyz", inputs: {"spectra": "spectra", "illuminant": "d65"}),
        (id: "good", type: "write_table", params: (path: "good.csv"), inputs: {"colours": "xyz"}),
    ],
)"#,
    )
    .unwrap();
    let bad = lib("specgraph_fixture_misbehaving");
    let stats = p.path().join("s.json");
    let r = specgraph(
        p.path(),
        &[
            "run",
            "graphs/bad.ron",
            "--plugin",
            &bad,
            "--stats-json",
            stats.to_str().unwrap(),
        ],
    );
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr.contains(&format!(
            "plugin {bad} (misbehaving 0.0.1), node `always_panics`: panicked: deliberate panic"
        )),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr
            .contains("node `wrong_shape`: output `out` has the wrong shape"),
        "{}",
        r.stderr
    );
    let st = statuses(&stats);
    assert_eq!(status_of(&st, "boom"), "failed");
    assert_eq!(status_of(&st, "shape"), "failed");
    assert_eq!(status_of(&st, "boom_table"), "skipped");
    assert_eq!(status_of(&st, "good"), "computed");
    assert!(p.path().join("graphs/good.csv").exists());
    assert!(!p.path().join("graphs/shape.png").exists());
}

/// The same plugin node's cache key changes with the plugin's version: a result cached from
/// one build of a plugin is not reused for another. Here: copy the LED plugin under another
/// file name (same name and version) — cached; the key does not depend on the file's path.
#[test]
fn a_plugin_nodes_cache_key_is_its_plugin_name_and_version_not_its_path() {
    let p = plugin_project();
    let (r, _) = run_plugins(p.path(), &["--target", "table"]);
    r.ok();
    let copy = p.path().join("libled_copy.so");
    std::fs::copy(lib("specgraph_plugin_led"), &copy).unwrap();
    let stats = p.path().join("s2.json");
    let r = specgraph(
        p.path(),
        &[
            "run",
            "graphs/plugins.ron",
            "--target",
            "table",
            "--plugin",
            copy.to_str().unwrap(),
            "--plugin",
            &lib("specgraph_plugin_filmic"),
            "--stats-json",
            stats.to_str().unwrap(),
        ],
    );
    r.ok();
    assert_eq!(status_of(&statuses(&stats), "led"), "cached");
}
