//! `specgraph watch GRAPH`: run, then re-run on every save of the graph file, printing which
//! nodes re-ran. The engine (and so its in-memory cache) lives across runs, so a re-run costs
//! only the nodes whose keys changed.

use std::sync::mpsc;
use std::time::Duration;

use notify::{RecursiveMode, Watcher};
use specgraph_core::exec::{Engine, NodeStatus};

use crate::args::RunArgs;
use crate::progress::Progress;
use crate::run_steps::{finish_run, load, open_cache, registry, run_options};

pub fn watch(args: &RunArgs, max_runs: Option<usize>) -> u8 {
    let reg = match registry(&args.graph.plugins) {
        Ok(r) => r,
        Err(c) => return c,
    };
    let path = &args.graph.graph;
    let disk = match open_cache(args, path) {
        Ok(d) => d,
        Err(c) => return c,
    };
    let engine = Engine::with_layers(disk);
    let (tx, rx) = mpsc::channel();
    let mut watcher = match notify::recommended_watcher(move |res| {
        let _ = tx.send(res);
    }) {
        Ok(w) => w,
        Err(e) => {
            eprintln!("error: cannot watch files: {e}");
            return 2;
        }
    };
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    if let Err(e) = watcher.watch(dir, RecursiveMode::NonRecursive) {
        eprintln!("error: {}: cannot watch: {e}", dir.display());
        return 2;
    }
    let name = path.file_name().map(|n| n.to_os_string());
    let mut runs = 0usize;
    let mut last;
    loop {
        match load(&args.graph, &reg) {
            Ok(graph) => {
                let progress = Progress::new(false);
                let report = engine.run(&graph, &run_options(args), &progress);
                progress.finish();
                match report {
                    Ok(r) => {
                        let reran: Vec<&str> = r
                            .nodes
                            .iter()
                            .filter(|n| n.status == NodeStatus::Computed)
                            .map(|n| n.id.as_str())
                            .collect();
                        println!(
                            "[run {}] re-ran: {}",
                            runs + 1,
                            if reran.is_empty() {
                                "(nothing)".to_string()
                            } else {
                                reran.join(", ")
                            }
                        );
                        last = finish_run(&r, args);
                    }
                    Err(e) => {
                        eprintln!("error: {e}");
                        last = 2;
                    }
                }
            }
            Err(code) => last = code,
        }
        runs += 1;
        if max_runs.is_some_and(|m| runs >= m) {
            return last;
        }
        println!("watching {} for changes…", path.display());
        // Wait for an event on the graph file, then let a burst of events (editors write,
        // rename and touch) settle before reloading.
        loop {
            let Ok(ev) = rx.recv() else { return last };
            let relevant = match ev {
                Ok(ev) => {
                    is_edit(&ev.kind)
                        && ev
                            .paths
                            .iter()
                            .any(|p| p.file_name().map(|n| n.to_os_string()) == name)
                }
                Err(_) => false,
            };
            if relevant {
                while rx.recv_timeout(Duration::from_millis(200)).is_ok() {}
                break;
            }
        }
    }
}

/// Whether an event can change the graph file's content. Reading the file (our own reload, an
/// editor's) raises `Access` events and may touch its access time; reacting to those would make
/// every run trigger the next.
fn is_edit(kind: &notify::EventKind) -> bool {
    use notify::event::{EventKind, MetadataKind, ModifyKind};
    !matches!(
        kind,
        EventKind::Access(_)
            | EventKind::Other
            | EventKind::Modify(ModifyKind::Metadata(MetadataKind::AccessTime))
    )
}
