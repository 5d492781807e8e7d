//! Graph files (design.md §3.1): RON text → a validated [`Graph`], or every problem at once.
//!
//! Loading validates *everything* before any node runs: RON syntax, duplicate ids, unknown
//! node types (with the nearest name), unknown ports, missing required inputs, type mismatches
//! between ports, cycles (naming the nodes on them), unknown or mistyped params (pointing inside
//! the params). Each [`Diagnostic`] names the node id and the line:column in the file.

use std::ops::Range;
use std::path::PathBuf;
use std::sync::Arc;

use crate::excerpt::{excerpt, shorten_quotes};
use crate::grid::SpectralGrid;
use crate::node::{NodeInstance, NodeType};

pub mod dot;
mod kinds;
pub mod load;
pub mod ron_span;

pub use load::{load_file, load_str};

/// Most characters of a diagnostic's message (and of its help) as printed.
pub const MAX_MESSAGE_CHARS: usize = 1000;

/// A loaded, validated graph. `nodes` is in file order; edges refer to indices into it and the
/// graph is acyclic.
pub struct Graph {
    /// The graph file (or a label such as `<stdin>`).
    pub path: PathBuf,
    /// The graph file's folder, absolute ([`crate::files::graph_dir`]): relative paths in
    /// params resolve against it.
    pub base_dir: PathBuf,
    pub source: String,
    pub grid: SpectralGrid,
    pub nodes: Vec<GraphNode>,
}

pub struct GraphNode {
    pub id: String,
    pub node_type: Arc<dyn NodeType>,
    pub instance: Arc<dyn NodeInstance>,
    /// Sorted by input port name, a list input's elements in their order.
    pub inputs: Vec<Edge>,
    /// Byte span of the node's entry in the file.
    pub span: Range<usize>,
}

impl GraphNode {
    pub fn type_name(&self) -> &str {
        &self.node_type.descriptor().type_name
    }
}

/// `inputs: {"port": "from.from_port"}`, or one element of a list input
/// `inputs: {"port": ["a.x", "b.x"]}`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Edge {
    pub port: String,
    pub from: usize,
    pub from_port: String,
    /// The element's place in a list input; `None` for a one-value port.
    pub index: Option<usize>,
}

/// `--set id.param[.field…]=value`: value is RON text.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    pub node: String,
    pub path: Vec<String>,
    pub value: String,
}

impl Override {
    /// Parse `id.param.sub=value`.
    pub fn parse(s: &str) -> Result<Override, String> {
        let (lhs, value) = s
            .split_once('=')
            .ok_or_else(|| format!("`--set {s}`: expected id.param=value"))?;
        let mut parts = lhs.trim().split('.').map(|p| p.trim().to_string());
        let node = parts.next().unwrap_or_default();
        let path: Vec<String> = parts.collect();
        if node.is_empty() || path.is_empty() || path.iter().any(|p| p.is_empty()) {
            return Err(format!("`--set {s}`: expected id.param=value"));
        }
        Ok(Override {
            node,
            path,
            value: value.to_string(),
        })
    }
}

/// One problem found while loading a graph.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// A stable short code: `syntax`, `duplicate-id`, `unknown-type`, `unknown-port`,
    /// `missing-input`, `type-mismatch`, `cycle`, `bad-param`, `unknown-node`, `bad-override`, `io`.
    pub code: &'static str,
    pub message: String,
    /// The node the problem belongs to, when there is one.
    pub node: Option<String>,
    /// Byte span in the source (None for problems with no place, e.g. an unreadable file).
    pub span: Option<Range<usize>>,
    /// 1-based line and column of `span.start` (0 when there is no span).
    pub line: usize,
    pub col: usize,
    pub help: Option<String>,
}

/// All the problems of one graph file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{} problem(s) in {}", diagnostics.len(), path.display())]
pub struct LoadError {
    pub path: PathBuf,
    pub text: String,
    pub diagnostics: Vec<Diagnostic>,
}

impl Diagnostic {
    /// The first line of the report, as compilers write it so that editors jump to the place:
    /// `PATH:LINE:COL: error[CODE]: node `ID`: MESSAGE` (no line and column without a place).
    /// The CLI and the Python package both print this.
    /// The message's quoted values are cut to an excerpt ([`crate::excerpt`]): a 50 MB
    /// string param is quoted by its first 200 characters and its length.
    pub fn header(&self, path: &str) -> String {
        let node = self
            .node
            .as_ref()
            .map(|n| format!("node `{}`: ", excerpt(n)))
            .unwrap_or_default();
        let message = shorten_quotes(&self.message, MAX_MESSAGE_CHARS);
        if self.line > 0 {
            format!(
                "{path}:{}:{}: error[{}]: {node}{message}",
                self.line, self.col, self.code
            )
        } else {
            format!("{path}: error[{}]: {node}{message}", self.code)
        }
    }

    /// The help line's text, its quoted values cut as the message's are.
    pub fn help_text(&self) -> Option<String> {
        self.help
            .as_deref()
            .map(|h| shorten_quotes(h, MAX_MESSAGE_CHARS).into_owned())
    }
}

impl LoadError {
    /// The report's last line: how many problems, and that nothing ran.
    pub fn summary(&self) -> String {
        format!(
            "{}: {} problem(s); nothing was run",
            self.path.display(),
            self.diagnostics.len()
        )
    }
}
