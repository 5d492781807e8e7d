//! The engine over a disk cache that is full or was written by another build (issue 23), on
//! toy nodes: when eviction must cut a chain it keeps the chain's upstream end (what the
//! downstream keys are made of), and an entry whose checksum holds but which is not a result
//! of this build is deleted, warned about and recomputed, not a failure of every run.

use std::path::Path;

use serde::{Deserialize, Serialize};
use specgraph_core::cache::disk::DiskCache;
use specgraph_core::cache::{entry, Hash, Key, Store};
use specgraph_core::exec::{Engine, NodeStatus, Quiet, RunOptions, RunReport};
use specgraph_core::graph::{load_str, Graph};
use specgraph_core::node::Node;
use specgraph_core::{
    EvalContext, Illuminant, Inputs, NodeError, Outputs, PortSpec, PortType, Registry, Value,
};

/// A flat spectrum of `level`.
#[derive(Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Level {
    level: f64,
}

impl Node for Level {
    const TYPE: &'static str = "level";
    const VERSION: u32 = 1;
    const DOC: &'static str = "a flat spectrum";
    fn inputs() -> Vec<PortSpec> {
        Vec::new()
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output("out", PortType::Illuminant, "")]
    }
    fn evaluate(&self, ctx: &EvalContext, _: &Inputs) -> Result<Outputs, NodeError> {
        Ok(Outputs::one("out", flat(ctx, self.level)))
    }
}

/// Its input plus `add`.
#[derive(Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Add {
    add: f64,
}

impl Node for Add {
    const TYPE: &'static str = "add";
    const VERSION: u32 = 1;
    const DOC: &'static str = "input plus a constant";
    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::input("in", PortType::Illuminant, "")]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output("out", PortType::Illuminant, "")]
    }
    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let Some(Value::Illuminant(i)) = inputs.get("in") else {
            return Err(NodeError::Invalid("input `in` is missing".into()));
        };
        Ok(Outputs::one("out", flat(ctx, i.values[0] + self.add)))
    }
}

fn flat(ctx: &EvalContext, v: f64) -> Value {
    Value::Illuminant(Illuminant {
        name: "flat".into(),
        grid: ctx.grid,
        values: vec![v; ctx.grid.len()],
    })
}

const CHAIN: &str = r#"(grid: (start: 400, end: 700, step: 100), nodes: [
    (id: "src", type: "level", params: (level: 1.0)),
    (id: "mid", type: "add", params: (add: 2.0), inputs: {"in": "src.out"}),
    (id: "end", type: "add", params: (add: 4.0), inputs: {"in": "mid.out"}),
])"#;

fn graph(dir: &Path) -> Graph {
    let mut reg = Registry::new();
    reg.register::<Level>().unwrap();
    reg.register::<Add>().unwrap();
    load_str(CHAIN, &dir.join("chain.ron"), &reg, &[]).unwrap()
}

fn run(dir: &Path, cap: u64) -> RunReport {
    let engine = Engine::new(Some(
        DiskCache::open_with_cap(&dir.join("cache"), cap).unwrap(),
    ));
    engine
        .run(&graph(dir), &RunOptions::default(), &Quiet)
        .unwrap()
}

fn key(r: &RunReport, id: &str) -> Key {
    r.node(id).unwrap().key.unwrap()
}

fn end_value(r: &RunReport) -> f64 {
    match r.output("end", None).map(|v| v.as_ref()) {
        Some(Value::Illuminant(i)) => i.values[0],
        _ => f64::NAN,
    }
}

#[test]
fn an_eviction_that_must_cut_a_chain_keeps_its_upstream_end() {
    let dir = tempfile::tempdir().unwrap();
    let first = run(dir.path(), 1 << 30);
    let cache = DiskCache::open(&dir.path().join("cache")).unwrap();
    let ids = ["src", "mid", "end"];
    let sizes: Vec<u64> = ids
        .iter()
        .map(|id| {
            std::fs::metadata(cache.entry_path(&key(&first, id)))
                .unwrap()
                .len()
        })
        .collect();
    // A fully cached run (what a later session does), then one more entry into a cache with
    // room for about two and a half: two entries must go.
    let again = run(dir.path(), 1 << 30);
    assert!(ids
        .iter()
        .all(|id| again.node(id).unwrap().status == NodeStatus::Cached));
    let one = sizes[0];
    let small = DiskCache::open_with_cap(&dir.path().join("cache"), 2 * one + one / 2).unwrap();
    // A new file's time is the kernel's coarse clock, which may lag the run's precise one by
    // a few milliseconds: the other entry is written after that, as a later run's would be.
    std::thread::sleep(std::time::Duration::from_millis(50));
    let other = Hash::of(b"another graph's entry");
    small.put(&other, &vec![0u8; one as usize], &[]).unwrap();
    let present: Vec<bool> = ids
        .iter()
        .map(|id| cache.entry_path(&key(&first, id)).exists())
        .collect();
    // What is left of the chain is its start, from which the rest is recomputed; its end
    // alone could not be found without recomputing everything before it.
    assert_eq!(present, [true, false, false], "sizes {sizes:?}");
    let after = run(dir.path(), 1 << 30);
    assert_eq!(after.node("src").unwrap().status, NodeStatus::Cached);
    assert_eq!(end_value(&after), 7.0);
}

#[test]
fn an_entry_of_another_build_is_deleted_and_recomputed_not_a_failure_of_every_run() {
    let dir = tempfile::tempdir().unwrap();
    let first = run(dir.path(), 1 << 30);
    assert_eq!(end_value(&first), 7.0);
    let cache = DiskCache::open(&dir.path().join("cache")).unwrap();
    // `src`'s entry, rewritten as a build whose node names its output `level` would: the
    // checksum and the key hold, the output `mid` reads is not there.
    let k = key(&first, "src");
    let bytes = std::fs::read(cache.entry_path(&k)).unwrap();
    let e = entry::parse(bytes, &k).unwrap();
    let o = &e.outputs[0];
    let foreign = entry::encode(
        &k,
        &[entry::OutputRef {
            name: "level",
            hash: o.hash,
            byte_size: o.byte_size,
            blobs: &[],
            bytes: &e.bytes[o.range.clone()],
        }],
    );
    std::fs::write(cache.entry_path(&k), foreign).unwrap();
    // `mid` must be recomputed too, to need `src`'s value.
    std::fs::remove_file(cache.entry_path(&key(&first, "mid"))).unwrap();
    let second = run(dir.path(), 1 << 30);
    assert!(!second.failed(), "{:?}", second.nodes);
    assert_eq!(end_value(&second), 7.0);
    let src = second.node("src").unwrap();
    assert_eq!(src.status, NodeStatus::Computed);
    assert!(
        src.warnings
            .iter()
            .any(|w| w.contains("has no output `out`")),
        "{:?}",
        src.warnings
    );
    // The entry was replaced: the next run is all hits and says nothing.
    let third = run(dir.path(), 1 << 30);
    for n in &third.nodes {
        assert_eq!(n.status, NodeStatus::Cached, "{}", n.id);
        assert!(n.warnings.is_empty(), "{:?}", n.warnings);
    }
}
