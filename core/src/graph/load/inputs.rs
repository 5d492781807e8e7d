//! Step 4: inputs: ports, referenced nodes and output ports, port types, missing required
//! inputs.

use std::collections::HashMap;

use super::loader::{Entry, Loader, Reference};
use crate::graph::ron_span::{MapEntry, RonNode, RonValue};
use crate::node::{NodeDescriptor, PortSpec};
use crate::suggest::nearest;

/// One `inputs` map entry of a node, as the steps below see it.
struct Input<'e, 'a> {
    /// The node the input belongs to, its index and id.
    to: usize,
    id: Option<&'e str>,
    descriptor: Option<&'e NodeDescriptor>,
    entry: &'a MapEntry,
    port: String,
}

impl Loader<'_, '_> {
    /// Every `inputs` entry checked; the references that name an existing node are returned
    /// (whatever their port problems) so the cycle check sees them.
    pub(super) fn references(
        &mut self,
        entries: &[Entry<'_>],
        ids: &HashMap<String, usize>,
    ) -> Vec<Reference> {
        let mut refs = Vec::new();
        for (to, entry) in entries.iter().enumerate() {
            let id = entry.id.as_deref();
            let descriptor = entry.node_type.as_ref().map(|t| t.descriptor());
            let mut connected: Vec<String> = Vec::new();
            if let Some(inputs) = entry.inputs {
                let Some(map) = self.inputs_map(id, inputs) else {
                    continue;
                };
                let mut legacy: Vec<String> = Vec::new();
                for e in map {
                    let Some(port) = self.input_port(id, e, &connected) else {
                        continue;
                    };
                    connected.push(port.clone());
                    let input = Input {
                        to,
                        id,
                        descriptor,
                        entry: e,
                        port,
                    };
                    let spec = self.input_spec(&input, map, &mut legacy);
                    let Some(targets) = self.input_targets(&input, spec) else {
                        continue;
                    };
                    for (value, index) in targets {
                        refs.extend(self.reference(&input, spec, value, index, entries, ids));
                    }
                }
            }
            if let Some(d) = descriptor {
                self.missing_inputs(entry, d, &connected, entries);
            }
        }
        refs
    }

    /// The `inputs` field as a map, or why it is not one.
    fn inputs_map<'a>(&mut self, id: Option<&str>, inputs: &'a RonNode) -> Option<&'a [MapEntry]> {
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
            return None;
        };
        Some(map)
    }

    /// The port an entry names, unless it is not a string or already connected.
    fn input_port(
        &mut self,
        id: Option<&str>,
        e: &MapEntry,
        connected: &[String],
    ) -> Option<String> {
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
                return None;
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
            return None;
        }
        Some(port)
    }

    /// The node type's spec of the input, or a report of the port it does not have.
    fn input_spec<'e>(
        &mut self,
        input: &Input<'e, '_>,
        map: &[MapEntry],
        legacy: &mut Vec<String>,
    ) -> Option<&'e PortSpec> {
        let (id, port, e) = (input.id, &input.port, input.entry);
        let d = input.descriptor?;
        match d.input(port) {
            Some(spec) => Some(spec),
            None if numbered_list_port(port, &d.inputs).is_some() => {
                // A graph from before list inputs (`rows_01`, `rows_02`, …):
                // one diagnostic for all of them, with the list to write.
                let list = numbered_list_port(port, &d.inputs).unwrap_or_default();
                if !legacy.contains(&list) {
                    legacy.push(list.clone());
                    let (message, help) = legacy_help(&list, map, &d.type_name);
                    self.report("unknown-port", id, e.key.span.clone(), message, Some(help));
                }
                None
            }
            None => {
                let help = port_help(port, &d.inputs, "inputs", &d.type_name);
                self.report(
                    "unknown-port",
                    id,
                    e.key.span.clone(),
                    format!("`{}` has no input `{port}`", d.type_name),
                    Some(help),
                );
                None
            }
        }
    }

    /// The values an input is connected to, each with its place in a list input. A list port
    /// takes `[...]` (a lone string is a one-element list); a one-value port takes a string.
    /// `None` (reported) for a list given to a one-value port.
    fn input_targets<'a>(
        &mut self,
        input: &Input<'_, 'a>,
        spec: Option<&PortSpec>,
    ) -> Option<Vec<(&'a RonNode, Option<usize>)>> {
        let (id, port, e) = (input.id, &input.port, input.entry);
        let many = spec.is_some_and(|s| s.many);
        let targets: Vec<(&RonNode, Option<usize>)> = match &e.value.value {
            RonValue::List(items) if many || spec.is_none() => items
                .iter()
                .enumerate()
                .map(|(k, i)| (i, Some(k)))
                .collect(),
            RonValue::List(_) => {
                let lists: Vec<String> = input
                    .descriptor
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
                return None;
            }
            _ if many => vec![(&e.value, Some(0))],
            _ => vec![(&e.value, None)],
        };
        if let Some(spec) = spec.filter(|s| s.many && s.required) {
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
        Some(targets)
    }

    /// One connection `"node"` or `"node.port"`: the reference, when the node exists, after
    /// checking the source's output port and its type against the input.
    fn reference(
        &mut self,
        input: &Input<'_, '_>,
        spec: Option<&PortSpec>,
        value: &RonNode,
        index: Option<usize>,
        entries: &[Entry<'_>],
        ids: &HashMap<String, usize>,
    ) -> Option<Reference> {
        let (id, port) = (input.id, &input.port);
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
            return None;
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
            return None;
        };
        let source_descriptor = entries
            .get(from)
            .and_then(|s| s.node_type.as_ref())
            .map(|t| t.descriptor());
        let mut resolved_port = from_port.map(str::to_string);
        if let Some(sd) = source_descriptor {
            let wire = (id, place.as_str(), from_id, from_port, value);
            if let Some(out) = self.source_output(wire, sd, spec) {
                resolved_port = Some(out);
            }
        }
        Some(Reference {
            to: input.to,
            port: port.clone(),
            index,
            from,
            from_port: resolved_port.unwrap_or_default(),
            span: value.span.clone(),
        })
    }

    /// The source node's output a connection names (its first when no port is given), its
    /// type checked against the input's; `None` (reported) when there is no such output.
    fn source_output(
        &mut self,
        (id, place, from_id, from_port, value): (Option<&str>, &str, &str, Option<&str>, &RonNode),
        sd: &NodeDescriptor,
        spec: Option<&PortSpec>,
    ) -> Option<String> {
        let output_spec = match from_port {
            Some(p) => sd.output(p),
            None => sd.outputs.first(),
        };
        match output_spec {
            Some(out) => {
                if let Some(inp) = spec {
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
                Some(out.name.clone())
            }
            None => {
                let (message, help) = match from_port {
                    Some(p) => (
                        format!("node `{from_id}` ({}) has no output `{p}`", sd.type_name),
                        port_help(p, &sd.outputs, "outputs", &sd.type_name),
                    ),
                    None => (
                        format!("node `{from_id}` ({}) has no outputs", sd.type_name),
                        format!("`{}` is a node with no outputs", sd.type_name),
                    ),
                };
                self.report("unknown-port", id, value.span.clone(), message, Some(help));
                None
            }
        }
    }

    /// A report for each required input of `entry` that nothing connects, naming the nodes
    /// that could feed it.
    fn missing_inputs(
        &mut self,
        entry: &Entry<'_>,
        d: &NodeDescriptor,
        connected: &[String],
        entries: &[Entry<'_>],
    ) {
        let id = entry.id.as_deref();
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

/// The list port `name` is a numbered stand-in for (`rows_07` → `rows`), if any.
fn numbered_list_port(name: &str, ports: &[PortSpec]) -> Option<String> {
    ports.iter().filter(|p| p.many).find_map(|p| {
        let digits = name.strip_prefix(p.name.as_str())?.strip_prefix('_')?;
        (!digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit())).then(|| p.name.clone())
    })
}

/// The message and help for the numbered `<list>_NN` inputs of an older graph file: what to
/// write instead, with the connections in the order of their numbers.
fn legacy_help(list: &str, map: &[MapEntry], type_name: &str) -> (String, String) {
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
fn port_help(name: &str, ports: &[PortSpec], what: &str, type_name: &str) -> String {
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
