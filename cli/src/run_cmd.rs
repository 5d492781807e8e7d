//! `specgraph run`, `validate` and `dot`.

use std::path::Path;

use specgraph_core::exec::{Engine, ShardMode};
use specgraph_core::files;
use specgraph_core::graph::{self, Graph};

use crate::args::{GraphArgs, RunArgs};
use crate::diagnostics::print_load_error;
use crate::progress::Progress;
use crate::run_steps::{finish_run, is_stdout, load, open_cache, registry, run_options};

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
    let mut progress = Progress::new(true);
    progress.lines_on_stderr = args.stats_json.as_deref().is_some_and(is_stdout);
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
        let found = diagnostics.len();
        // Declared files are resolved already (specgraph_core::files): checked as they are.
        for path in node.instance.file_dependencies(&g.base_dir) {
            // Opened as the nodes will read them: a FIFO or a device is a problem here, at
            // once (a plain open of a FIFO would block validate).
            let problem = match files::open_limited(&path, files::MAX_DIGEST_BYTES) {
                Ok(_) => None,
                Err(files::ReadError::NotAFile {
                    what: "a folder", ..
                }) => Some("is a folder, not a file".to_string()),
                Err(files::ReadError::Io { .. })
                    if path.to_string_lossy().contains(['*', '?', '[']) =>
                {
                    // What the folder holds and the pattern that would match it.
                    use specgraph_nodes::capture::file_pattern::{expand, PatternError};
                    Some(match expand(&path) {
                        Err(PatternError::NoMatch(hint)) => {
                            format!("no file matches this pattern{hint}")
                        }
                        Err(e) => e.to_string(),
                        Ok(_) => "no file matches this pattern".to_string(),
                    })
                }
                Err(e) => Some(e.reason()),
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
        // Files that exist but do not parse (a spectral CSV a node needs whole).
        if diagnostics.len() == found {
            if let Err(problem) = node.instance.check_files(&g.base_dir) {
                let span = node.span.clone();
                let (line, col) = line_col(&g.source, span.start);
                diagnostics.push(graph::Diagnostic {
                    code: "bad-file",
                    message: problem,
                    node: Some(node.id.clone()),
                    span: Some(span),
                    line,
                    col,
                    help: None,
                });
            }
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
