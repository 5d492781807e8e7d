//! Sharded runs through the scheduler and its persistent stores (issue 21): after an assembly
//! Step A is held once. The stores are in memory here, two "machines" each with its own local
//! store in front of one shared "bucket", as tests/cluster.rs runs them on disk and S3; the
//! node is a tiny shardable one defined here, so these tests depend only on core.

use std::collections::HashMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde::{Deserialize, Serialize};
use specgraph_core::cache::blob::BlobRef;
use specgraph_core::cache::{CacheError, CacheStats, Cleared, Hash, Key, Layers, Store};
use specgraph_core::exec::{Engine, NodeStatus, Quiet, RunOptions, RunReport, ShardMode};
use specgraph_core::graph::{load_str, Graph};
use specgraph_core::{
    Cell, EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Registry, Shard,
    Table, Value,
};

/// `rows` numbered rows; shard I/N holds rows I, I+N, … (as `nband_trace` interleaves its
/// tile rows), and `assemble` puts them back in order.
#[derive(Serialize, Deserialize, Default, Clone)]
#[serde(default, deny_unknown_fields)]
struct Rows {
    rows: usize,
}

impl Rows {
    fn table(&self, rows: impl Iterator<Item = usize>) -> Outputs {
        Outputs::one(
            "out",
            Value::Table(Table {
                columns: vec!["row".into()],
                rows: rows.map(|r| vec![Cell::Num(r as f64)]).collect(),
            }),
        )
    }
}

impl Node for Rows {
    const TYPE: &'static str = "rows";
    const VERSION: u32 = 1;
    const DOC: &'static str = "Test shardable node.";
    fn inputs() -> Vec<PortSpec> {
        Vec::new()
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output("out", PortType::Table, "the rows")]
    }
    fn evaluate(&self, _: &EvalContext, _: &Inputs) -> Result<Outputs, NodeError> {
        Ok(self.table(0..self.rows))
    }
    fn max_shards(&self) -> Option<usize> {
        Some(self.rows)
    }
    fn evaluate_shard(
        &self,
        _: &EvalContext,
        _: &Inputs,
        shard: Shard,
    ) -> Result<Outputs, NodeError> {
        Ok(self.table((shard.index..self.rows).step_by(shard.count)))
    }
    fn assemble(&self, parts: Vec<Outputs>) -> Result<Outputs, NodeError> {
        let n = parts.len();
        let mut rows = vec![None; self.rows];
        for (i, p) in parts.iter().enumerate() {
            let Some(Value::Table(t)) = p.map.get("out") else {
                return Err(NodeError::invalid("no table"));
            };
            for (r, row) in (i..self.rows).step_by(n).zip(&t.rows) {
                rows[r] = Some(row.clone());
            }
        }
        let rows: Option<Vec<_>> = rows.into_iter().collect();
        let rows = rows.ok_or_else(|| NodeError::invalid("a row is missing"))?;
        Ok(Outputs::one(
            "out",
            Value::Table(Table {
                columns: vec!["row".into()],
                rows,
            }),
        ))
    }
}

/// An in-memory store, shareable between engines like a bucket between machines; it can be
/// told to refuse writes (a full disk, a revoked credential).
#[derive(Clone, Default)]
struct MemStore {
    map: Arc<Mutex<HashMap<Key, Vec<u8>>>>,
    blobs: Arc<Mutex<HashMap<Hash, Vec<u8>>>>,
    refuse_puts: Arc<AtomicBool>,
}

impl MemStore {
    fn keys(&self) -> Vec<Key> {
        let mut k: Vec<Key> = self.map.lock().unwrap().keys().copied().collect();
        k.sort();
        k
    }
}

impl Store for MemStore {
    fn location(&self) -> String {
        "memory".into()
    }
    fn location_of(&self, key: &Key) -> String {
        format!("memory/{}", key.hex())
    }
    fn get(&self, key: &Key) -> Result<Option<Vec<u8>>, CacheError> {
        Ok(self.map.lock().unwrap().get(key).cloned())
    }
    fn put(&self, key: &Key, entry: &[u8], _blobs: &[BlobRef]) -> Result<(), CacheError> {
        if self.refuse_puts.load(Ordering::SeqCst) {
            return Err(CacheError::Remote {
                location: self.location(),
                reason: "writes refused".into(),
            });
        }
        self.map
            .lock()
            .unwrap()
            .entry(*key)
            .or_insert_with(|| entry.to_vec());
        Ok(())
    }
    fn remove(&self, key: &Key) -> Result<(), CacheError> {
        self.map.lock().unwrap().remove(key);
        Ok(())
    }
    fn stats(&self) -> Result<CacheStats, CacheError> {
        let m = self.map.lock().unwrap();
        Ok(CacheStats {
            entries: m.len() as u64,
            bytes: m.values().map(|v| v.len() as u64).sum(),
            ..CacheStats::default()
        })
    }
    fn clear(&self, _: Option<Duration>) -> Result<Cleared, CacheError> {
        let mut m = self.map.lock().unwrap();
        let mut b = self.blobs.lock().unwrap();
        let out = Cleared {
            entries: m.len() as u64,
            blobs: b.len() as u64,
            bytes: m.values().chain(b.values()).map(|v| v.len() as u64).sum(),
            ..Cleared::default()
        };
        m.clear();
        b.clear();
        Ok(out)
    }
    fn blob_location(&self, hash: &Hash) -> String {
        format!("memory/blobs/{}", hash.hex())
    }
    fn get_blob(&self, hash: &Hash, out: &mut [u8]) -> Result<bool, CacheError> {
        match self.blobs.lock().unwrap().get(hash) {
            Some(b) if b.len() == out.len() => {
                out.copy_from_slice(b);
                Ok(true)
            }
            Some(_) => Err(CacheError::Corrupt {
                location: self.blob_location(hash),
                reason: "blob of another length".into(),
            }),
            None => Ok(false),
        }
    }
    fn put_blob(&self, hash: &Hash, bytes: &[u8]) -> Result<(), CacheError> {
        if self.refuse_puts.load(Ordering::SeqCst) {
            return Err(CacheError::Remote {
                location: self.location(),
                reason: "writes refused".into(),
            });
        }
        self.blobs
            .lock()
            .unwrap()
            .entry(*hash)
            .or_insert_with(|| bytes.to_vec());
        Ok(())
    }
    fn touch_blob(&self, hash: &Hash) -> Result<bool, CacheError> {
        Ok(self.blobs.lock().unwrap().contains_key(hash))
    }
    fn remove_blob(&self, hash: &Hash) -> Result<(), CacheError> {
        self.blobs.lock().unwrap().remove(hash);
        Ok(())
    }
}

fn graph() -> Graph {
    let mut reg = Registry::new();
    reg.register::<Rows>().unwrap();
    let text =
        "(\n    nodes: [\n        (id: \"r\", type: \"rows\", params: (rows: 7)),\n    ],\n)\n";
    load_str(text, Path::new("<test>"), &reg, &[]).unwrap()
}

/// A machine: its own local store in front of the shared bucket.
fn machine(bucket: &MemStore) -> (Engine, MemStore) {
    let local = MemStore::default();
    let layers = Layers::new(vec![Box::new(local.clone()), Box::new(bucket.clone())]);
    (Engine::with_layers(layers), local)
}

fn run(engine: &Engine, mode: ShardMode) -> RunReport {
    let opts = RunOptions {
        shard: mode,
        ..RunOptions::default()
    };
    engine.run(&graph(), &opts, &Quiet).unwrap()
}

fn only(index: usize, count: usize) -> ShardMode {
    ShardMode::Only(Shard { index, count })
}

/// The node's one report.
fn report(r: &RunReport) -> &specgraph_core::exec::NodeReport {
    &r.nodes[0]
}

/// The content hash of the node's output in a run.
fn out_hash(r: &RunReport) -> Hash {
    r.results["r"].outputs["out"].hash
}

/// The content hash of the unsharded result, computed without any cache.
fn whole_hash() -> Hash {
    out_hash(&run(&Engine::new(None), ShardMode::Whole))
}

#[test]
fn an_assembly_replaces_the_shards_and_a_rerun_shard_finds_the_whole() {
    let bucket = MemStore::default();
    let (a, a_local) = machine(&bucket);
    let (b, _) = machine(&bucket);
    run(&a, only(0, 3));
    run(&b, only(1, 3));
    run(&b, only(2, 3));
    // Three shards and the plan.
    assert_eq!(bucket.keys().len(), 4);

    let (c, c_local) = machine(&bucket);
    let r = run(&c, ShardMode::Assemble);
    assert_eq!(report(&r).status, NodeStatus::Computed);
    assert_eq!(out_hash(&r), whole_hash());
    let key = report(&r).key.unwrap();
    // Only the whole result is left, in the bucket and in the assembling machine's store.
    assert_eq!(bucket.keys(), vec![key]);
    assert_eq!(c_local.keys(), vec![key]);
    // A machine's own store is not the others' to clean: a's keeps its shard and plan.
    assert_eq!(a_local.keys().len(), 2);

    // Assembling again finds the whole result.
    let (d, _) = machine(&bucket);
    let r = run(&d, ShardMode::Assemble);
    assert_eq!(report(&r).status, NodeStatus::Cached);
    assert_eq!(out_hash(&r), whole_hash());
    // A shard re-run on a machine without that shard is a hit of the whole result: nothing is
    // rendered and no shard is written back.
    let (e, e_local) = machine(&bucket);
    let r = run(&e, only(1, 3));
    assert_eq!(report(&r).status, NodeStatus::Cached);
    assert_eq!(report(&r).key, Some(key));
    assert_eq!(bucket.keys(), vec![key]);
    assert_eq!(e_local.keys(), vec![key]);
}

#[test]
fn a_plain_run_over_some_shards_keeps_only_the_whole_result() {
    let bucket = MemStore::default();
    let (a, _) = machine(&bucket);
    run(&a, only(1, 2));
    let (b, b_local) = machine(&bucket);
    let r = run(&b, ShardMode::Whole);
    assert!(
        report(&r)
            .notes
            .iter()
            .any(|n| n.contains("assembled from 2 shards: 1 from the cache, 1 computed")),
        "{:?}",
        report(&r).notes
    );
    assert_eq!(out_hash(&r), whole_hash());
    let key = report(&r).key.unwrap();
    // The computed shard was written and, like the cached one, removed once the whole was in.
    assert_eq!(bucket.keys(), vec![key]);
    assert_eq!(b_local.keys(), vec![key]);
}

#[test]
fn a_store_that_refuses_the_whole_result_keeps_its_shards() {
    let bucket = MemStore::default();
    let (a, _) = machine(&bucket);
    run(&a, only(0, 2));
    run(&a, only(1, 2));
    let shards = bucket.keys();
    assert_eq!(shards.len(), 3);
    bucket.refuse_puts.store(true, Ordering::SeqCst);
    let (c, c_local) = machine(&bucket);
    let r = run(&c, ShardMode::Assemble);
    assert_eq!(report(&r).status, NodeStatus::Computed);
    let key = report(&r).key.unwrap();
    assert!(
        report(&r)
            .warnings
            .iter()
            .any(|w| w.contains("could not write the cache")),
        "{:?}",
        report(&r).warnings
    );
    // The bucket did not take the whole result, so it keeps what another machine needs to
    // assemble; the local store took it and drops its copies of the shards.
    assert_eq!(bucket.keys(), shards);
    assert_eq!(c_local.keys(), vec![key]);
    bucket.refuse_puts.store(false, Ordering::SeqCst);
    let (d, _) = machine(&bucket);
    let r = run(&d, ShardMode::Assemble);
    assert_eq!(out_hash(&r), whole_hash());
    assert_eq!(bucket.keys(), vec![key]);
}
