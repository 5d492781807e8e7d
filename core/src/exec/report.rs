//! What a run did, node by node: the `--stats-json` file and the CLI's summary.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use crate::cache::{Key, NodeResult};
use crate::graph::GraphNode;
use crate::value::Value;

/// How a node's result was obtained.
#[derive(Clone, Debug, PartialEq)]
pub enum NodeStatus {
    Computed,
    Cached,
    Failed(String),
    /// Not run because an input failed.
    Skipped(String),
}

impl NodeStatus {
    pub fn word(&self) -> &'static str {
        match self {
            NodeStatus::Computed => "computed",
            NodeStatus::Cached => "cached",
            NodeStatus::Failed(_) => "failed",
            NodeStatus::Skipped(_) => "skipped",
        }
    }
}

#[derive(Clone, Debug)]
pub struct NodeReport {
    pub id: String,
    pub type_name: String,
    pub status: NodeStatus,
    pub ms: f64,
    pub bytes: u64,
    pub key: Option<Key>,
    /// Problems worth the user's attention (corrupt cache entry, saturated pixels, …).
    pub warnings: Vec<String>,
    /// Informational notes (why a sink re-ran).
    pub notes: Vec<String>,
    /// For a cache hit from a persistent store: which one (a folder, an `s3://` URL).
    pub cache_from: Option<String>,
    /// False when a computed result must not be cached (a file it declared changed while it
    /// ran).
    pub cacheable: bool,
}

impl NodeReport {
    pub fn blank(id: &str, type_name: &str) -> Self {
        NodeReport {
            id: id.into(),
            type_name: type_name.into(),
            status: NodeStatus::Computed,
            ms: 0.0,
            bytes: 0,
            key: None,
            warnings: Vec::new(),
            notes: Vec::new(),
            cache_from: None,
            cacheable: true,
        }
    }
    pub fn new(node: &GraphNode, status: NodeStatus) -> Self {
        NodeReport {
            status,
            ..NodeReport::blank(&node.id, node.type_name())
        }
    }
}

/// The outcome of a run.
pub struct RunReport {
    pub graph: PathBuf,
    pub total_ms: f64,
    /// One entry per node the run needed, in file order.
    pub nodes: Vec<NodeReport>,
    /// The results, by node id.
    pub results: BTreeMap<String, Arc<NodeResult>>,
}

impl RunReport {
    pub fn failed(&self) -> bool {
        self.nodes
            .iter()
            .any(|n| matches!(n.status, NodeStatus::Failed(_) | NodeStatus::Skipped(_)))
    }

    pub fn node(&self, id: &str) -> Option<&NodeReport> {
        self.nodes.iter().find(|n| n.id == id)
    }

    /// A node's output value on `port` (its first output when `port` is None), decoded now if
    /// it came from a cache; `None` also when a cached value does not decode.
    pub fn output(&self, id: &str, port: Option<&str>) -> Option<&Arc<Value>> {
        let r = self.results.get(id)?;
        let o = match port {
            Some(p) => r.outputs.get(p),
            None => r.outputs.values().next(),
        }?;
        o.value().ok()
    }

    /// Exactly `{"total_ms": f64, "nodes": [{"id", "type", "status", "ms", "bytes"}]}`; failed
    /// and skipped nodes appear with their status word.
    pub fn stats_json(&self) -> String {
        let nodes: Vec<serde_json::Value> = self
            .nodes
            .iter()
            .map(|n| {
                serde_json::json!({
                    "id": n.id,
                    "type": n.type_name,
                    "status": n.status.word(),
                    "ms": n.ms,
                    "bytes": n.bytes,
                })
            })
            .collect();
        let v = serde_json::json!({ "total_ms": self.total_ms, "nodes": nodes });
        serde_json::to_string_pretty(&v).unwrap_or_default()
    }
}
