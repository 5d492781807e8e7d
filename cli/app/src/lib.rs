//! `specgraph-app`: the application logic that the `specgraph` binary and the Python package
//! share, one concept per file, so that both front ends decide the same way (ripgrep's
//! `grep-cli` under its thin binary). It takes options as plain values (no clap, no PyO3) and
//! returns typed errors; the front ends print them.
//!
//! - [`age`] — `cache clear --older-than DAYS`.
//! - [`cache`] — the cache policy: options → [`CachePolicy`] → the engine's `Layers`.
//! - [`cache_url`] — a `--cache` value: an `s3://` URL, a folder, or a malformed URL (an error
//!   with a did-you-mean).
//! - [`size`] — the cap's text (`10G`, `500MiB`).
//! - [`shard`] — `--shard I/N | auto | auto/N`, from Slurm job arrays and Kubernetes Indexed
//!   Jobs.
//! - [`sweep`] — a parameter sweep planned on the graph: values as RON, the sinks downstream of
//!   the swept node, each value's overrides.

pub mod age;
pub mod cache;
pub mod cache_url;
pub mod shard;
pub mod size;
pub mod sweep;

pub use age::{parse_days, AgeError};
pub use cache::{CacheConfig, CachePolicy, CachePolicyError};
pub use shard::{parse_shard, ShardError};
pub use size::{parse_size, SizeError};
pub use sweep::{SweepError, SweepPlan, SweepSpec};
