//! Issue 22's safety net: the files the shipped graphs write, at test size, are byte-identical
//! to the hashes committed in `tests/golden/outputs.txt` before the restructure. A change that
//! moves code must not move a bit; a change that means to (a new node version, a different
//! random-number path) says so and re-blesses with `SPECGRAPH_BLESS=1 cargo test --release
//! -p specgraph-cli --test golden_outputs`, and the diff of outputs.txt shows what moved.
//!
//! The expectation is independent of the code under test: the hashes were written by the build
//! before the change (see the commit that last touched outputs.txt).

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::{repo, specgraph, PAPER_SMALL_CAPTURE};

fn sets(pairs: &[(&str, &str)]) -> Vec<String> {
    pairs
        .iter()
        .flat_map(|(k, v)| ["--set".to_string(), format!("{k}={v}")])
        .collect()
}

/// Each shipped graph with the settings that make it run in seconds.
fn cases() -> Vec<(&'static str, Vec<String>)> {
    let mut paper = sets(&[
        ("trace.width", "48"),
        ("trace.height", "27"),
        ("trace.spp", "4"),
    ]);
    paper.extend(PAPER_SMALL_CAPTURE.iter().map(|s| s.to_string()));
    let trace = sets(&[
        ("trace.width", "24"),
        ("trace.height", "16"),
        ("trace.spp", "2"),
        ("trace.max_depth", "2"),
        ("capture.width", "64"),
        ("capture.height", "32"),
    ]);
    let mut evaluate = Vec::new();
    for t in common::EVALUATE_TRACES {
        evaluate.extend(sets(&[
            (&format!("{t}.width"), "16"),
            (&format!("{t}.height"), "12"),
            (&format!("{t}.spp"), "4"),
        ]));
    }
    for o in common::EVALUATE_OPTIMISED {
        evaluate.extend(sets(&[
            (&format!("{o}.max_iters"), "20"),
            (&format!("{o}.restarts"), "0"),
            (&format!("{o}.pairs"), "10"),
            (&format!("{o}.triples"), "10"),
        ]));
    }
    evaluate.extend(sets(&[("capture.width", "64"), ("capture.height", "32")]));
    vec![
        ("paper.ron", paper),
        ("trace.ron", trace),
        ("hdr.ron", Vec::new()),
        ("colorimetry.ron", Vec::new()),
        ("evaluate.ron", evaluate),
    ]
}

/// Every file below `dir`, relative to it.
fn files_below(dir: &Path) -> Vec<PathBuf> {
    common::files_under(dir)
        .into_iter()
        .map(|p| p.strip_prefix(dir).unwrap().to_path_buf())
        .collect()
}

fn copy_tree(from: &Path, to: &Path) {
    for f in files_below(from) {
        let dst = to.join(&f);
        std::fs::create_dir_all(dst.parent().unwrap()).unwrap();
        std::fs::copy(from.join(&f), dst).unwrap();
    }
}

/// `graph file → blake3` of every file each case writes, in a fresh copy of `graphs/`.
fn outputs() -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for (graph, extra) in cases() {
        let d = tempfile::tempdir().unwrap();
        copy_tree(&repo().join("graphs"), &d.path().join("graphs"));
        let before = files_below(d.path());
        let mut args = vec![
            "run".to_string(),
            format!("graphs/{graph}"),
            "--no-cache".into(),
        ];
        args.extend(extra);
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        specgraph(d.path(), &a).ok();
        let written: Vec<PathBuf> = files_below(d.path())
            .into_iter()
            .filter(|f| !before.contains(f))
            .collect();
        assert!(!written.is_empty(), "{graph} wrote no file");
        for f in written {
            let bytes = std::fs::read(d.path().join(&f)).unwrap();
            out.insert(
                format!("{graph} {}", f.display()),
                blake3::hash(&bytes).to_hex().to_string(),
            );
        }
    }
    out
}

#[test]
fn the_shipped_graphs_write_the_committed_bytes() {
    let golden = repo().join("tests/golden/outputs.txt");
    let now = outputs();
    let text: String = now.iter().map(|(k, h)| format!("{k} {h}\n")).collect();
    if std::env::var_os("SPECGRAPH_BLESS").is_some() {
        std::fs::create_dir_all(golden.parent().unwrap()).unwrap();
        std::fs::write(&golden, text).unwrap();
        return;
    }
    let committed =
        std::fs::read_to_string(&golden).expect("tests/golden/outputs.txt is committed");
    let mut moved = Vec::new();
    let want: BTreeMap<String, String> = committed
        .lines()
        .filter_map(|l| l.rsplit_once(' '))
        .map(|(k, h)| (k.to_string(), h.to_string()))
        .collect();
    for (k, h) in &want {
        match now.get(k) {
            Some(g) if g == h => {}
            Some(g) => moved.push(format!("{k}: {h} → {g}")),
            None => moved.push(format!("{k}: no longer written")),
        }
    }
    for k in now.keys().filter(|k| !want.contains_key(*k)) {
        moved.push(format!("{k}: newly written"));
    }
    assert!(moved.is_empty(), "outputs moved:\n{}", moved.join("\n"));
}
