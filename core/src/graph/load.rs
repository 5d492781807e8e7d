//! Loading a graph file: RON text → a validated [`Graph`], or a [`LoadError`] listing every
//! problem found (design.md §3.1).
//!
//! The file is parsed once into a span tree ([`ron_span`]), and every check runs on that tree so
//! each [`Diagnostic`] can point at the exact id, type, input or param it is about. Checks do not
//! stop at the first problem: as in rust-analyzer, a user fixing a graph wants the whole list.
//! Only a RON syntax error stops loading, because after one there is no tree to check.
//!
//! Order of work, and why:
//! 1. the top level and each node entry's own fields (`id`, `type`, `params`, `inputs`);
//! 2. ids (duplicates) and `--set` overrides naming unknown nodes;
//! 3. params: each node type configures itself from the exact source slice of its params (so
//!    `ron`'s error position maps straight back into the file) or, after `--set`, from the
//!    edited tree printed back to RON;
//! 4. inputs: ports, referenced nodes and output ports, port types, missing required inputs;
//! 5. cycles, over every reference that named an existing node, so a cycle is reported even
//!    when one of its edges also has a type problem;
//! 6. port types again, with each union output narrowed to the kind that reaches the input it
//!    follows ([`kinds`](super::kinds)): an image through Step B into a samples-only port.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::ops::Range;
use std::path::Path;
use std::sync::Arc;

use petgraph::graph::{DiGraph, NodeIndex};

use super::kinds::{self, Wire};
use super::ron_span::{self, Field, RonNode, RonValue};
use super::{Diagnostic, Edge, Graph, GraphNode, LoadError, Override};
use crate::grid::SpectralGrid;
use crate::node::{NodeInstance, NodeType, ParamError};
use crate::registry::{nearest, Registry};

/// The fields a graph file's top level may have.
const TOP_FIELDS: [&str; 2] = ["grid", "nodes"];
/// The fields a node entry may have.
const NODE_FIELDS: [&str; 4] = ["id", "type", "params", "inputs"];
/// The fields of `grid: (...)`.
const GRID_FIELDS: [&str; 3] = ["start", "end", "step"];
/// How many bare-identifier `--set` values the string leniency tries every combination of;
/// beyond this only "all of them as strings" is tried, to bound the work.
const MAX_LENIENT_COMBINATIONS: usize = 6;

/// Read and load a graph file. An unreadable file is a [`LoadError`] with code `io`.
pub fn load_file(
    path: &Path,
    registry: &Registry,
    overrides: &[Override],
) -> Result<Graph, LoadError> {
    match std::fs::read_to_string(path) {
        Ok(text) => load_str(&text, path, registry, overrides),
        Err(e) => Err(LoadError {
            path: path.to_path_buf(),
            text: String::new(),
            diagnostics: vec![Diagnostic {
                code: "io",
                message: format!("cannot read graph file {}: {e}", path.display()),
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

/// Byte offset → 1-based line and column (columns count chars, as editors do).
struct LineIndex {
    starts: Vec<usize>,
}

impl LineIndex {
    fn new(text: &str) -> Self {
        let starts = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        LineIndex { starts }
    }

    fn line_col(&self, text: &str, offset: usize) -> (usize, usize) {
        let offset = floor_char_boundary(text, offset);
        let line = self.starts.partition_point(|s| *s <= offset).max(1);
        let start = self.starts.get(line - 1).copied().unwrap_or(0);
        let col = text.get(start..offset).map_or(0, |s| s.chars().count()) + 1;
        (line, col)
    }
}

fn floor_char_boundary(text: &str, offset: usize) -> usize {
    let mut o = offset.min(text.len());
    while o > 0 && !text.is_char_boundary(o) {
        o -= 1;
    }
    o
}

/// `ron`'s 1-based (line, byte column) inside `slice` → byte offset inside `slice`. Line 1
/// starts at the slice's first byte, which in the file is somewhere in the middle of a line;
/// converting to an offset first and to a file line:col after avoids that trap.
fn offset_in_slice(slice: &str, line: usize, col: usize) -> usize {
    let line_start = if line <= 1 {
        Some(0)
    } else {
        slice.match_indices('\n').nth(line - 2).map(|(i, _)| i + 1)
    };
    match line_start {
        Some(start) => (start + col.saturating_sub(1)).min(slice.len()),
        None => slice.len(),
    }
}

/// The smallest part of `node` at `offset` (end inclusive, since `ron` reports many errors just
/// after the token): a field name if the offset is on or just after one, else the innermost
/// value.
fn locate(node: &RonNode, offset: usize) -> Option<Range<usize>> {
    if offset < node.span.start || offset > node.span.end {
        return None;
    }
    let inner = match &node.value {
        RonValue::Struct { fields, .. } => fields.iter().find_map(|f| {
            if f.name_span.start <= offset && offset <= f.name_span.end {
                Some(f.name_span.clone())
            } else {
                locate(&f.value, offset)
            }
        }),
        RonValue::List(items) | RonValue::Tuple { items, .. } => {
            items.iter().find_map(|i| locate(i, offset))
        }
        RonValue::Map(entries) => entries
            .iter()
            .find_map(|e| locate(&e.key, offset).or_else(|| locate(&e.value, offset))),
        _ => None,
    };
    Some(inner.unwrap_or_else(|| node.span.clone()))
}

/// One node entry as far as its own fields could be read.
struct Entry<'a> {
    id: Option<String>,
    id_span: Range<usize>,
    /// The whole `(id: .., ...)` entry.
    span: Range<usize>,
    node_type: Option<Arc<dyn NodeType>>,
    params: Option<&'a RonNode>,
    inputs: Option<&'a RonNode>,
    /// Whether this entry's id is the first use of it (later duplicates cannot be referenced).
    owns_id: bool,
}

/// A resolved `inputs` reference, before port checks: enough for the cycle check.
struct Reference {
    to: usize,
    port: String,
    /// The element's place in a list input.
    index: Option<usize>,
    from: usize,
    from_port: String,
    /// The `"node.port"` string in the file.
    span: Range<usize>,
}

/// One `--set` value as RON, or why it is not RON.
struct ParsedOverride<'o> {
    ov: &'o Override,
    value: Result<RonNode, ron_span::SyntaxError>,
}

impl ParsedOverride<'_> {
    /// A bare identifier such as `A` is most likely a string whose quotes the shell removed.
    fn is_bare_identifier(&self) -> bool {
        matches!(
            &self.value,
            Ok(RonNode {
                value: RonValue::Ident(_),
                ..
            })
        )
    }

    /// The value to insert: as parsed, or as a RON string of the raw text.
    fn node(&self, as_string: bool) -> RonNode {
        match (&self.value, as_string) {
            (Ok(node), false) => node.clone(),
            _ => RonNode::new(RonValue::Str(self.ov.value.trim().to_string()), 0..0),
        }
    }
}

fn describe_override(ov: &Override) -> String {
    format!("--set {}.{}={}", ov.node, ov.path.join("."), ov.value)
}

struct Loader<'t, 'r> {
    text: &'t str,
    lines: LineIndex,
    registry: &'r Registry,
    diagnostics: Vec<Diagnostic>,
}

impl Loader<'_, '_> {
    fn report(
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

    /// Everything, in the order the module doc gives. Returns the pieces of a [`Graph`] when
    /// every node could be configured; the caller still refuses it if any diagnostic exists.
    fn load(&mut self, overrides: &[Override]) -> Option<(SpectralGrid, Vec<GraphNode>)> {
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

    /// A struct's fields by name, reporting duplicates and names not in `allowed` (with the
    /// nearest allowed name). `what` names the struct in messages.
    fn known_fields<'f>(
        &mut self,
        fields: &'f [Field],
        allowed: &[&'static str],
        node: Option<&str>,
        what: &str,
    ) -> BTreeMap<&'static str, &'f RonNode> {
        let mut found: BTreeMap<&'static str, &'f RonNode> = BTreeMap::new();
        for f in fields {
            match allowed.iter().find(|a| **a == f.name) {
                Some(name) if found.contains_key(name) => self.report(
                    "bad-field",
                    node,
                    f.name_span.clone(),
                    format!("field `{}` is given twice in the {what}", f.name),
                    None,
                ),
                Some(name) => {
                    found.insert(name, &f.value);
                }
                None => {
                    let help = nearest(&f.name, allowed.iter().copied())
                        .map(|n| format!("did you mean `{n}`?"))
                        .or_else(|| {
                            let list: Vec<String> =
                                allowed.iter().map(|a| format!("`{a}`")).collect();
                            Some(format!("the {what} has fields {}", list.join(", ")))
                        });
                    self.report(
                        "unknown-field",
                        node,
                        f.name_span.clone(),
                        format!("unknown field `{}` in the {what}", f.name),
                        help,
                    );
                }
            }
        }
        found
    }

    /// `grid: (start: .., end: .., step: ..)`; missing fields take the default grid's values.
    fn grid(&mut self, value: &RonNode) -> Option<SpectralGrid> {
        let Some(fields) = value.fields() else {
            self.report(
                "bad-grid",
                None,
                value.span.clone(),
                format!(
                    "`grid` is a struct `(start: 380, end: 780, step: 5)`, found {}",
                    value.kind()
                ),
                None,
            );
            return None;
        };
        let given = self.known_fields(fields, &GRID_FIELDS, None, "grid");
        let mut grid = SpectralGrid::DEFAULT;
        let mut ok = true;
        for (name, slot) in [
            ("start", &mut grid.start),
            ("end", &mut grid.end),
            ("step", &mut grid.step),
        ] {
            if let Some(v) = given.get(name) {
                match v.as_f64() {
                    Some(x) => *slot = x,
                    None => {
                        self.report(
                            "bad-grid",
                            None,
                            v.span.clone(),
                            format!("grid `{name}` must be a number of nm, found {}", v.kind()),
                            None,
                        );
                        ok = false;
                    }
                }
            }
        }
        if !ok {
            return None;
        }
        match grid.validate() {
            Ok(()) => Some(grid),
            Err(e) => {
                self.report("bad-grid", None, value.span.clone(), e.to_string(), None);
                None
            }
        }
    }

    /// The `nodes` list, each entry's own fields checked.
    fn entries<'a>(&mut self, nodes: &'a RonNode) -> Vec<Entry<'a>> {
        let RonValue::List(items) = &nodes.value else {
            self.report(
                "bad-field",
                None,
                nodes.span.clone(),
                format!(
                    "`nodes` is a list `[(id: .., type: ..), ...]`, found {}",
                    nodes.kind()
                ),
                None,
            );
            return Vec::new();
        };
        items.iter().map(|item| self.entry(item)).collect()
    }

    fn entry<'a>(&mut self, item: &'a RonNode) -> Entry<'a> {
        let mut entry = Entry {
            id: None,
            id_span: item.span.clone(),
            span: item.span.clone(),
            node_type: None,
            params: None,
            inputs: None,
            owns_id: false,
        };
        let Some(fields) = item.fields() else {
            self.report(
                "bad-field",
                None,
                item.span.clone(),
                format!(
                    "a node is a struct `(id: \"..\", type: \"..\")`, found {}",
                    item.kind()
                ),
                None,
            );
            return entry;
        };
        // The id is read first so that problems with the other fields can name the node.
        let id_value = fields.iter().find(|f| f.name == "id").map(|f| &f.value);
        match id_value {
            Some(v) => match v.as_str() {
                Some(id) if !id.is_empty() && !id.contains('.') => {
                    entry.id = Some(id.to_string());
                    entry.id_span = v.span.clone();
                }
                Some(id) => self.report(
                    "bad-field",
                    None,
                    v.span.clone(),
                    format!("node id `{id}` must be non-empty and contain no `.`"),
                    Some("`.` separates a node from its port in `inputs`".to_string()),
                ),
                None => self.report(
                    "bad-field",
                    None,
                    v.span.clone(),
                    format!("a node `id` is a string, found {}", v.kind()),
                    None,
                ),
            },
            None => self.report(
                "bad-field",
                None,
                item.span.clone(),
                "this node has no `id`".to_string(),
                None,
            ),
        }
        let id = entry.id.clone();
        let id = id.as_deref();
        let known = self.known_fields(fields, &NODE_FIELDS, id, "node");
        match known.get("type") {
            Some(v) => match v.as_str() {
                Some(type_name) => match self.registry.get(type_name) {
                    Some(t) => entry.node_type = Some(t.clone()),
                    None => {
                        // A plugin's type is unknown until its library is loaded: say how.
                        let plugin = "a plugin's node type needs its library: `--plugin PATH` \
                                      or a folder in SPECGRAPH_PLUGIN_PATH";
                        let help = match self.registry.nearest(type_name) {
                            Some(n) => format!("did you mean `{n}`? ({plugin})"),
                            None => format!("`specgraph nodes` lists the node types; {plugin}"),
                        };
                        self.report(
                            "unknown-type",
                            id,
                            v.span.clone(),
                            format!("unknown node type `{type_name}`"),
                            Some(help),
                        );
                    }
                },
                None => self.report(
                    "bad-field",
                    id,
                    v.span.clone(),
                    format!("a node `type` is a string, found {}", v.kind()),
                    None,
                ),
            },
            None => self.report(
                "bad-field",
                id,
                item.span.clone(),
                "this node has no `type`".to_string(),
                None,
            ),
        }
        entry.params = known.get("params").copied();
        entry.inputs = known.get("inputs").copied();
        entry
    }

    /// First entry of each id; later entries with the same id are reported.
    fn ids(&mut self, entries: &mut [Entry<'_>]) -> HashMap<String, usize> {
        let mut ids: HashMap<String, usize> = HashMap::new();
        for i in 0..entries.len() {
            let Some(entry) = entries.get(i) else {
                continue;
            };
            let Some(id) = entry.id.clone() else { continue };
            if let Some(first) = ids.get(&id).and_then(|f| entries.get(*f)) {
                let (line, _) = self.lines.line_col(self.text, first.id_span.start);
                let span = entry.id_span.clone();
                self.report(
                    "duplicate-id",
                    Some(&id),
                    span,
                    format!("node id `{id}` is already used on line {line}"),
                    Some("node ids must be unique".to_string()),
                );
            } else {
                ids.insert(id, i);
                if let Some(e) = entries.get_mut(i) {
                    e.owns_id = true;
                }
            }
        }
        ids
    }

    /// `--set` values by the index of the node they name; unknown nodes are reported.
    fn overrides_by_node<'o>(
        &mut self,
        overrides: &'o [Override],
        ids: &HashMap<String, usize>,
        entries: &[Entry<'_>],
    ) -> HashMap<usize, Vec<ParsedOverride<'o>>> {
        let mut by_node: HashMap<usize, Vec<ParsedOverride<'o>>> = HashMap::new();
        for ov in overrides {
            match ids.get(&ov.node) {
                Some(&i) => by_node.entry(i).or_default().push(ParsedOverride {
                    ov,
                    value: ron_span::parse(&ov.value),
                }),
                None => {
                    let help = nearest(&ov.node, entries.iter().filter_map(|e| e.id.as_deref()))
                        .map(|n| format!("did you mean `{n}`?"));
                    self.diagnostics.push(Diagnostic {
                        code: "bad-override",
                        message: format!(
                            "`{}` names node `{}`, which is not in the graph",
                            describe_override(ov),
                            ov.node
                        ),
                        node: None,
                        span: None,
                        line: 0,
                        col: 0,
                        help,
                    });
                }
            }
        }
        by_node
    }

    /// Configure one node from its params (and its overrides). `None` when the node cannot be
    /// configured; the reason is reported unless it was already (unknown type).
    fn configure(
        &mut self,
        entry: &Entry<'_>,
        overrides: &[ParsedOverride<'_>],
    ) -> Option<Arc<dyn NodeInstance>> {
        let node_type = entry.node_type.clone()?;
        let id = entry.id.as_deref();
        let type_name = node_type.descriptor().type_name.clone();
        if overrides.is_empty() {
            let slice = match entry.params {
                Some(p) => Some(self.text.get(p.span.clone()).unwrap_or("")),
                None => None,
            };
            return match node_type.configure(slice) {
                Ok(instance) => Some(instance),
                Err(e) => {
                    let span = match (entry.params, slice) {
                        (Some(p), Some(slice)) if e.line > 0 => {
                            let at = p.span.start + offset_in_slice(slice, e.line, e.col);
                            locate(p, at).unwrap_or_else(|| p.span.clone())
                        }
                        (Some(p), _) => p.span.clone(),
                        (None, _) => entry.span.clone(),
                    };
                    self.report(
                        "bad-param",
                        id,
                        span,
                        format!(
                            "bad params for `{}` ({type_name}): {}",
                            id.unwrap_or("?"),
                            tidy(&e)
                        ),
                        e.help.clone(),
                    );
                    None
                }
            };
        }
        self.configure_overridden(entry, &node_type, overrides)
    }

    /// Params edited by `--set`: applied on the span tree, printed back to RON, configured.
    /// Bare-identifier values are retried as strings (the shell ate the quotes of
    /// `--set illuminant.spec="A"`), and values that are not RON at all are taken as strings.
    fn configure_overridden(
        &mut self,
        entry: &Entry<'_>,
        node_type: &Arc<dyn NodeType>,
        overrides: &[ParsedOverride<'_>],
    ) -> Option<Arc<dyn NodeInstance>> {
        let id = entry.id.as_deref();
        let type_name = node_type.descriptor().type_name.clone();
        let place = entry.params.map_or(entry.span.clone(), |p| p.span.clone());
        let base = entry.params.cloned().unwrap_or_else(|| {
            RonNode::new(
                RonValue::Struct {
                    name: None,
                    fields: Vec::new(),
                },
                place.clone(),
            )
        });
        let build = |as_string: &dyn Fn(usize) -> bool| -> Result<String, (usize, String)> {
            let mut params = base.clone();
            for (i, po) in overrides.iter().enumerate() {
                params
                    .set_path(&po.ov.path, po.node(as_string(i)))
                    .map_err(|e| (i, e))?;
            }
            Ok(ron_span::print(&params))
        };
        let lenient: Vec<usize> = overrides
            .iter()
            .enumerate()
            .filter(|(_, po)| po.is_bare_identifier())
            .map(|(i, _)| i)
            .collect();
        let invalid: Vec<usize> = overrides
            .iter()
            .enumerate()
            .filter(|(_, po)| po.value.is_err())
            .map(|(i, _)| i)
            .collect();

        // Attempt 0 changes nothing that parsed; later attempts turn ever more bare
        // identifiers into strings. Values that are not RON are strings in every attempt.
        let attempts: Vec<u64> = if lenient.len() <= MAX_LENIENT_COMBINATIONS {
            let mut masks: Vec<u64> = (0..(1u64 << lenient.len())).collect();
            masks.sort_by_key(|m| m.count_ones());
            masks
        } else {
            vec![0, u64::MAX]
        };
        let mut first_error: Option<ParamError> = None;
        let mut last_error: Option<ParamError> = None;
        for mask in attempts {
            let as_string = |i: usize| {
                invalid.contains(&i)
                    || lenient
                        .iter()
                        .position(|l| *l == i)
                        .is_some_and(|bit| bit >= 64 || mask & (1u64 << bit) != 0)
            };
            let text = match build(&as_string) {
                Ok(text) => text,
                Err((i, message)) => {
                    let ov = overrides.get(i).map(|po| describe_override(po.ov));
                    self.report(
                        "bad-override",
                        id,
                        place,
                        format!("`{}`: {message}", ov.unwrap_or_default()),
                        None,
                    );
                    return None;
                }
            };
            match node_type.configure(Some(&text)) {
                Ok(instance) => return Some(instance),
                Err(e) => {
                    if first_error.is_none() {
                        first_error = Some(e);
                    } else {
                        last_error = Some(e);
                    }
                }
            }
        }
        // The original error: a value that is not RON, else the first attempt's error.
        if let Some(po) = invalid.first().and_then(|i| overrides.get(*i)) {
            if let Err(e) = &po.value {
                self.report(
                    "bad-override",
                    id,
                    place,
                    format!(
                        "`{}`: the value is not valid RON: {}",
                        describe_override(po.ov),
                        e.message
                    ),
                    Some("a string value needs quotes that reach specgraph, e.g. --set 'id.p=\"a b\"'".into()),
                );
                return None;
            }
        }
        let all: Vec<String> = overrides
            .iter()
            .map(|po| describe_override(po.ov))
            .collect();
        let first_help = first_error.as_ref().and_then(|e| e.help.clone());
        let message = first_error.map_or_else(String::new, |e| tidy(&e));
        let help = last_error
            .map(|e| tidy(&e))
            .filter(|m| *m != message)
            .map(|m| format!("read as a string, the value is refused too: {m}"))
            .or(first_help);
        self.report(
            "bad-param",
            id,
            place,
            format!(
                "bad params for `{}` ({type_name}): {message} (after {})",
                id.unwrap_or("?"),
                all.join(", ")
            ),
            help,
        );
        None
    }

    /// Every `inputs` entry checked; the references that name an existing node are returned
    /// (whatever their port problems) so the cycle check sees them.
    fn references(
        &mut self,
        entries: &[Entry<'_>],
        ids: &HashMap<String, usize>,
    ) -> Vec<Reference> {
        let mut refs = Vec::new();
        for (to, entry) in entries.iter().enumerate() {
            let id = entry.id.as_deref();
            let descriptor = entry.node_type.as_ref().map(|t| t.descriptor());
            let mut connected: Vec<String> = Vec::new();
            let mut legacy: Vec<String> = Vec::new();
            if let Some(inputs) = entry.inputs {
                let RonValue::Map(map) = &inputs.value else {
                    self.report(
                        "bad-field",
                        id,
                        inputs.span.clone(),
                        format!(
                            "`inputs` is a map `{{\"port\": \"node.port\"}}`, found {}",
                            inputs.kind()
                        ),
                        None,
                    );
                    continue;
                };
                for e in map {
                    let port = match &e.key.value {
                        RonValue::Str(s) | RonValue::Ident(s) => s.clone(),
                        _ => {
                            self.report(
                                "bad-field",
                                id,
                                e.key.span.clone(),
                                format!("an input port name is a string, found {}", e.key.kind()),
                                None,
                            );
                            continue;
                        }
                    };
                    if connected.contains(&port) {
                        self.report(
                            "bad-field",
                            id,
                            e.key.span.clone(),
                            format!("input `{port}` is connected twice"),
                            None,
                        );
                        continue;
                    }
                    connected.push(port.clone());
                    let input_spec = match descriptor {
                        Some(d) => match d.input(&port) {
                            Some(spec) => Some(spec),
                            None if numbered_list_port(&port, &d.inputs).is_some() => {
                                // A graph from before list inputs (`rows_01`, `rows_02`, …):
                                // one diagnostic for all of them, with the list to write.
                                let list = numbered_list_port(&port, &d.inputs).unwrap_or_default();
                                if !legacy.contains(&list) {
                                    legacy.push(list.clone());
                                    let (message, help) = legacy_help(&list, map, &d.type_name);
                                    self.report(
                                        "unknown-port",
                                        id,
                                        e.key.span.clone(),
                                        message,
                                        Some(help),
                                    );
                                }
                                None
                            }
                            None => {
                                let help = port_help(&port, &d.inputs, "inputs", &d.type_name);
                                self.report(
                                    "unknown-port",
                                    id,
                                    e.key.span.clone(),
                                    format!("`{}` has no input `{port}`", d.type_name),
                                    Some(help),
                                );
                                None
                            }
                        },
                        None => None,
                    };
                    // A list port takes `[...]` (a lone string is a one-element list); a
                    // one-value port takes a string. Each element is checked like an input.
                    let many = input_spec.is_some_and(|s| s.many);
                    let targets: Vec<(&RonNode, Option<usize>)> = match &e.value.value {
                        RonValue::List(items) if many || input_spec.is_none() => items
                            .iter()
                            .enumerate()
                            .map(|(k, i)| (i, Some(k)))
                            .collect(),
                        RonValue::List(_) => {
                            let lists: Vec<String> = descriptor
                                .map(|d| {
                                    d.inputs
                                        .iter()
                                        .filter(|p| p.many)
                                        .map(|p| format!("`{}`", p.name))
                                        .collect()
                                })
                                .unwrap_or_default();
                            let help = if lists.is_empty() {
                                "connect it to one \"node.port\"".to_string()
                            } else {
                                format!(
                                    "connect it to one \"node.port\"; the list inputs here are {}",
                                    lists.join(", ")
                                )
                            };
                            self.report(
                                "bad-field",
                                id,
                                e.value.span.clone(),
                                format!("input `{port}` takes one value, not a list"),
                                Some(help),
                            );
                            continue;
                        }
                        _ if many => vec![(&e.value, Some(0))],
                        _ => vec![(&e.value, None)],
                    };
                    if let Some(spec) = input_spec.filter(|s| s.many && s.required) {
                        if targets.is_empty() {
                            self.report(
                                "missing-input",
                                id,
                                e.value.span.clone(),
                                format!("list input `{port}` needs at least one {}", spec.ty),
                                None,
                            );
                        }
                    }
                    for (value, index) in targets {
                        let place = match index {
                            Some(k) => format!("{port}[{k}]"),
                            None => port.clone(),
                        };
                        let Some(target) = value.as_str() else {
                            self.report(
                                "bad-field",
                                id,
                                value.span.clone(),
                                format!(
                                    "an input is connected to \"node\" or \"node.port\", found {}",
                                    value.kind()
                                ),
                                None,
                            );
                            continue;
                        };
                        let (from_id, from_port) = match target.split_once('.') {
                            Some((n, p)) => (n, Some(p)),
                            None => (target, None),
                        };
                        let Some(&from) = ids.get(from_id) else {
                            let help = nearest(from_id, ids.keys().map(String::as_str))
                                .map(|n| format!("did you mean `{n}`?"));
                            self.report(
                                "unknown-node",
                                id,
                                value.span.clone(),
                                format!("input `{place}` refers to node `{from_id}`, which is not in the graph"),
                                help,
                            );
                            continue;
                        };
                        let source = entries.get(from);
                        let source_descriptor = source
                            .and_then(|s| s.node_type.as_ref())
                            .map(|t| t.descriptor());
                        let mut resolved_port = from_port.map(str::to_string);
                        if let Some(sd) = source_descriptor {
                            let output_spec = match from_port {
                                Some(p) => sd.output(p),
                                None => sd.outputs.first(),
                            };
                            match output_spec {
                                Some(out) => {
                                    resolved_port = Some(out.name.clone());
                                    if let Some(inp) = input_spec {
                                        if !inp.ty.accepts(out.ty) {
                                            self.report(
                                                "type-mismatch",
                                                id,
                                                value.span.clone(),
                                                format!(
                                                    "input `{place}` takes {}, but `{from_id}.{}` is {}",
                                                    inp.ty, out.name, out.ty
                                                ),
                                                None,
                                            );
                                        }
                                    }
                                }
                                None => {
                                    let (message, help) = match from_port {
                                        Some(p) => (
                                            format!(
                                                "node `{from_id}` ({}) has no output `{p}`",
                                                sd.type_name
                                            ),
                                            port_help(p, &sd.outputs, "outputs", &sd.type_name),
                                        ),
                                        None => (
                                            format!(
                                                "node `{from_id}` ({}) has no outputs",
                                                sd.type_name
                                            ),
                                            format!("`{}` is a node with no outputs", sd.type_name),
                                        ),
                                    };
                                    self.report(
                                        "unknown-port",
                                        id,
                                        value.span.clone(),
                                        message,
                                        Some(help),
                                    );
                                }
                            }
                        }
                        refs.push(Reference {
                            to,
                            port: port.clone(),
                            index,
                            from,
                            from_port: resolved_port.unwrap_or_default(),
                            span: value.span.clone(),
                        });
                    }
                }
            }
            if let Some(d) = descriptor {
                for spec in d.inputs.iter().filter(|s| s.required) {
                    if connected.contains(&spec.name) {
                        continue;
                    }
                    let providers: Vec<String> = entries
                        .iter()
                        .filter(|e| e.owns_id)
                        .filter(|e| {
                            e.node_type.as_ref().is_some_and(|t| {
                                t.descriptor().outputs.iter().any(|o| spec.ty.accepts(o.ty))
                            })
                        })
                        .filter_map(|e| e.id.as_ref().map(|i| format!("`{i}`")))
                        .filter(|i| Some(i.trim_matches('`')) != id)
                        .collect();
                    let help = if providers.is_empty() {
                        None
                    } else {
                        Some(format!(
                            "nodes with a {} output: {}",
                            spec.ty,
                            providers.join(", ")
                        ))
                    };
                    let span = entry.inputs.map_or(entry.span.clone(), |i| i.span.clone());
                    self.report(
                        "missing-input",
                        id,
                        span,
                        format!(
                            "`{}` ({}) needs input `{}` ({})",
                            id.unwrap_or("?"),
                            d.type_name,
                            spec.name,
                            spec.ty
                        ),
                        help,
                    );
                }
            }
        }
        refs
    }

    /// A wire whose declared types match but whose source, narrowed to what it carries in
    /// this graph ([`super::kinds`]), cannot feed its input.
    fn carried_kinds(&mut self, entries: &[Entry<'_>], refs: &[Reference]) {
        let descriptors: Vec<_> = entries
            .iter()
            .map(|e| e.node_type.as_ref().map(|t| t.descriptor()))
            .collect();
        let wires: Vec<Wire<'_>> = refs
            .iter()
            .map(|r| Wire {
                to: r.to,
                port: &r.port,
                index: r.index,
                from: r.from,
                from_port: &r.from_port,
            })
            .collect();
        let carried = kinds::carried(&descriptors, &wires);
        if carried.is_empty() {
            return;
        }
        let id = |n: usize| {
            entries
                .get(n)
                .and_then(|e| e.id.clone())
                .unwrap_or_else(|| "?".into())
        };
        for r in refs {
            let Some(c) = carried.get(&(r.from, r.from_port.clone())) else {
                continue;
            };
            let Some(inp) = descriptors
                .get(r.to)
                .copied()
                .flatten()
                .and_then(|d| d.input(&r.port))
            else {
                continue;
            };
            if inp.ty.accepts(c.ty) {
                continue;
            }
            let place = match r.index {
                Some(k) => format!("{}[{k}]", r.port),
                None => r.port.clone(),
            };
            let (from_id, to_id) = (id(r.from), id(r.to));
            self.report(
                "type-mismatch",
                Some(&to_id),
                r.span.clone(),
                format!(
                    "input `{place}` takes {}, but `{from_id}.{}` carries {} here (`{from_id}` outputs the kind of its input, which comes from `{}.{}`)",
                    inp.ty,
                    r.from_port,
                    c.ty,
                    id(c.origin.0),
                    c.origin.1
                ),
                None,
            );
        }
    }

    /// One diagnostic per strongly connected component that holds a cycle, naming the nodes
    /// of one cycle through it in data-flow order, starting from the earliest node in the file.
    fn cycles(&mut self, entries: &[Entry<'_>], refs: &[Reference]) {
        let mut g: DiGraph<usize, usize> = DiGraph::new();
        let idx: Vec<NodeIndex> = (0..entries.len()).map(|i| g.add_node(i)).collect();
        for (k, r) in refs.iter().enumerate() {
            if let (Some(&a), Some(&b)) = (idx.get(r.from), idx.get(r.to)) {
                g.add_edge(a, b, k);
            }
        }
        let mut sccs = petgraph::algo::tarjan_scc(&g);
        for scc in &mut sccs {
            scc.sort_by_key(|n| n.index());
        }
        sccs.sort_by_key(|scc| scc.first().map(|n| n.index()));
        for scc in sccs {
            let Some(&start) = scc.first() else { continue };
            let self_loop = g.find_edge(start, start);
            if scc.len() == 1 && self_loop.is_none() {
                continue;
            }
            let Some((path, closing)) = shortest_cycle(&g, start, &scc) else {
                continue;
            };
            let name = |n: NodeIndex| {
                entries
                    .get(n.index())
                    .and_then(|e| e.id.clone())
                    .unwrap_or_else(|| "?".into())
            };
            let names: Vec<String> = path.iter().map(|n| name(*n)).collect();
            let span = refs.get(closing).map_or(0..0, |r| r.span.clone());
            let start_id = name(start);
            self.report(
                "cycle",
                Some(&start_id),
                span,
                format!("the graph has a cycle: {}", names.join(" → ")),
                Some("a node cannot depend on its own output".to_string()),
            );
        }
    }
}

/// The shortest cycle through `start` inside its component, as the list of nodes from `start`
/// back to `start`, and the reference (edge weight) that closes it.
fn shortest_cycle(
    g: &DiGraph<usize, usize>,
    start: NodeIndex,
    scc: &[NodeIndex],
) -> Option<(Vec<NodeIndex>, usize)> {
    // Breadth-first from `start`: the first edge found back into `start` closes a shortest
    // cycle, and `prev` holds the way there.
    let mut prev: HashMap<NodeIndex, NodeIndex> = HashMap::new();
    let mut queue = VecDeque::from([start]);
    while let Some(n) = queue.pop_front() {
        let mut next: Vec<_> = g
            .edges(n)
            .map(|e| (petgraph::visit::EdgeRef::target(&e), *e.weight()))
            .collect();
        next.sort_by_key(|(t, w)| (t.index(), *w));
        for (t, weight) in next {
            if t == start {
                let mut path = vec![start];
                let mut cur = n;
                while cur != start {
                    path.push(cur);
                    cur = *prev.get(&cur)?;
                }
                path.push(start);
                path.reverse();
                return Some((path, weight));
            }
            if scc.contains(&t) && !prev.contains_key(&t) {
                prev.insert(t, n);
                queue.push_back(t);
            }
        }
    }
    None
}

/// The list port `name` is a numbered stand-in for (`rows_07` → `rows`), if any.
fn numbered_list_port(name: &str, ports: &[crate::node::PortSpec]) -> Option<String> {
    ports.iter().filter(|p| p.many).find_map(|p| {
        let digits = name.strip_prefix(p.name.as_str())?.strip_prefix('_')?;
        (!digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit())).then(|| p.name.clone())
    })
}

/// The message and help for the numbered `<list>_NN` inputs of an older graph file: what to
/// write instead, with the connections in the order of their numbers.
fn legacy_help(list: &str, map: &[ron_span::MapEntry], type_name: &str) -> (String, String) {
    let mut numbered: Vec<(u64, String, String)> = map
        .iter()
        .filter_map(|e| {
            let key = match &e.key.value {
                RonValue::Str(s) | RonValue::Ident(s) => s,
                _ => return None,
            };
            let n = key.strip_prefix(list)?.strip_prefix('_')?.parse().ok()?;
            Some((n, key.clone(), e.value.as_str()?.to_string()))
        })
        .collect();
    numbered.sort();
    let (first, last) = match (numbered.first(), numbered.last()) {
        (Some(f), Some(l)) => (f.1.clone(), l.1.clone()),
        _ => (format!("{list}_01"), format!("{list}_01")),
    };
    let targets: Vec<String> = numbered.iter().map(|(_, _, t)| format!("{t:?}")).collect();
    let ports = if first == last {
        format!("no input `{first}`")
    } else {
        format!("no inputs `{first}` … `{last}`")
    };
    (
        format!(
            "`{type_name}` has {ports}: the numbered ports were replaced by the list input \
             `{list}`"
        ),
        format!(
            "write one list in their order instead: \"{list}\": [{}]",
            targets.join(", ")
        ),
    )
}

/// "did you mean" for a port, or the list of ports when nothing is close.
fn port_help(name: &str, ports: &[crate::node::PortSpec], what: &str, type_name: &str) -> String {
    match nearest(name, ports.iter().map(|p| p.name.as_str())) {
        Some(n) => format!("did you mean `{n}`?"),
        None if ports.is_empty() => format!("`{type_name}` has no {what}"),
        None => {
            let list: Vec<String> = ports
                .iter()
                .map(|p| format!("`{}` ({})", p.name, p.ty))
                .collect();
            format!("`{type_name}` has {what} {}", list.join(", "))
        }
    }
}

/// `ron` 0.8 glues a word to a name in some messages ("named `x`in `P`"); fix the spacing.
fn tidy(e: &ParamError) -> String {
    e.message.replace("`in `", "` in `")
}
