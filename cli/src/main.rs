//! `specgraph`: a thin binary over specgraph-app, specgraph-core and specgraph-nodes. It parses
//! arguments, loads graphs, runs the engine and turns typed errors into reports. All the work
//! is in the libraries; what the Python package decides the same way (cache policy, shard
//! parsing) is in specgraph-app.
//!
//! Exit codes: 0 success; 1 a node failed (the others finished); 2 bad input (a graph that
//! does not load, bad arguments, an unreadable file); killed by SIGPIPE (141 in a shell) when
//! the reader of its output goes away (`specgraph nodes | head -1`), as Unix tools are.

mod cache_cmd;
mod diagnostics;
mod nodes_cmd;
mod progress;
mod relight_cmd;
mod run_cmd;
mod sweep_cmd;
mod view_cmd;
mod watch_cmd;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "specgraph",
    version,
    about = "Multispectral image-based lighting as a node graph"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Options shared by the commands that load and run a graph.
#[derive(clap::Args, Clone, Debug)]
pub struct GraphArgs {
    /// The RON graph file.
    pub graph: PathBuf,
    /// Override a param: `id.param[.field]=value` (value is RON; a bare word is taken as a string).
    #[arg(long = "set", value_name = "ID.PARAM=VALUE")]
    pub set: Vec<String>,
    /// Load a plugin library (repeatable); folders in SPECGRAPH_PLUGIN_PATH are also searched.
    #[arg(long = "plugin", value_name = "PATH")]
    pub plugins: Vec<PathBuf>,
}

/// Options of `run` and `watch`.
#[derive(clap::Args, Clone, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    pub graph: GraphArgs,
    /// Cache: a folder (default: `.specgraph-cache/` beside the graph), or a shared object
    /// store `s3://bucket/prefix` (endpoint and credentials from the standard AWS variables
    /// and files) read through the local folder (`--local-cache`).
    #[arg(
        long,
        value_name = "DIR|s3://BUCKET/PREFIX",
        conflicts_with = "no_cache"
    )]
    pub cache: Option<PathBuf>,
    /// The local disk cache in front of an `s3://` cache (default: beside the graph).
    #[arg(long, value_name = "DIR")]
    pub local_cache: Option<PathBuf>,
    /// Size cap of the local disk cache, least recently used entries evicted first (default
    /// 10GiB, or SPECGRAPH_CACHE_SIZE): bytes, or with K, M, G, T (binary multiples).
    #[arg(long, value_name = "SIZE")]
    pub cache_size: Option<String>,
    /// Compute only shard I of N of every shardable node (`nband_trace`), into the cache, and
    /// write no outputs; `auto` takes I and N from a Slurm job array, `auto/N` takes I from a
    /// Kubernetes Indexed Job (JOB_COMPLETION_INDEX).
    #[arg(long, value_name = "I/N|auto|auto/N", conflicts_with = "assemble")]
    pub shard: Option<String>,
    /// Assemble every shardable node from its shards in the cache (a missing one is an
    /// error; none is computed) and run the rest of the graph.
    #[arg(long)]
    pub assemble: bool,
    /// Do not read or write the disk cache.
    #[arg(long)]
    pub no_cache: bool,
    /// Write per-node statistics as JSON.
    #[arg(long, value_name = "FILE")]
    pub stats_json: Option<PathBuf>,
    /// Worker threads (default: one per core).
    #[arg(short = 'j', long = "threads", value_name = "THREADS")]
    pub threads: Option<usize>,
    /// Only produce these nodes (and what they need); default: every sink.
    #[arg(long = "target", value_name = "ID")]
    pub targets: Vec<String>,
    /// Recompute every cache hit and compare (catches a node whose key misses an input).
    #[arg(long)]
    pub checked: bool,
    /// Run once per value: `id.param=v1,v2,…`. Every file a sink writes gets the value as a
    /// suffix, and each PNG sink also gets a labelled contact sheet `<name>_sweep.png`.
    #[arg(long, value_name = "ID.PARAM=V1,V2,…")]
    pub sweep: Option<String>,
}

impl RunArgs {
    /// The cache flags as the application library takes them.
    pub fn cache_config(&self) -> specgraph_app::CacheConfig {
        specgraph_app::CacheConfig {
            cache: self.cache.clone(),
            local_cache: self.local_cache.clone(),
            cache_size: self.cache_size.clone(),
            no_cache: self.no_cache,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Run a graph.
    Run(RunArgs),
    /// Load and validate a graph without running it.
    Validate(GraphArgs),
    /// List every node type with its ports and params.
    Nodes {
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
        /// Load a plugin library (repeatable).
        #[arg(long = "plugin", value_name = "PATH")]
        plugins: Vec<PathBuf>,
    },
    /// Print the graph in Graphviz dot.
    Dot(GraphArgs),
    /// Run a graph and re-run it on every save of the file, printing which nodes re-ran.
    Watch {
        #[command(flatten)]
        run: RunArgs,
        /// Stop after this many runs (for scripts and tests).
        #[arg(long, hide = true)]
        max_runs: Option<usize>,
    },
    /// Relight a rendered N-band EXR under a new illuminant, with no graph and no renderer.
    Relight(relight_cmd::RelightArgs),
    /// Relight a relightable EXR live in the browser (WebGL2): serves one page on 127.0.0.1,
    /// or writes it as one self-contained HTML file with --html.
    View(view_cmd::ViewArgs),
    /// Inspect or clear the disk cache.
    Cache {
        #[command(subcommand)]
        action: cache_cmd::CacheAction,
    },
}

/// Rust programs ignore SIGPIPE, so `println!` to a closed pipe panics ("failed printing to
/// stdout: Broken pipe", exit 101 and a backtrace). Every command here only prints results
/// it has already written safely (outputs and cache entries are atomic, see
/// `specgraph_core::atomic`), so the Unix default — end at once, silently — is right: it is
/// what `cat`, `grep` and `ls` do. Sockets are unaffected: std writes to them with
/// MSG_NOSIGNAL on Linux.
#[cfg(unix)]
fn default_sigpipe() {
    // SAFETY: called first thing in `main`, before any other thread exists; SIG_DFL is a
    // valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    #[cfg(unix)]
    default_sigpipe();
    let cli = Cli::parse();
    let code = match cli.command {
        Command::Run(args) => run_cmd::run(&args),
        Command::Validate(args) => run_cmd::validate(&args),
        Command::Nodes { json, plugins } => nodes_cmd::nodes(json, &plugins),
        Command::Dot(args) => run_cmd::dot(&args),
        Command::Watch { run, max_runs } => watch_cmd::watch(&run, max_runs),
        Command::Cache { action } => cache_cmd::cache(&action),
        Command::Relight(args) => relight_cmd::relight(&args),
        Command::View(args) => view_cmd::view(&args),
    };
    ExitCode::from(code)
}
