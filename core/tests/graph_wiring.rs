//! Graph loading, the inputs (design.md §3.1): ports, references, missing inputs, port types
//! and unions narrowed through the graph, cycles, list inputs. The exact diagnostics (code,
//! node, line:col) out; the test registry and helpers are in `common/`.

mod common;

use common::*;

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
