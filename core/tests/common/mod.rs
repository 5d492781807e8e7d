//! The test registry of the graph loading tests (`graph_load.rs`, `graph_wiring.rs`,
//! `graph_params.rs`): a few tiny nodes defined here, so these tests depend only on core, and
//! the helpers that load a text and summarise its diagnostics. The graph helper puts node `i`
//! on line `3 + i` starting at column 9, so a column is `9 + ` the char offset inside the
//! node's string.

// Each test file uses a part of these helpers and re-exports.
#![allow(dead_code, unused_imports)]

pub use std::path::{Path, PathBuf};

pub use proptest::prelude::*;
use serde::{Deserialize, Serialize};
pub use specgraph_core::graph::{load_file, load_str, Diagnostic, Graph, Override};
pub use specgraph_core::node::to_ron;
pub use specgraph_core::Registry;
use specgraph_core::{EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType};

/// Produces samples (and a table on a second port).
#[derive(Serialize, Deserialize, Default, Clone)]
#[serde(default, deny_unknown_fields)]
pub struct Source {
    pub count: u32,
    pub label: String,
}

impl Node for Source {
    const TYPE: &'static str = "source";
    const VERSION: u32 = 1;
    const DOC: &'static str = "Test source.";
    fn inputs() -> Vec<PortSpec> {
        Vec::new()
    }
    fn outputs() -> Vec<PortSpec> {
        vec![
            PortSpec::output("out", PortType::Samples, "samples"),
            PortSpec::output("aux", PortType::Table, "a table"),
        ]
    }
    fn evaluate(&self, _: &EvalContext, _: &Inputs) -> Result<Outputs, NodeError> {
        Err(NodeError::invalid("loader tests never evaluate"))
    }
}

#[derive(Serialize, Deserialize, Default, Clone, PartialEq, Debug)]
#[serde(default, deny_unknown_fields)]
pub struct Lens {
    pub focal: f64,
    pub name: String,
}

#[derive(Serialize, Deserialize, Default, Clone, PartialEq, Debug)]
pub enum Interp {
    #[default]
    Linear,
    Cubic,
}

/// An illuminant with nested and enum params, and a load-time check.
#[derive(Serialize, Deserialize, Default, Clone, PartialEq, Debug)]
#[serde(default, deny_unknown_fields)]
pub struct Lamp {
    pub spec: String,
    pub lens: Option<Lens>,
    pub interp: Interp,
}

impl Node for Lamp {
    const TYPE: &'static str = "lamp";
    const VERSION: u32 = 1;
    const DOC: &'static str = "Test illuminant.";
    fn inputs() -> Vec<PortSpec> {
        Vec::new()
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output(
            "out",
            PortType::Illuminant,
            "the illuminant",
        )]
    }
    fn check(&self) -> Result<(), String> {
        if self.spec == "bogus" {
            return Err("unknown illuminant `bogus`".into());
        }
        Ok(())
    }
    fn evaluate(&self, _: &EvalContext, _: &Inputs) -> Result<Outputs, NodeError> {
        Err(NodeError::invalid("loader tests never evaluate"))
    }
}

/// Needs samples and an illuminant; weights are optional.
#[derive(Serialize, Deserialize, Default, Clone)]
#[serde(default, deny_unknown_fields)]
pub struct Mix {}

impl Node for Mix {
    const TYPE: &'static str = "mix";
    const VERSION: u32 = 1;
    const DOC: &'static str = "Test consumer.";
    fn inputs() -> Vec<PortSpec> {
        vec![
            PortSpec::input("samples", PortType::Samples, "samples"),
            PortSpec::input("illuminant", PortType::Illuminant, "illuminant"),
            PortSpec::optional("weights", PortType::Table, "weights"),
        ]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output("out", PortType::Image, "image")]
    }
    fn evaluate(&self, _: &EvalContext, _: &Inputs) -> Result<Outputs, NodeError> {
        Err(NodeError::invalid("loader tests never evaluate"))
    }
}

/// Passes anything through (for cycles).
#[derive(Serialize, Deserialize, Default, Clone)]
#[serde(default, deny_unknown_fields)]
pub struct Pass {}

impl Node for Pass {
    const TYPE: &'static str = "pass";
    const VERSION: u32 = 1;
    const DOC: &'static str = "Test pass-through.";
    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::input("in", PortType::Any, "anything")]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output("out", PortType::Any, "the same")]
    }
    fn evaluate(&self, _: &EvalContext, _: &Inputs) -> Result<Outputs, NodeError> {
        Err(NodeError::invalid("loader tests never evaluate"))
    }
}

/// A per-channel stage: takes an image or samples and outputs the kind it was given (the shape
/// of every Step B node).
#[derive(Serialize, Deserialize, Default, Clone)]
#[serde(default, deny_unknown_fields)]
pub struct Stage {}

impl Node for Stage {
    const TYPE: &'static str = "stage";
    const VERSION: u32 = 1;
    const DOC: &'static str = "Test Step B stage.";
    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::input("in", PortType::ImageOrSamples, "either")]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output("out", PortType::ImageOrSamples, "as the input").follows("in")]
    }
    fn evaluate(&self, _: &EvalContext, _: &Inputs) -> Result<Outputs, NodeError> {
        Err(NodeError::invalid("loader tests never evaluate"))
    }
}

/// A sink writing an image.
#[derive(Serialize, Deserialize, Default, Clone)]
#[serde(default, deny_unknown_fields)]
pub struct Writer {
    pub path: String,
}

impl Node for Writer {
    const TYPE: &'static str = "writer";
    const VERSION: u32 = 1;
    const DOC: &'static str = "Test sink.";
    const SINK: bool = true;
    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::input("image", PortType::Image, "image")]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output("files", PortType::Files, "written files")]
    }
    fn evaluate(&self, _: &EvalContext, _: &Inputs) -> Result<Outputs, NodeError> {
        Err(NodeError::invalid("loader tests never evaluate"))
    }
}

/// Collects any number of tables (a list input).
#[derive(Serialize, Deserialize, Default, Clone)]
#[serde(default, deny_unknown_fields)]
pub struct Collect {}

impl Node for Collect {
    const TYPE: &'static str = "collect";
    const VERSION: u32 = 1;
    const DOC: &'static str = "Test list input.";
    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::many("rows", PortType::Table, "tables")]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output("out", PortType::Table, "all rows")]
    }
    fn evaluate(&self, _: &EvalContext, _: &Inputs) -> Result<Outputs, NodeError> {
        Err(NodeError::invalid("loader tests never evaluate"))
    }
}

pub fn registry() -> Registry {
    let mut r = Registry::new();
    for res in [
        r.register::<Collect>(),
        r.register::<Source>(),
        r.register::<Lamp>(),
        r.register::<Mix>(),
        r.register::<Pass>(),
        r.register::<Stage>(),
        r.register::<Writer>(),
    ] {
        assert!(res.is_ok(), "test node types have distinct names");
    }
    r
}

/// A graph file with node `i` on line `3 + i`, column 9.
pub fn graph(nodes: &[&str]) -> String {
    let mut s = String::from("(\n    nodes: [\n");
    for n in nodes {
        s.push_str("        ");
        s.push_str(n);
        s.push_str(",\n");
    }
    s.push_str("    ],\n)\n");
    s
}

pub const SRC: &str = r#"(id: "src", type: "source", params: (count: 3))"#;
pub const LAMP: &str = r#"(id: "lamp", type: "lamp", params: (spec: "D65"))"#;
pub const MIX: &str =
    r#"(id: "mix", type: "mix", inputs: {"samples": "src", "illuminant": "lamp.out"})"#;
pub const SAVE: &str = r#"(id: "save", type: "writer", inputs: {"image": "mix"})"#;

pub fn path() -> &'static Path {
    Path::new("/graphs/test.ron")
}

pub fn load(text: &str, overrides: &[Override]) -> Result<Graph, Vec<Diagnostic>> {
    load_str(text, path(), &registry(), overrides).map_err(|e| e.diagnostics)
}

pub fn ok(text: &str, overrides: &[Override]) -> Graph {
    match load(text, overrides) {
        Ok(g) => g,
        Err(d) => panic!("graph should load, got {d:#?}\n{text}"),
    }
}

pub fn errors(text: &str, overrides: &[Override]) -> Vec<Diagnostic> {
    match load(text, overrides) {
        Ok(_) => panic!("graph should not load:\n{text}"),
        Err(d) => d,
    }
}

/// (code, node, line, col) of each diagnostic, for compact assertions.
pub fn summary(d: &[Diagnostic]) -> Vec<(&'static str, Option<String>, usize, usize)> {
    d.iter()
        .map(|d| (d.code, d.node.clone(), d.line, d.col))
        .collect()
}

pub fn one(text: &str, overrides: &[Override]) -> Diagnostic {
    let d = errors(text, overrides);
    assert_eq!(d.len(), 1, "exactly one problem expected, got {d:#?}");
    d.into_iter().next().unwrap_or_else(|| unreachable!())
}

pub fn set(s: &str) -> Override {
    match Override::parse(s) {
        Ok(o) => o,
        Err(e) => panic!("{e}"),
    }
}

pub fn node<'g>(g: &'g Graph, id: &str) -> &'g specgraph_core::graph::GraphNode {
    match g.nodes.iter().find(|n| n.id == id) {
        Some(n) => n,
        None => panic!("no node {id}"),
    }
}
