//! What the viewer's test suites share: a project with a relightable render, and the viewer
//! started on it in the background.

#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Child, Command, Stdio};

use crate::common;

/// The toy relighting graph's own nodes (common::toy_relight_graph): the graph's Step B under A
/// written as an XYZ EXR (the probe's reference), and a plain camera-RGB EXR (no relighting
/// metadata).
const VIEW_OUTPUTS: &str = r#"        (id: "plain", type: "write_image", params: (path: "out/plain.exr"),
         inputs: {"image": "capture.camera_rgb"}),
        (id: "xyz_out", type: "write_image", params: (path: "out/xyz_A.exr"),
         inputs: {"image": "xyz"}),
"#;

/// A folder with `out/render.exr` (6 bands, 96×64), `out/xyz_A.exr` and `out/plain.exr`.
pub fn project() -> tempfile::TempDir {
    let d = tempfile::tempdir().expect("temp dir");
    std::fs::write(
        d.path().join("paper.ron"),
        common::toy_relight_graph(96, 64, VIEW_OUTPUTS),
    )
    .unwrap();
    std::fs::write(
        d.path().join("scene.ron"),
        include_str!("relight_scene.ron"),
    )
    .unwrap();
    common::specgraph(d.path(), &["run", "paper.ron", "--no-cache"]).ok();
    d
}

/// `specgraph view ARGS` in the background; returns the child and the URL it printed.
pub fn start_viewer(dir: &Path, args: &[&str]) -> (Child, String) {
    start_viewer_with_env(dir, args, &[])
}

/// [`start_viewer`] with extra environment variables.
pub fn start_viewer_with_env(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> (Child, String) {
    let mut child = Command::new(common::bin())
        .current_dir(dir)
        .arg("view")
        .args(args)
        .envs(env.iter().copied())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("specgraph runs");
    let mut line = String::new();
    let stdout = child.stdout.take().expect("piped");
    let mut reader = BufReader::new(stdout);
    reader.read_line(&mut line).expect("a line");
    // Keep draining stdout so the child never blocks on a full pipe.
    std::thread::spawn(move || {
        let mut rest = String::new();
        let _ = reader.read_to_string(&mut rest);
    });
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap_or_else(|| {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                let _ = e.read_to_string(&mut err);
            }
            panic!("no URL in `{line}`; stderr: {err}")
        })
        .to_string();
    (child, url)
}
