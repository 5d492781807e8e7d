//! Steps 1 and 2: the top level, the grid, each node entry's own fields, and ids.

use std::collections::{BTreeMap, HashMap};

use super::loader::{Entry, Loader};
use crate::graph::ron_span::{Field, RonNode, RonValue};
use crate::grid::SpectralGrid;
use crate::suggest::nearest;

/// The fields a node entry may have.
const NODE_FIELDS: [&str; 4] = ["id", "type", "params", "inputs"];
/// The fields of `grid: (...)`.
const GRID_FIELDS: [&str; 3] = ["start", "end", "step"];

impl Loader<'_, '_> {
    /// A struct's fields by name, reporting duplicates and names not in `allowed` (with the
    /// nearest allowed name). `what` names the struct in messages.
    pub(super) fn known_fields<'f>(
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
    pub(super) fn grid(&mut self, value: &RonNode) -> Option<SpectralGrid> {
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
    pub(super) fn entries<'a>(&mut self, nodes: &'a RonNode) -> Vec<Entry<'a>> {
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

    pub(super) fn entry<'a>(&mut self, item: &'a RonNode) -> Entry<'a> {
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
    pub(super) fn ids(&mut self, entries: &mut [Entry<'_>]) -> HashMap<String, usize> {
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
}
