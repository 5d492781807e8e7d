//! Feeding a value into a loaded graph: a node is replaced by a constant source that produces
//! the given value on the port its dependents read. This is how a host program (the Python
//! package, a notebook) drives a graph with its own data instead of a file.
//!
//! The constant's cache key is the content hash of the value (its canonical params are the
//! hash), so feeding the same data twice is a cache hit and feeding different data re-runs
//! exactly the dependents. The fed node keeps its id, its span and its output port names, so
//! edges and diagnostics stay as they were; its own inputs are dropped (it no longer needs
//! them, and a run does not compute them for it).

use std::path::Path;
use std::sync::Arc;

use crate::cache::{content_hash, Hash};
use crate::graph::Graph;
use crate::node::{
    EvalContext, Inputs, NodeDescriptor, NodeError, NodeInstance, NodeOrigin, NodeType, Outputs,
    ParamError, PortSpec,
};
use crate::value::Value;

/// Why a value cannot be fed to a node.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FeedError {
    #[error("node `{0}` is not in the graph")]
    UnknownNode(String),
    #[error("node `{node}` ({type_name}) has no outputs to replace")]
    NoOutputs { node: String, type_name: String },
    #[error("node `{node}`: its output `{port}` is {expected}, the value is {found}")]
    Type {
        node: String,
        port: String,
        expected: String,
        found: String,
    },
    #[error(
        "node `{node}`: `{user}` reads its output `{port}`; a fed value replaces only the first \
         output `{first}`"
    )]
    OtherPort {
        node: String,
        user: String,
        port: String,
        first: String,
    },
    #[error("node `{node}`: the value cannot be encoded: {message}")]
    Encode { node: String, message: String },
}

/// The node type of a fed value: one output, no inputs, the value's hash as its params.
struct FedType {
    descriptor: NodeDescriptor,
    instance: Arc<FedValue>,
}

struct FedValue {
    port: String,
    value: Arc<Value>,
    hash: Hash,
}

impl NodeType for FedType {
    fn descriptor(&self) -> &NodeDescriptor {
        &self.descriptor
    }
    fn configure(&self, _params: Option<&str>) -> Result<Arc<dyn NodeInstance>, ParamError> {
        Ok(self.instance.clone())
    }
}

impl NodeInstance for FedValue {
    fn canonical_params(&self) -> String {
        format!("(blake3:\"{}\")", self.hash.hex())
    }
    fn file_dependencies(&self, _base_dir: &Path) -> Vec<std::path::PathBuf> {
        Vec::new()
    }
    fn evaluate(&self, _ctx: &EvalContext, _inputs: &Inputs) -> Result<Outputs, NodeError> {
        // The value is shared, not copied: `Value` clones its pixel buffer by `Arc`.
        Ok(Outputs::one(&self.port, self.value.as_ref().clone()))
    }
}

impl Graph {
    /// Replace node `id` by a constant that produces `value` on its first output port.
    ///
    /// The value's port type must be accepted by that port's declared type, and no other node
    /// may read another output port of `id` (those would have nothing to read). The node's
    /// type is reported as `value` from then on.
    pub fn feed(&mut self, id: &str, value: Value) -> Result<(), FeedError> {
        let index = self
            .nodes
            .iter()
            .position(|n| n.id == id)
            .ok_or_else(|| FeedError::UnknownNode(id.to_string()))?;
        let node = &self.nodes[index];
        let d = node.node_type.descriptor();
        let first = d.outputs.first().ok_or_else(|| FeedError::NoOutputs {
            node: id.to_string(),
            type_name: d.type_name.clone(),
        })?;
        if !first.ty.accepts(value.port_type()) {
            return Err(FeedError::Type {
                node: id.to_string(),
                port: first.name.clone(),
                expected: first.ty.to_string(),
                found: value.port_type().to_string(),
            });
        }
        for user in &self.nodes {
            if let Some(e) = user
                .inputs
                .iter()
                .find(|e| e.from == index && e.from_port != first.name)
            {
                return Err(FeedError::OtherPort {
                    node: id.to_string(),
                    user: user.id.clone(),
                    port: e.from_port.clone(),
                    first: first.name.clone(),
                });
            }
        }
        // The same content hash the scheduler gives an output (no copy of the pixels).
        let hash = content_hash(&value).map_err(|e| FeedError::Encode {
            node: id.to_string(),
            message: e.to_string(),
        })?;
        let instance = Arc::new(FedValue {
            port: first.name.clone(),
            value: Arc::new(value),
            hash,
        });
        let fed = FedType {
            descriptor: NodeDescriptor {
                type_name: "value".into(),
                version: 1,
                doc: format!("a value fed to node `{id}` by the host program"),
                inputs: Vec::new(),
                outputs: vec![PortSpec::output(&first.name, first.ty, &first.doc)],
                default_params: String::new(),
                sink: false,
                origin: NodeOrigin::Builtin,
            },
            instance: instance.clone(),
        };
        let node = &mut self.nodes[index];
        node.node_type = Arc::new(fed);
        node.instance = instance;
        node.inputs.clear();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exec::{Engine, NodeStatus, Quiet, RunOptions};
    use crate::grid::SpectralGrid;
    use crate::node::Node;
    use crate::registry::Registry;
    use crate::value::{ChannelLayout, Illuminant, PortType};
    use serde::{Deserialize, Serialize};

    /// A source of a flat spectrum and a node that doubles one: enough for a graph to feed.
    #[derive(Default, Serialize, Deserialize)]
    struct Flat {
        level: f64,
    }
    impl Node for Flat {
        const TYPE: &'static str = "flat";
        const VERSION: u32 = 1;
        const DOC: &'static str = "a flat spectrum";
        fn inputs() -> Vec<PortSpec> {
            Vec::new()
        }
        fn outputs() -> Vec<PortSpec> {
            vec![PortSpec::output("out", PortType::Illuminant, "")]
        }
        fn evaluate(&self, ctx: &EvalContext, _: &Inputs) -> Result<Outputs, NodeError> {
            Ok(Outputs::one(
                "out",
                Value::Illuminant(Illuminant {
                    name: "flat".into(),
                    grid: ctx.grid,
                    values: vec![self.level; ctx.grid.len()],
                }),
            ))
        }
    }
    #[derive(Default, Serialize, Deserialize)]
    struct Double {}
    impl Node for Double {
        const TYPE: &'static str = "double";
        const VERSION: u32 = 1;
        const DOC: &'static str = "doubles a spectrum";
        fn inputs() -> Vec<PortSpec> {
            vec![PortSpec::input("in", PortType::Illuminant, "")]
        }
        fn outputs() -> Vec<PortSpec> {
            vec![PortSpec::output("out", PortType::Illuminant, "")]
        }
        fn evaluate(&self, _: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
            let mut i = inputs.illuminant("in")?.clone();
            i.values.iter_mut().for_each(|v| *v *= 2.0);
            Ok(Outputs::one("out", Value::Illuminant(i)))
        }
    }

    fn graph() -> Graph {
        let mut reg = Registry::new();
        reg.register::<Flat>().unwrap();
        reg.register::<Double>().unwrap();
        let text = r#"(grid: (start: 400, end: 700, step: 100), nodes: [
            (id: "a", type: "flat", params: (level: 1.0)),
            (id: "b", type: "double", inputs: {"in": "a"}),
        ])"#;
        crate::graph::load_str(text, Path::new("<test>"), &reg, &[]).unwrap()
    }

    fn spectrum(values: Vec<f64>) -> Value {
        Value::Illuminant(Illuminant {
            name: "fed".into(),
            grid: SpectralGrid::new(400.0, 700.0, 100.0).unwrap(),
            values,
        })
    }

    #[test]
    fn a_fed_value_reaches_its_dependents_and_same_data_is_a_cache_hit() {
        let engine = Engine::new(None);
        let opts = RunOptions::default();
        let mut g = graph();
        g.feed("a", spectrum(vec![1.0, 2.0, 3.0, 4.0])).unwrap();
        let r = engine.run(&g, &opts, &Quiet).unwrap();
        let Some(Value::Illuminant(out)) = r.output("b", None).map(|v| v.as_ref()) else {
            panic!("no output");
        };
        // Doubling by hand: the expected values are 2 × the fed ones.
        assert_eq!(out.values, vec![2.0, 4.0, 6.0, 8.0]);
        assert_eq!(r.node("a").unwrap().type_name, "value");

        let mut same = graph();
        same.feed("a", spectrum(vec![1.0, 2.0, 3.0, 4.0])).unwrap();
        let r = engine.run(&same, &opts, &Quiet).unwrap();
        assert!(r.nodes.iter().all(|n| n.status == NodeStatus::Cached));

        let mut other = graph();
        other.feed("a", spectrum(vec![1.0, 2.0, 3.0, 5.0])).unwrap();
        let r = engine.run(&other, &opts, &Quiet).unwrap();
        assert_eq!(r.node("b").unwrap().status, NodeStatus::Computed);
    }

    #[test]
    fn a_value_of_the_wrong_type_or_an_unknown_node_is_refused() {
        let mut g = graph();
        let image = Value::Image(crate::value::Image::new(
            1,
            1,
            ChannelLayout::Mask,
            vec![0.0],
        ));
        assert!(matches!(g.feed("a", image), Err(FeedError::Type { .. })));
        assert!(matches!(
            g.feed("zz", spectrum(vec![0.0; 4])),
            Err(FeedError::UnknownNode(_))
        ));
    }
}
