//! specgraph-core: the engine. Values, the node trait, the registry, graph files, the
//! scheduler and its caches, and the plugin host. See ARCHITECTURE.md.
//!
//! **Architecture Invariant:** core knows shapes and names (a wavelength grid, a channel
//! layout), never colour science: no CIE table, no illuminant, no camera lives here.

pub mod node;
pub mod registry;

// The vocabulary lives in specgraph-types (so the maths crates need not depend on the
// engine); these re-exports keep `specgraph_core::value::Image`, `specgraph_core::atomic` … .
pub use specgraph_types::{atomic, excerpt, grid, raw, suggest, value};

pub use grid::SpectralGrid;
pub use node::{
    EvalContext, Inputs, Node, NodeDescriptor, NodeError, NodeInstance, NodeType, Outputs,
    ParamError, PortSpec, Shard,
};
pub use registry::Registry;
pub use value::*;
pub mod cache;
pub mod exec;
pub mod feed;
pub mod files;
pub mod graph;
pub mod plugin;
