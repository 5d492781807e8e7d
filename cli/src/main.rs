//! `specgraph`: a thin binary over specgraph-app, specgraph-core and specgraph-nodes. It parses
//! arguments, loads graphs, runs the engine and turns typed errors into reports. All the work
//! is in the libraries; what the Python package decides the same way (cache policy, shard
//! parsing) is in specgraph-app.
//!
//! Exit codes: 0 success; 1 a node failed (the others finished); 2 bad input (a graph that
//! does not load, bad arguments, an unreadable file); killed by SIGPIPE (141 in a shell) when
//! the reader of its output goes away (`specgraph nodes | head -1`), as Unix tools are.

mod args;
mod cache_cmd;
mod diagnostics;
mod nodes_cmd;
mod progress;
mod relight_cmd;
mod run_cmd;
mod run_steps;
mod sweep_cmd;
mod view;
mod watch_cmd;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use args::{GraphArgs, RunArgs};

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
    View(view::ViewArgs),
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
        Command::View(args) => view::view(&args),
    };
    ExitCode::from(code)
}
