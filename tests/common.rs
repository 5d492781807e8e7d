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
