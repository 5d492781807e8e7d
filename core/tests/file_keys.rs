//! The scheduler's view of files (issue 21), on a toy node that reads a number from a file:
//! a file enters a key by its content alone, resolved once against the graph's absolute
//! folder, and a file that changes while its reader runs is never cached under the old
//! content's key. Expectations are the node's own arithmetic.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use specgraph_core::exec::{Engine, NodeStatus, Quiet, RunOptions};
use specgraph_core::graph::{load_file, Graph};
use specgraph_core::node::Node;
use specgraph_core::{
    EvalContext, Illuminant, Inputs, NodeError, Outputs, PortSpec, PortType, Registry, Value,
};

/// Reads `path` (a decimal number) and outputs it as a flat spectrum; with `append`, appends
/// to its own file while it runs (an editor saving during a render).
#[derive(Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ReadLevel {
    path: PathBuf,
    #[serde(default)]
    append: bool,
}

impl Node for ReadLevel {
    const TYPE: &'static str = "read_level";
    const VERSION: u32 = 1;
    const DOC: &'static str = "a level read from a file";
    fn inputs() -> Vec<PortSpec> {
        Vec::new()
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output("out", PortType::Illuminant, "")]
    }
    fn files(&self, base_dir: &Path) -> Vec<PathBuf> {
        vec![specgraph_core::files::resolve(base_dir, &self.path)]
    }
    fn evaluate(&self, ctx: &EvalContext, _: &Inputs) -> Result<Outputs, NodeError> {
        let path = ctx.resolve(&self.path);
        assert!(path.is_absolute(), "a node is handed resolved paths");
        let text = std::fs::read_to_string(&path).map_err(|e| NodeError::file(&path, e))?;
        let level: f64 = text
            .split_whitespace()
            .next()
            .and_then(|t| t.parse().ok())
            .ok_or_else(|| NodeError::file(&path, "not a number"))?;
        if self.append {
            std::fs::write(&path, format!("{text} more")).map_err(|e| NodeError::file(&path, e))?;
        }
        Ok(Outputs::one(
            "out",
            Value::Illuminant(Illuminant {
                name: "level".into(),
                grid: ctx.grid,
                values: vec![level; ctx.grid.len()],
            }),
        ))
    }
}

fn registry() -> Registry {
    let mut reg = Registry::new();
    reg.register::<ReadLevel>().unwrap();
    reg
}

fn graph_text(path: &str, append: bool) -> String {
    format!(
        r#"(grid: (start: 400, end: 700, step: 100), nodes: [
            (id: "level", type: "read_level", params: (path: "{path}", append: {append})),
        ])"#
    )
}

fn load(path: &Path) -> Graph {
    load_file(path, &registry(), &[]).unwrap()
}

fn run(engine: &Engine, g: &Graph) -> (NodeStatus, f64, Vec<String>) {
    let r = engine.run(g, &RunOptions::default(), &Quiet).unwrap();
    let n = r.node("level").unwrap();
    let level = match r.output("level", None).map(|v| v.as_ref()) {
        Some(Value::Illuminant(i)) => i.values[0],
        _ => f64::NAN,
    };
    (n.status.clone(), level, n.warnings.clone())
}

#[test]
fn a_graph_loaded_by_any_path_has_one_absolute_folder_and_one_key() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("g")).unwrap();
    std::fs::write(
        dir.path().join("g/x.ron"),
        graph_text("../level.txt", false),
    )
    .unwrap();
    std::fs::write(dir.path().join("level.txt"), "3").unwrap();
    let engine = Engine::new(None);
    let abs = load(&dir.path().join("g/x.ron"));
    assert!(abs.base_dir.is_absolute());
    assert_eq!(run(&engine, &abs).0, NodeStatus::Computed);
    // Through `..` and a symlinked folder: the same folder's file, so the same key.
    std::os::unix::fs::symlink(dir.path().join("g"), dir.path().join("link")).unwrap();
    for p in ["g/../g/x.ron", "link/x.ron"] {
        let g = load(&dir.path().join(p));
        assert!(g.base_dir.is_absolute());
        assert_eq!(run(&engine, &g), (NodeStatus::Cached, 3.0, vec![]), "{p}");
    }
}

#[test]
fn a_file_enters_the_key_by_content_so_an_edit_reruns_and_a_restore_hits() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("level.txt");
    std::fs::write(dir.path().join("x.ron"), graph_text("level.txt", false)).unwrap();
    let g = load(&dir.path().join("x.ron"));
    let engine = Engine::new(None);
    std::fs::write(&file, "1").unwrap();
    assert_eq!(run(&engine, &g).0, NodeStatus::Computed);
    std::fs::write(&file, "2").unwrap();
    assert_eq!(run(&engine, &g), (NodeStatus::Computed, 2.0, vec![]));
    std::fs::write(&file, "1").unwrap();
    assert_eq!(run(&engine, &g), (NodeStatus::Cached, 1.0, vec![]));
    // Another folder's file with the same content and the same param: the same key, since
    // the result depends on nothing else.
    let other = tempfile::tempdir().unwrap();
    std::fs::write(other.path().join("x.ron"), graph_text("level.txt", false)).unwrap();
    std::fs::write(other.path().join("level.txt"), "1").unwrap();
    let g2 = load(&other.path().join("x.ron"));
    assert_eq!(run(&engine, &g2), (NodeStatus::Cached, 1.0, vec![]));
}

#[test]
fn a_file_that_changes_while_its_reader_runs_is_not_cached_under_the_old_key() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("level.txt");
    std::fs::write(dir.path().join("x.ron"), graph_text("level.txt", true)).unwrap();
    std::fs::write(&file, "5").unwrap();
    let g = load(&dir.path().join("x.ron"));
    let engine = Engine::new(None);
    let (status, level, warnings) = run(&engine, &g);
    assert_eq!((status, level), (NodeStatus::Computed, 5.0));
    assert!(
        warnings.len() == 1 && warnings[0].contains("changed while the node ran"),
        "{warnings:?}"
    );
    // Had it been cached, restoring "5" would hit an entry keyed by "5" but computed from a
    // file the node was still changing. It was not: the restored file is read again.
    std::fs::write(&file, "5").unwrap();
    assert_eq!(run(&engine, &g).0, NodeStatus::Computed);
}
