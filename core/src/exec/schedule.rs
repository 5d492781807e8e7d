//! `Engine::run`: which nodes a run needs, and the jobs that schedule each other on the
//! pool (`Dispatch::pump`): a job that ends posts its message and, if no other thread is at
//! it, does the bookkeeping and spawns the nodes that became ready.

use std::collections::{BTreeMap, VecDeque};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex, TryLockError};
use std::time::Instant;

use crate::cache::{Key, NodeResult};
use crate::graph::Graph;
use crate::node::Shard;

use super::engine::Engine;
use super::job::{Finished, Job, Msg};
use super::node_key::NodeRef;
use super::options::{RunError, RunObserver, RunOptions, ShardMode};
use super::report::{NodeReport, NodeStatus, RunReport};
use super::use_order::downstream_first;
use super::work::{unstored, Prepared};

impl Engine {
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
        if !self.layers.is_empty() {
            self.layers
                .used_in_order(&downstream_first(graph, &reports, &results));
        }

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
}

/// Which nodes the targets need: the targets and all their ancestors.
pub(super) fn needed_nodes(graph: &Graph, targets: &[String]) -> Result<Vec<bool>, RunError> {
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
pub(super) fn ancestors(graph: &Graph, roots: Vec<usize>) -> Vec<bool> {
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

/// One run's scheduling: the state of the graph's nodes, and the jobs' messages about them.
///
/// There is no coordinating thread. A job that ends posts its message to `inbox` and, if no
/// other thread is doing so, takes `sched` and handles every waiting message, spawning the jobs
/// that became ready. A job spawned from a pool thread goes onto that thread's own queue, so a
/// chain of nodes (the relight path: `relit` → `xyz` → `display` → `output`) runs on one
/// thread, each node as soon as its input is ready, with no thread woken between them (a
/// handover to a sleeping thread cost up to milliseconds per edge on a virtual machine).
pub(super) struct Dispatch<'a> {
    pub(super) engine: &'a Engine,
    pub(super) graph: &'a Graph,
    pub(super) opts: &'a RunOptions,
    pub(super) observer: &'a dyn RunObserver,
    pub(super) cancel: Arc<AtomicBool>,
    pub(super) inbox: Mutex<Vec<Msg>>,
    pub(super) sched: Mutex<Sched>,
}

/// What the scheduler knows of each node (indexed like `graph.nodes`).
pub(super) struct Sched {
    pub(super) ready: VecDeque<usize>,
    pub(super) dependents: Vec<Vec<usize>>,
    /// Inputs still to finish.
    pub(super) waiting: Vec<usize>,
    pub(super) results: Vec<Option<Arc<NodeResult>>>,
    pub(super) reports: Vec<Option<NodeReport>>,
    // A cached input whose value turns out not to decode (a blob found corrupt or gone when
    // read, an entry of an incompatible build) is recomputed once: its entry is deleted, the
    // node that produced it re-runs and the node that needed it runs after.
    pub(super) retried: Vec<bool>,
    pub(super) redoing: Vec<bool>,
    pub(super) redo_waiters: Vec<Vec<usize>>,
    pub(super) awaiting_redo: Vec<usize>,
    pub(super) redo_notes: Vec<Vec<String>>,
}

impl<'a> Dispatch<'a> {
    pub(super) fn post(&self, m: Msg) {
        self.inbox.lock().unwrap_or_else(|e| e.into_inner()).push(m);
    }

    /// Handle the waiting messages and spawn what became ready, unless another thread is at
    /// it (it sees this thread's message: it looks at the inbox again after letting go).
    pub(super) fn pump(&'a self, scope: &rayon::Scope<'a>) {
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
    pub(super) fn dispatch(&'a self, s: &mut Sched, scope: &rayon::Scope<'a>) {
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
                consumed: s.consumed_ports(graph, i),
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
    pub(super) fn persist(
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
            let everywhere = engine.persist(&key, &r, &superseded, &mut w, &mut notes);
            self.post(Msg::Stored(i, w, notes, everywhere));
            self.pump(scope);
        });
    }

    pub(super) fn handle(&'a self, s: &mut Sched, msg: Msg, scope: &rayon::Scope<'a>) {
        let Finished {
            index: i,
            result: res,
            report: mut rep,
            undecodable,
            superseded,
        } = match msg {
            Msg::Finished(f) => *f,
            Msg::Stored(i, warnings, notes, everywhere) => {
                let shard = self.shard_of(i);
                if let Some(r) = s.reports[i].as_mut() {
                    match shard {
                        Some(shard) if !everywhere => {
                            r.status = NodeStatus::Failed(unstored(shard, &warnings));
                        }
                        _ => r.warnings.extend(warnings),
                    }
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
        // A shard run's shard that must not be cached (a file changed while it ran) is not
        // stored: the run fails, as for a cache that refused it.
        let uncacheable_shard = self
            .shard_of(i)
            .filter(|_| res.is_ok() && rep.status == NodeStatus::Computed && !rep.cacheable);
        match res {
            Ok(_) if uncacheable_shard.is_some() => {
                if let Some(shard) = uncacheable_shard {
                    let why = std::mem::take(&mut rep.warnings);
                    rep.status = NodeStatus::Failed(unstored(shard, &why));
                }
            }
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

impl Dispatch<'_> {
    /// The shard node `i` computes in a `--shard` run, if it is a shardable node of one.
    fn shard_of(&self, i: usize) -> Option<Shard> {
        match self.opts.shard {
            ShardMode::Only(shard) if self.graph.nodes[i].instance.max_shards().is_some() => {
                Some(shard)
            }
            _ => None,
        }
    }
}

impl Sched {
    /// The output ports of node `i` that its dependents in this run read.
    pub(super) fn consumed_ports(&self, graph: &Graph, i: usize) -> Vec<String> {
        let mut ports: Vec<String> = self.dependents[i]
            .iter()
            .flat_map(|&d| graph.nodes[d].inputs.iter())
            .filter(|e| e.from == i)
            .map(|e| e.from_port.clone())
            .collect();
        ports.sort();
        ports.dedup();
        ports
    }

    /// Node `i` is done (finished, failed or skipped): its dependents wait for one input less.
    pub(super) fn release_dependents(&mut self, i: usize) {
        for k in 0..self.dependents[i].len() {
            let d = self.dependents[i][k];
            self.waiting[d] -= 1;
            if self.waiting[d] == 0 {
                self.ready.push_back(d);
            }
        }
    }
}
