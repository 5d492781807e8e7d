//! A job's key looked up in the caches: a finished result, or the work to do (a whole node,
//! a shard, an assembly of shards, a checked re-run), and the shard plan.

use std::time::Instant;

use super::engine::Engine;
use super::job::Job;
use super::node_key::shard_key;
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
        // A shardable node without its whole result: its shards, if shard runs planned them;
        // the first plan that is complete, whatever its count.
        let mut chosen = self.choose_plan(&key, &mut rep);
        rep.cache_from = None;
        if job.shard == ShardMode::Assemble && chosen.complete.is_none() {
            let msg = if chosen.incomplete.is_empty() {
                format!(
                    "--assemble: no shard of node `{}` (key {}) is in the cache; run `specgraph \
                     run GRAPH --shard I/N` for every I first",
                    node.id,
                    key.hex()
                )
            } else {
                // What is missing of each recorded plan (none is complete).
                let each: Vec<String> = chosen
                    .incomplete
                    .iter()
                    .map(|p| {
                        let missing = p.missing(&key);
                        format!(
                            "{} of {n} shards of node `{}` (key {}) are missing from the \
                             cache: shard {}; run `specgraph run GRAPH --shard I/{n}` for each",
                            missing.len(),
                            node.id,
                            key.hex(),
                            missing.join(", shard "),
                            n = p.count,
                        )
                    })
                    .collect();
                format!("--assemble: {}", each.join("; and "))
            };
            rep.key = Some(key);
            rep.ms = t0.elapsed().as_secs_f64() * 1e3;
            return Prepared::Done(Err(msg), Box::new(rep));
        }
        let superseded = chosen.superseded(&key);
        // A whole run uses a complete plan, else the one with the most shards cached (and
        // computes the rest), else renders whole.
        let plan = chosen.complete.take().or_else(|| {
            let best = (0..chosen.incomplete.len())
                .filter(|&i| chosen.incomplete[i].found() > 0)
                .max_by_key(|&i| (chosen.incomplete[i].found(), std::cmp::Reverse(i)))?;
            Some(chosen.incomplete.swap_remove(best))
        });
        let kind = match plan {
            None => Kind::Whole,
            Some(p) => Kind::Assemble(p.parts, superseded),
        };
        Prepared::Evaluate(Box::new(Work::new(job, key, kind, rep)))
    }
}
