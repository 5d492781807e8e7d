//! What a pool job carries to its evaluation and back to the scheduler.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use crate::cache::{Key, NodeResult};
use crate::files::FileDigest;

use super::node_key::{JobInput, NodeRef};
use super::options::ShardMode;
use super::report::NodeReport;

/// What a job tells the scheduler.
pub(super) enum Msg {
    Finished(Box<Finished>),
    /// Node `i`'s result went to the persistent stores; the warnings and notes of writing it,
    /// and whether every store took it.
    Stored(usize, Vec<String>, Vec<String>, bool),
}

pub(super) struct Job {
    pub(super) index: usize,
    pub(super) graph_node: NodeRef,
    pub(super) inputs: Vec<JobInput>,
    pub(super) checked: bool,
    pub(super) shard: ShardMode,
    pub(super) cancel: Arc<AtomicBool>,
    /// The declared files and the digests the key was made of.
    pub(super) files: Vec<(PathBuf, FileDigest)>,
    /// The output ports this run's dependents read: a cache hit without one of them (an entry
    /// of another build, checksum intact) is no hit.
    pub(super) consumed: Vec<String>,
}

/// A job's outcome, sent back to the coordinating thread.
pub(super) struct Finished {
    pub(super) index: usize,
    pub(super) result: Result<Arc<NodeResult>, String>,
    pub(super) report: NodeReport,
    /// Inputs (node indices) whose cached values did not decode: recomputed, then this node.
    pub(super) undecodable: Vec<usize>,
    /// Cache entries the result replaces (an assembly's shards and plan): removed once the
    /// result is stored.
    pub(super) superseded: Vec<Key>,
}
