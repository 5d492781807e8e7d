//! The cache policy of a run: which persistent stores the engine reads and writes, from the
//! options a user gives (the CLI's `--cache DIR | s3://bucket/prefix`, `--local-cache DIR`,
//! `--cache-size SIZE`, `--no-cache`; the same keywords of Python's `Graph.run`).
//!
//! - Nothing given: the disk cache `.specgraph-cache/` beside the graph (design §3.2).
//! - `cache` a folder: that folder is the disk cache; `local_cache` is not used.
//! - `cache` an `s3://` URL: the object store, read through a local disk cache in front of it
//!   (`local_cache`, else the folder beside the graph), so a second run on one machine does not
//!   download again.
//! - The disk cache is capped (least recently used entries evicted first) by `cache_size`,
//!   else SPECGRAPH_CACHE_SIZE, else [`DEFAULT_CAP`].
//! - `no_cache`: no persistent store; the other options are not looked at, so a bad cap with
//!   `--no-cache` is no error, as it was when this lived in the CLI.
//!
//! Resolving ([`CacheConfig::policy`]) and opening ([`CachePolicy::open`]) are two steps: a
//! front end that keeps an engine between runs (Python's `Graph`, `specgraph watch`) compares
//! policies to know whether its stores are still the right ones.

use std::path::{Path, PathBuf};

use specgraph_core::cache::disk::DiskCache;
use specgraph_core::cache::{CacheError, Layers, Store};

pub use specgraph_core::cache::disk::DEFAULT_CAP;

use crate::cache_url::{check_url, looks_like_url, CacheUrlError};
use crate::size::{parse_size, SizeError};

/// The environment variable that gives the disk cache's cap when no option does.
pub const CACHE_SIZE_VAR: &str = "SPECGRAPH_CACHE_SIZE";

/// The cache options as given, unresolved.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CacheConfig {
    /// A cache folder, or an `s3://bucket/prefix` URL.
    pub cache: Option<PathBuf>,
    /// The disk cache in front of an `s3://` cache.
    pub local_cache: Option<PathBuf>,
    /// The disk cache's cap as text (`10G`, `500MiB`, bytes).
    pub cache_size: Option<String>,
    pub no_cache: bool,
}

/// The stores a run uses, resolved against the graph and the environment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CachePolicy {
    /// No persistent cache (the engine's in-memory cache only).
    Off,
    /// The disk cache `local` capped at `cap` bytes, and behind it the object store `remote`.
    Stores {
        local: PathBuf,
        cap: u64,
        remote: Option<String>,
    },
}

/// Why a run's cache cannot be opened. The texts are those the CLI printed before this
/// library existed (`tests/engine.rs`, `tests/cluster.rs` match them).
#[derive(Debug, thiserror::Error)]
pub enum CachePolicyError {
    #[error(transparent)]
    Size(#[from] SizeError),
    /// A disk cache that cannot be created or read, or an object store that cannot be used
    /// (unreachable, credentials refused, no bucket).
    #[error(transparent)]
    Store(#[from] CacheError),
    #[error("{url}: this specgraph was built without the remote cache (cargo feature `remote`)")]
    NoRemote { url: String },
    /// A URL-looking `--cache` that is not `s3://bucket/prefix` (never taken as a folder).
    #[error(transparent)]
    Url(#[from] CacheUrlError),
}

impl CacheConfig {
    /// The policy for a run of the graph at `graph_path`, the cap's fallback read from the
    /// process's SPECGRAPH_CACHE_SIZE.
    pub fn policy(&self, graph_path: &Path) -> Result<CachePolicy, CachePolicyError> {
        self.policy_with(graph_path, &|k| std::env::var(k).ok())
    }

    /// As [`CacheConfig::policy`], reading the environment through `env` (tests).
    pub fn policy_with(
        &self,
        graph_path: &Path,
        env: &dyn Fn(&str) -> Option<String>,
    ) -> Result<CachePolicy, CachePolicyError> {
        if self.no_cache {
            return Ok(CachePolicy::Off);
        }
        let cap = cache_cap(self.cache_size.as_deref(), env)?;
        let remote = match self.cache.as_deref().and_then(remote_url) {
            Some(url) => Some(check_url(url)?),
            None => None,
        };
        let local = match (&remote, &self.cache, &self.local_cache) {
            (Some(_), _, Some(d)) | (None, Some(d), _) => d.clone(),
            _ => default_cache_dir(graph_path),
        };
        Ok(CachePolicy::Stores {
            local,
            cap,
            remote: remote.map(str::to_string),
        })
    }

    /// Resolve and open in one step: the engine's [`Layers`] for a run of `graph_path`.
    pub fn open(&self, graph_path: &Path) -> Result<Layers, CachePolicyError> {
        self.policy(graph_path)?.open()
    }
}

impl CachePolicy {
    /// The stores, fastest first: the disk cache (created if missing), then the object store,
    /// whose bucket is checked now so that a bad remote fails before any node runs.
    pub fn open(&self) -> Result<Layers, CachePolicyError> {
        let CachePolicy::Stores { local, cap, remote } = self else {
            return Ok(Layers::default());
        };
        let mut stores: Vec<Box<dyn Store>> =
            vec![Box::new(DiskCache::open_with_cap(local, *cap)?)];
        if let Some(url) = remote {
            stores.push(open_remote(url)?);
        }
        Ok(Layers::new(stores))
    }
}

/// `.specgraph-cache/` in the graph's folder (the current folder for a bare file name).
pub fn default_cache_dir(graph_path: &Path) -> PathBuf {
    graph_path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .join(".specgraph-cache")
}

/// The URL when `cache` names an object store, None for a folder. Every URL-looking value
/// (`scheme:/…`, [`looks_like_url`]) is a URL here, well-formed or not: [`open_remote`] and
/// [`CacheConfig::policy`] refuse the malformed ones ([`check_url`]) instead of making a
/// folder named `S3:`.
pub fn remote_url(cache: &Path) -> Option<&str> {
    cache.to_str().filter(|s| looks_like_url(s))
}

/// The object-store cache at `url`, its settings from the process's `AWS_*` variables.
#[cfg(feature = "remote")]
pub fn open_remote(url: &str) -> Result<Box<dyn Store>, CachePolicyError> {
    let url = check_url(url)?;
    Ok(Box::new(specgraph_core::cache::object::ObjectCache::open(
        url,
    )?))
}

/// Without the `remote` feature an `s3://` cache is a clear error, not a folder named `s3:`.
#[cfg(not(feature = "remote"))]
pub fn open_remote(url: &str) -> Result<Box<dyn Store>, CachePolicyError> {
    let url = check_url(url)?;
    Err(CachePolicyError::NoRemote {
        url: url.to_string(),
    })
}

/// The disk cache's cap: `flag`, else SPECGRAPH_CACHE_SIZE (read through `env`), else 10 GiB.
pub fn cache_cap(
    flag: Option<&str>,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<u64, SizeError> {
    match flag.map(str::to_string).or_else(|| env(CACHE_SIZE_VAR)) {
        None => Ok(DEFAULT_CAP),
        Some(s) => parse_size(&s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn no_env(_: &str) -> Option<String> {
        None
    }

    fn config(cache: Option<&str>, local: Option<&str>, size: Option<&str>) -> CacheConfig {
        CacheConfig {
            cache: cache.map(PathBuf::from),
            local_cache: local.map(PathBuf::from),
            cache_size: size.map(str::to_string),
            no_cache: false,
        }
    }

    fn stores(local: &str, cap: u64, remote: Option<&str>) -> CachePolicy {
        CachePolicy::Stores {
            local: PathBuf::from(local),
            cap,
            remote: remote.map(str::to_string),
        }
    }

    #[test]
    fn by_default_the_folder_beside_the_graph_with_a_10_gib_cap() {
        let p = CacheConfig::default().policy_with(Path::new("graphs/paper.ron"), &no_env);
        assert_eq!(
            p.unwrap(),
            stores("graphs/.specgraph-cache", 10 << 30, None)
        );
        let p = CacheConfig::default().policy_with(Path::new("paper.ron"), &no_env);
        assert_eq!(p.unwrap(), stores("./.specgraph-cache", 10 << 30, None));
    }

    #[test]
    fn a_folder_cache_is_the_cache_and_local_cache_is_not_used() {
        let c = config(Some("/tmp/c"), Some("/tmp/local"), Some("200M"));
        let p = c.policy_with(Path::new("g.ron"), &no_env).unwrap();
        assert_eq!(p, stores("/tmp/c", 200 << 20, None));
    }

    #[test]
    fn an_s3_cache_is_read_through_the_local_cache() {
        let c = config(Some("s3://bucket/prefix"), Some("/tmp/local"), None);
        let p = c.policy_with(Path::new("g/x.ron"), &no_env).unwrap();
        assert_eq!(
            p,
            stores("/tmp/local", DEFAULT_CAP, Some("s3://bucket/prefix"))
        );
        let c = config(Some("s3://bucket/prefix"), None, None);
        let p = c.policy_with(Path::new("g/x.ron"), &no_env).unwrap();
        assert_eq!(
            p,
            stores(
                "g/.specgraph-cache",
                DEFAULT_CAP,
                Some("s3://bucket/prefix")
            )
        );
    }

    #[test]
    fn the_cap_comes_from_the_option_then_the_environment() {
        let env = |k: &str| (k == CACHE_SIZE_VAR).then(|| "1.5K".to_string());
        let p = config(None, None, None).policy_with(Path::new("g.ron"), &env);
        assert_eq!(p.unwrap(), stores("./.specgraph-cache", 1536, None));
        let p = config(None, None, Some("2K")).policy_with(Path::new("g.ron"), &env);
        assert_eq!(p.unwrap(), stores("./.specgraph-cache", 2048, None));
        let bad_env = |k: &str| (k == CACHE_SIZE_VAR).then(|| "lots".to_string());
        let e = config(None, None, None)
            .policy_with(Path::new("g.ron"), &bad_env)
            .unwrap_err();
        assert!(e.to_string().starts_with("cache size `lots`: "), "{e}");
    }

    #[test]
    fn no_cache_is_off_whatever_else_is_given() {
        let mut c = config(Some("s3://bucket/p"), Some("/tmp/l"), Some("lots"));
        c.no_cache = true;
        assert_eq!(
            c.policy_with(Path::new("g.ron"), &no_env).unwrap(),
            CachePolicy::Off
        );
        assert!(CachePolicy::Off.open().unwrap().is_empty());
    }

    #[test]
    fn a_bad_cap_is_a_typed_error_quoting_it() {
        let e = config(None, None, Some("lots"))
            .policy_with(Path::new("g.ron"), &no_env)
            .unwrap_err();
        assert!(matches!(&e, CachePolicyError::Size(s) if s.text == "lots"));
        assert_eq!(
            e.to_string(),
            "cache size `lots`: expected bytes or a number with K, M, G or T (e.g. 10G, 500MiB)"
        );
    }

    #[test]
    fn opening_creates_the_disk_cache_with_its_cap() {
        let dir = tempfile::tempdir().unwrap();
        let local = dir.path().join("cache");
        let c = CacheConfig {
            cache: Some(local.clone()),
            cache_size: Some("1M".into()),
            ..CacheConfig::default()
        };
        let layers = c.open(Path::new("g.ron")).unwrap();
        assert_eq!(layers.stores().len(), 1);
        assert!(local.is_dir());
        let stats = layers.stores()[0].stats().unwrap();
        assert_eq!(stats.cap, Some(1 << 20));
    }

    #[test]
    fn a_cache_folder_that_cannot_be_made_is_a_store_error() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("a-file");
        std::fs::write(&file, b"x").unwrap();
        let c = CacheConfig {
            cache: Some(file.join("cache")),
            ..CacheConfig::default()
        };
        let Err(e) = c.open(Path::new("g.ron")) else {
            panic!("a cache folder under a file opened");
        };
        assert!(matches!(e, CachePolicyError::Store(_)), "{e}");
        assert!(e.to_string().starts_with("cache folder "), "{e}");
    }

    #[test]
    fn an_s3_url_is_recognised_only_with_its_scheme() {
        assert_eq!(remote_url(Path::new("s3://b/p")), Some("s3://b/p"));
        assert_eq!(remote_url(Path::new("./s3://b")), None);
        assert_eq!(remote_url(Path::new("/tmp/cache")), None);
    }

    /// `S3://` and `s3:/` were folders named `S3:` and `s3:`: now errors, before any folder
    /// is made.
    #[test]
    fn a_malformed_cache_url_is_an_error_not_a_folder() {
        let dir = tempfile::tempdir().unwrap();
        let g = dir.path().join("g.ron");
        for url in ["S3://bucket/x", "s3:/bucket/x"] {
            let e = config(Some(url), None, None)
                .policy_with(&g, &no_env)
                .unwrap_err();
            assert!(
                matches!(&e, CachePolicyError::Url(u) if u.suggestion.as_deref() == Some("s3://bucket/x")),
                "{e}"
            );
            assert!(open_remote(url).is_err());
        }
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[cfg(not(feature = "remote"))]
    #[test]
    fn without_the_remote_feature_an_s3_cache_says_so() {
        let Err(e) = open_remote("s3://bucket/p") else {
            panic!("an s3:// cache opened without the remote feature");
        };
        assert!(e.to_string().contains("cargo feature `remote`"), "{e}");
    }
}
