//! The scheduler (design.md §3.2): run the ancestors of the requested targets, independent
//! branches in parallel, each node through the caches.
//!
//! The calling thread coordinates; node evaluations are spawned onto a rayon pool of `-j`
//! threads, where nodes parallelise internally on the same pool. A failed node fails only its
//! dependents: independent branches finish and their results are cached.
//!
//! **Architecture Invariant:** the scheduler does no file I/O except the cache and the hashing
//! of the files nodes declare. Results never depend on scheduling order or thread count.

pub mod report;

use std::collections::{BTreeMap, VecDeque};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::mpsc;
use std::sync::Arc;
use std::time::Instant;

use crate::cache::disk::{CacheError, DiskCache};
use crate::cache::{encode, Hash, Key, MemoryCache, NodeResult, Output};
use crate::graph::Graph;
use crate::node::{resolve_path, EvalContext, Inputs, NodeOrigin};
use crate::value::Value;

pub use report::{NodeReport, NodeStatus, RunReport};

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
}

/// The engine: caches that outlive one run (watch mode, sweeps).
pub struct Engine {
    memory: MemoryCache,
    disk: Option<DiskCache>,
}

impl Engine {
    pub fn new(disk: Option<DiskCache>) -> Self {
        Engine {
            memory: MemoryCache::default(),
            disk,
        }
    }

    pub fn disk(&self) -> Option<&DiskCache> {
        self.disk.as_ref()
    }

    /// Run `graph` for `opts.targets`.
    pub fn run(
        &self,
        graph: &Graph,
        opts: &RunOptions,
        observer: &dyn RunObserver,
    ) -> Result<RunReport, RunError> {
        let t0 = Instant::now();
        let needed = needed_nodes(graph, &opts.targets)?;
        let threads = opts.threads.unwrap_or(0);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("specgraph-{i}"))
            .build()
            .map_err(|e| RunError::Threads(threads, e.to_string()))?;
        observer.started(needed.iter().filter(|&&n| n).count());

        let n = graph.nodes.len();
        let mut dependents: Vec<Vec<usize>> = vec![Vec::new(); n];
        let mut waiting: Vec<usize> = vec![0; n];
        for (i, node) in graph.nodes.iter().enumerate() {
            if !needed[i] {
                continue;
            }
            for e in &node.inputs {
                dependents[e.from].push(i);
                waiting[i] += 1;
            }
        }
        let mut results: Vec<Option<Arc<NodeResult>>> = vec![None; n];
        let mut reports: Vec<Option<NodeReport>> = vec![None; n];
        let mut ready: VecDeque<usize> = (0..n).filter(|&i| needed[i] && waiting[i] == 0).collect();
        let mut in_flight = 0usize;
        let (tx, rx) = mpsc::channel::<(usize, Result<Arc<NodeResult>, String>, NodeReport)>();
        let cancel = Arc::new(AtomicBool::new(false));

        // `in_place_scope` runs this coordinating closure on the calling thread (not a pool
        // worker), so blocking on the channel never starves the pool, even with `-j 1`.
        pool.in_place_scope(|scope| loop {
            while let Some(i) = ready.pop_front() {
                let node = &graph.nodes[i];
                // A node whose input failed is skipped, and so are its dependents.
                let failed_input = node.inputs.iter().find_map(|e| {
                    reports[e.from].as_ref().and_then(|r| match &r.status {
                        NodeStatus::Failed(_) | NodeStatus::Skipped(_) => {
                            Some(graph.nodes[e.from].id.clone())
                        }
                        _ => None,
                    })
                });
                if let Some(dep) = failed_input {
                    let rep = NodeReport::new(
                        node,
                        NodeStatus::Skipped(format!("input node `{dep}` failed")),
                    );
                    observer.node_finished(&rep);
                    reports[i] = Some(rep);
                    for &d in &dependents[i] {
                        waiting[d] -= 1;
                        if waiting[d] == 0 {
                            ready.push_back(d);
                        }
                    }
                    continue;
                }
                let inputs = node
                    .inputs
                    .iter()
                    .map(|e| {
                        let out = results[e.from]
                            .as_ref()
                            .and_then(|r| r.outputs.get(&e.from_port).cloned());
                        (e.port.clone(), e.index, out)
                    })
                    .collect();
                let job = Job {
                    index: i,
                    graph_node: NodeRef::new(graph, i),
                    inputs,
                    checked: opts.checked,
                    cancel: cancel.clone(),
                };
                let tx = tx.clone();
                in_flight += 1;
                scope.spawn(move |_| {
                    let out = match self.prepare(job) {
                        Prepared::Done(res, rep) => (i, res, rep),
                        Prepared::Evaluate(work) => work.evaluate(),
                    };
                    let _ = tx.send(out);
                });
            }
            if in_flight == 0 {
                break;
            }
            let Ok((i, res, mut rep)) = rx.recv() else {
                break;
            };
            in_flight -= 1;
            match res {
                Ok(r) => {
                    self.store(&r, &mut rep);
                    rep.bytes = r.bytes();
                    results[i] = Some(r);
                }
                Err(msg) => rep.status = NodeStatus::Failed(msg),
            }
            observer.node_finished(&rep);
            reports[i] = Some(rep);
            for &d in &dependents[i] {
                waiting[d] -= 1;
                if waiting[d] == 0 {
                    ready.push_back(d);
                }
            }
        });

        let mut out = RunReport {
            graph: graph.path.clone(),
            total_ms: 0.0,
            nodes: Vec::new(),
            results: BTreeMap::new(),
        };
        for i in 0..n {
            if let Some(r) = reports[i].take() {
                out.nodes.push(r);
            }
            if let Some(res) = results[i].take() {
                out.results.insert(graph.nodes[i].id.clone(), res);
            }
        }
        out.total_ms = t0.elapsed().as_secs_f64() * 1e3;
        Ok(out)
    }

    /// Look a job up in the caches; hand back either a finished result or the work to do.
    fn prepare(&self, job: Job) -> Prepared {
        let node = &job.graph_node;
        let mut rep = NodeReport::blank(&node.id, &node.type_name);
        let t0 = Instant::now();
        let key = node.key(&job.inputs);
        if let Some(hit) = self.memory.get(&key) {
            if node.sink_is_intact(&hit) {
                if job.checked {
                    return Prepared::Evaluate(Box::new(Work::checked(job, key, hit, rep)));
                }
                rep.status = NodeStatus::Cached;
                rep.ms = t0.elapsed().as_secs_f64() * 1e3;
                return Prepared::Done(Ok(hit), rep);
            }
            rep.notes
                .push("output file is missing or changed on disk: rewritten".into());
        } else if let Some(disk) = &self.disk {
            match disk.get(&key) {
                Ok(Some(stored)) => match decode_stored(stored) {
                    Ok(hit) => {
                        let hit = Arc::new(hit);
                        if node.sink_is_intact(&hit) {
                            self.memory.put(key, hit.clone());
                            if job.checked {
                                return Prepared::Evaluate(Box::new(Work::checked(
                                    job, key, hit, rep,
                                )));
                            }
                            rep.status = NodeStatus::Cached;
                            rep.ms = t0.elapsed().as_secs_f64() * 1e3;
                            return Prepared::Done(Ok(hit), rep);
                        }
                        rep.notes
                            .push("output file is missing or changed on disk: rewritten".into());
                    }
                    Err(reason) => {
                        rep.warnings.push(format!(
                            "cache entry {} cannot be decoded ({reason}); deleted and recomputed",
                            disk.entry_path(&key).display()
                        ));
                        disk.remove(&key);
                    }
                },
                Ok(None) => {}
                Err(e @ CacheError::Corrupt { .. }) => {
                    rep.warnings.push(format!("{e}; deleted and recomputed"));
                    disk.remove(&key);
                }
                Err(e) => rep.warnings.push(format!("{e}; recomputing")),
            }
        }
        Prepared::Evaluate(Box::new(Work {
            job,
            key,
            check_against: None,
            report: rep,
        }))
    }

    /// Put a freshly computed result into the caches.
    fn store(&self, r: &Arc<NodeResult>, rep: &mut NodeReport) {
        let Some(key) = rep.key else { return };
        if rep.status != NodeStatus::Computed {
            return;
        }
        self.memory.put(key, r.clone());
        if let Some(disk) = &self.disk {
            let encoded: Result<Vec<(String, Hash, Vec<u8>)>, String> = r
                .outputs
                .iter()
                .map(|(name, o)| {
                    encode(&o.value)
                        .map(|b| (name.clone(), o.hash, b))
                        .map_err(|e| e.to_string())
                })
                .collect();
            match encoded {
                Ok(list) => {
                    let refs: Vec<(&str, Hash, &[u8])> = list
                        .iter()
                        .map(|(n, h, b)| (n.as_str(), *h, b.as_slice()))
                        .collect();
                    if let Err(e) = disk.put(&key, &refs) {
                        rep.warnings.push(format!("could not write the cache: {e}"));
                    }
                }
                Err(e) => rep
                    .warnings
                    .push(format!("could not encode for the cache: {e}")),
            }
        }
    }
}

fn decode_stored(stored: Vec<crate::cache::disk::StoredOutput>) -> Result<NodeResult, String> {
    let mut r = NodeResult::default();
    for s in stored {
        r.outputs.insert(
            s.name,
            Output {
                value: Arc::new(s.value),
                hash: s.hash,
            },
        );
    }
    Ok(r)
}

/// Which nodes the targets need: the targets and all their ancestors.
fn needed_nodes(graph: &Graph, targets: &[String]) -> Result<Vec<bool>, RunError> {
    let n = graph.nodes.len();
    let mut roots: Vec<usize> = Vec::new();
    if targets.is_empty() {
        roots.extend((0..n).filter(|&i| graph.nodes[i].node_type.descriptor().sink));
        if roots.is_empty() {
            let mut has_dependent = vec![false; n];
            for node in &graph.nodes {
                for e in &node.inputs {
                    has_dependent[e.from] = true;
                }
            }
            roots.extend((0..n).filter(|&i| !has_dependent[i]));
        }
    } else {
        for t in targets {
            let i = graph
                .nodes
                .iter()
                .position(|nd| &nd.id == t)
                .ok_or_else(|| RunError::UnknownTarget(t.clone()))?;
            roots.push(i);
        }
    }
    let mut needed = vec![false; n];
    let mut stack = roots;
    while let Some(i) = stack.pop() {
        if std::mem::replace(&mut needed[i], true) {
            continue;
        }
        stack.extend(graph.nodes[i].inputs.iter().map(|e| e.from));
    }
    Ok(needed)
}

/// What a pool job needs of its graph node, owned.
struct NodeRef {
    id: String,
    type_name: String,
    version: u32,
    origin: NodeOrigin,
    sink: bool,
    instance: Arc<dyn crate::node::NodeInstance>,
    grid: crate::grid::SpectralGrid,
    base_dir: PathBuf,
}

impl NodeRef {
    fn new(graph: &Graph, i: usize) -> NodeRef {
        let node = &graph.nodes[i];
        let d = node.node_type.descriptor();
        NodeRef {
            id: node.id.clone(),
            type_name: d.type_name.clone(),
            version: d.version,
            origin: d.origin.clone(),
            sink: d.sink,
            instance: node.instance.clone(),
            grid: graph.grid,
            base_dir: graph.base_dir.clone(),
        }
    }

    /// The cache key: blake3 of type, version, origin, canonical params, grid, input content
    /// hashes and declared file contents. See [`crate::cache`].
    fn key(&self, inputs: &[JobInput]) -> Key {
        let mut h = blake3::Hasher::new();
        let mut field = |tag: &str, bytes: &[u8]| {
            h.update(tag.as_bytes());
            h.update(&(bytes.len() as u64).to_le_bytes());
            h.update(bytes);
        };
        field("specgraph-key", b"1");
        field("type", self.type_name.as_bytes());
        field("version", &self.version.to_le_bytes());
        if let NodeOrigin::Plugin {
            plugin, version, ..
        } = &self.origin
        {
            field("plugin", plugin.as_bytes());
            field("plugin-version", version.as_bytes());
        }
        field("params", self.instance.canonical_params().as_bytes());
        for v in [self.grid.start, self.grid.end, self.grid.step] {
            field("grid", &v.to_le_bytes());
        }
        for (port, index, out) in inputs {
            field("input", port.as_bytes());
            // A list element's place is part of the key (order matters); one-value ports
            // hash as before, so existing cache entries stay valid.
            if let Some(k) = index {
                field("index", &(*k as u64).to_le_bytes());
            }
            match out {
                Some(o) => field("hash", &o.hash.0),
                None => field("absent", b""),
            }
        }
        for f in self.instance.file_dependencies(&self.base_dir) {
            let p = resolve_path(&self.base_dir, &f);
            field("file", p.to_string_lossy().as_bytes());
            match std::fs::read(&p) {
                Ok(b) => field("content", blake3::hash(&b).as_bytes()),
                Err(_) => field("missing", b""),
            }
        }
        Key::from_hasher(h)
    }

    /// A cached sink result is only good while the files it wrote are still there, unchanged.
    fn sink_is_intact(&self, r: &NodeResult) -> bool {
        if !self.sink {
            return true;
        }
        r.outputs.values().all(|o| match o.value.as_ref() {
            Value::Files(files) => files.iter().all(|f| {
                std::fs::read(&f.path)
                    .map(|b| *blake3::hash(&b).as_bytes() == f.hash)
                    .unwrap_or(false)
            }),
            _ => true,
        })
    }
}

/// One input edge of a job: port, place in a list port (`None` for a one-value port), value.
type JobInput = (String, Option<usize>, Option<Output>);

struct Job {
    index: usize,
    graph_node: NodeRef,
    inputs: Vec<JobInput>,
    checked: bool,
    cancel: Arc<AtomicBool>,
}

enum Prepared {
    Done(Result<Arc<NodeResult>, String>, NodeReport),
    Evaluate(Box<Work>),
}

/// A node evaluation to run on the pool.
struct Work {
    job: Job,
    key: Key,
    /// In checked mode, the cached result this evaluation must reproduce.
    check_against: Option<Arc<NodeResult>>,
    report: NodeReport,
}

impl Work {
    fn checked(job: Job, key: Key, hit: Arc<NodeResult>, report: NodeReport) -> Work {
        Work {
            job,
            key,
            check_against: Some(hit),
            report,
        }
    }

    fn evaluate(self) -> (usize, Result<Arc<NodeResult>, String>, NodeReport) {
        let Work {
            job,
            key,
            check_against,
            mut report,
        } = self;
        let t0 = Instant::now();
        let node = &job.graph_node;
        let ctx = EvalContext::new(&node.id, node.grid, &node.base_dir, job.cancel.clone());
        let mut inputs = Inputs::new();
        for (port, index, out) in &job.inputs {
            match (out, index) {
                (Some(o), None) => inputs.insert(port.clone(), o.value.clone()),
                (Some(o), Some(_)) => inputs.push(port.clone(), o.value.clone()),
                (None, _) => {}
            }
        }
        let evaluated = catch_unwind(AssertUnwindSafe(|| node.instance.evaluate(&ctx, &inputs)));
        report.warnings.extend(ctx.take_warnings());
        report.notes.extend(ctx.take_notes());
        let result = match evaluated {
            Err(panic) => Err(format!("panicked: {}", panic_message(&panic))),
            Ok(Err(e)) => Err(e.to_string()),
            Ok(Ok(outputs)) => {
                let mut r = NodeResult::default();
                let mut err = None;
                for (port, value) in outputs.map {
                    match encode(&value) {
                        Ok(bytes) => {
                            r.outputs.insert(
                                port,
                                Output {
                                    value: Arc::new(value),
                                    hash: Hash::of(&bytes),
                                },
                            );
                        }
                        Err(e) => err = Some(format!("output `{port}` cannot be encoded: {e}")),
                    }
                }
                match err {
                    Some(e) => Err(e),
                    None => Ok(Arc::new(r)),
                }
            }
        };
        report.ms = t0.elapsed().as_secs_f64() * 1e3;
        report.key = Some(key);
        let result = match (result, check_against) {
            (Ok(fresh), Some(cached)) => {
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
            (Ok(fresh), None) => {
                report.status = NodeStatus::Computed;
                Ok(fresh)
            }
            (Err(e), _) => Err(e),
        };
        (job.index, result, report)
    }
}

fn panic_message(p: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

impl Hash {
    fn from_hasher(h: blake3::Hasher) -> Hash {
        Hash(*h.finalize().as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::{NodeError, Outputs};

    struct Fixed;
    impl crate::node::NodeInstance for Fixed {
        fn canonical_params(&self) -> String {
            "(gain:1.0)".into()
        }
        fn evaluate(&self, _: &EvalContext, _: &Inputs) -> Result<Outputs, NodeError> {
            Ok(Outputs::default())
        }
    }

    fn node(origin: NodeOrigin) -> NodeRef {
        NodeRef {
            id: "n".into(),
            type_name: "gain".into(),
            version: 1,
            origin,
            sink: false,
            instance: Arc::new(Fixed),
            grid: crate::grid::SpectralGrid::DEFAULT,
            base_dir: PathBuf::from("."),
        }
    }

    fn plugin(name: &str, version: &str, path: &str) -> NodeOrigin {
        NodeOrigin::Plugin {
            plugin: name.into(),
            version: version.into(),
            path: path.into(),
        }
    }

    #[test]
    fn a_plugin_nodes_key_includes_plugin_name_and_version_but_not_its_path() {
        let k = |o| node(o).key(&[]);
        let base = k(plugin("filmic", "0.1.0", "/a/libfilmic.so"));
        assert_eq!(base, k(plugin("filmic", "0.1.0", "/elsewhere/copy.so")));
        assert_ne!(base, k(plugin("filmic", "0.1.1", "/a/libfilmic.so")));
        assert_ne!(base, k(plugin("other", "0.1.0", "/a/libfilmic.so")));
        assert_ne!(base, k(NodeOrigin::Builtin));
    }
}
