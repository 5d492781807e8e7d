//! Step 6: port types again, each union output narrowed to the kind that reaches the input it
//! follows ([`crate::graph::kinds`]).

use super::loader::{Entry, Loader, Reference};
use crate::graph::kinds::{self, Wire};

impl Loader<'_, '_> {
    /// A wire whose declared types match but whose source, narrowed to what it carries in
    /// this graph ([`super::kinds`]), cannot feed its input.
    pub(super) fn carried_kinds(&mut self, entries: &[Entry<'_>], refs: &[Reference]) {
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
}
