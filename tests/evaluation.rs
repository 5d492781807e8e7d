//! The quantitative colour evaluation (issue 6): `graphs/evaluate.ron` through the real CLI, and
//! the docs' table against the committed numbers.
//!
//! Why two tests and an ignored one: the evaluation at the docs' settings (128×96, 64 spp, 12
//! renders, three of them at 81 bands, and three band optimisations) takes minutes — too slow for the
//! default suite. So
//! - `evaluation_key_facts_hold_at_a_tiny_size` runs the shipped graph itself (every node, every
//!   wire) at 40×30, 24 spp and checks what must hold at any size: more bands beat three under
//!   every illuminant, the reference against itself is exactly 0, the files are written;
//! - `docs_table_is_the_committed_csv` checks that `docs/evaluation.md`'s table is exactly the
//!   table made from `docs/evaluation/evaluation.csv` by the generator's own formatter, and that
//!   the CSV covers every case × illuminant of the graph;
//! - `full_evaluation_reproduces_the_docs` (`--ignored`) re-runs the graph at the docs' settings
//!   and compares the fresh CSV with the committed one byte for byte (the renderer is
//!   deterministic); `cargo run --release -p specgraph-bench -- evaluate --check` does the same.

mod common;

use std::path::Path;

use common::{repo, specgraph};
use specgraph_spectra::evaluation::report::{
    convergence_table, extract_between, markdown_table, parse_csv, EvaluationRow, TABLE_2X_BEGIN,
    TABLE_2X_END, TABLE_BEGIN, TABLE_END,
};

const TRACES: &[&str] = common::EVALUATE_TRACES;
const OPTIMISED: &[&str] = common::EVALUATE_OPTIMISED;

/// A temporary project holding the shipped evaluation graph and its scene.
fn project() -> tempfile::TempDir {
    let d = tempfile::tempdir().expect("temp dir");
    for f in ["evaluate.ron", "data/evaluation_scene.ron"] {
        let dst = d.path().join("graphs").join(f);
        std::fs::create_dir_all(dst.parent().expect("parent")).expect("mkdir");
        std::fs::copy(repo().join("graphs").join(f), &dst).expect("copy");
    }
    d
}

fn find<'a>(rows: &'a [EvaluationRow], case: &str, n: usize, ill: &str) -> &'a EvaluationRow {
    rows.iter()
        .find(|r| r.case == case && r.n == n && r.illuminant == ill)
        .unwrap_or_else(|| panic!("no row {case}, N = {n}, {ill}"))
}

const ILLUMINANTS: &[&str] = &["D65", "A", "FL11", "daylight:3000"];

#[test]
fn evaluation_key_facts_hold_at_a_tiny_size() {
    let d = project();
    let mut args: Vec<String> = vec![
        "run".into(),
        "graphs/evaluate.ron".into(),
        "--no-cache".into(),
    ];
    for t in TRACES {
        for (p, v) in [("width", "40"), ("height", "30"), ("spp", "24")] {
            args.push("--set".into());
            args.push(format!("{t}.{p}={v}"));
        }
    }
    // A short optimisation: the tiny run checks the wiring, not how good the bands get.
    for o in OPTIMISED {
        for (p, v) in [
            ("max_iters", "60"),
            ("restarts", "0"),
            ("pairs", "40"),
            ("triples", "40"),
        ] {
            args.push("--set".into());
            args.push(format!("{o}.{p}={v}"));
        }
    }
    args.extend([
        "--set".into(),
        "capture.width=128".into(),
        "--set".into(),
        "capture.height=64".into(),
    ]);
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    specgraph(d.path(), &a).ok();
    let out = d.path().join("out/evaluation");
    let csv = std::fs::read_to_string(out.join("evaluation.csv")).expect("csv written");
    let rows = parse_csv(&csv).expect("csv parses");
    assert_eq!(rows.len(), 80, "20 cases × 4 illuminants");
    for ill in ILLUMINANTS {
        // The paper's claim in numbers: more virtual bands approximate the spectral render
        // better. Three bands cannot follow a ColorChecker spectrum; sixteen can.
        for case in ["nband", "nband_vs_estimated"] {
            let (n3, n16) = (find(&rows, case, 3, ill), find(&rows, case, 16, ill));
            assert!(
                n16.mean < n3.mean && n16.p95 < n3.p95,
                "{case} {ill}: N=16 {n16:?} vs N=3 {n3:?}"
            );
        }
        // The optimised cameras are in the table at their N.
        for n in [4, 6, 8] {
            for case in ["optimised", "optimised_vs_estimated"] {
                let r = find(&rows, case, n, ill);
                assert!(r.mean.is_finite() && r.p99 <= r.max, "{r:?}");
            }
        }
        // The reference against itself: identical arithmetic on identical pixels.
        let r = find(&rows, "reference", 81, ill);
        assert_eq!((r.mean, r.p95, r.p99, r.max), (0.0, 0.0, 0.0, 0.0), "{ill}");
        assert!(r.pixels > 100, "the objects cover the frame: {}", r.pixels);
        // Every case looks at the same object pixels (one mask).
        assert!(rows
            .iter()
            .filter(|x| &x.illuminant == ill)
            .all(|x| x.pixels == r.pixels));
    }
    for f in [
        "delta_e_vs_n.png",
        "delta_e_vs_n_band_error.png",
        "heatmaps/n6_fl11.png",
        "heatmaps/rgb_a.png",
    ] {
        let img = image::open(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(img.width() > 100, "{f}");
    }
    let md = std::fs::read_to_string(out.join("evaluation.md")).expect("markdown written");
    assert_eq!(md, markdown_table(&rows), "the Markdown is the CSV's table");
}

#[test]
fn docs_table_is_the_committed_csv() {
    let root = repo();
    let csv = std::fs::read_to_string(root.join("docs/evaluation/evaluation.csv"))
        .expect("docs/evaluation/evaluation.csv is committed");
    let doc = std::fs::read_to_string(root.join("docs/evaluation.md")).expect("docs/evaluation.md");
    let rows = parse_csv(&csv).expect("the committed CSV parses");
    let shown = extract_between(&doc, TABLE_BEGIN, TABLE_END).expect("table markers");
    assert_eq!(
        shown.trim(),
        markdown_table(&rows).trim(),
        "docs/evaluation.md's table is stale: run `cargo run --release -p specgraph-bench -- evaluate`"
    );
    // Once the README carries the table (between the same markers), it must match too.
    let readme = std::fs::read_to_string(root.join("README.md")).expect("README.md");
    if readme.contains(TABLE_BEGIN) {
        let shown = extract_between(&readme, TABLE_BEGIN, TABLE_END).expect("README markers");
        assert_eq!(
            shown.trim(),
            markdown_table(&rows).trim(),
            "README.md's evaluation table is stale"
        );
    }
    // The committed numbers cover the graph's cases: every case × illuminant of the graph.
    let graph = std::fs::read_to_string(root.join("graphs/evaluate.ron")).expect("graph");
    let de_nodes = graph.matches("type: \"relight_delta_e\"").count();
    assert_eq!(rows.len(), de_nodes, "one CSV row per relight_delta_e node");
    for ill in ILLUMINANTS {
        assert_eq!(
            rows.iter().filter(|r| &r.illuminant == ill).count(),
            20,
            "{ill}"
        );
    }
    // The 1× / 2× spp convergence table is the one made from the two committed CSVs.
    let csv_2x = std::fs::read_to_string(root.join("docs/evaluation/evaluation_2x.csv"))
        .expect("docs/evaluation/evaluation_2x.csv is committed");
    let rows_2x = parse_csv(&csv_2x).expect("the committed 2× CSV parses");
    let shown_2x = extract_between(&doc, TABLE_2X_BEGIN, TABLE_2X_END).expect("2× markers");
    assert_eq!(
        shown_2x.trim(),
        convergence_table(&rows, &rows_2x, 2)
            .expect("same cases")
            .trim(),
        "docs/evaluation.md's 2× table is stale"
    );
    for png in [
        "delta_e_vs_n.png",
        "delta_e_vs_n_band_error.png",
        "optimised_bands.png",
    ] {
        assert!(
            root.join("docs/evaluation").join(png).exists(),
            "{png} committed"
        );
        assert!(
            doc.contains(&format!("evaluation/{png}")),
            "docs show {png}"
        );
    }
}

#[test]
#[ignore = "several minutes on two cores: the evaluation at the docs' settings"]
fn full_evaluation_reproduces_the_docs() {
    let d = project();
    specgraph(d.path(), &["run", "graphs/evaluate.ron", "--no-cache"]).ok();
    let fresh = std::fs::read_to_string(d.path().join("out/evaluation/evaluation.csv"))
        .expect("csv written");
    let committed =
        std::fs::read_to_string(Path::new(&repo()).join("docs/evaluation/evaluation.csv"))
            .expect("committed csv");
    assert_eq!(fresh, committed, "a fresh run changed the numbers");
}
