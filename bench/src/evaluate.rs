//! `evaluate`: regenerate the quantitative colour evaluation (issue 6, `graphs/evaluate.ron`) and
//! the docs that show it, or check that the docs still match a fresh run.
//!
//! - `specgraph-bench evaluate`: runs `graphs/evaluate.ron` with no cache (every number fresh;
//!   outputs in `out/evaluation/`), then copies the CSV, the two plots, the optimised bands'
//!   tables and the heat maps of the cases against the true environment into
//!   `docs/evaluation/`, draws the optimised band shapes (`optimised_bands.png`), and rewrites
//!   the table of `docs/evaluation.md` between its markers from the CSV. Then it runs the same
//!   graph at 2× spp (issue 16's convergence check: every `spp: S` of the graph becomes 2S) and
//!   writes `docs/evaluation/evaluation_2x.csv` and the 1× / 2× comparison table between the
//!   `evaluation-2x` markers, with a `crn_floor` line: per illuminant, the largest change of a
//!   mean between 1× and 2× spp over the method rows.
//! - `specgraph-bench evaluate --check`: runs both in a temporary folder and compares the
//!   fresh CSVs with the committed ones byte for byte, and the docs' tables with the tables
//!   made from them; exits 1 on any difference. The renderer is deterministic for any thread
//!   count, so a difference means the code or the graph changed the numbers.
//!
//! Figures: the wall time of the evaluation, beside the time of its most expensive node (the
//! full-spectral reference render), as a ratio.

use std::path::Path;
use std::time::Instant;

use specgraph_core::exec::{Engine, Quiet, RunOptions};
use specgraph_core::graph;
use specgraph_spectra::evaluation::report::{
    convergence_table, extract_between, markdown_table, parse_csv, TABLE_2X_BEGIN, TABLE_2X_END,
    TABLE_BEGIN, TABLE_END,
};

use crate::timing::repo;

mod band_plot;
use band_plot::{band_shapes_png, bands_from_report_csv};

/// The heat maps that go into the docs (the cases against the true environment).
const DOC_HEATMAP_PREFIXES: &[&str] = &[
    "n3_",
    "n6_",
    "n9_",
    "n16_",
    "opt6_",
    "rgb_",
    "estimated_env_",
];

/// The optimised virtual cameras of the graph (`opt_n<N>` nodes).
const OPTIMISED: &[usize] = &[4, 6, 8];

/// The spp of the graph's renders, and the factor of the convergence run.
const SPP: u32 = 64;
const SPP_FACTOR: u32 = 2;

fn fail(msg: impl std::fmt::Display) -> ! {
    eprintln!("evaluate: {msg}");
    std::process::exit(1)
}

/// Run `graph_file` on `engine` (no disk cache: every number fresh; its memory cache lets the
/// 2× run reuse the nodes it shares with the 1× run: capture, Wiener, the band optimisations);
/// returns (wall ms, ms of `trace_reference`).
fn run_graph(engine: &Engine, graph_file: &Path) -> (f64, f64) {
    let reg = specgraph_nodes::builtin_registry();
    let g = graph::load_file(graph_file, &reg, &[])
        .unwrap_or_else(|e| fail(format!("{}: {e:?}", graph_file.display())));
    let t0 = Instant::now();
    let report = engine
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

/// `doc` with the text between the markers replaced by `table`; None without markers.
fn replace_between(doc: &str, begin: &str, end: &str, table: &str) -> Option<String> {
    let b = doc.find(begin)?;
    let e = b + doc[b..].find(end)?;
    Some(format!("{}{begin}\n{table}{}", &doc[..b], &doc[e..]))
}

/// Copy the evaluation graph and its scene into `dir/graphs`, with every render's spp × `factor`.
fn stage_graph(root: &Path, dir: &Path, factor: u32) -> std::path::PathBuf {
    let gdir = dir.join("graphs");
    for f in ["evaluate.ron", "data/evaluation_scene.ron"] {
        let dst = gdir.join(f);
        if let Some(d) = dst.parent() {
            std::fs::create_dir_all(d).unwrap_or_else(|e| fail(e));
        }
        let mut text = read(&root.join("graphs").join(f));
        if f == "evaluate.ron" && factor != 1 {
            let from = format!("spp: {SPP},");
            if !text.contains(&from) {
                fail(format!(
                    "graphs/evaluate.ron has no `{from}`: update SPP in bench/src/evaluate.rs"
                ));
            }
            text = text.replace(&from, &format!("spp: {},", SPP * factor));
        }
        write(&dst, text.as_bytes());
    }
    gdir.join("evaluate.ron")
}

/// The band-shape plot from the `optimised_bands_n<N>.csv` tables in `dir`.
fn band_plot(dir: &Path) -> Vec<u8> {
    let sets: Vec<(String, Vec<f64>, Vec<f64>)> = OPTIMISED
        .iter()
        .map(|n| {
            let f = dir.join(format!("optimised_bands_n{n}.csv"));
            let (c, w) = bands_from_report_csv(&read(&f))
                .unwrap_or_else(|e| fail(format!("{}: {e}", f.display())));
            (format!("optimised N = {n}"), c, w)
        })
        .collect();
    band_shapes_png(&sets).unwrap_or_else(|e| fail(format!("band plot: {e}")))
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
    let docs_2x = root.join("docs/evaluation/evaluation_2x.csv");
    let docs_md = root.join("docs/evaluation.md");
    let tmp = tempfile::tempdir().unwrap_or_else(|e| fail(e));
    let (run_dir, run_2x_dir) = if check {
        (tmp.path().join("1x"), tmp.path().join("2x"))
    } else {
        (root.clone(), tmp.path().join("2x"))
    };
    let graph_1x = if check {
        stage_graph(&root, &run_dir, 1)
    } else {
        root.join("graphs/evaluate.ron")
    };
    let engine = Engine::new(None);
    let (wall, reference) = run_graph(&engine, &graph_1x);
    println!(
        "evaluation run ({SPP} spp): {wall:.0} ms  (full-spectral reference render: {reference:.0} ms, ratio {:.2})",
        wall / reference
    );
    let (wall2, reference2) = run_graph(&engine, &stage_graph(&root, &run_2x_dir, SPP_FACTOR));
    println!(
        "evaluation run ({} spp): {wall2:.0} ms  (reference render: {reference2:.0} ms, ratio {:.2})",
        SPP * SPP_FACTOR,
        wall2 / reference2
    );
    let out = run_dir.join("out/evaluation");
    let csv = read(&out.join("evaluation.csv"));
    let csv_2x = read(&run_2x_dir.join("out/evaluation/evaluation.csv"));
    let rows = parse_csv(&csv).unwrap_or_else(|e| fail(e));
    let rows_2x = parse_csv(&csv_2x).unwrap_or_else(|e| fail(e));
    let table = markdown_table(&rows);
    let table_2x = convergence_table(&rows, &rows_2x, SPP_FACTOR).unwrap_or_else(|e| fail(e));
    if check {
        for (fresh, path) in [(&csv, &docs_csv), (&csv_2x, &docs_2x)] {
            let committed = read(path);
            if *fresh != committed {
                fail(format!(
                    "a fresh run differs from {}:\n--- committed\n{committed}\n--- fresh\n{fresh}",
                    path.display()
                ));
            }
        }
        let doc = read(&docs_md);
        for (begin, end, made) in [
            (TABLE_BEGIN, TABLE_END, &table),
            (TABLE_2X_BEGIN, TABLE_2X_END, &table_2x),
        ] {
            let shown = extract_between(&doc, begin, end).unwrap_or_else(|e| fail(e));
            if shown.trim() != made.trim() {
                fail(format!(
                    "docs/evaluation.md's table ({begin}) differs from a fresh run:\n--- docs\n{shown}\n--- fresh\n{made}"
                ));
            }
        }
        let readme = read(&root.join("README.md"));
        if readme.contains(TABLE_BEGIN) {
            if let Err(e) = docs_table_matches(&readme, &csv) {
                fail(format!("README.md: {e}"));
            }
        }
        println!("docs/evaluation.md and docs/evaluation/evaluation{{,_2x}}.csv match a fresh run");
        return;
    }
    let docs = root.join("docs/evaluation");
    write(&docs_csv, csv.as_bytes());
    write(&docs_2x, csv_2x.as_bytes());
    for png in ["delta_e_vs_n.png", "delta_e_vs_n_band_error.png"] {
        let bytes = std::fs::read(out.join(png)).unwrap_or_else(|e| fail(format!("{png}: {e}")));
        write(&docs.join(png), &bytes);
    }
    for n in OPTIMISED {
        let f = format!("optimised_bands_n{n}.csv");
        write(&docs.join(&f), read(&out.join(&f)).as_bytes());
    }
    write(&docs.join("optimised_bands.png"), &band_plot(&out));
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
    let doc = read(&docs_md);
    let doc = replace_between(&doc, TABLE_BEGIN, TABLE_END, &table)
        .unwrap_or_else(|| fail("docs/evaluation.md has no table markers"));
    let doc = replace_between(&doc, TABLE_2X_BEGIN, TABLE_2X_END, &table_2x)
        .unwrap_or_else(|| fail("docs/evaluation.md has no evaluation-2x markers"));
    write(&docs_md, doc.as_bytes());
    let readme_path = root.join("README.md");
    let readme = read(&readme_path);
    if let Some(new) = replace_between(&readme, TABLE_BEGIN, TABLE_END, &table) {
        write(&readme_path, new.as_bytes());
    }
    println!("{table}\n{table_2x}");
    println!(
        "wrote docs/evaluation/evaluation.csv, evaluation_2x.csv, 3 plots, {} heat maps, the optimised bands, and the tables of docs/evaluation.md",
        names.len()
    );
}
