//! `specgraph run`, `validate` and `dot`.

use std::io::Write;
use std::path::{Path, PathBuf};

use specgraph_core::cache::disk::DiskCache;
use specgraph_core::exec::{Engine, NodeStatus, RunOptions, RunReport};
use specgraph_core::graph::{self, Graph, Override};
use specgraph_core::Registry;

use crate::diagnostics::print_load_error;
use crate::progress::Progress;
use crate::{GraphArgs, RunArgs};

/// The built-in nodes plus every plugin named on the command line or found on
/// SPECGRAPH_PLUGIN_PATH. Errors are printed; the caller exits with 2.
pub fn registry(plugins: &[PathBuf]) -> Result<Registry, u8> {
    let mut reg = Registry::new();
    if let Err(e) = specgraph_nodes::register_builtins(&mut reg) {
        eprintln!("error: {e}");
        return Err(2);
    }
    // Plugins named with --plugin first, then every library in the SPECGRAPH_PLUGIN_PATH
    // folders. Every plugin is tried, so all load errors are reported at once.
    let mut all: Vec<PathBuf> = plugins.to_vec();
    if let Some(list) = std::env::var_os("SPECGRAPH_PLUGIN_PATH") {
        all.extend(specgraph_core::plugin::plugins_in_path_list(
            &list.to_string_lossy(),
        ));
    }
    let mut failed = false;
    for p in &all {
        match specgraph_core::plugin::register_plugin(&mut reg, p) {
            Ok(Some(warning)) => eprintln!("warning: {warning}"),
            Ok(None) => {}
            Err(e) => {
                eprintln!("error: {e}");
                failed = true;
            }
        }
    }
    if failed {
        return Err(2);
    }
    Ok(reg)
}

pub fn overrides(set: &[String]) -> Result<Vec<Override>, u8> {
    set.iter()
        .map(|s| Override::parse(s))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| {
            eprintln!("error: {e}");
            2
        })
}

/// Load and validate a graph, printing every diagnostic on failure.
pub fn load(args: &GraphArgs, reg: &Registry) -> Result<Graph, u8> {
    let ov = overrides(&args.set)?;
    graph::load_file(&args.graph, reg, &ov).map_err(|e| {
        print_load_error(&e);
        2
    })
}

/// The disk cache a run uses: `--cache DIR`, none with `--no-cache`, else beside the graph.
pub fn open_cache(args: &RunArgs, graph_path: &Path) -> Result<Option<DiskCache>, u8> {
    if args.no_cache {
        return Ok(None);
    }
    let dir = match &args.cache {
        Some(d) => d.clone(),
        None => default_cache_dir(graph_path),
    };
    DiskCache::open(&dir).map(Some).map_err(|e| {
        eprintln!("error: {e}");
        2
    })
}

pub fn default_cache_dir(graph_path: &Path) -> PathBuf {
    graph_path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .join(".specgraph-cache")
}

pub fn run_options(args: &RunArgs) -> RunOptions {
    RunOptions {
        targets: args.targets.clone(),
        threads: args.threads,
        checked: args.checked,
    }
}

/// Write `text` to `path` atomically (temp file + rename).
pub fn write_file_atomic(path: &Path, text: &str) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let mut tmp = tempfile::NamedTempFile::new_in(dir)?;
    tmp.write_all(text.as_bytes())?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// Print a run's warnings and summary, write its stats; the exit code.
pub fn finish_run(report: &RunReport, args: &RunArgs) -> u8 {
    for n in &report.nodes {
        for note in &n.notes {
            eprintln!("note: node `{}`: {note}", n.id);
        }
        for w in &n.warnings {
            eprintln!("warning: node `{}`: {w}", n.id);
        }
        if let NodeStatus::Failed(m) = &n.status {
            eprintln!("error: node `{}` ({}): {m}", n.id, n.type_name);
        }
    }
    let count = |w: &str| report.nodes.iter().filter(|n| n.status.word() == w).count();
    println!(
        "{} computed, {} cached, {} failed, {} skipped in {:.1} ms",
        count("computed"),
        count("cached"),
        count("failed"),
        count("skipped"),
        report.total_ms
    );
    if let Some(p) = &args.stats_json {
        if let Err(e) = write_file_atomic(p, &report.stats_json()) {
            eprintln!("error: {}: cannot write stats: {e}", p.display());
            return 2;
        }
    }
    u8::from(report.failed())
}

pub fn run(args: &RunArgs) -> u8 {
    let reg = match registry(&args.graph.plugins) {
        Ok(r) => r,
        Err(c) => return c,
    };
    if let Some(sweep) = &args.sweep {
        return crate::sweep_cmd::sweep(args, &reg, sweep);
    }
    let graph = match load(&args.graph, &reg) {
        Ok(g) => g,
        Err(c) => return c,
    };
    let disk = match open_cache(args, &args.graph.graph) {
        Ok(d) => d,
        Err(c) => return c,
    };
    let engine = Engine::new(disk);
    let progress = Progress::new(true);
    let report = engine.run(&graph, &run_options(args), &progress);
    progress.finish();
    match report {
        Ok(r) => finish_run(&r, args),
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}

pub fn validate(args: &GraphArgs) -> u8 {
    let reg = match registry(&args.plugins) {
        Ok(r) => r,
        Err(c) => return c,
    };
    match load(args, &reg) {
        Ok(g) => {
            println!("{}: ok, {} nodes", args.graph.display(), g.nodes.len());
            0
        }
        Err(c) => c,
    }
}

pub fn dot(args: &GraphArgs) -> u8 {
    let reg = match registry(&args.plugins) {
        Ok(r) => r,
        Err(c) => return c,
    };
    match load(args, &reg) {
        Ok(g) => {
            print!("{}", graph::dot::to_dot(&g));
            0
        }
        Err(c) => c,
    }
}
