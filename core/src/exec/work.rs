//! Evaluating a node: the whole node, one shard, an assembly of shards, or a checked re-run
//! of a cache hit, a panic caught as the node's error.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;
use std::time::Instant;

use crate::cache::{Key, NodeResult, Output};
use crate::files::digest;
use crate::node::{EvalContext, Inputs, Outputs, Shard};

use super::engine::Engine;
use super::job::{Finished, Job};
use super::node_key::{shard_key, NodeRef};
use super::report::{NodeReport, NodeStatus};

pub(super) enum Prepared {
    Done(Result<Arc<NodeResult>, String>, Box<NodeReport>),
    Evaluate(Box<Work>),
}

/// A node evaluation to run on the pool.
pub(super) struct Work {
    pub(super) job: Job,
    pub(super) key: Key,
    pub(super) kind: Kind,
    pub(super) report: NodeReport,
}

pub(super) enum Kind {
    Whole,
    /// Checked mode: the cached result this evaluation must reproduce.
    Check(Arc<NodeResult>),
    /// One shard, cached under its own key; the node's key, for the shard plan.
    Shard(Shard, Key),
    /// The whole result from shards 0..n: the cached ones given, the missing ones computed;
    /// what the stored result supersedes (every recorded plan's shards, and the plans).
    Assemble(Vec<Option<Arc<NodeResult>>>, Vec<Key>),
}

impl Work {
    pub(super) fn new(job: Job, key: Key, kind: Kind, report: NodeReport) -> Work {
        Work {
            job,
            key,
            kind,
            report,
        }
    }

    pub(super) fn evaluate(self, engine: &Engine) -> Finished {
        let Work {
            job,
            key,
            kind,
            mut report,
        } = self;
        let t0 = Instant::now();
        let node = &job.graph_node;
        let ctx = EvalContext::new(&node.id, node.grid, &node.base_dir, job.cancel.clone());
        let mut inputs = Inputs::new();
        let mut bad_input = None;
        let mut undecodable = Vec::new();
        for (port, index, out, from) in &job.inputs {
            if let Some(o) = out {
                // Lazy decoding: a cached input is decoded here, by the node that needs it.
                match o.value() {
                    Ok(v) if index.is_some() => inputs.push(port.clone(), v.clone()),
                    Ok(v) => inputs.insert(port.clone(), v.clone()),
                    Err(e) => {
                        undecodable.push(*from);
                        bad_input = Some(format!("input `{port}`: {e}"))
                    }
                }
            }
        }
        let evaluated = match bad_input {
            Some(e) => Ok(Err(e)),
            None => catch_unwind(AssertUnwindSafe(|| match &kind {
                Kind::Whole | Kind::Check(_) => into_result(node.instance.evaluate(&ctx, &inputs)),
                Kind::Shard(shard, _) => {
                    into_result(node.instance.evaluate_shard(&ctx, &inputs, *shard))
                }
                Kind::Assemble(parts, _) => {
                    assemble(engine, &key, node, &ctx, &inputs, parts).map(|(r, note)| {
                        report.notes.push(note);
                        r
                    })
                }
            })),
        };
        report.warnings.extend(ctx.take_warnings());
        report.notes.extend(ctx.take_notes());
        let result = match evaluated {
            Err(panic) => Err(format!("panicked: {}", panic_message(&panic))),
            Ok(r) => r,
        };
        report.ms = t0.elapsed().as_secs_f64() * 1e3;
        report.key = Some(key);
        if result.is_ok() {
            // The key holds the files as they were before the node read them. One that
            // changed since (an editor saving during a render) may have been read either way:
            // the result is used by this run but never cached under a key it does not match.
            let changed: Vec<String> = job
                .files
                .iter()
                .filter(|(p, d)| digest(p) != *d)
                .map(|(p, _)| p.display().to_string())
                .collect();
            if !changed.is_empty() {
                report.cacheable = false;
                report.warnings.push(format!(
                    "{} changed while the node ran: its result is not cached; run again",
                    changed.join(", ")
                ));
            }
        }
        let mut superseded = Vec::new();
        let result = match (result, kind) {
            (Ok(fresh), Kind::Check(cached)) => {
                let same = fresh.outputs.len() == cached.outputs.len()
                    && fresh
                        .outputs
                        .iter()
                        .all(|(p, o)| cached.outputs.get(p).is_some_and(|c| c.hash == o.hash));
                report.status = NodeStatus::Cached;
                if !same {
                    report.warnings.push(
                        "checked cache: recomputing this cache hit gave different output; its \
                         cache key misses one of its real inputs"
                            .into(),
                    );
                    report.status = NodeStatus::Computed;
                }
                Ok(fresh)
            }
            (Ok(fresh), Kind::Shard(shard, node_key)) => {
                report.status = NodeStatus::Computed;
                // The plan before the shard itself (stored by the caller): an assembly that
                // finds the shard also finds its count. Without it the shard run failed: its
                // job ending well would start an assembly (Slurm's afterok) that cannot.
                let mut w = Vec::new();
                if engine.write_plan(&node_key, shard.count, &mut w) {
                    report.warnings.extend(w);
                    Ok(fresh)
                } else {
                    Err(unstored(shard, &w))
                }
            }
            (Ok(fresh), Kind::Assemble(_, replaced)) => {
                report.status = NodeStatus::Computed;
                superseded = replaced;
                Ok(fresh)
            }
            (Ok(fresh), _) => {
                report.status = NodeStatus::Computed;
                Ok(fresh)
            }
            (Err(e), _) => Err(e),
        };
        Finished {
            index: job.index,
            result,
            report,
            undecodable,
            superseded,
        }
    }
}

/// Why a shard run failed although its shard was computed: the cache did not take it (or its
/// plan), so an assembly would not find it.
pub(super) fn unstored(shard: Shard, warnings: &[String]) -> String {
    let why = match warnings {
        [] => "the cache refused it".to_string(),
        w => w.join("; "),
    };
    format!(
        "shard {shard} was computed but could not be stored in the cache, so an assembly would \
         not find it: {why}"
    )
}

/// A node's outputs as a result: each value encoded once (cache encoding) for its content hash.
pub(super) fn into_result(
    evaluated: Result<Outputs, crate::node::NodeError>,
) -> Result<Arc<NodeResult>, String> {
    let outputs = evaluated.map_err(|e| e.to_string())?;
    let mut r = NodeResult::default();
    for (port, value) in outputs.map {
        // The cache encoding, once: its hash is the content hash, and it is kept for the
        // entry. A large pixel buffer is hashed once per process (cache::blob), so a Step B
        // node that shares its input's pixels costs its pending map here, not a copy.
        let out = Output::of(Arc::new(value))
            .map_err(|e| format!("output `{port}` cannot be encoded: {e}"))?;
        r.outputs.insert(port, out);
    }
    Ok(Arc::new(r))
}

/// Assemble a shardable node's whole result from its shards, computing the missing ones (each
/// written to the persistent stores as it is done, so an interrupted run keeps its progress;
/// removed with the others once the whole result is stored); the note says how many came
/// from where.
pub(super) fn assemble(
    engine: &Engine,
    key: &Key,
    node: &NodeRef,
    ctx: &EvalContext,
    inputs: &Inputs,
    parts: &[Option<Arc<NodeResult>>],
) -> Result<(Arc<NodeResult>, String), String> {
    let count = parts.len();
    let mut computed = 0;
    let mut outputs = Vec::with_capacity(count);
    for (index, part) in parts.iter().enumerate() {
        let part = match part {
            Some(p) => p.clone(),
            None => {
                let shard = Shard { index, count };
                let r = into_result(node.instance.evaluate_shard(ctx, inputs, shard))?;
                let mut w = Vec::new();
                engine.persist(&shard_key(key, shard), &r, &[], &mut w, &mut Vec::new());
                for w in w {
                    ctx.warn(w);
                }
                computed += 1;
                r
            }
        };
        let mut o = Outputs::default();
        for (port, out) in &part.outputs {
            let v = out
                .value()
                .map_err(|e| format!("shard {index}/{count}, output `{port}`: {e}"))?;
            o.map.insert(port.clone(), v.as_ref().clone());
        }
        outputs.push(o);
    }
    let r = into_result(node.instance.assemble(outputs))?;
    Ok((
        r,
        format!(
            "assembled from {count} shards: {} from the cache, {computed} computed",
            count - computed
        ),
    ))
}

pub(super) fn panic_message(p: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}
