//! `evaluate`: regenerate the quantitative colour evaluation (issue 6, `graphs/evaluate.ron`) and
//! the docs that show it, or check that the docs still match a fresh run.
//!
//! - `specgraph-bench evaluate`: runs `graphs/evaluate.ron` with no cache (every number fresh;
//!   outputs in `out/evaluation/`), then copies the CSV, the two plots and the heat maps of the
//!   cases against the true environment into `docs/evaluation/`, and rewrites the table of
//!   `docs/evaluation.md` between its markers from the CSV.
//! - `specgraph-bench evaluate --check`: runs the graph in a temporary folder and compares the
//!   fresh CSV with `docs/evaluation/evaluation.csv` byte for byte, and the docs' table with the
//!   table made from that CSV; exits 1 on any difference. The renderer is deterministic for any
//!   thread count, so a difference means the code or the graph changed the numbers.
//!
//! Figures: the wall time of the evaluation, beside the time of its most expensive node (the
//! full-spectral reference render), as a ratio.

use std::path::Path;
use std::time::Instant;

use specgraph_core::exec::{Engine, Quiet, RunOptions};
use specgraph_core::graph;
use specgraph_nodes::evaluation::{
    extract_between, markdown_table, parse_csv, TABLE_BEGIN, TABLE_END,
};

use crate::timing::repo;

/// The heat maps that go into the docs (the cases against the true environment).
const DOC_HEATMAP_PREFIXES: &[&str] = &["n3_", "n6_", "n9_", "n16_", "rgb_", "estimated_env_"];

fn fail(msg: impl std::fmt::Display) -> ! {
    eprintln!("evaluate: {msg}");
    std::process::exit(1)
}

/// Run `graph_file` uncached; returns (wall ms, ms of `trace_reference`).
fn run_graph(graph_file: &Path) -> (f64, f64) {
    let reg = specgraph_nodes::builtin_registry();
    let g = graph::load_file(graph_file, &reg, &[])
        .unwrap_or_else(|e| fail(format!("{}: {e:?}", graph_file.display())));
    let t0 = Instant::now();
    let report = Engine::new(None)
        .run(&g, &RunOptions::default(), &Quiet)
        .unwrap_or_else(|e| fail(format!("run failed: {e}")));
    let wall = t0.elapsed().as_secs_f64() * 1e3;
    let reference = report
        .nodes
        .iter()
        .find(|n| n.id == "trace_reference")
        .map(|n| n.ms)
        .unwrap_or(f64::NAN);
    (wall, reference)
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| fail(format!("{}: {e}", path.display())))
}

fn write(path: &Path, bytes: &[u8]) {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).unwrap_or_else(|e| fail(format!("{}: {e}", dir.display())));
    }
    std::fs::write(path, bytes).unwrap_or_else(|e| fail(format!("{}: {e}", path.display())));
}

/// `doc` with the text between the table markers replaced by `table`; None without markers.
fn replace_table(doc: &str, table: &str) -> Option<String> {
    let b = doc.find(TABLE_BEGIN)?;
    let e = b + doc[b..].find(TABLE_END)?;
    Some(format!("{}{TABLE_BEGIN}\n{table}{}", &doc[..b], &doc[e..]))
}

/// The docs' table must be the table made from the docs' CSV.
fn docs_table_matches(doc: &str, csv: &str) -> Result<(), String> {
    let shown = extract_between(doc, TABLE_BEGIN, TABLE_END)?;
    let rows = parse_csv(csv)?;
    let made = markdown_table(&rows);
    if shown.trim() != made.trim() {
        return Err(format!(
            "docs/evaluation.md's table differs from docs/evaluation/evaluation.csv:\n--- docs\n{shown}\n--- from the CSV\n{made}"
        ));
    }
    Ok(())
}

pub fn run(check: bool) {
    println!("== evaluate ==");
    let root = repo();
    let docs_csv = root.join("docs/evaluation/evaluation.csv");
    let docs_md = root.join("docs/evaluation.md");
    if check {
        let tmp = tempfile::tempdir().unwrap_or_else(|e| fail(e));
        let gdir = tmp.path().join("graphs");
        for f in ["evaluate.ron", "data/evaluation_scene.ron"] {
            let dst = gdir.join(f);
            if let Some(d) = dst.parent() {
                std::fs::create_dir_all(d).unwrap_or_else(|e| fail(e));
            }
            std::fs::copy(root.join("graphs").join(f), &dst)
                .unwrap_or_else(|e| fail(format!("copy {f}: {e}")));
        }
        let (wall, reference) = run_graph(&gdir.join("evaluate.ron"));
        println!(
            "evaluation run: {wall:.0} ms  (full-spectral reference render: {reference:.0} ms, ratio {:.2})",
            wall / reference
        );
        let fresh = read(&tmp.path().join("out/evaluation/evaluation.csv"));
        let committed = read(&docs_csv);
        if fresh != committed {
            fail(format!(
                "a fresh run differs from {}:\n--- committed\n{committed}\n--- fresh\n{fresh}",
                docs_csv.display()
            ));
        }
        if let Err(e) = docs_table_matches(&read(&docs_md), &committed) {
            fail(e);
        }
        let readme = read(&root.join("README.md"));
        if readme.contains(TABLE_BEGIN) {
            if let Err(e) = docs_table_matches(&readme, &committed) {
                fail(format!("README.md: {e}"));
            }
        }
        println!("docs/evaluation.md and docs/evaluation/evaluation.csv match a fresh run");
        return;
    }
    let (wall, reference) = run_graph(&root.join("graphs/evaluate.ron"));
    println!(
        "evaluation run: {wall:.0} ms  (full-spectral reference render: {reference:.0} ms, ratio {:.2})",
        wall / reference
    );
    let out = root.join("out/evaluation");
    let csv = read(&out.join("evaluation.csv"));
    let docs = root.join("docs/evaluation");
    write(&docs_csv, csv.as_bytes());
    for png in ["delta_e_vs_n.png", "delta_e_vs_n_band_error.png"] {
        let bytes = std::fs::read(out.join(png)).unwrap_or_else(|e| fail(format!("{png}: {e}")));
        write(&docs.join(png), &bytes);
    }
    let heat = out.join("heatmaps");
    let mut names: Vec<String> = std::fs::read_dir(&heat)
        .unwrap_or_else(|e| fail(format!("{}: {e}", heat.display())))
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| DOC_HEATMAP_PREFIXES.iter().any(|p| n.starts_with(p)))
        .collect();
    names.sort();
    for n in &names {
        let bytes = std::fs::read(heat.join(n)).unwrap_or_else(|e| fail(format!("{n}: {e}")));
        write(&docs.join("heatmaps").join(n), &bytes);
    }
    let rows = parse_csv(&csv).unwrap_or_else(|e| fail(e));
    let table = markdown_table(&rows);
    let readme = root.join("README.md");
    for (path, required) in [(&docs_md, true), (&readme, false)] {
        let doc = read(path);
        match replace_table(&doc, &table) {
            Some(new_doc) => write(path, new_doc.as_bytes()),
            None if required => fail(format!("{} has no table markers", path.display())),
            None => {}
        }
    }
    println!("{table}");
    println!(
        "wrote docs/evaluation/evaluation.csv, 2 plots, {} heat maps, and the table of docs/evaluation.md",
        names.len()
    );
}
