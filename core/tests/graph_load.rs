//! Graph loading and validation (design.md §3.1), data-driven: a graph text in, the exact
//! diagnostics (code, node, line:col) out.
//!
//! The test registry holds a few tiny nodes defined here, so these tests depend only on core.
//! Every expected line:col is counted by hand from the text: the graph helper puts node `i` on
//! line `3 + i` starting at column 9, so a column is `9 + ` the char offset inside the node's
//! string.

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use serde::{Deserialize, Serialize};
use specgraph_core::graph::{load_file, load_str, Diagnostic, Graph, Override};
use specgraph_core::node::to_ron;
use specgraph_core::{EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Registry};

/// Produces samples (and a table on a second port).
#[derive(Serialize, Deserialize, Default, Clone)]
#[serde(default, deny_unknown_fields)]
struct Source {
    count: u32,
    label: String,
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
struct Lens {
    focal: f64,
    name: String,
}

#[derive(Serialize, Deserialize, Default, Clone, PartialEq, Debug)]
enum Interp {
    #[default]
    Linear,
    Cubic,
}

/// An illuminant with nested and enum params, and a load-time check.
#[derive(Serialize, Deserialize, Default, Clone, PartialEq, Debug)]
#[serde(default, deny_unknown_fields)]
struct Lamp {
    spec: String,
    lens: Option<Lens>,
    interp: Interp,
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
struct Mix {}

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
struct Pass {}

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
struct Stage {}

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
struct Writer {
    path: String,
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
struct Collect {}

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

fn registry() -> Registry {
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
fn graph(nodes: &[&str]) -> String {
    let mut s = String::from("(\n    nodes: [\n");
    for n in nodes {
        s.push_str("        ");
        s.push_str(n);
        s.push_str(",\n");
    }
    s.push_str("    ],\n)\n");
    s
}

const SRC: &str = r#"(id: "src", type: "source", params: (count: 3))"#;
const LAMP: &str = r#"(id: "lamp", type: "lamp", params: (spec: "D65"))"#;
const MIX: &str =
    r#"(id: "mix", type: "mix", inputs: {"samples": "src", "illuminant": "lamp.out"})"#;
const SAVE: &str = r#"(id: "save", type: "writer", inputs: {"image": "mix"})"#;

fn path() -> &'static Path {
    Path::new("/graphs/test.ron")
}

fn load(text: &str, overrides: &[Override]) -> Result<Graph, Vec<Diagnostic>> {
    load_str(text, path(), &registry(), overrides).map_err(|e| e.diagnostics)
}

fn ok(text: &str, overrides: &[Override]) -> Graph {
    match load(text, overrides) {
        Ok(g) => g,
        Err(d) => panic!("graph should load, got {d:#?}\n{text}"),
    }
}

fn errors(text: &str, overrides: &[Override]) -> Vec<Diagnostic> {
    match load(text, overrides) {
        Ok(_) => panic!("graph should not load:\n{text}"),
        Err(d) => d,
    }
}

/// (code, node, line, col) of each diagnostic, for compact assertions.
fn summary(d: &[Diagnostic]) -> Vec<(&'static str, Option<String>, usize, usize)> {
    d.iter()
        .map(|d| (d.code, d.node.clone(), d.line, d.col))
        .collect()
}

fn one(text: &str, overrides: &[Override]) -> Diagnostic {
    let d = errors(text, overrides);
    assert_eq!(d.len(), 1, "exactly one problem expected, got {d:#?}");
    d.into_iter().next().unwrap_or_else(|| unreachable!())
}

fn set(s: &str) -> Override {
    match Override::parse(s) {
        Ok(o) => o,
        Err(e) => panic!("{e}"),
    }
}

fn node<'g>(g: &'g Graph, id: &str) -> &'g specgraph_core::graph::GraphNode {
    match g.nodes.iter().find(|n| n.id == id) {
        Some(n) => n,
        None => panic!("no node {id}"),
    }
}

#[test]
fn a_valid_graph_loads_with_resolved_default_ports_and_sorted_edges() {
    let g = ok(&graph(&[SRC, LAMP, MIX, SAVE]), &[]);
    assert_eq!(g.grid, specgraph_core::SpectralGrid::DEFAULT);
    assert_eq!(g.base_dir, PathBuf::from("/graphs"));
    let ids: Vec<&str> = g.nodes.iter().map(|n| n.id.as_str()).collect();
    assert_eq!(ids, ["src", "lamp", "mix", "save"]);
    let mix = node(&g, "mix");
    // Sorted by port name: "illuminant" < "samples"; "src" means src's first output, "out".
    let edges: Vec<(&str, usize, &str)> = mix
        .inputs
        .iter()
        .map(|e| (e.port.as_str(), e.from, e.from_port.as_str()))
        .collect();
    assert_eq!(edges, [("illuminant", 1, "out"), ("samples", 0, "out")]);
    // The node's span is its whole entry: line 5 of the file.
    assert_eq!(g.source.get(mix.span.clone()), Some(MIX));
    // The params reached the node type: its canonical params equal the struct built directly.
    let lamp = Lamp {
        spec: "D65".into(),
        ..Lamp::default()
    };
    assert_eq!(node(&g, "lamp").instance.canonical_params(), to_ron(&lamp));
}

#[test]
fn grid_is_read_and_validated() {
    let text = "(grid: (start: 400, end: 700, step: 10), nodes: [])";
    let g = ok(text, &[]);
    assert_eq!(
        (g.grid.start, g.grid.end, g.grid.step),
        (400.0, 700.0, 10.0)
    );
    // 400..=705 is not a whole number of 10 nm steps (GridError::NotWhole); points at `(`, col 8.
    let d = one("(grid: (start: 400, end: 705, step: 10), nodes: [])", &[]);
    assert_eq!((d.code, d.line, d.col), ("bad-grid", 1, 8));
    let d = one("(grid: (start: 400, ende: 700), nodes: [])", &[]);
    assert_eq!((d.code, d.line, d.col), ("unknown-field", 1, 21));
    assert_eq!(d.help.as_deref(), Some("did you mean `end`?"));
}

#[test]
fn syntax_error_points_at_the_offending_token() {
    // Missing comma after `"src"`: the parser stops at `type`, offset 11 in the node string.
    let d = one(&graph(&[r#"(id: "src" type: "source")"#]), &[]);
    assert_eq!((d.code, d.node, d.line, d.col), ("syntax", None, 3, 20));
}

#[test]
fn unknown_fields_are_reported_with_the_nearest_name() {
    let text = "(\n    nodez: [],\n)";
    let d = errors(text, &[]);
    assert_eq!(
        summary(&d),
        [
            ("bad-field", None, 1, 1), // no `nodes` at all: points at the graph
            ("unknown-field", None, 2, 5)
        ]
    );
    assert_eq!(d[1].help.as_deref(), Some("did you mean `nodes`?"));
    // `parms` starts at offset 28 of the node string.
    let d = one(
        &graph(&[r#"(id: "src", type: "source", parms: (count: 3))"#]),
        &[],
    );
    assert_eq!(
        (d.code, d.node.as_deref(), d.line, d.col),
        ("unknown-field", Some("src"), 3, 37)
    );
    assert_eq!(d.help.as_deref(), Some("did you mean `params`?"));
}

#[test]
fn duplicate_id_points_at_the_second_and_names_the_first_line() {
    let d = one(&graph(&[SRC, LAMP, r#"(id: "src", type: "lamp")"#]), &[]);
    // The id string of the third node: offset 5, line 5.
    assert_eq!(
        (d.code, d.node.as_deref(), d.line, d.col),
        ("duplicate-id", Some("src"), 5, 14)
    );
    assert!(
        d.message.contains("already used on line 3"),
        "{}",
        d.message
    );
}

#[test]
fn unknown_type_suggests_the_nearest() {
    let d = one(&graph(&[r#"(id: "lamp", type: "lmap")"#]), &[]);
    assert_eq!(
        (d.code, d.node.as_deref(), d.line, d.col),
        ("unknown-type", Some("lamp"), 3, 28)
    );
    let help = d.help.unwrap_or_default();
    assert!(help.starts_with("did you mean `lamp`?"), "{help}");
    // A type from a plugin that was not loaded: the help says how to load it.
    assert!(help.contains("--plugin PATH"), "{help}");
}

#[test]
fn unknown_input_port_suggests_the_nearest() {
    let mix = r#"(id: "mix", type: "mix", inputs: {"samples": "src", "ilumminant": "lamp"})"#;
    // The misspelt key is at offset 52 of the node string; and the real `illuminant` input
    // is then missing too (the map starts at offset 33).
    let d2 = errors(&graph(&[SRC, LAMP, mix]), &[]);
    assert_eq!(
        summary(&d2),
        [
            ("missing-input", Some("mix".into()), 5, 42),
            ("unknown-port", Some("mix".into()), 5, 61),
        ]
    );
    assert_eq!(d2[1].help.as_deref(), Some("did you mean `illuminant`?"));
}

#[test]
fn reference_to_an_unknown_node_suggests_the_nearest() {
    let mix = r#"(id: "mix", type: "mix", inputs: {"samples": "src", "illuminant": "lampp.out"})"#;
    let d = one(&graph(&[SRC, LAMP, mix]), &[]);
    // The value string `"lampp.out"` is at offset 66.
    assert_eq!(
        (d.code, d.node.as_deref(), d.line, d.col),
        ("unknown-node", Some("mix"), 5, 75)
    );
    assert_eq!(d.help.as_deref(), Some("did you mean `lamp`?"));
}

#[test]
fn unknown_output_port_on_the_source_suggests_the_nearest() {
    let mix = r#"(id: "mix", type: "mix", inputs: {"samples": "src.outt", "illuminant": "lamp"})"#;
    let d = one(&graph(&[SRC, LAMP, mix]), &[]);
    assert_eq!(
        (d.code, d.node.as_deref(), d.line, d.col),
        ("unknown-port", Some("mix"), 5, 54)
    );
    assert_eq!(d.help.as_deref(), Some("did you mean `out`?"));
}

#[test]
fn missing_required_input_points_at_the_inputs_and_lists_providers() {
    let mix = r#"(id: "mix", type: "mix", inputs: {"samples": "src"})"#;
    let d = one(&graph(&[SRC, LAMP, mix]), &[]);
    assert_eq!(
        (d.code, d.node.as_deref(), d.line, d.col),
        ("missing-input", Some("mix"), 5, 42)
    );
    assert!(d.message.contains("`illuminant`"), "{}", d.message);
    assert_eq!(
        d.help.as_deref(),
        Some("nodes with a Illuminant output: `lamp`")
    );
    // Without `inputs`, the diagnostic points at the node entry itself; both inputs missing.
    let d = errors(&graph(&[SRC, LAMP, r#"(id: "mix", type: "mix")"#]), &[]);
    assert_eq!(
        summary(&d),
        [
            ("missing-input", Some("mix".into()), 5, 9),
            ("missing-input", Some("mix".into()), 5, 9),
        ]
    );
}

#[test]
fn type_mismatch_names_both_types() {
    // `aux` is a Table; `samples` takes Samples.
    let mix = r#"(id: "mix", type: "mix", inputs: {"samples": "src.aux", "illuminant": "lamp"})"#;
    let d = one(&graph(&[SRC, LAMP, mix]), &[]);
    assert_eq!(
        (d.code, d.node.as_deref(), d.line, d.col),
        ("type-mismatch", Some("mix"), 5, 54)
    );
    assert!(
        d.message.contains("Samples") && d.message.contains("Table"),
        "{}",
        d.message
    );
}

#[test]
fn a_table_into_an_image_or_samples_port_is_a_type_mismatch() {
    // Issue 22: the Step B union takes an Image or Samples and nothing else, at load time.
    let stage = r#"(id: "st", type: "stage", inputs: {"in": "src.aux"})"#;
    let d = one(&graph(&[SRC, stage]), &[]);
    assert_eq!(
        (d.code, d.node.as_deref(), d.line, d.col),
        ("type-mismatch", Some("st"), 4, 9 + 41)
    );
    assert!(
        d.message
            .contains("input `in` takes ImageOrSamples, but `src.aux` is Table"),
        "{}",
        d.message
    );
}

#[test]
fn an_image_or_samples_port_takes_either_kind_and_passes_it_on() {
    let g = ok(
        &graph(&[
            SRC,
            LAMP,
            MIX,
            r#"(id: "per_sample", type: "stage", inputs: {"in": "src"})"#,
            r#"(id: "per_pixel", type: "stage", inputs: {"in": "mix"})"#,
            r#"(id: "again", type: "stage", inputs: {"in": "per_pixel"})"#,
            r#"(id: "save", type: "writer", inputs: {"image": "again"})"#,
            r#"(id: "mix2", type: "mix", inputs: {"samples": "per_sample", "illuminant": "lamp"})"#,
        ]),
        &[],
    );
    assert_eq!(g.nodes.len(), 8);
}

#[test]
fn a_union_output_carries_the_kind_it_is_given_down_the_chain() {
    // Samples through two stages into an Image port: the declared types would allow it (the
    // stage may output an image), but in this graph `st2.out` can only be samples.
    let d = one(
        &graph(&[
            SRC,
            r#"(id: "st", type: "stage", inputs: {"in": "src"})"#,
            r#"(id: "st2", type: "stage", inputs: {"in": "st"})"#,
            r#"(id: "save", type: "writer", inputs: {"image": "st2"})"#,
        ]),
        &[],
    );
    assert_eq!(
        (d.code, d.node.as_deref(), d.line, d.col),
        ("type-mismatch", Some("save"), 6, 9 + 47)
    );
    assert!(
        d.message.contains("input `image` takes Image")
            && d.message.contains("`st2.out` carries Samples here")
            && d.message.contains("comes from `src.out`"),
        "{}",
        d.message
    );
}

#[test]
fn a_cycle_is_reported_once_naming_its_nodes_in_order() {
    let nodes = [
        r#"(id: "a", type: "pass", inputs: {"in": "c"})"#,
        r#"(id: "b", type: "pass", inputs: {"in": "a"})"#,
        r#"(id: "c", type: "pass", inputs: {"in": "b.out"})"#,
    ];
    let d = one(&graph(&nodes), &[]);
    // Points at a's input `"c"` (offset 39), the reference that closes the cycle.
    assert_eq!(
        (d.code, d.node.as_deref(), d.line, d.col),
        ("cycle", Some("a"), 3, 48)
    );
    assert!(d.message.ends_with("a → b → c → a"), "{}", d.message);
    // A node feeding itself is a cycle too.
    let d = one(
        &graph(&[r#"(id: "x", type: "pass", inputs: {"in": "x"})"#]),
        &[],
    );
    assert!(d.message.ends_with("x → x"), "{}", d.message);
}

#[test]
fn bad_params_point_inside_the_params() {
    // Unknown field `sepc` at offset 49; ron reports just after the name, we point at its start.
    let lamp = r#"(id: "lamp", type: "lamp", params: (spec: "D65", sepc: 1))"#;
    let d = one(&graph(&[lamp]), &[]);
    assert_eq!(
        (d.code, d.node.as_deref(), d.line, d.col),
        ("bad-param", Some("lamp"), 3, 58)
    );
    assert!(d.message.contains("`sepc` in `Lamp`"), "{}", d.message);
    // A wrong type in a nested field on the params' second line: line 2, col 24 is `"x"`.
    // Line 1 of the params slice starts mid-line, line 2 starts at the file's column 1.
    let text = "(nodes: [(id: \"lamp\", type: \"lamp\", params: (spec: \"D65\",\n    lens: Some((focal: \"x\"))))])";
    let d = one(text, &[]);
    assert_eq!((d.code, d.line, d.col), ("bad-param", 2, 24));
    // check() errors have no position: the whole params value, offset 35.
    let lamp = r#"(id: "lamp", type: "lamp", params: (spec: "bogus"))"#;
    let d = one(&graph(&[lamp]), &[]);
    assert_eq!((d.code, d.line, d.col), ("bad-param", 3, 44));
    assert!(
        d.message.contains("unknown illuminant `bogus`"),
        "{}",
        d.message
    );
}

#[test]
fn four_different_problems_are_all_reported() {
    let nodes = [
        SRC,
        r#"(id: "lamp", type: "lmap")"#,
        r#"(id: "mix", type: "mix", inputs: {"samples": "srcc", "illuminant": "lamp"})"#,
        r#"(id: "save", type: "writer", params: (path: 3), inputs: {"image": "mix"})"#,
        r#"(id: "src", type: "source")"#,
    ];
    let d = errors(&graph(&nodes), &[]);
    assert_eq!(
        summary(&d),
        [
            ("unknown-type", Some("lamp".into()), 4, 28),
            ("unknown-node", Some("mix".into()), 5, 54),
            // `3` where a string belongs, offset 44 of the node string.
            ("bad-param", Some("save".into()), 6, 53),
            ("duplicate-id", Some("src".into()), 7, 14),
        ]
    );
}

#[test]
fn override_reaches_a_nested_field_inside_an_option() {
    let lamp = r#"(id: "lamp", type: "lamp", params: (spec: "D65", lens: Some((focal: 50, name: "kit"))))"#;
    let g = ok(&graph(&[lamp]), &[set("lamp.lens.focal=35.5")]);
    let want = Lamp {
        spec: "D65".into(),
        lens: Some(Lens {
            focal: 35.5,
            name: "kit".into(),
        }),
        interp: Interp::Linear,
    };
    assert_eq!(node(&g, "lamp").instance.canonical_params(), to_ron(&want));
}

#[test]
fn override_creates_params_when_absent() {
    let g = ok(
        &graph(&[r#"(id: "src", type: "source")"#]),
        &[set("src.count=7"), set("src.label=\"a b\"")],
    );
    let want = Source {
        count: 7,
        label: "a b".into(),
    };
    assert_eq!(node(&g, "src").instance.canonical_params(), to_ron(&want));
}

#[test]
fn override_bare_identifier_is_taken_as_a_string_when_needed() {
    // `--set lamp.spec="A"` arrives as `A`; `Cubic` is a real enum variant and must stay one.
    let g = ok(
        &graph(&[LAMP]),
        &[set("lamp.spec=A"), set("lamp.interp=Cubic")],
    );
    let want = Lamp {
        spec: "A".into(),
        lens: None,
        interp: Interp::Cubic,
    };
    assert_eq!(node(&g, "lamp").instance.canonical_params(), to_ron(&want));
    // Text that is not RON at all is a string too.
    let g = ok(&graph(&[LAMP]), &[set("lamp.spec=my lamp 2")]);
    let want = Lamp {
        spec: "my lamp 2".into(),
        ..Lamp::default()
    };
    assert_eq!(node(&g, "lamp").instance.canonical_params(), to_ron(&want));
}

#[test]
fn override_errors() {
    // Unknown node: no place in the file, nearest id suggested.
    let d = one(&graph(&[SRC, LAMP]), &[set("lampp.spec=A")]);
    assert_eq!(
        (d.code, d.node, d.line, d.col),
        ("bad-override", None, 0, 0)
    );
    assert_eq!(d.help.as_deref(), Some("did you mean `lamp`?"));
    // A bare identifier where an integer belongs fails as a string too: the original error,
    // at the params value (offset 36), saying which --set caused it.
    let d = one(&graph(&[SRC]), &[set("src.count=abc")]);
    assert_eq!(
        (d.code, d.node.as_deref(), d.line, d.col),
        ("bad-param", Some("src"), 3, 45)
    );
    assert!(d.message.contains("Expected integer"), "{}", d.message);
    assert!(
        d.message.contains("(after --set src.count=abc)"),
        "{}",
        d.message
    );
    // A path through a non-struct.
    let d = one(&graph(&[SRC]), &[set("src.count.x=1")]);
    assert_eq!((d.code, d.line, d.col), ("bad-override", 3, 45));
    assert!(d.message.contains("`count` is a number"), "{}", d.message);
    // The lamp refuses `bogus` both as an identifier (ron: a string is expected) and as a
    // string (its check): the original error is reported, the string's in the help.
    let d = one(&graph(&[LAMP]), &[set("lamp.spec=bogus")]);
    assert!(d.message.contains("Expected string"), "{}", d.message);
    assert!(
        d.help
            .as_deref()
            .is_some_and(|h| h.contains("unknown illuminant `bogus`")),
        "{:?}",
        d.help
    );
}

#[test]
fn unreadable_file_is_an_io_error_naming_it() {
    let missing = Path::new("/nonexistent/specgraph/graph.ron");
    let e = match load_file(missing, &registry(), &[]) {
        Ok(_) => panic!("a missing file cannot load"),
        Err(e) => e,
    };
    assert_eq!(e.diagnostics.len(), 1);
    assert_eq!(e.diagnostics[0].code, "io");
    assert!(e.diagnostics[0]
        .message
        .contains("/nonexistent/specgraph/graph.ron"));
}

#[test]
fn load_file_reads_and_sets_the_base_dir() {
    let dir = match tempfile::tempdir() {
        Ok(d) => d,
        Err(e) => panic!("tempdir: {e}"),
    };
    let file = dir.path().join("g.ron");
    assert!(std::fs::write(&file, graph(&[SRC, LAMP, MIX, SAVE])).is_ok());
    match load_file(&file, &registry(), &[]) {
        Ok(g) => {
            assert_eq!(g.base_dir, dir.path());
            assert_eq!(g.nodes.len(), 4);
        }
        Err(e) => panic!("{e}: {:#?}", e.diagnostics),
    }
}

#[test]
fn dot_output_has_every_node_and_labelled_edge() {
    let g = ok(&graph(&[SRC, LAMP, MIX, SAVE]), &[]);
    let dot = specgraph_core::graph::dot::to_dot(&g);
    // Expected lines written from the graph: node indices in file order.
    for line in [
        "n0 [label=\"src\\nsource\"];",
        "n3 [label=\"save\\nwriter\", style=filled, fillcolor=\"#dde8f7\", peripheries=2];",
        "n1 -> n2 [label=\"out → illuminant\"];",
        "n0 -> n2 [label=\"out → samples\"];",
        "n2 -> n3 [label=\"out → image\"];",
    ] {
        assert!(dot.contains(line), "missing `{line}` in\n{dot}");
    }
    assert_eq!(dot.matches("->").count(), 3);
}

/// Random edits of a valid graph text: delete, insert or duplicate a byte range.
fn mutate(text: &[u8], ops: &[(u8, usize, usize, u8)]) -> Vec<u8> {
    let mut t = text.to_vec();
    for &(kind, at, len, byte) in ops {
        let at = at % (t.len() + 1);
        let end = (at + len % 8).min(t.len());
        match kind % 3 {
            0 => {
                t.drain(at..end);
            }
            1 => t.insert(at, byte),
            _ => {
                let piece: Vec<u8> = t[at..end].to_vec();
                t.splice(at..at, piece);
            }
        }
    }
    t
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = load(&text, &[]);
    }

    #[test]
    fn mutated_graphs_never_panic(
        ops in proptest::collection::vec((any::<u8>(), any::<usize>(), any::<usize>(), any::<u8>()), 1..6),
        with_override in any::<bool>(),
    ) {
        let base = graph(&[SRC, LAMP, MIX, SAVE, r#"(id: "p", type: "pass", inputs: {"in": "mix"})"#]);
        let text = String::from_utf8_lossy(&mutate(base.as_bytes(), &ops)).into_owned();
        let overrides = if with_override { vec![set("lamp.spec=A"), set("src.count=2")] } else { Vec::new() };
        if let Err(d) = load(&text, &overrides) {
            // Every diagnostic with a span points inside the text with a real line:col.
            for diag in d {
                if let Some(span) = diag.span {
                    prop_assert!(span.start <= span.end && span.end <= text.len());
                    prop_assert!(diag.line >= 1 && diag.col >= 1);
                }
            }
        }
    }
}

#[test]
fn a_list_input_keeps_its_order_and_checks_every_element() {
    let g = ok(
        &graph(&[
            SRC,
            r#"(id: "c", type: "collect", inputs: {"rows": ["src.aux", "b", "src.aux"]})"#,
            r#"(id: "b", type: "pass", inputs: {"in": "src.aux"})"#,
        ]),
        &[],
    );
    let edges: Vec<(&str, usize, &str, Option<usize>)> = node(&g, "c")
        .inputs
        .iter()
        .map(|e| (e.port.as_str(), e.from, e.from_port.as_str(), e.index))
        .collect();
    assert_eq!(
        edges,
        [
            ("rows", 0, "aux", Some(0)),
            ("rows", 2, "out", Some(1)),
            ("rows", 0, "aux", Some(2))
        ]
    );
    // Each element is checked where it is: a wrong type and an unknown node (did you mean).
    // Line 4 is `c`; `"src"` starts at char 45 of the entry, `"srx.aux"` at 52.
    let d = errors(
        &graph(&[
            SRC,
            r#"(id: "c", type: "collect", inputs: {"rows": ["src", "srx.aux"]})"#,
        ]),
        &[],
    );
    assert_eq!(
        summary(&d),
        [
            ("type-mismatch", Some("c".into()), 4, 9 + 45),
            ("unknown-node", Some("c".into()), 4, 9 + 52)
        ]
    );
    assert!(
        d[0].message.contains("input `rows[0]` takes Table"),
        "{d:?}"
    );
    assert!(d[1].message.contains("input `rows[1]`"), "{d:?}");
    assert_eq!(d[1].help.as_deref(), Some("did you mean `src`?"));
    // A one-value port given a list says which ports take lists.
    let d = one(
        &graph(&[
            SRC,
            LAMP,
            r#"(id: "mix", type: "mix", inputs: {"samples": ["src"], "illuminant": "lamp"})"#,
        ]),
        &[],
    );
    assert_eq!(d.code, "bad-field");
    assert!(d.message.contains("takes one value, not a list"), "{d:?}");
}

#[test]
fn numbered_ports_of_an_older_graph_get_one_error_with_the_list_to_write() {
    let d = one(
        &graph(&[
            SRC,
            r#"(id: "c", type: "collect", inputs: {"rows_02": "src.aux", "rows_01": "b.out"})"#,
            r#"(id: "b", type: "pass", inputs: {"in": "src.aux"})"#,
        ]),
        &[],
    );
    assert_eq!(d.code, "unknown-port");
    assert!(
        d.message.contains("no inputs `rows_01` … `rows_02`")
            && d.message.contains("list input `rows`"),
        "{d:?}"
    );
    assert_eq!(
        d.help.as_deref(),
        Some(r#"write one list in their order instead: "rows": ["b.out", "src.aux"]"#)
    );
}

#[test]
fn a_misspelt_param_gets_a_did_you_mean_and_ron_messages_are_spaced() {
    let d = one(
        &graph(&[r#"(id: "lamp", type: "lamp", params: (spek: "D65"))"#]),
        &[],
    );
    assert_eq!(d.code, "bad-param");
    assert_eq!(d.help.as_deref(), Some("did you mean `spec`?"));
    // ron 0.8 writes "named `spek`in `Lamp`"; every word is separated.
    assert!(d.message.contains("`spek` in `Lamp`"), "{}", d.message);
    let d = one(
        &graph(&[r#"(id: "lamp", type: "lamp", params: (interp: Cubik))"#]),
        &[],
    );
    assert_eq!(d.help.as_deref(), Some("did you mean `Cubic`?"));
    assert!(!d.message.contains("`in"), "{}", d.message);
}
