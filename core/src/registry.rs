//! The registry of node types: built-ins add themselves, plugins are added by the plugin host.

use std::collections::BTreeMap;
use std::sync::Arc;

use crate::node::{Builtin, Node, NodeOrigin, NodeType};
pub use crate::suggest::nearest;

/// Two sources tried to register the same node type name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("node type `{type_name}` is registered twice: by {first} and by {second}")]
pub struct DuplicateNodeType {
    pub type_name: String,
    pub first: String,
    pub second: String,
}

/// Name → node type. Iteration is in name order, so `specgraph nodes` is stable.
#[derive(Default, Clone)]
pub struct Registry {
    types: BTreeMap<String, Arc<dyn NodeType>>,
}

fn origin_name(o: &NodeOrigin) -> String {
    match o {
        NodeOrigin::Builtin => "the built-in nodes".into(),
        NodeOrigin::Plugin { plugin, path, .. } => {
            format!("plugin `{plugin}` ({})", path.display())
        }
    }
}

impl Registry {
    pub fn new() -> Self {
        Registry::default()
    }

    /// Register a typed built-in node.
    pub fn register<N: Node>(&mut self) -> Result<(), DuplicateNodeType> {
        self.register_dyn(Arc::new(Builtin::<N>::new()))
    }

    /// Register any node type; the first registration of a name wins and the second is an error.
    pub fn register_dyn(&mut self, t: Arc<dyn NodeType>) -> Result<(), DuplicateNodeType> {
        let name = t.descriptor().type_name.clone();
        if let Some(prev) = self.types.get(&name) {
            return Err(DuplicateNodeType {
                type_name: name,
                first: origin_name(&prev.descriptor().origin),
                second: origin_name(&t.descriptor().origin),
            });
        }
        self.types.insert(name, t);
        Ok(())
    }

    pub fn get(&self, name: &str) -> Option<&Arc<dyn NodeType>> {
        self.types.get(name)
    }

    pub fn iter(&self) -> impl Iterator<Item = &Arc<dyn NodeType>> {
        self.types.values()
    }

    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.types.keys().map(|s| s.as_str())
    }

    /// The registered name nearest to `name` (for "did you mean …?"), if any is close.
    pub fn nearest(&self, name: &str) -> Option<&str> {
        nearest(name, self.names())
    }
}
