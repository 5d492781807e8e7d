//! The loader's state: the text, the registry, the diagnostics found so far, and the node
//! entries and references the steps pass on to each other.

use std::ops::Range;
use std::sync::Arc;

use super::text::LineIndex;
use crate::graph::ron_span::RonNode;
use crate::graph::Diagnostic;
use crate::node::NodeType;
use crate::registry::Registry;

/// One node entry as far as its own fields could be read.
pub(super) struct Entry<'a> {
    pub(super) id: Option<String>,
    pub(super) id_span: Range<usize>,
    /// The whole `(id: .., ...)` entry.
    pub(super) span: Range<usize>,
    pub(super) node_type: Option<Arc<dyn NodeType>>,
    pub(super) params: Option<&'a RonNode>,
    pub(super) inputs: Option<&'a RonNode>,
    /// Whether this entry's id is the first use of it (later duplicates cannot be referenced).
    pub(super) owns_id: bool,
}

/// A resolved `inputs` reference, before port checks: enough for the cycle check.
pub(super) struct Reference {
    pub(super) to: usize,
    pub(super) port: String,
    /// The element's place in a list input.
    pub(super) index: Option<usize>,
    pub(super) from: usize,
    pub(super) from_port: String,
    /// The `"node.port"` string in the file.
    pub(super) span: Range<usize>,
}

pub(super) struct Loader<'t, 'r> {
    pub(super) text: &'t str,
    pub(super) lines: LineIndex,
    pub(super) registry: &'r Registry,
    pub(super) diagnostics: Vec<Diagnostic>,
}

impl Loader<'_, '_> {
    pub(super) fn report(
        &mut self,
        code: &'static str,
        node: Option<&str>,
        span: Range<usize>,
        message: String,
        help: Option<String>,
    ) {
        let (line, col) = self.lines.line_col(self.text, span.start);
        self.diagnostics.push(Diagnostic {
            code,
            message,
            node: node.map(str::to_string),
            span: Some(span),
            line,
            col,
            help,
        });
    }
}
