//! Graphviz export of a loaded graph (`specgraph graph --dot`): one box per node labelled with
//! its id and type, one arrow per input labelled `output → input`, sinks (nodes that write
//! files) drawn as filled double boxes so the ends of the pipeline stand out.
//!
//! Graphviz node names are `n<index>` rather than the user's ids, so that no id (which may hold
//! quotes, spaces or non-ASCII text) can break the DOT syntax; ids only appear in quoted labels.

use std::fmt::Write as _;

use super::Graph;

/// The graph in DOT, data flowing left to right.
pub fn to_dot(graph: &Graph) -> String {
    let mut out = String::from("digraph specgraph {\n    rankdir=LR;\n    node [shape=box, fontname=\"Helvetica\"];\n    edge [fontname=\"Helvetica\", fontsize=10];\n");
    for (i, node) in graph.nodes.iter().enumerate() {
        let label = format!("{}\\n{}", escape(&node.id), escape(node.type_name()));
        let style = if node.node_type.descriptor().sink {
            ", style=filled, fillcolor=\"#dde8f7\", peripheries=2"
        } else {
            ""
        };
        let _ = writeln!(out, "    n{i} [label=\"{label}\"{style}];");
    }
    for (i, node) in graph.nodes.iter().enumerate() {
        for edge in &node.inputs {
            let port = match edge.index {
                Some(k) => format!("{}[{k}]", edge.port),
                None => edge.port.clone(),
            };
            let _ = writeln!(
                out,
                "    n{} -> n{i} [label=\"{} → {}\"];",
                edge.from,
                escape(&edge.from_port),
                escape(&port)
            );
        }
    }
    out.push_str("}\n");
    out
}

/// Escape text for a DOT double-quoted string.
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => {}
            c => out.push(c),
        }
    }
    out
}
