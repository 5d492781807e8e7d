//! What the union-typed outputs of one graph carry.
//!
//! A Step B stage declares its output `ImageOrSamples` because it outputs the kind it is
//! given ([`PortSpec::follows`]). Compared by declared types alone, `display.out` may feed a
//! `Samples`-only port (the CSV writer) even when the graph gives `display` an image, and that
//! graph would fail only when `write_table` runs, after Step A. So the loader narrows each such
//! output to the type that reaches the input it follows, in data-flow order, and checks every
//! wire again with the narrowed type.
//!
//! [`PortSpec::follows`]: crate::node::PortSpec::follows

use std::collections::HashMap;

use petgraph::graph::DiGraph;

use crate::node::NodeDescriptor;
use crate::value::PortType;

/// One wire as far as kinds are concerned: `to.port` (element `index` of a list port) is fed
/// by `from.from_port`.
pub(super) struct Wire<'a> {
    pub to: usize,
    pub port: &'a str,
    pub index: Option<usize>,
    pub from: usize,
    pub from_port: &'a str,
}

/// A narrowed output: the type it carries in this graph, and the output that type comes from
/// (the first one up the chain whose type is not itself narrowed), for the diagnostic.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Carried {
    pub ty: PortType,
    pub origin: (usize, String),
}

/// Every output, by (node, port), whose type is narrower here than it is declared. Empty for
/// a cyclic graph: its cycle is already an error, and there is no data-flow order to follow.
pub(super) fn carried(
    descriptors: &[Option<&NodeDescriptor>],
    wires: &[Wire<'_>],
) -> HashMap<(usize, String), Carried> {
    let mut g: DiGraph<(), ()> = DiGraph::new();
    let idx: Vec<_> = descriptors.iter().map(|_| g.add_node(())).collect();
    for w in wires {
        if let (Some(&a), Some(&b)) = (idx.get(w.from), idx.get(w.to)) {
            g.add_edge(a, b, ());
        }
    }
    // The wire into each (node, port), found once: a scan of every wire per node made a
    // 200 000-node chain quadratic. The first wire wins, as the scan's `find` did.
    let mut into: HashMap<(usize, &str), &Wire<'_>> = HashMap::new();
    for w in wires.iter().filter(|w| w.index.is_none()) {
        into.entry((w.to, w.port)).or_insert(w);
    }
    let mut out: HashMap<(usize, String), Carried> = HashMap::new();
    let Ok(order) = petgraph::algo::toposort(&g, None) else {
        return out;
    };
    for n in order.into_iter().map(|n| n.index()) {
        let Some(d) = descriptors.get(n).copied().flatten() else {
            continue;
        };
        for o in &d.outputs {
            let Some(input) = o.follows.as_deref() else {
                continue;
            };
            let Some(&w) = into.get(&(n, input)) else {
                continue;
            };
            let Some(source) = source_type(descriptors, &out, w) else {
                continue;
            };
            // Only a narrowing is recorded: a source of some other type is the wire's own
            // type mismatch, reported where it is.
            let narrower =
                source.ty != o.ty && source.ty.kinds().iter().all(|k| o.ty.kinds().contains(k));
            if narrower {
                out.insert((n, o.name.clone()), source);
            }
        }
    }
    out
}

/// What the source of wire `w` carries: its narrowed type, or its declared one.
fn source_type(
    descriptors: &[Option<&NodeDescriptor>],
    carried: &HashMap<(usize, String), Carried>,
    w: &Wire<'_>,
) -> Option<Carried> {
    if let Some(c) = carried.get(&(w.from, w.from_port.to_string())) {
        return Some(c.clone());
    }
    let d = descriptors.get(w.from).copied().flatten()?;
    let spec = d.output(w.from_port)?;
    Some(Carried {
        ty: spec.ty,
        origin: (w.from, spec.name.clone()),
    })
}
