//! Graph loading and validation (design.md §3.1), data-driven: a graph text in, the exact
//! diagnostics (code, node, line:col) out. This file: the file's own shape (fields, grid,
//! syntax, ids, types), reading a file, dot, and fuzzing; `graph_wiring.rs` the inputs;
//! `graph_params.rs` params and `--set`.
//!
//! The test registry holds a few tiny nodes defined here, so these tests depend only on core.
//! Every expected line:col is counted by hand from the text: the graph helper puts node `i` on
//! line `3 + i` starting at column 9, so a column is `9 + ` the char offset inside the node's
//! string.

mod common;

use common::*;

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
