//! A job's key looked up in the caches: a finished result, or the work to do (a whole node,
//! a shard, an assembly of shards, a checked re-run), and the shard plan.

use std::sync::Arc;
use std::time::Instant;

use crate::cache::{Key, NodeResult, Output};
use crate::node::Shard;
use crate::value::{Cell, Table, Value};

use super::engine::Engine;
use super::job::Job;
use super::node_key::{plan_key, shard_key};
use super::options::ShardMode;
use super::report::{NodeReport, NodeStatus};
use super::work::{Kind, Prepared, Work};

impl Engine {
    /// Look a job up in the caches; hand back either a finished result or the work to do.
    pub(super) fn prepare(&self, mut job: Job) -> Prepared {
        let t0 = Instant::now();
        let (key, files) = job.graph_node.key(&job.inputs);
        job.files = files;
        let node = &job.graph_node;
        let mut rep = NodeReport::blank(&node.id, &node.type_name);
        let shardable = node.instance.max_shards().is_some();
        if let (ShardMode::Only(shard), true) = (job.shard, shardable) {
            let skey = shard_key(&key, shard);
            rep.notes
                .push(format!("shard {shard} (key {})", skey.hex()));
            if let Some(hit) = self.lookup(&skey, &mut rep) {
                rep.status = NodeStatus::Cached;
                rep.key = Some(skey);
                rep.ms = t0.elapsed().as_secs_f64() * 1e3;
                return Prepared::Done(Ok(hit), Box::new(rep));
            }
            // The shard is gone once an assembly stored the whole result (which it does
            // before removing the shards, so a shard found missing here means the whole is
            // already there): nothing to render. Nothing downstream runs in a shard run, so
            // the whole result stands in for the shard.
            if let Some(hit) = self.lookup(&key, &mut rep) {
                rep.notes.push(format!(
                    "the whole result (key {}) is cached: shard {shard} is not needed",
                    key.hex()
                ));
                rep.status = NodeStatus::Cached;
                rep.key = Some(key);
                rep.ms = t0.elapsed().as_secs_f64() * 1e3;
                return Prepared::Done(Ok(hit), Box::new(rep));
            }
            return Prepared::Evaluate(Box::new(Work::new(
                job,
                skey,
                Kind::Shard(shard, key),
                rep,
            )));
        }
        if let Some(hit) = self.lookup(&key, &mut rep) {
            let missing = job.consumed.iter().find(|p| !hit.outputs.contains_key(*p));
            let usable = match missing {
                Some(p) => Err(format!("has no output `{p}`")),
                None => node.sink_is_intact(&hit),
            };
            match usable {
                Ok(true) => {
                    if job.checked {
                        return Prepared::Evaluate(Box::new(Work::new(
                            job,
                            key,
                            Kind::Check(hit),
                            rep,
                        )));
                    }
                    rep.status = NodeStatus::Cached;
                    // The key of a hit, so a value of it that turns out not to decode can be
                    // deleted from the caches and recomputed (see `run`).
                    rep.key = Some(key);
                    rep.ms = t0.elapsed().as_secs_f64() * 1e3;
                    return Prepared::Done(Ok(hit), Box::new(rep));
                }
                Ok(false) => rep
                    .notes
                    .push("output file is missing or changed on disk: rewritten".into()),
                // Checksum intact but not a result of this build (another build shares the
                // folder or bucket): deleted, so the recomputed result is stored in its place
                // (a store keeps the first entry of a key), instead of failing every run.
                Err(why) => {
                    self.memory.remove(&key);
                    self.layers.remove(&key, &mut rep.warnings);
                    rep.warnings.push(format!(
                        "cache entry of key {} {why} (written by another build?); deleted and \
                         recomputed",
                        key.hex()
                    ));
                }
            }
            rep.cache_from = None;
        }
        if !shardable {
            return Prepared::Evaluate(Box::new(Work::new(job, key, Kind::Whole, rep)));
        }
        // A shardable node without its whole result: its shards, if a shard run planned them.
        let count = self.plan(&key, &mut rep);
        let parts: Vec<Option<Arc<NodeResult>>> = match count {
            Some(n) => (0..n)
                .map(|index| {
                    self.lookup_part(&shard_key(&key, Shard { index, count: n }), &mut rep)
                })
                .collect(),
            None => Vec::new(),
        };
        rep.cache_from = None;
        if job.shard == ShardMode::Assemble {
            let missing: Vec<String> = parts
                .iter()
                .enumerate()
                .filter(|(_, p)| p.is_none())
                .map(|(index, _)| {
                    let shard = Shard {
                        index,
                        count: parts.len(),
                    };
                    format!("{shard} (key {})", shard_key(&key, shard).hex())
                })
                .collect();
            let msg = match count {
                None => Some(format!(
                    "--assemble: no shard of node `{}` (key {}) is in the cache; run `specgraph \
                     run GRAPH --shard I/N` for every I first",
                    node.id,
                    key.hex()
                )),
                Some(n) if !missing.is_empty() => Some(format!(
                    "--assemble: {} of {n} shards of node `{}` (key {}) are missing from the \
                     cache: shard {}; run `specgraph run GRAPH --shard I/{n}` for each",
                    missing.len(),
                    node.id,
                    key.hex(),
                    missing.join(", shard ")
                )),
                Some(_) => None,
            };
            if let Some(msg) = msg {
                rep.key = Some(key);
                rep.ms = t0.elapsed().as_secs_f64() * 1e3;
                return Prepared::Done(Err(msg), Box::new(rep));
            }
        }
        let kind = if parts.is_empty() {
            Kind::Whole
        } else {
            Kind::Assemble(parts)
        };
        Prepared::Evaluate(Box::new(Work::new(job, key, kind, rep)))
    }

    /// The shard count a shard run recorded for `key`.
    pub(super) fn plan(&self, key: &Key, rep: &mut NodeReport) -> Option<usize> {
        let r = self.lookup(&plan_key(key), rep)?;
        let v = r.outputs.get("shards")?.value().ok()?;
        match v.as_ref() {
            Value::Table(t) => match t.rows.first()?.first()? {
                Cell::Num(n) if *n >= 1.0 && n.fract() == 0.0 => Some(*n as usize),
                _ => None,
            },
            _ => None,
        }
    }

    /// Record that `key`'s node was split into `count` shards.
    pub(super) fn write_plan(&self, key: &Key, count: usize, warnings: &mut Vec<String>) {
        let v = Value::Table(Table {
            columns: vec!["shards".into()],
            rows: vec![vec![Cell::Num(count as f64)]],
        });
        match Output::of(Arc::new(v)) {
            Ok(out) => {
                let mut r = NodeResult::default();
                r.outputs.insert("shards".into(), out);
                self.put(&plan_key(key), Arc::new(r), warnings);
            }
            Err(e) => warnings.push(format!("could not encode the shard plan: {e}")),
        }
    }
}
