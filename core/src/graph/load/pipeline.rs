//! The entry points and the order of the steps (the module doc of [`super`]).

use std::path::Path;
use std::sync::Arc;

use super::loader::Loader;
use super::text::{floor_char_boundary, LineIndex};
use crate::graph::ron_span;
use crate::graph::{Diagnostic, Edge, Graph, GraphNode, LoadError, Override};
use crate::grid::SpectralGrid;
use crate::node::NodeInstance;
use crate::registry::Registry;

/// Largest graph file read (a 200 000-node graph is about 15 MB).
pub const MAX_GRAPH_BYTES: u64 = 256 << 20;

/// The fields a graph file's top level may have.
const TOP_FIELDS: [&str; 2] = ["grid", "nodes"];

/// Read and load a graph file. An unreadable file is a [`LoadError`] with code `io`.
pub fn load_file(
    path: &Path,
    registry: &Registry,
    overrides: &[Override],
) -> Result<Graph, LoadError> {
    match crate::files::read_text_limited(path, MAX_GRAPH_BYTES) {
        Ok(text) => load_str(&text, path, registry, overrides),
        Err(e) => Err(LoadError {
            path: path.to_path_buf(),
            text: String::new(),
            diagnostics: vec![Diagnostic {
                code: "io",
                message: format!("cannot read graph file {}: {}", path.display(), e.reason()),
                node: None,
                span: None,
                line: 0,
                col: 0,
                help: None,
            }],
        }),
    }
}

/// Load a graph from text. `path` names it in messages and its folder is the graph's
/// `base_dir` (use a label such as `<stdin>` for text that is not from a file: its folder is
/// the current one).
pub fn load_str(
    text: &str,
    path: &Path,
    registry: &Registry,
    overrides: &[Override],
) -> Result<Graph, LoadError> {
    let mut loader = Loader {
        text,
        lines: LineIndex::new(text),
        registry,
        diagnostics: Vec::new(),
    };
    let result = loader.load(overrides);
    let mut diagnostics = loader.diagnostics;
    match result {
        Some((grid, nodes)) if diagnostics.is_empty() => {
            Ok(Graph {
                path: path.to_path_buf(),
                // Resolved once, here: every path a node reads is joined to this absolute
                // folder and to nothing else (crate::files).
                base_dir: crate::files::graph_dir(path),
                source: text.to_string(),
                grid,
                nodes,
            })
        }
        _ => {
            // Problems without a place (overrides) first, then in file order; the sort is
            // stable so problems at one place keep the order they were found in.
            diagnostics.sort_by_key(|d| d.span.as_ref().map_or(0, |s| s.start));
            Err(LoadError {
                path: path.to_path_buf(),
                text: text.to_string(),
                diagnostics,
            })
        }
    }
}

impl Loader<'_, '_> {
    /// Everything, in the order the module doc gives. Returns the pieces of a [`Graph`] when
    /// every node could be configured; the caller still refuses it if any diagnostic exists.
    pub(super) fn load(
        &mut self,
        overrides: &[Override],
    ) -> Option<(SpectralGrid, Vec<GraphNode>)> {
        let root = match ron_span::parse(self.text) {
            Ok(root) => root,
            Err(e) => {
                let start = floor_char_boundary(self.text, e.offset);
                let len = self.text.get(start..).and_then(|s| s.chars().next());
                let end = start + len.map_or(0, char::len_utf8);
                self.report("syntax", None, start..end, e.message, None);
                return None;
            }
        };
        let root_fields = match root.fields() {
            Some(f) => f,
            None => {
                self.report(
                    "bad-field",
                    None,
                    root.span.clone(),
                    format!(
                        "a graph file is a struct `(nodes: [...])`, found {}",
                        root.kind()
                    ),
                    None,
                );
                return None;
            }
        };
        let top = self.known_fields(root_fields, &TOP_FIELDS, None, "graph");
        let grid = match top.get("grid") {
            Some(g) => self.grid(g),
            None => Some(SpectralGrid::DEFAULT),
        };
        let entries = match top.get("nodes") {
            Some(nodes) => self.entries(nodes),
            None => {
                self.report(
                    "bad-field",
                    None,
                    root.span.clone(),
                    "the graph has no `nodes: [...]` list".to_string(),
                    None,
                );
                Vec::new()
            }
        };
        let mut entries = entries;
        let ids = self.ids(&mut entries);
        let by_node = self.overrides_by_node(overrides, &ids, &entries);

        let instances: Vec<Option<Arc<dyn NodeInstance>>> = entries
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let ovs = by_node.get(&i).map(Vec::as_slice).unwrap_or_default();
                self.configure(e, ovs)
            })
            .collect();

        let references = self.references(&entries, &ids);
        self.cycles(&entries, &references);
        self.carried_kinds(&entries, &references);

        let grid = grid?;
        let mut nodes = Vec::with_capacity(entries.len());
        let mut edges: Vec<Vec<Edge>> = vec![Vec::new(); entries.len()];
        for r in &references {
            if let Some(list) = edges.get_mut(r.to) {
                list.push(Edge {
                    port: r.port.clone(),
                    from: r.from,
                    from_port: r.from_port.clone(),
                    index: r.index,
                });
            }
        }
        for ((entry, instance), mut inputs) in entries.into_iter().zip(instances).zip(edges) {
            inputs.sort_by(|a, b| a.port.cmp(&b.port));
            nodes.push(GraphNode {
                id: entry.id?,
                node_type: entry.node_type?,
                instance: instance?,
                inputs,
                span: entry.span,
            });
        }
        Some((grid, nodes))
    }
}
