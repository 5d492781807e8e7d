//! `specgraph run GRAPH --sweep id.param=v1,v2,…`: one run per value, in one process, so the
//! nodes a value does not touch are computed once (in-memory and disk caches). Every sink
//! downstream of the swept node that writes a `path` writes `<stem>_<value><ext>` (the others
//! write their one file once); each such PNG sink also gets a labelled contact sheet
//! `<stem>_sweep.png` of all values.

use std::path::{Path, PathBuf};

use specgraph_core::exec::Engine;
use specgraph_core::files::resolve;
use specgraph_core::graph::{self, Graph, Override};
use specgraph_core::Registry;

use crate::args::RunArgs;
use crate::diagnostics::print_load_error;
use crate::progress::Progress;
use crate::run_steps::{finish_run, open_cache, overrides, run_options};

/// A PNG sink's id, its path, and the (label, file) of each value's image.
type Sheet = (String, PathBuf, Vec<(String, PathBuf)>);

/// A value made safe for a file name: `daylight:6504` → `daylight-6504`.
fn label(value: &str) -> String {
    let v = value.trim().trim_matches('"');
    v.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '.' | '_') {
                c
            } else {
                '-'
            }
        })
        .collect()
}

/// `path` of a node's canonical params, if it has one.
fn path_param(canonical: &str) -> Option<PathBuf> {
    let v: ron::Value = ron::from_str(canonical).ok()?;
    let ron::Value::Map(m) = v else { return None };
    m.into_iter().find_map(|(k, v)| match (k, v) {
        (ron::Value::String(k), ron::Value::String(p)) if k == "path" => Some(PathBuf::from(p)),
        _ => None,
    })
}

fn with_suffix(p: &Path, suffix: &str) -> PathBuf {
    let stem = p
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match p.extension() {
        Some(e) => format!("{stem}_{suffix}.{}", e.to_string_lossy()),
        None => format!("{stem}_{suffix}"),
    };
    p.with_file_name(name)
}

/// `true` for `start` and every node that (transitively) reads one of its outputs.
fn downstream_of(g: &Graph, start: usize) -> Vec<bool> {
    let mut down = vec![false; g.nodes.len()];
    down[start] = true;
    // Edges point from earlier to any index, so iterate to a fixed point (graphs are small).
    let mut changed = true;
    while changed {
        changed = false;
        for (i, n) in g.nodes.iter().enumerate() {
            if !down[i] && n.inputs.iter().any(|e| down[e.from]) {
                down[i] = true;
                changed = true;
            }
        }
    }
    down
}

fn load(args: &RunArgs, reg: &Registry, ov: &[Override]) -> Result<Graph, u8> {
    graph::load_file(&args.graph.graph, reg, ov).map_err(|e| {
        print_load_error(&e);
        2
    })
}

pub fn sweep(args: &RunArgs, reg: &Registry, spec: &str) -> u8 {
    let Some((target, values)) = spec.split_once('=') else {
        eprintln!("error: `--sweep {spec}`: expected id.param=v1,v2,…");
        return 2;
    };
    let values: Vec<&str> = values
        .split(',')
        .map(str::trim)
        .filter(|v| !v.is_empty())
        .collect();
    if values.is_empty() {
        eprintln!("error: `--sweep {spec}`: no values");
        return 2;
    }
    let base = match overrides(&args.graph.set) {
        Ok(o) => o,
        Err(c) => return c,
    };
    // The sinks' paths as the graph (with --set) has them.
    let plain = match load(args, reg, &base) {
        Ok(g) => g,
        Err(c) => return c,
    };
    // Only the sinks downstream of the swept node get one file per value; the others (the
    // relightable EXR of Step A under an illuminant sweep, say) write their one file once.
    let swept = target.split('.').next().unwrap_or_default();
    let Some(start) = plain.nodes.iter().position(|n| n.id == swept) else {
        eprintln!("error: `--sweep {spec}`: no node `{swept}` in the graph");
        return 2;
    };
    let downstream = downstream_of(&plain, start);
    let sinks: Vec<(String, PathBuf)> = plain
        .nodes
        .iter()
        .enumerate()
        .filter(|(i, _)| downstream[*i])
        .map(|(_, n)| n)
        .filter(|n| n.node_type.descriptor().sink)
        .filter_map(|n| path_param(&n.instance.canonical_params()).map(|p| (n.id.clone(), p)))
        .collect();
    let disk = match open_cache(args, &args.graph.graph) {
        Ok(d) => d,
        Err(c) => return c,
    };
    let engine = Engine::with_layers(disk);
    let mut worst = 0u8;
    let mut sheets: Vec<Sheet> = sinks
        .iter()
        .filter(|(_, p)| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")))
        .map(|(id, p)| (id.clone(), p.clone(), Vec::new()))
        .collect();
    for value in &values {
        let tag = label(value);
        let mut ov = base.clone();
        match Override::parse(&format!("{target}={value}")) {
            Ok(o) => ov.push(o),
            Err(e) => {
                eprintln!("error: {e}");
                return 2;
            }
        }
        for (id, p) in &sinks {
            let new = with_suffix(p, &tag);
            ov.push(Override {
                node: id.clone(),
                path: vec!["path".into()],
                value: format!("{:?}", new.to_string_lossy()),
            });
        }
        let g = match load(args, reg, &ov) {
            Ok(g) => g,
            Err(c) => return c,
        };
        println!("== {target} = {value}");
        let progress = Progress::new(true);
        let report = engine.run(&g, &run_options(args), &progress);
        progress.finish();
        let mut one = args.clone();
        one.stats_json = args.stats_json.as_ref().map(|p| with_suffix(p, &tag));
        let code = match report {
            Ok(r) => finish_run(&r, &one),
            Err(e) => {
                eprintln!("error: {e}");
                2
            }
        };
        worst = worst.max(code);
        for (_, p, tiles) in &mut sheets {
            let file = resolve(&g.base_dir, &with_suffix(p, &tag));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_and_suffixes() {
        assert_eq!(label("daylight:6504"), "daylight-6504");
        assert_eq!(label("\"A\""), "A");
        assert_eq!(
            with_suffix(Path::new("../out/paper.png"), "A"),
            PathBuf::from("../out/paper_A.png")
        );
        assert_eq!(
            path_param("(path:\"../out/x.png\",bits:8)"),
            Some(PathBuf::from("../out/x.png"))
        );
    }
}
