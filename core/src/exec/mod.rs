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
//!
//! One concept per file: [`options`] (what a run is asked to do), [`engine`] (the engine and
//! its cache lookups), [`schedule`] (`Engine::run`: which nodes, and the jobs that schedule
//! each other), [`job`] (what a job carries), [`prepare`] (a job's key looked up in the
//! caches), [`work`] (evaluating a node, a shard or an assembly), [`persist`] (results into
//! the stores), [`plan`] (the shard counts recorded for a node, the plan an assembly uses),
//! [`node_key`] (a node's cache key), [`use_order`] (the run's uses, downstream first, for the
//! stores' LRU), [`report`] (the run report).

mod engine;
mod job;
mod node_key;
mod options;
mod persist;
mod plan;
mod prepare;
pub mod report;
mod schedule;
mod use_order;
mod work;

pub use engine::Engine;
pub use options::{Quiet, RunError, RunObserver, RunOptions, ShardMode};
pub use report::{NodeReport, NodeStatus, RunReport};
