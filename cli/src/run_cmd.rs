//! `specgraph run`, `validate` and `dot`.

use std::path::{Path, PathBuf};

use specgraph_core::cache::disk::DiskCache;
use specgraph_core::cache::{Layers, Store};
use specgraph_core::exec::{Engine, NodeStatus, RunOptions, RunReport, ShardMode};
use specgraph_core::graph::{self, Graph, Override};
use specgraph_core::Registry;
use specgraph_core::Shard;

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

/// The persistent caches a run uses: the local disk cache (`--cache DIR`, `--local-cache DIR`
/// or beside the graph; capped by `--cache-size`) and, with `--cache s3://…`, the remote
/// object store behind it. None with `--no-cache`. Errors are printed; the caller exits 2.
pub fn open_cache(args: &RunArgs, graph_path: &Path) -> Result<Layers, u8> {
    if args.no_cache {
        return Ok(Layers::default());
    }
    let fail = |e: &dyn std::fmt::Display| {
        eprintln!("error: {e}");
        2
    };
    let cap = cache_cap(args.cache_size.as_deref()).map_err(|e| fail(&e))?;
    let remote = args.cache.as_ref().and_then(|c| remote_url(c));
    // `--local-cache` is the folder in front of a remote cache; a folder `--cache` is the cache.
    let local_dir = match (&remote, &args.cache, &args.local_cache) {
        (Some(_), _, Some(d)) | (None, Some(d), _) => d.clone(),
        _ => default_cache_dir(graph_path),
    };
    let local = DiskCache::open_with_cap(&local_dir, cap).map_err(|e| fail(&e))?;
    let mut stores: Vec<Box<dyn Store>> = vec![Box::new(local)];
    if let Some(url) = remote {
        stores.push(open_remote(&url).map_err(|e| fail(&e))?);
    }
    Ok(Layers::new(stores))
}

/// The object-store cache at `url`.
#[cfg(feature = "remote")]
pub fn open_remote(url: &str) -> Result<Box<dyn Store>, String> {
    specgraph_core::cache::object::ObjectCache::open(url)
        .map(|c| Box::new(c) as Box<dyn Store>)
        .map_err(|e| e.to_string())
}

#[cfg(not(feature = "remote"))]
pub fn open_remote(url: &str) -> Result<Box<dyn Store>, String> {
    Err(format!(
        "{url}: this specgraph was built without the remote cache (cargo feature `remote`)"
    ))
}

/// `s3://…` as given to `--cache`, or None for a folder.
pub fn remote_url(cache: &Path) -> Option<String> {
    let s = cache.to_str()?;
    s.starts_with("s3://").then(|| s.to_string())
}

/// The disk cache's cap: `--cache-size`, else SPECGRAPH_CACHE_SIZE, else 10 GiB.
pub fn cache_cap(flag: Option<&str>) -> Result<u64, String> {
    let env = std::env::var("SPECGRAPH_CACHE_SIZE").ok();
    match flag.or(env.as_deref()) {
        None => Ok(specgraph_core::cache::disk::DEFAULT_CAP),
        Some(s) => parse_size(s).ok_or_else(|| {
            format!(
                "cache size `{s}`: expected bytes or a number with K, M, G or T (e.g. 10G, \
                 500MiB)"
            )
        }),
    }
}

/// `10G`, `10GiB`, `500M`, `1024`: binary multiples, as sccache's SCCACHE_CACHE_SIZE.
pub fn parse_size(s: &str) -> Option<u64> {
    let t = s.trim();
    let t = t
        .strip_suffix("iB")
        .or_else(|| t.strip_suffix('B'))
        .unwrap_or(t);
    let (num, mult) = match t.char_indices().last()? {
        (i, 'K' | 'k') => (&t[..i], 1u64 << 10),
        (i, 'M' | 'm') => (&t[..i], 1 << 20),
        (i, 'G' | 'g') => (&t[..i], 1 << 30),
        (i, 'T' | 't') => (&t[..i], 1 << 40),
        _ => (t, 1),
    };
    let v: f64 = num.trim().parse().ok()?;
    (v.is_finite() && v >= 0.0 && v * (mult as f64) < u64::MAX as f64)
        .then_some((v * mult as f64) as u64)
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
        shard: ShardMode::Whole,
    }
}

/// `--shard I/N`, `auto` (a Slurm job array) or `auto/N` (a Kubernetes Indexed Job, or a Slurm
/// array checked against N). `env` reads the environment.
pub fn parse_shard(spec: &str, env: &dyn Fn(&str) -> Option<String>) -> Result<Shard, String> {
    let num = |what: &str, v: &str| -> Result<usize, String> {
        v.trim()
            .parse::<usize>()
            .map_err(|_| format!("--shard {spec}: {what} `{v}` is not a whole number ≥ 0"))
    };
    let (index, count) = match spec.split_once('/') {
        Some(("auto", n)) => (None, Some(num("the count", n)?)),
        None if spec == "auto" => (None, None),
        Some((i, n)) => (Some(num("the index", i)?), Some(num("the count", n)?)),
        None => {
            return Err(format!(
                "--shard {spec}: expected I/N (e.g. 0/3), `auto` or `auto/N`"
            ))
        }
    };
    let (index, count) = match index {
        Some(i) => (i, count.unwrap_or(0)),
        None => {
            if let Some(id) = env("SLURM_ARRAY_TASK_ID") {
                let id = num("SLURM_ARRAY_TASK_ID", &id)?;
                let min = match env("SLURM_ARRAY_TASK_MIN") {
                    Some(m) => num("SLURM_ARRAY_TASK_MIN", &m)?,
                    None => 0,
                };
                let n = match env("SLURM_ARRAY_TASK_COUNT") {
                    Some(n) => num("SLURM_ARRAY_TASK_COUNT", &n)?,
                    None => count.ok_or_else(|| {
                        format!("--shard {spec}: SLURM_ARRAY_TASK_COUNT is not set")
                    })?,
                };
                if count.is_some_and(|c| c != n) {
                    return Err(format!(
                        "--shard {spec}: the Slurm array has {n} tasks, not {}",
                        count.unwrap_or(0)
                    ));
                }
                (id.checked_sub(min).ok_or_else(|| {
                    format!("--shard {spec}: SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}")
                })?, n)
            } else if let Some(i) = env("JOB_COMPLETION_INDEX") {
                let n = count.ok_or_else(|| {
                    format!(
                        "--shard {spec}: a Kubernetes Indexed Job gives the index only; give \
                         the count as `--shard auto/N` (N = the Job's completions)"
                    )
                })?;
                (num("JOB_COMPLETION_INDEX", &i)?, n)
            } else {
                return Err(format!(
                    "--shard {spec}: no scheduler index in the environment \
                     (SLURM_ARRAY_TASK_ID for a Slurm job array, JOB_COMPLETION_INDEX for a \
                     Kubernetes Indexed Job)"
                ));
            }
        }
    };
    if count == 0 {
        return Err(format!(
            "--shard {spec}: the shard count must be at least 1"
        ));
    }
    if index >= count {
        return Err(format!(
            "--shard {spec}: shard index {index} is out of range; {count} shards are numbered \
             0 to {}",
            count - 1
        ));
    }
    Ok(Shard { index, count })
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
        match parse_shard(spec, &|k| std::env::var(k).ok()) {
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
