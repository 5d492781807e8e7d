//! After a run, the order its entries were used in, as the persistent stores' LRU should see
//! it: downstream first, upstream last.
//!
//! A run looks its nodes up upstream first, so by lookup time a chain's upstream entries are
//! its oldest and an eviction takes them first — and a downstream entry whose upstream is gone
//! cannot be found without recomputing the upstream (its key is made of its inputs' content
//! hashes), so what survives is unreachable. Recording the uses again, downstream first, makes
//! every upstream entry more recent than what depends on it: an eviction then cuts chains from
//! their downstream end, and whatever survives of a chain is reusable from its start.

use std::collections::VecDeque;
use std::sync::Arc;

use crate::cache::blob::BlobRef;
use crate::cache::{Key, NodeResult};
use crate::graph::Graph;

use super::report::{NodeReport, NodeStatus};

/// The entries of a finished run (cached or computed and cacheable), downstream first, each
/// with the blobs its outputs refer to.
pub(super) fn downstream_first(
    graph: &Graph,
    reports: &[Option<NodeReport>],
    results: &[Option<Arc<NodeResult>>],
) -> Vec<(Key, Vec<BlobRef>)> {
    let n = graph.nodes.len();
    let ran = |i: usize| reports[i].is_some();
    // Kahn's order over the nodes of the run (iterative: no recursion over the graph's depth).
    let mut waiting = vec![0usize; n];
    let mut dependents: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, node) in graph.nodes.iter().enumerate() {
        if !ran(i) {
            continue;
        }
        for e in node.inputs.iter().filter(|e| ran(e.from)) {
            dependents[e.from].push(i);
            waiting[i] += 1;
        }
    }
    let mut ready: VecDeque<usize> = (0..n).filter(|&i| ran(i) && waiting[i] == 0).collect();
    let mut order = Vec::with_capacity(n);
    while let Some(i) = ready.pop_front() {
        order.push(i);
        for &d in &dependents[i] {
            waiting[d] -= 1;
            if waiting[d] == 0 {
                ready.push_back(d);
            }
        }
    }
    order
        .into_iter()
        .rev()
        .filter_map(|i| {
            let rep = reports[i].as_ref()?;
            let stored = matches!(rep.status, NodeStatus::Cached | NodeStatus::Computed);
            if !stored || !rep.cacheable {
                return None;
            }
            let r = results[i].as_ref()?;
            let blobs = r
                .outputs
                .values()
                .flat_map(|o| o.blob_refs().iter().copied());
            Some((rep.key?, blobs.collect()))
        })
        .collect()
}
