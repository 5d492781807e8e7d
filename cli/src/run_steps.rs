//! The steps every command that runs a graph shares (`run`, `run --sweep`, `watch`, `nodes`):
//! the registry with its plugins, `--set` overrides, loading, the cache, the run options, and
//! the report at the end.

use std::io::Write;
use std::path::{Path, PathBuf};

use specgraph_core::cache::Layers;
use specgraph_core::excerpt::shorten_quotes;
use specgraph_core::exec::{NodeStatus, RunOptions, RunReport, ShardMode};
use specgraph_core::graph::{self, Graph, Override, MAX_MESSAGE_CHARS};
use specgraph_core::Registry;

use crate::args::{GraphArgs, RunArgs};
use crate::diagnostics::print_load_error;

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

/// The persistent caches a run uses (`specgraph_app::cache`: the folder beside the graph,
/// `--cache`, `--local-cache`, `--cache-size`, `--no-cache`). Errors are printed; the caller
/// exits 2.
pub fn open_cache(args: &RunArgs, graph_path: &Path) -> Result<Layers, u8> {
    args.cache_config().open(graph_path).map_err(|e| {
        eprintln!("error: {e}");
        2
    })
}

pub fn run_options(args: &RunArgs) -> RunOptions {
    RunOptions {
        targets: args.targets.clone(),
        threads: args.threads,
        checked: args.checked,
        shard: ShardMode::Whole,
    }
}

/// Whether an output path is `-`, standard output.
pub fn is_stdout(p: &Path) -> bool {
    p.as_os_str() == "-"
}

/// Print a run's warnings and summary, write its stats; the exit code.
pub fn finish_run(report: &RunReport, args: &RunArgs) -> u8 {
    for n in &report.nodes {
        // A node's message may quote an input (a CSV cell, a param): cut to an excerpt.
        let cut = |m: &str| shorten_quotes(m, MAX_MESSAGE_CHARS).into_owned();
        for note in &n.notes {
            eprintln!("note: node `{}`: {}", n.id, cut(note));
        }
        for w in &n.warnings {
            eprintln!("warning: node `{}`: {}", n.id, cut(w));
        }
        if let NodeStatus::Failed(m) = &n.status {
            eprintln!("error: node `{}` ({}): {}", n.id, n.type_name, cut(m));
        }
    }
    let count = |w: &str| report.nodes.iter().filter(|n| n.status.word() == w).count();
    // Hits from a remote store, by store.
    let mut remote: std::collections::BTreeMap<&str, usize> = Default::default();
    for n in &report.nodes {
        if let Some(from) = n.cache_from.as_deref().filter(|f| f.contains("://")) {
            *remote.entry(from).or_default() += 1;
        }
    }
    let from: String = remote
        .iter()
        .map(|(url, k)| format!(" ({k} from {url})"))
        .collect();
    let summary = format!(
        "{} computed, {} cached{from}, {} failed, {} skipped in {:.1} ms",
        count("computed"),
        count("cached"),
        count("failed"),
        count("skipped"),
        report.total_ms
    );
    match args.stats_json.as_deref() {
        // `--stats-json -`: the JSON alone on stdout (for a pipe), the summary on stderr.
        Some(p) if is_stdout(p) => {
            eprintln!("{summary}");
            let mut out = std::io::stdout().lock();
            if let Err(e) = writeln!(out, "{}", report.stats_json()).and_then(|()| out.flush()) {
                eprintln!("error: cannot write stats to stdout: {e}");
                return 2;
            }
        }
        Some(p) => {
            println!("{summary}");
            let json = report.stats_json();
            if let Err(e) = specgraph_core::atomic::write_atomic(p, json.as_bytes()) {
                eprintln!("error: {}: cannot write stats: {e}", p.display());
                return 2;
            }
        }
        None => println!("{summary}"),
    }
    u8::from(report.failed())
}
