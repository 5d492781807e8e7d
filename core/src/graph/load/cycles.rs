//! Step 5: cycles, over every reference that named an existing node.

use std::collections::{HashMap, HashSet, VecDeque};

use petgraph::graph::{DiGraph, NodeIndex};

use super::loader::{Entry, Loader, Reference};

/// Most nodes of a cycle its message names before `…`.
const MAX_NAMED: usize = 8;

impl Loader<'_, '_> {
    /// One diagnostic per strongly connected component that holds a cycle, naming the nodes
    /// of one cycle through it in data-flow order, starting from the earliest node in the file.
    pub(super) fn cycles(&mut self, entries: &[Entry<'_>], refs: &[Reference]) {
        let mut g: DiGraph<usize, usize> = DiGraph::new();
        let idx: Vec<NodeIndex> = (0..entries.len()).map(|i| g.add_node(i)).collect();
        for (k, r) in refs.iter().enumerate() {
            if let (Some(&a), Some(&b)) = (idx.get(r.from), idx.get(r.to)) {
                g.add_edge(a, b, k);
            }
        }
        // Kosaraju's walks are petgraph's explicit-stack DFS; its Tarjan recurses once per node
        // of a path and overflowed the stack on a 100 000-node chain.
        let mut sccs = petgraph::algo::kosaraju_scc(&g);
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
            // A long cycle is named by its first nodes and the one that closes it: a 200 000-node
            // cycle listed whole was a 1.4 MB message.
            let names: Vec<String> = if path.len() > MAX_NAMED + 2 {
                let mut v: Vec<String> = path.iter().take(MAX_NAMED).map(|n| name(*n)).collect();
                v.push(format!("… ({} nodes) …", path.len() - 1 - MAX_NAMED));
                v.extend(path.iter().rev().take(1).map(|n| name(*n)));
                v
            } else {
                path.iter().map(|n| name(*n)).collect()
            };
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
    let inside: HashSet<NodeIndex> = scc.iter().copied().collect();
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
            if inside.contains(&t) && !prev.contains_key(&t) {
                prev.insert(t, n);
                queue.push_back(t);
            }
        }
    }
    None
}
