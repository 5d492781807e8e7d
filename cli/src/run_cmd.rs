//! `specgraph run`, `validate` and `dot`.

use std::path::{Path, PathBuf};

use specgraph_core::cache::Layers;
use specgraph_core::exec::{Engine, NodeStatus, RunOptions, RunReport, ShardMode};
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
    println!(
        "{} computed, {} cached{from}, {} failed, {} skipped in {:.1} ms",
        count("computed"),
        count("cached"),
        count("failed"),
        count("skipped"),
        report.total_ms
    );
    if let Some(p) = &args.stats_json {
        if let Err(e) = specgraph_core::atomic::write_atomic(p, report.stats_json().as_bytes()) {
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
    let mut opts = run_options(args);
    if let Some(spec) = &args.shard {
        match specgraph_app::parse_shard(spec, &|k| std::env::var(k).ok()) {
            Ok(s) => opts.shard = ShardMode::Only(s),
            Err(e) => {
                eprintln!("error: {e}");
                return 2;
            }
        }
    } else if args.assemble {
        opts.shard = ShardMode::Assemble;
    }
    let layers = match open_cache(args, &args.graph.graph) {
        Ok(d) => d,
        Err(c) => return c,
    };
    if opts.shard != ShardMode::Whole && layers.is_empty() {
        eprintln!("error: --shard and --assemble work through the cache: drop --no-cache");
        return 2;
    }
    let engine = Engine::with_layers(layers);
    let progress = Progress::new(true);
    let report = engine.run(&graph, &opts, &progress);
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
            if let Err(e) = check_files(&g) {
                print_load_error(&e);
                return 2;
            }
            println!("{}: ok, {} nodes", args.graph.display(), g.nodes.len());
            0
        }
        Err(c) => c,
    }
}

/// What `validate` can check without running: every file a node's params name (what it
/// declares for its cache key: CSVs, images, scene files and their meshes, each match of a
/// glob) exists and is readable. Each problem is a located diagnostic pointing at the string
/// in the params that names the file (else at the node), like every load error.
pub fn check_files(g: &Graph) -> Result<(), graph::LoadError> {
    let mut diagnostics = Vec::new();
    for node in &g.nodes {
        // Declared files are resolved already (specgraph_core::files): checked as they are.
        for path in node.instance.file_dependencies(&g.base_dir) {
            let problem = match std::fs::File::open(&path) {
                Ok(file) => match file.metadata() {
                    Ok(m) if m.is_dir() => Some("is a folder, not a file".to_string()),
                    Ok(_) => None,
                    Err(e) => Some(e.to_string()),
                },
                Err(_) if path.to_string_lossy().contains(['*', '?', '[']) => {
                    Some("no file matches this pattern".to_string())
                }
                Err(e) => Some(e.to_string()),
            };
            let Some(problem) = problem else { continue };
            let span = name_span(&g.source, node.span.clone(), &path, &g.base_dir);
            let (line, col) = line_col(&g.source, span.start);
            diagnostics.push(graph::Diagnostic {
                code: "missing-file",
                message: format!("cannot read {}: {problem}", path.display()),
                node: Some(node.id.clone()),
                span: Some(span),
                line,
                col,
                help: Some(format!(
                    "relative paths are resolved against the graph's folder, {}",
                    g.base_dir.display()
                )),
            });
        }
    }
    if diagnostics.is_empty() {
        return Ok(());
    }
    Err(graph::LoadError {
        path: g.path.clone(),
        text: g.source.clone(),
        diagnostics,
    })
}

/// The span of the string literal in `within` that names `file` (its whole text, else its
/// file name), or `within` itself.
fn name_span(
    text: &str,
    within: std::ops::Range<usize>,
    file: &Path,
    base: &Path,
) -> std::ops::Range<usize> {
    let Some(entry) = text.get(within.clone()) else {
        return within;
    };
    // The declared path is resolved; the params hold it as written: absolute, relative to
    // the graph's folder, or (a mesh in a scene file, a glob's match) only its file name.
    let whole = file.to_string_lossy();
    let relative = file
        .strip_prefix(base)
        .map(|r| r.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    for needle in [whole.as_ref(), relative.as_str(), name.as_str()] {
        if needle.is_empty() {
            continue;
        }
        if let Some(at) = entry.find(needle) {
            // Widen to the enclosing quotes, so the whole `"…"` is underlined.
            let start = entry[..at].rfind('"').unwrap_or(at);
            let end = entry[at..]
                .find('"')
                .map_or(at + needle.len(), |e| at + e + 1);
            return within.start + start..within.start + end;
        }
    }
    within
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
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
