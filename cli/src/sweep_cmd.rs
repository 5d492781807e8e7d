//! `specgraph run GRAPH --sweep id.param=v1,v2,…`: one run per value, in one process, so the
//! nodes a value does not touch are computed once (in-memory and disk caches). Every sink
//! downstream of the swept node that writes a `path` writes `<stem>_<value><ext>` (the others
//! write their one file once); each such PNG sink also gets a labelled contact sheet
//! `<stem>_sweep.png` of all values. The plan (values as RON, which sinks, each run's
//! overrides) is `specgraph_app::sweep`; this file runs it and draws the contact sheets.

use std::path::PathBuf;

use specgraph_app::sweep::with_suffix;
use specgraph_app::{SweepPlan, SweepSpec};
use specgraph_core::exec::Engine;
use specgraph_core::files::resolve;
use specgraph_core::graph::{self, Graph, Override};
use specgraph_core::Registry;

use crate::args::RunArgs;
use crate::diagnostics::print_load_error;
use crate::progress::Progress;
use crate::run_steps::{finish_run, is_stdout, open_cache, overrides, run_options};

/// A PNG sink's id, its path, and the (label, file) of each value's image.
type Sheet = (String, PathBuf, Vec<(String, PathBuf)>);

fn load(args: &RunArgs, reg: &Registry, ov: &[Override]) -> Result<Graph, u8> {
    graph::load_file(&args.graph.graph, reg, ov).map_err(|e| {
        print_load_error(&e);
        2
    })
}

pub fn sweep(args: &RunArgs, reg: &Registry, spec: &str) -> u8 {
    let spec = match SweepSpec::parse(spec) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    let base = match overrides(&args.graph.set) {
        Ok(o) => o,
        Err(c) => return c,
    };
    // The sinks' paths as the graph (with --set) has them.
    let plain = match load(args, reg, &base) {
        Ok(g) => g,
        Err(c) => return c,
    };
    let plan = match SweepPlan::new(spec, &plain) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    let disk = match open_cache(args, &args.graph.graph) {
        Ok(d) => d,
        Err(c) => return c,
    };
    let engine = Engine::with_layers(disk);
    let mut worst = 0u8;
    let mut sheets: Vec<Sheet> = plan
        .png_sinks()
        .map(|(id, p)| (id.clone(), p.clone(), Vec::new()))
        .collect();
    for (value, tag) in plan.runs() {
        let ov = plan.overrides(&base, value, tag);
        let g = match load(args, reg, &ov) {
            Ok(g) => g,
            Err(c) => return c,
        };
        println!("== {} = {value}", plan.spec.target);
        let progress = Progress::new(true);
        let report = engine.run(&g, &run_options(args), &progress);
        progress.finish();
        let mut one = args.clone();
        // `-` stays stdout: each run's JSON follows its `==` line.
        one.stats_json = args.stats_json.as_ref().map(|p| match is_stdout(p) {
            true => p.clone(),
            false => with_suffix(p, tag),
        });
        let code = match report {
            Ok(r) => finish_run(&r, &one),
            Err(e) => {
                eprintln!("error: {e}");
                2
            }
        };
        worst = worst.max(code);
        for (_, p, tiles) in &mut sheets {
            let file = resolve(&g.base_dir, &with_suffix(p, tag));
            if file.exists() {
                tiles.push((value.trim_matches('"').to_string(), file));
            }
        }
    }
    for (id, p, tiles) in &sheets {
        if tiles.is_empty() {
            continue;
        }
        let out = resolve(&plain.base_dir, &with_suffix(p, "sweep"));
        match specgraph_nodes::display::contact_sheet::contact_sheet(tiles, 0) {
            Ok(png) => {
                if let Err(e) = specgraph_core::atomic::write_atomic(&out, &png) {
                    eprintln!(
                        "error: {}: cannot write the contact sheet: {e}",
                        out.display()
                    );
                    worst = worst.max(2);
                } else {
                    println!("contact sheet of `{id}`: {}", out.display());
                }
            }
            Err(e) => {
                eprintln!("error: contact sheet of `{id}`: {e}");
                worst = worst.max(1);
            }
        }
    }
    worst
}
