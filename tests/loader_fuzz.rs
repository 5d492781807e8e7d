//! No panic on any input: random bytes and random mutations of every shipped graph, fed to the
//! loader with the real node registry (so params reach every built-in node's deserializer and
//! `check`). The expectation is simply "returns Ok or Err", and every diagnostic's span lies
//! inside the text.

use std::path::Path;

use proptest::prelude::*;
use specgraph_core::graph::{load_str, Override};

fn shipped_graphs() -> Vec<(String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../graphs");
    let mut out: Vec<(String, String)> = std::fs::read_dir(&dir)
        .expect("graphs/ exists")
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "ron"))
        .map(|e| {
            (
                e.path().display().to_string(),
                std::fs::read_to_string(e.path()).expect("graph is text"),
            )
        })
        .collect();
    out.sort();
    assert!(!out.is_empty());
    out
}

fn check(text: &str, overrides: &[Override]) {
    let reg = specgraph_nodes::builtin_registry();
    if let Err(e) = load_str(text, Path::new("fuzz/graph.ron"), &reg, overrides) {
        for d in &e.diagnostics {
            if let Some(s) = &d.span {
                assert!(s.start <= s.end && s.end <= text.len(), "{d:?}");
            }
        }
    }
}

#[test]
fn every_shipped_graph_loads() {
    let reg = specgraph_nodes::builtin_registry();
    for (path, text) in shipped_graphs() {
        // plugins.ron names node types that only its plugins register; tests/plugins.rs loads
        // and runs it with both plugins built.
        if path.ends_with("plugins.ron") {
            continue;
        }
        if let Err(e) = load_str(&text, Path::new(&path), &reg, &[]) {
            panic!("{path}: {:?}", e.diagnostics);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        check(&String::from_utf8_lossy(&bytes), &[]);
    }

    #[test]
    fn mutated_shipped_graphs_never_panic(
        which in any::<usize>(),
        ops in proptest::collection::vec((0u8..3, any::<usize>(), any::<usize>(), any::<u8>()), 1..8),
        set in proptest::option::of("[a-z_]{1,10}\\.[a-z_]{1,8}=[ -~]{0,12}"),
    ) {
        let graphs = shipped_graphs();
        let (_, text) = &graphs[which % graphs.len()];
        let mut b = text.as_bytes().to_vec();
        for (op, at, len, byte) in ops {
            let at = at % (b.len() + 1);
            match op {
                0 => { let end = (at + len % 16).min(b.len()); b.drain(at..end); }
                1 => b.insert(at, byte),
                _ => {
                    let end = (at + len % 32).min(b.len());
                    let chunk: Vec<u8> = b[at..end].to_vec();
                    b.splice(at..at, chunk);
                }
            }
        }
        let overrides: Vec<Override> = set.iter().filter_map(|s| Override::parse(s).ok()).collect();
        check(&String::from_utf8_lossy(&b), &overrides);
    }
}
