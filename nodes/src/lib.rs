//! specgraph-nodes: the built-in nodes, one module per pipeline stage.

pub mod trace;

/// Register every built-in node type.
pub fn register_builtins(reg: &mut specgraph_core::Registry) {
    // A duplicate is a programming error in this crate; the registry reports it by name.
    let _ = reg.register::<trace::NBandTrace>();
}
