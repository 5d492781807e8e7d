//! What a run is asked to do: its options, the shard mode, the observer of its progress, and
//! why a run cannot start.

use super::report::NodeReport;
use crate::node::Shard;

/// How a run is carried out.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Node ids to produce; empty = every sink (or every leaf when the graph has no sink).
    pub targets: Vec<String>,
    /// Worker threads (`-j`); `None` = one per core.
    pub threads: Option<usize>,
    /// Gaffer's checked cache mode: recompute every cache hit and compare content hashes, to
    /// catch a node whose key misses one of its real inputs.
    pub checked: bool,
    /// Sharded Step A: a whole run, one shard only, or an assembly of cached shards.
    pub shard: ShardMode,
}

/// How a run treats shardable nodes ([`crate::node::NodeInstance::max_shards`]).
///
/// Shard `I/N` of a node with key `k` is cached under `k.derive("shard", [I, N])`, and every
/// shard run also records `N` under `k.derive("shard-plan")`, so an assembly finds them. The
/// assembled result is the node's whole result, cached under `k` itself; once it is stored in
/// a persistent store, the shards and the plan are removed from that store, so Step A is held
/// once. A shard run that misses its shard looks for `k` too (an assembly stores `k` before it
/// removes the shards): after an assembly, a re-run shard is a cache hit of the whole result.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ShardMode {
    /// Reuse the whole result or a plan's cached shards (computing the missing ones), else
    /// evaluate whole: the same bytes either way.
    #[default]
    Whole,
    /// Run only what the shardable nodes need and compute (or find) this one shard of each;
    /// no sink runs.
    Only(Shard),
    /// Assemble every shardable node from its cached shards, computing none; run the rest.
    Assemble,
}

/// Observer of a run, for progress bars and watch mode.
pub trait RunObserver: Sync {
    fn started(&self, _total: usize) {}
    fn node_finished(&self, _report: &NodeReport) {}
}

/// No-op observer.
pub struct Quiet;

impl RunObserver for Quiet {}

/// Errors that stop a run before any node runs.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("unknown target node `{0}`")]
    UnknownTarget(String),
    #[error("cannot start {0} worker threads: {1}")]
    Threads(usize, String),
    #[error(
        "--shard: no node the run needs can be sharded (only `nband_trace` can, and not with a \
         `time_budget_s`: its pass count depends on the clock)"
    )]
    NothingToShard,
    #[error("--shard {shard}: node `{node}` splits into at most {max} shards")]
    TooManyShards {
        shard: Shard,
        node: String,
        max: usize,
    },
}
