//! End-to-end tests of the commands around `run`: `validate`'s diagnostics, `nodes`, `dot`,
//! `watch`.

mod common;

use common::*;

/// One broken graph per problem kind of the loader: exit code 2, the node id and line:column.
#[test]
fn broken_graphs_name_the_node_and_the_line_and_column() {
    let p = project();
    let cases: &[(&str, &str, &str)] = &[
        (
            "syntax",
            "(\n    nodes: [\n        (id: \"a\", type: \"spectra\"\n    ],\n)\n",
            "syntax.ron:4:",
        ),
        (
            "duplicate",
            "(\n    nodes: [\n        (id: \"a\", type: \"spectra\"),\n        (id: \"a\", type: \"illuminant\"),\n    ],\n)\n",
            "duplicate.ron:4:",
        ),
        (
            "unknown_type",
            "(\n    nodes: [\n        (id: \"a\", type: \"spectrum\"),\n    ],\n)\n",
            "unknown_type.ron:3:",
        ),
        (
            "unknown_port",
            "(\n    nodes: [\n        (id: \"s\", type: \"spectra\"),\n        (id: \"i\", type: \"illuminant\"),\n        (id: \"x\", type: \"to_xyz\", inputs: {\"spectra\": \"s\", \"illuminant\": \"i\", \"observer\": \"s\"}),\n    ],\n)\n",
            "unknown_port.ron:5:",
        ),
        (
            "missing_input",
            "(\n    nodes: [\n        (id: \"s\", type: \"spectra\"),\n        (id: \"x\", type: \"to_xyz\", inputs: {\"spectra\": \"s\"}),\n    ],\n)\n",
            "missing_input.ron:4:",
        ),
        (
            "type_mismatch",
            "(\n    nodes: [\n        (id: \"s\", type: \"spectra\"),\n        (id: \"x\", type: \"to_xyz\", inputs: {\"spectra\": \"s\", \"illuminant\": \"s\"}),\n    ],\n)\n",
            "type_mismatch.ron:4:",
        ),
        (
            "cycle",
            "(\n    nodes: [\n        (id: \"i\", type: \"illuminant\"),\n        (id: \"x\", type: \"to_xyz\", inputs: {\"spectra\": \"y\", \"illuminant\": \"i\"}),\n        (id: \"y\", type: \"to_xyz\", inputs: {\"spectra\": \"x\", \"illuminant\": \"i\"}),\n    ],\n)\n",
            "cycle.ron:",
        ),
        (
            "bad_param",
            "(\n    nodes: [\n        (id: \"i\", type: \"illuminant\", params: (spec: \"D65\", colour: 3)),\n    ],\n)\n",
            "bad_param.ron:3:",
        ),
        (
            "mistyped_param",
            "(\n    nodes: [\n        (id: \"i\", type: \"illuminant\",\n         params: (spec: 65)),\n    ],\n)\n",
            "mistyped_param.ron:4:",
        ),
    ];
    for (name, text, location) in cases {
        let file = format!("graphs/{name}.ron");
        std::fs::write(p.path().join(&file), text).unwrap();
        for cmd in ["validate", "run"] {
            let r = specgraph(p.path(), &[cmd, &file]);
            assert_eq!(r.code, 2, "{name} {cmd}: {}", r.stderr);
            assert!(
                r.stderr.contains(location),
                "{name}: want `{location}` in\n{}",
                r.stderr
            );
            assert!(!r.stderr.contains("panicked"), "{name}: {}", r.stderr);
            if *name != "syntax" {
                assert!(
                    r.stderr.contains("node `"),
                    "{name}: no node id in\n{}",
                    r.stderr
                );
            }
        }
    }
    // Several problems in one file are all reported.
    std::fs::write(
        p.path().join("graphs/many.ron"),
        "(\n    nodes: [\n        (id: \"a\", type: \"spectrum\"),\n        (id: \"b\", type: \"illuminant\", params: (spec: 1)),\n        (id: \"c\", type: \"to_xyz\", inputs: {\"spectra\": \"nowhere\"}),\n        (id: \"c\", type: \"spectra\"),\n    ],\n)\n",
    )
    .unwrap();
    let r = specgraph(p.path(), &["validate", "graphs/many.ron"]);
    assert_eq!(r.code, 2);
    for want in ["many.ron:3:", "many.ron:4:", "many.ron:5:", "many.ron:6:"] {
        assert!(r.stderr.contains(want), "want `{want}` in\n{}", r.stderr);
    }
    assert!(r.stderr.contains("did you mean `spectra`"), "{}", r.stderr);
}

#[test]
fn nodes_lists_every_builtin_with_ports_and_params() {
    let r = specgraph(&repo(), &["nodes", "--json"]);
    r.ok();
    let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    let names: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["type_name"].as_str().unwrap())
        .collect();
    for n in ["spectra", "illuminant", "to_xyz", "write_table"] {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }
    let text = specgraph(&repo(), &["nodes"]);
    text.ok();
    assert!(
        text.stdout.contains("params: (spec:\"D65\""),
        "{}",
        text.stdout
    );
}

#[test]
fn dot_draws_every_node_and_edge() {
    let r = specgraph(&repo(), &["dot", "graphs/colorimetry.ron"]);
    r.ok();
    assert!(r.stdout.starts_with("digraph"), "{}", r.stdout);
    for id in ["spectra", "illuminant", "xyz", "table", "plot"] {
        assert!(
            r.stdout.contains(&format!("label=\"{id}\\n")),
            "{id}: {}",
            r.stdout
        );
    }
    assert_eq!(r.stdout.matches("->").count(), 4, "{}", r.stdout);
}

#[test]
fn watch_reruns_only_what_a_saved_edit_changed() {
    use std::io::{BufRead, BufReader};
    let p = project();
    let graph = p.path().join("graphs/colorimetry.ron");
    let mut child = std::process::Command::new(bin())
        .current_dir(p.path())
        .args(["watch", "graphs/colorimetry.ron", "--max-runs", "2"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let mut seen = Vec::new();
    // First run: everything computed; then it waits for a save.
    for line in lines.by_ref() {
        let line = line.unwrap();
        seen.push(line.clone());
        if line.starts_with("watching") {
            break;
        }
    }
    assert!(
        seen.iter()
            .any(|l| l.starts_with("[run 1] re-ran: spectra, illuminant, xyz, table, plot")),
        "{seen:?}"
    );
    // Nothing happens while nothing changes: the watcher's own reading of the graph file must
    // not count as a save (it once did, and every run triggered the next).
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let text = std::fs::read_to_string(&graph).unwrap();
    std::fs::write(&graph, text.replace("spec: \"D65\"", "spec: \"A\"")).unwrap();
    let mut second = None;
    for line in lines.by_ref() {
        let line = line.unwrap();
        if line.starts_with("[run 2]") {
            second = Some(line);
            break;
        }
    }
    let status = child.wait().unwrap();
    assert!(status.success());
    assert_eq!(
        second.as_deref(),
        Some("[run 2] re-ran: illuminant, xyz, table, plot")
    );
}
