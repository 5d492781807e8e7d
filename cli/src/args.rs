//! The options the commands that load and run a graph share (`run`, `validate`, `dot`,
//! `watch`).

use std::path::PathBuf;

/// Options shared by the commands that load and run a graph.
#[derive(clap::Args, Clone, Debug)]
pub struct GraphArgs {
    /// The RON graph file.
    pub graph: PathBuf,
    /// Override a param: `id.param[.field]=value` (value is RON; a bare word is taken as a string).
    #[arg(long = "set", value_name = "ID.PARAM=VALUE")]
    pub set: Vec<String>,
    /// Load a plugin library (repeatable); folders in SPECGRAPH_PLUGIN_PATH are also searched.
    #[arg(long = "plugin", value_name = "PATH")]
    pub plugins: Vec<PathBuf>,
}

/// Most worker threads `-j` takes.
pub const MAX_THREADS: u64 = 1024;

/// Options of `run` and `watch`.
#[derive(clap::Args, Clone, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    pub graph: GraphArgs,
    /// Cache: a folder (default: `.specgraph-cache/` beside the graph), or a shared object
    /// store `s3://bucket/prefix` (endpoint and credentials from the standard AWS variables
    /// and files) read through the local folder (`--local-cache`).
    #[arg(
        long,
        value_name = "DIR|s3://BUCKET/PREFIX",
        conflicts_with = "no_cache"
    )]
    pub cache: Option<PathBuf>,
    /// The local disk cache in front of an `s3://` cache (default: beside the graph).
    #[arg(long, value_name = "DIR")]
    pub local_cache: Option<PathBuf>,
    /// Size cap of the local disk cache, least recently used entries evicted first (default
    /// 10GiB, or SPECGRAPH_CACHE_SIZE): bytes, or with K, M, G, T (binary multiples).
    #[arg(long, value_name = "SIZE")]
    pub cache_size: Option<String>,
    /// Compute only shard I of N of every shardable node (`nband_trace`), into the cache, and
    /// write no outputs; `auto` takes I and N from a Slurm job array, `auto/N` takes I from a
    /// Kubernetes Indexed Job (JOB_COMPLETION_INDEX).
    #[arg(long, value_name = "I/N|auto|auto/N", conflicts_with = "assemble")]
    pub shard: Option<String>,
    /// Assemble every shardable node from its shards in the cache (a missing one is an
    /// error; none is computed) and run the rest of the graph.
    #[arg(long)]
    pub assemble: bool,
    /// Do not read or write the disk cache.
    #[arg(long)]
    pub no_cache: bool,
    /// Write per-node statistics as JSON (`-`: to stdout, the summary line then on stderr).
    /// Only a regular file is replaced: a symlink, FIFO or device there is an error.
    #[arg(long, value_name = "FILE|-")]
    pub stats_json: Option<PathBuf>,
    /// Worker threads (default, or 0: one per core), at most 1024: `-j 100000` spent minutes
    /// starting threads and a count near 2^64 never started.
    #[arg(short = 'j', long = "threads", value_name = "THREADS",
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=MAX_THREADS))]
    pub threads: Option<usize>,
    /// Only produce these nodes (and what they need); default: every sink.
    #[arg(long = "target", value_name = "ID")]
    pub targets: Vec<String>,
    /// Recompute every cache hit and compare (catches a node whose key misses an input).
    #[arg(long)]
    pub checked: bool,
    /// Run once per value: `id.param=v1,v2,…`. Every file a sink writes gets the value as a
    /// suffix, and each PNG sink also gets a labelled contact sheet `<name>_sweep.png`.
    #[arg(long, value_name = "ID.PARAM=V1,V2,…")]
    pub sweep: Option<String>,
}

impl RunArgs {
    /// The cache flags as the application library takes them.
    pub fn cache_config(&self) -> specgraph_app::CacheConfig {
        specgraph_app::CacheConfig {
            cache: self.cache.clone(),
            local_cache: self.local_cache.clone(),
            cache_size: self.cache_size.clone(),
            no_cache: self.no_cache,
        }
    }
}
