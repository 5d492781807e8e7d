//! The scheduler (design.md §3.2): run the ancestors of the requested targets, independent
//! branches in parallel, each node through the caches.
//!
//! Node evaluations run on a rayon pool of `-j` threads, where nodes parallelise internally on
//! the same pool; the jobs schedule each other (`Dispatch`), the calling thread only starts
//! the first and waits. A failed node fails only its dependents: independent branches finish
//! and their results are cached.
//!
//! **Architecture Invariant:** the scheduler does no file I/O except the cache and the hashing
//! of the files nodes declare. Results never depend on scheduling order or thread count.

pub mod report;

use std::collections::{BTreeMap, VecDeque};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex, TryLockError};
use std::time::Instant;

use crate::cache::disk::DiskCache;
use crate::cache::{Hash, Key, Layers, MemoryCache, NodeResult, Output, Store};
use crate::files::{digest, FileDigest};
use crate::graph::Graph;
use crate::node::{EvalContext, Inputs, NodeOrigin, Outputs, Shard};
use crate::value::{Cell, PortType, Table, Value};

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

/// The engine: caches that outlive one run (watch mode, sweeps).
pub struct Engine {
    memory: MemoryCache,
    layers: Layers,
}

impl Engine {
    /// An engine over the memory cache and, optionally, a disk cache.
    pub fn new(disk: Option<DiskCache>) -> Self {
        let stores: Vec<Box<dyn Store>> = match disk {
            Some(d) => vec![Box::new(d)],
            None => Vec::new(),
        };
        Self::with_layers(Layers::new(stores))
    }

    /// An engine over the memory cache and these persistent stores, fastest first.
    pub fn with_layers(layers: Layers) -> Self {
        Engine {
            memory: MemoryCache::default(),
            layers,
        }
    }

    pub fn layers(&self) -> &Layers {
        &self.layers
    }

    /// Run `graph` for `opts.targets`.
    pub fn run(
        &self,
        graph: &Graph,
        opts: &RunOptions,
        observer: &dyn RunObserver,
    ) -> Result<RunReport, RunError> {
        let t0 = Instant::now();
        let mut needed = needed_nodes(graph, &opts.targets)?;
        if let ShardMode::Only(shard) = opts.shard {
            // Only the shardable nodes and what they need: no sink runs.
            let roots: Vec<usize> = (0..graph.nodes.len())
                .filter(|&i| needed[i] && graph.nodes[i].instance.max_shards().is_some())
                .collect();
            if roots.is_empty() {
                return Err(RunError::NothingToShard);
            }
            for &i in &roots {
                let max = graph.nodes[i].instance.max_shards().unwrap_or(1);
                if shard.count > max {
                    return Err(RunError::TooManyShards {
                        shard,
                        node: graph.nodes[i].id.clone(),
                        max,
                    });
                }
            }
            needed = ancestors(graph, roots);
        }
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
        let ready = (0..n).filter(|&i| needed[i] && waiting[i] == 0).collect();
        let run = Dispatch {
            engine: self,
            graph,
            opts,
            observer,
            cancel: Arc::new(AtomicBool::new(false)),
            inbox: Mutex::new(Vec::new()),
            sched: Mutex::new(Sched {
                ready,
                dependents,
                waiting,
                results: vec![None; n],
                reports: vec![None; n],
                retried: vec![false; n],
                redoing: vec![false; n],
                redo_waiters: vec![Vec::new(); n],
                awaiting_redo: vec![0; n],
                redo_notes: vec![Vec::new(); n],
            }),
        };
        // The calling thread only starts the first jobs and waits for the scope: each job, when
        // it ends, does the bookkeeping and spawns what became ready (`Dispatch::pump`).
        pool.in_place_scope(|scope| run.pump(scope));
        let Sched {
            mut results,
            mut reports,
            ..
        } = run.sched.into_inner().unwrap_or_else(|e| e.into_inner());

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

    /// Look `key` up in the memory cache, then the persistent layers (copying a persistent hit
    /// into memory). Problems become the report's warnings; a hit from a persistent store is
    /// recorded in `rep.cache_from`.
    fn lookup(&self, key: &Key, rep: &mut NodeReport) -> Option<Arc<NodeResult>> {
        if let Some(hit) = self.memory.get(key) {
            return Some(hit);
        }
        let hit = self.layers.get(key, &mut rep.warnings)?;
        rep.cache_from = Some(self.layers.stores()[hit.layer].location());
        let r = Arc::new(hit.result);
        self.memory.put(*key, r.clone());
        Some(r)
    }

    /// As [`Engine::lookup`], but a persistent hit is not copied into the memory cache: for a
    /// shard about to be assembled, which nothing needs after its assembly.
    fn lookup_part(&self, key: &Key, rep: &mut NodeReport) -> Option<Arc<NodeResult>> {
        if let Some(hit) = self.memory.get(key) {
            return Some(hit);
        }
        self.layers
            .get(key, &mut rep.warnings)
            .map(|hit| Arc::new(hit.result))
    }

    /// Look a job up in the caches; hand back either a finished result or the work to do.
    fn prepare(&self, mut job: Job) -> Prepared {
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
            if node.sink_is_intact(&hit) {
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
            rep.cache_from = None;
            rep.notes
                .push("output file is missing or changed on disk: rewritten".into());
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
    fn plan(&self, key: &Key, rep: &mut NodeReport) -> Option<usize> {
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
    fn write_plan(&self, key: &Key, count: usize, warnings: &mut Vec<String>) {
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

    /// Put a result into the memory cache and every persistent layer.
    fn put(&self, key: &Key, r: Arc<NodeResult>, warnings: &mut Vec<String>) {
        self.persist(key, &r, &[], warnings, &mut Vec::new());
        self.memory.put(*key, r);
    }

    /// Put a result into every persistent layer (blobs, then the entry); then remove
    /// `superseded` (an assembly's shards and plan) from each store that took it, so that
    /// Step A is held once. A store that could not take the whole result keeps its shards,
    /// so whatever reads it next still finds Step A there.
    fn persist(
        &self,
        key: &Key,
        r: &NodeResult,
        superseded: &[Key],
        warnings: &mut Vec<String>,
        notes: &mut Vec<String>,
    ) {
        if self.layers.is_empty() {
            return;
        }
        let (stored, kept) = match r.to_entry(key) {
            Ok((entry, blobs)) => (
                self.layers.put(key, &entry, &blobs, warnings),
                blobs.iter().map(|(b, _)| b.hash).collect::<Vec<Hash>>(),
            ),
            Err(e) => {
                warnings.push(format!("could not encode for the cache: {e}"));
                return;
            }
        };
        if superseded.is_empty() {
            return;
        }
        let mut cleaned = false;
        for (store, ok) in self.layers.stores().iter().zip(stored) {
            if !ok {
                continue;
            }
            cleaned = true;
            for k in superseded {
                // The shard's pixels go with it: its blobs are its own rows, which no other
                // entry holds (a blob removed that another entry did refer to would make that
                // entry a miss, recomputed, never a wrong result).
                let blobs: Vec<Hash> = match store.get(k) {
                    Ok(Some(bytes)) => crate::cache::entry::parse(bytes, k)
                        .map(|e| {
                            e.outputs
                                .iter()
                                .flat_map(|o| o.blobs.iter().map(|b| b.hash))
                                .collect()
                        })
                        .unwrap_or_default(),
                    _ => Vec::new(),
                };
                if let Err(e) = store.remove(k) {
                    warnings.push(format!(
                        "could not remove shard entry {} after the assembly: {e}",
                        store.location_of(k)
                    ));
                    continue;
                }
                // A one-shard plan's blob is the assembled entry's own.
                for b in blobs.iter().filter(|b| !kept.contains(b)) {
                    if let Err(e) = store.remove_blob(b) {
                        warnings.push(format!(
                            "could not remove shard blob {} after the assembly: {e}",
                            store.blob_location(b)
                        ));
                    }
                }
            }
        }
        if cleaned {
            notes.push(format!(
                "the shards and their plan are removed from the cache: the assembled result \
                 replaces them (key {})",
                key.hex()
            ));
        }
    }
}

/// The cache key of one shard of the node with key `key`.
fn shard_key(key: &Key, shard: Shard) -> Key {
    key.derive("shard", &[shard.index as u64, shard.count as u64])
}

/// The cache key of the shard count a shard run recorded for the node with key `key`.
fn plan_key(key: &Key) -> Key {
    key.derive("shard-plan", &[])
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
    Ok(ancestors(graph, roots))
}

/// `roots` and every node they depend on.
fn ancestors(graph: &Graph, roots: Vec<usize>) -> Vec<bool> {
    let mut needed = vec![false; graph.nodes.len()];
    let mut stack = roots;
    while let Some(i) = stack.pop() {
        if std::mem::replace(&mut needed[i], true) {
            continue;
        }
        stack.extend(graph.nodes[i].inputs.iter().map(|e| e.from));
    }
    needed
}

/// What a pool job needs of its graph node, owned.
struct NodeRef {
    id: String,
    type_name: String,
    version: u32,
    origin: NodeOrigin,
    sink: bool,
    /// The output ports that may hold a sink's file records (`Files`, or a type that includes it).
    file_ports: Vec<String>,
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
            file_ports: d
                .outputs
                .iter()
                .filter(|p| p.ty.kinds().contains(&PortType::Files))
                .map(|p| p.name.clone())
                .collect(),
            instance: node.instance.clone(),
            grid: graph.grid,
            base_dir: graph.base_dir.clone(),
        }
    }

    /// The cache key: blake3 of type, version, origin, canonical params, grid, input content
    /// hashes and declared file contents (see [`crate::cache`] and [`crate::files`]), with the
    /// digests of the declared files, so the evaluation can tell whether one changed under it.
    fn key(&self, inputs: &[JobInput]) -> (Key, Vec<(PathBuf, FileDigest)>) {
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
        for (port, index, out, _) in inputs {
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
        // Declared files are already resolved (crate::files): they enter by content alone,
        // so every way of naming the graph gives one key. The path as the user wrote it is in
        // the params above.
        let files: Vec<(PathBuf, FileDigest)> = self
            .instance
            .file_dependencies(&self.base_dir)
            .into_iter()
            .map(|f| {
                let d = digest(&f);
                (f, d)
            })
            .collect();
        for (_, d) in &files {
            match d {
                FileDigest::Content(c) => field("file-content", &c.0),
                FileDigest::Unreadable => field("file-unreadable", b""),
            }
        }
        // A sink's result is the files it wrote, and relative output paths land in the graph's
        // folder: two graphs with the same text in two folders must not share a sink's entry
        // (the second would never write its files). The folder enters as its canonical path,
        // which is the same for every way of naming the graph, symlinks included.
        if self.sink && self.instance.writes_files() {
            let dir =
                std::fs::canonicalize(&self.base_dir).unwrap_or_else(|_| self.base_dir.clone());
            field("sink-folder", dir.to_string_lossy().as_bytes());
        }
        (Key::from_hasher(h), files)
    }

    /// A cached sink result is only good while the files it wrote are still there, unchanged.
    fn sink_is_intact(&self, r: &NodeResult) -> bool {
        if !self.sink {
            return true;
        }
        // Only the ports that can hold file records are decoded: a cached run of a sink such as
        // `synthetic_capture` need not decode its exposure stack to know its files are there.
        r.outputs
            .iter()
            .filter(|(port, _)| self.file_ports.contains(port))
            .all(|(_, o)| match o.value().map(|v| v.as_ref()) {
                Ok(Value::Files(files)) => files
                    .iter()
                    .all(|f| digest(&f.path) == FileDigest::Content(Hash(f.hash))),
                Ok(_) => true,
                // An entry of an incompatible build: run the sink again.
                Err(_) => false,
            })
    }
}

/// One input edge of a job: port, place in a list port (`None` for a one-value port), value,
/// the node it comes from.
type JobInput = (String, Option<usize>, Option<Output>, usize);

/// One run's scheduling: the state of the graph's nodes, and the jobs' messages about them.
///
/// There is no coordinating thread. A job that ends posts its message to `inbox` and, if no
/// other thread is doing so, takes `sched` and handles every waiting message, spawning the jobs
/// that became ready. A job spawned from a pool thread goes onto that thread's own queue, so a
/// chain of nodes (the relight path: `relit` → `xyz` → `display` → `output`) runs on one
/// thread, each node as soon as its input is ready, with no thread woken between them (a
/// handover to a sleeping thread cost up to milliseconds per edge on a virtual machine).
struct Dispatch<'a> {
    engine: &'a Engine,
    graph: &'a Graph,
    opts: &'a RunOptions,
    observer: &'a dyn RunObserver,
    cancel: Arc<AtomicBool>,
    inbox: Mutex<Vec<Msg>>,
    sched: Mutex<Sched>,
}

/// What the scheduler knows of each node (indexed like `graph.nodes`).
struct Sched {
    ready: VecDeque<usize>,
    dependents: Vec<Vec<usize>>,
    /// Inputs still to finish.
    waiting: Vec<usize>,
    results: Vec<Option<Arc<NodeResult>>>,
    reports: Vec<Option<NodeReport>>,
    // A cached input whose value turns out not to decode (a blob found corrupt or gone when
    // read, an entry of an incompatible build) is recomputed once: its entry is deleted, the
    // node that produced it re-runs and the node that needed it runs after.
    retried: Vec<bool>,
    redoing: Vec<bool>,
    redo_waiters: Vec<Vec<usize>>,
    awaiting_redo: Vec<usize>,
    redo_notes: Vec<Vec<String>>,
}

impl<'a> Dispatch<'a> {
    fn post(&self, m: Msg) {
        self.inbox.lock().unwrap_or_else(|e| e.into_inner()).push(m);
    }

    /// Handle the waiting messages and spawn what became ready, unless another thread is at
    /// it (it sees this thread's message: it looks at the inbox again after letting go).
    fn pump(&'a self, scope: &rayon::Scope<'a>) {
        loop {
            let mut s = match self.sched.try_lock() {
                Ok(s) => s,
                Err(TryLockError::Poisoned(e)) => e.into_inner(),
                Err(TryLockError::WouldBlock) => return,
            };
            loop {
                let msgs =
                    std::mem::take(&mut *self.inbox.lock().unwrap_or_else(|e| e.into_inner()));
                if msgs.is_empty() {
                    break;
                }
                for m in msgs {
                    self.handle(&mut s, m, scope);
                }
            }
            self.dispatch(&mut s, scope);
            drop(s);
            if self
                .inbox
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .is_empty()
            {
                return;
            }
        }
    }

    /// Spawn a job for every ready node (skipping those whose input failed).
    fn dispatch(&'a self, s: &mut Sched, scope: &rayon::Scope<'a>) {
        let graph = self.graph;
        while let Some(i) = s.ready.pop_front() {
            let node = &graph.nodes[i];
            // A node whose input failed is skipped, and so are its dependents.
            let failed_input = node.inputs.iter().find_map(|e| {
                s.reports[e.from].as_ref().and_then(|r| match &r.status {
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
                self.observer.node_finished(&rep);
                s.reports[i] = Some(rep);
                s.release_dependents(i);
                continue;
            }
            let inputs = node
                .inputs
                .iter()
                .map(|e| {
                    let out = s.results[e.from]
                        .as_ref()
                        .and_then(|r| r.outputs.get(&e.from_port).cloned());
                    (e.port.clone(), e.index, out, e.from)
                })
                .collect();
            let job = Job {
                index: i,
                graph_node: NodeRef::new(graph, i),
                inputs,
                checked: self.opts.checked,
                shard: self.opts.shard,
                cancel: self.cancel.clone(),
                files: Vec::new(),
            };
            scope.spawn(move |scope| {
                let out = match self.engine.prepare(job) {
                    Prepared::Done(res, rep) => Finished {
                        index: i,
                        result: res,
                        report: *rep,
                        undecodable: Vec::new(),
                        superseded: Vec::new(),
                    },
                    Prepared::Evaluate(work) => work.evaluate(self.engine),
                };
                self.post(Msg::Finished(Box::new(out)));
                self.pump(scope);
            });
        }
    }

    /// A result goes into the memory cache now and into the persistent stores on the pool,
    /// off the critical path: its dependents start at once instead of after the entry's
    /// fsyncs (milliseconds each on a real disk, once per node on the relight path). Its
    /// warnings join its report when the write is done; the run ends after every write.
    fn persist(
        &'a self,
        i: usize,
        r: &Arc<NodeResult>,
        rep: &NodeReport,
        superseded: Vec<Key>,
        scope: &rayon::Scope<'a>,
    ) {
        let Some(key) = rep.key else { return };
        if rep.status != NodeStatus::Computed || !rep.cacheable {
            return;
        }
        let engine = self.engine;
        engine.memory.put(key, r.clone());
        if engine.layers.is_empty() {
            return;
        }
        let r = r.clone();
        scope.spawn(move |scope| {
            let (mut w, mut notes) = (Vec::new(), Vec::new());
            engine.persist(&key, &r, &superseded, &mut w, &mut notes);
            self.post(Msg::Stored(i, w, notes));
            self.pump(scope);
        });
    }

    fn handle(&'a self, s: &mut Sched, msg: Msg, scope: &rayon::Scope<'a>) {
        let Finished {
            index: i,
            result: res,
            report: mut rep,
            undecodable,
            superseded,
        } = match msg {
            Msg::Finished(f) => *f,
            Msg::Stored(i, warnings, notes) => {
                if let Some(r) = s.reports[i].as_mut() {
                    r.warnings.extend(warnings);
                    r.notes.extend(notes);
                }
                return;
            }
        };
        let engine = self.engine;
        if !undecodable.is_empty() && !s.retried[i] {
            s.retried[i] = true;
            if let Err(msg) = &res {
                for &u in &undecodable {
                    if let Some(k) = s.reports[u].as_ref().and_then(|r| r.key) {
                        engine.memory.remove(&k);
                        engine.layers.remove(&k, &mut s.redo_notes[u]);
                    }
                    s.redo_notes[u].push(format!(
                        "its cached value could not be read ({msg}); deleted and recomputed"
                    ));
                    s.redo_waiters[u].push(i);
                    s.awaiting_redo[i] += 1;
                    if !std::mem::replace(&mut s.redoing[u], true) {
                        s.ready.push_back(u);
                    }
                }
            }
            return;
        }
        // A recomputation of a node whose cached value did not decode replaces the cached
        // result, and only the nodes waiting for it go on.
        let redo = std::mem::replace(&mut s.redoing[i], false);
        if redo {
            rep.warnings.append(&mut s.redo_notes[i]);
        }
        match res {
            Ok(r) => {
                self.persist(i, &r, &rep, superseded, scope);
                rep.bytes = r.bytes();
                s.results[i] = Some(r);
            }
            Err(msg) => rep.status = NodeStatus::Failed(msg),
        }
        if redo {
            s.reports[i] = Some(rep);
            for w in std::mem::take(&mut s.redo_waiters[i]) {
                s.awaiting_redo[w] -= 1;
                if s.awaiting_redo[w] == 0 {
                    s.ready.push_back(w);
                }
            }
            return;
        }
        self.observer.node_finished(&rep);
        s.reports[i] = Some(rep);
        s.release_dependents(i);
    }
}

impl Sched {
    /// Node `i` is done (finished, failed or skipped): its dependents wait for one input less.
    fn release_dependents(&mut self, i: usize) {
        for k in 0..self.dependents[i].len() {
            let d = self.dependents[i][k];
            self.waiting[d] -= 1;
            if self.waiting[d] == 0 {
                self.ready.push_back(d);
            }
        }
    }
}

/// What a job tells the scheduler.
enum Msg {
    Finished(Box<Finished>),
    /// Node `i`'s result is in the persistent stores; the warnings and notes of writing it.
    Stored(usize, Vec<String>, Vec<String>),
}

struct Job {
    index: usize,
    graph_node: NodeRef,
    inputs: Vec<JobInput>,
    checked: bool,
    shard: ShardMode,
    cancel: Arc<AtomicBool>,
    /// The declared files and the digests the key was made of.
    files: Vec<(PathBuf, FileDigest)>,
}

/// A job's outcome, sent back to the coordinating thread.
struct Finished {
    index: usize,
    result: Result<Arc<NodeResult>, String>,
    report: NodeReport,
    /// Inputs (node indices) whose cached values did not decode: recomputed, then this node.
    undecodable: Vec<usize>,
    /// Cache entries the result replaces (an assembly's shards and plan): removed once the
    /// result is stored.
    superseded: Vec<Key>,
}

enum Prepared {
    Done(Result<Arc<NodeResult>, String>, Box<NodeReport>),
    Evaluate(Box<Work>),
}

/// A node evaluation to run on the pool.
struct Work {
    job: Job,
    key: Key,
    kind: Kind,
    report: NodeReport,
}

enum Kind {
    Whole,
    /// Checked mode: the cached result this evaluation must reproduce.
    Check(Arc<NodeResult>),
    /// One shard, cached under its own key; the node's key, for the shard plan.
    Shard(Shard, Key),
    /// The whole result from shards 0..n: the cached ones given, the missing ones computed.
    Assemble(Vec<Option<Arc<NodeResult>>>),
}

impl Work {
    fn new(job: Job, key: Key, kind: Kind, report: NodeReport) -> Work {
        Work {
            job,
            key,
            kind,
            report,
        }
    }

    fn evaluate(self, engine: &Engine) -> Finished {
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
                Kind::Assemble(parts) => {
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
                // finds the shard also finds its count.
                engine.write_plan(&node_key, shard.count, &mut report.warnings);
                Ok(fresh)
            }
            (Ok(fresh), Kind::Assemble(parts)) => {
                report.status = NodeStatus::Computed;
                let count = parts.len();
                superseded.extend((0..count).map(|index| shard_key(&key, Shard { index, count })));
                superseded.push(plan_key(&key));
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

/// A node's outputs as a result: each value encoded once (cache encoding) for its content hash.
fn into_result(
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
fn assemble(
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
            file_ports: Vec::new(),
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
        let k = |o| node(o).key(&[]).0;
        let base = k(plugin("filmic", "0.1.0", "/a/libfilmic.so"));
        assert_eq!(base, k(plugin("filmic", "0.1.0", "/elsewhere/copy.so")));
        assert_ne!(base, k(plugin("filmic", "0.1.1", "/a/libfilmic.so")));
        assert_ne!(base, k(plugin("other", "0.1.0", "/a/libfilmic.so")));
        assert_ne!(base, k(NodeOrigin::Builtin));
    }
}
