//! The remote cache: an S3-compatible object store (`--cache s3://bucket/prefix`), through the
//! `object_store` crate, as sccache's and Bazel's remote caches share work between machines.
//!
//! Objects are `<prefix>/v3/<key hex>.entry`, each one whole [`super::entry`] (checksummed, so
//! a corrupt or truncated object is detected by [`super::Layers`], reported, deleted and
//! recomputed), and `<prefix>/v3/blobs/<hash hex>.blob`, the pixel blobs ([`super::blob`]) the
//! entries refer to, uploaded before them and verified by their hash when read. Writes are put-if-absent (`If-None-Match: *`): of two machines writing the
//! same key, the second finds it there, which is harmless because the bytes are the same.
//!
//! Endpoint, region and credentials come from the standard AWS environment variables
//! (`AWS_ENDPOINT_URL`, `AWS_REGION`, `AWS_ACCESS_KEY_ID`, `AWS_SECRET_ACCESS_KEY`,
//! `AWS_SESSION_TOKEN`, …) and, for what they leave unset, from the shared config files
//! (`~/.aws/credentials`, `~/.aws/config`, profile `AWS_PROFILE` or `default`), as every S3
//! tool reads them. An `http://` endpoint is allowed as given (a store on the local network).
//!
//! `object_store` is async; the async stays here: a current-thread tokio runtime owned by the
//! cache runs each request to completion, and the [`Store`] API is synchronous.
//!
//! Time limits ([`Timeouts`], issue 23: an endpoint that accepted and never answered took 300 s
//! to fail), each settable in seconds by an environment variable:
//! - `SPECGRAPH_S3_CONNECT_TIMEOUT` (default 5): a TCP + TLS connection;
//! - `SPECGRAPH_S3_TIMEOUT` (default 30): one HTTP request, body included (raise it for large
//!   blobs over a slow link);
//! - `SPECGRAPH_S3_OPERATION_TIMEOUT` (default 120): one cache operation whole (a put is a
//!   `HEAD` then a `PUT`, each retried up to twice);
//! - the probe of [`ObjectCache::open`] (one small `LIST`) is given at most
//!   [`PROBE_TIMEOUT`] (or the request timeout when that is shorter), so a silent endpoint is
//!   an error within seconds of the start, before any node runs.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, SystemTime};

use futures_util::StreamExt;
use object_store::aws::AmazonS3Builder;
use object_store::path::Path as ObjPath;
use object_store::{
    BackoffConfig, ClientOptions, ObjectStore, ObjectStoreExt, PutMode, PutOptions, PutPayload,
    RetryConfig,
};

use super::blob::BlobRef;
use super::entry::MAX_ENTRY_BYTES;
use super::{CacheError, CacheStats, Cleared, Hash, Key, Store};

mod timeouts;

pub use timeouts::{Timeouts, PROBE_TIMEOUT};

pub struct ObjectCache {
    url: String,
    prefix: ObjPath,
    store: Arc<dyn ObjectStore>,
    rt: tokio::runtime::Runtime,
    timeouts: Timeouts,
}

/// `s3://bucket[/prefix]` split, or None when `s` is not an object-store URL.
pub fn parse_url(s: &str) -> Option<Result<(String, String), String>> {
    let rest = s.strip_prefix("s3://")?;
    let (bucket, prefix) = rest.split_once('/').unwrap_or((rest, ""));
    let shown = crate::excerpt::excerpt(s);
    if bucket.len() < 3 {
        return Some(Err(format!(
            "`{shown}`: a bucket name has at least 3 characters (s3://bucket/prefix)"
        )));
    }
    // object_store panics on a bucket that is not a valid URL host (InvalidUriChar).
    if let Some(c) = bucket
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_')))
    {
        return Some(Err(format!(
            "`{shown}`: a bucket name has only letters, digits, `.`, `-` and `_`, not `{}`",
            c.escape_default()
        )));
    }
    Some(Ok((
        bucket.to_string(),
        prefix.trim_matches('/').to_string(),
    )))
}

impl ObjectCache {
    /// Connect to `s3://bucket/prefix` and check that the bucket can be listed with the given
    /// credentials: an unreachable endpoint, refused credentials or a missing bucket is an
    /// error here, before any node runs. Settings from the process's `AWS_*` variables.
    pub fn open(url: &str) -> Result<ObjectCache, CacheError> {
        Self::open_with(url, std::env::vars().collect())
    }

    /// As [`ObjectCache::open`], with the `AWS_*` variables given (tests, benchmarks).
    pub fn open_with(url: &str, vars: HashMap<String, String>) -> Result<ObjectCache, CacheError> {
        let remote = |reason: String| CacheError::Remote {
            location: url.to_string(),
            reason,
        };
        // The process's TLS provider is ring (see the workspace manifest); a second install
        // (another store, a test) finds it there and is a no-op. rustls deprecates ring's
        // provider for lacking post-quantum key exchange; for a cache's objects, X25519 and
        // TLS 1.3 are what every S3 endpoint offers, and aws-lc-rs's C build doubled a fresh
        // clone's compile.
        #[allow(deprecated)]
        let provider = rustls::crypto::ring::default_provider();
        let _ = provider.install_default();
        let (bucket, prefix) = parse_url(url)
            .unwrap_or_else(|| {
                let shown = crate::excerpt::excerpt(url);
                Err(format!("`{shown}` is not an s3:// URL"))
            })
            .map_err(remote)?;
        let timeouts = Timeouts::from_vars(&vars).map_err(remote)?;
        // The client options first: `with_client_options` replaces them whole, so an
        // `allow_http` (or AWS_ALLOW_HTTP) set before it would be lost ("URL scheme is not
        // allowed").
        let mut b = AmazonS3Builder::new()
            .with_bucket_name(&bucket)
            .with_client_options(
                ClientOptions::new()
                    .with_connect_timeout(timeouts.connect)
                    .with_timeout(timeouts.request),
            );
        for (k, v) in &vars {
            if k.starts_with("AWS_") && !v.is_empty() {
                if let Ok(config_key) = k.to_ascii_lowercase().parse() {
                    b = b.with_config(config_key, v);
                }
            }
        }
        let file = aws_files(&vars);
        let env = |k: &str| vars.get(k).filter(|v| !v.is_empty()).cloned();
        if env("AWS_ACCESS_KEY_ID").is_none() {
            if let (Some(id), Some(secret)) = (
                file.get("aws_access_key_id"),
                file.get("aws_secret_access_key"),
            ) {
                b = b.with_access_key_id(id).with_secret_access_key(secret);
                if let Some(t) = file.get("aws_session_token") {
                    b = b.with_token(t);
                }
            }
        }
        if env("AWS_REGION").or(env("AWS_DEFAULT_REGION")).is_none() {
            if let Some(r) = file.get("region") {
                b = b.with_region(r);
            }
        }
        let endpoint = env("AWS_ENDPOINT_URL_S3")
            .or(env("AWS_ENDPOINT_URL"))
            .or(env("AWS_ENDPOINT"))
            .or_else(|| file.get("endpoint_url").cloned());
        if let Some(e) = &endpoint {
            b = b.with_endpoint(e).with_allow_http(e.starts_with("http://"));
        }
        let store = b
            .with_retry(RetryConfig {
                backoff: BackoffConfig {
                    init_backoff: Duration::from_millis(100),
                    max_backoff: Duration::from_secs(2),
                    base: 2.0,
                },
                max_retries: 2,
                // No retry starts after this much of an operation's time has gone.
                retry_timeout: timeouts.operation.min(Duration::from_secs(20)),
            })
            .build()
            .map_err(|e| remote(format!("cannot configure the S3 client: {e}")))?;
        let mut c = Self::with_store(url, &prefix, Arc::new(store))?;
        c.timeouts = timeouts;
        // The probe: a list of at most one page. It fails on every bad-input case at once,
        // and within seconds on an endpoint that accepts and never answers.
        let limit = timeouts.probe();
        let probe = c.rt.block_on(async {
            tokio::time::timeout(limit, c.store.list_with_delimiter(Some(&c.prefix))).await
        });
        match probe {
            Ok(Ok(_)) => Ok(c),
            Ok(Err(e)) => Err(remote(explain(&e, &bucket, endpoint.as_deref()))),
            Err(_) => Err(remote(format!(
                "no answer from {} within {} s (is the endpoint right and the server up? \
                 SPECGRAPH_S3_TIMEOUT sets the limit, up to {} s here)",
                endpoint.as_deref().unwrap_or("the default AWS endpoint"),
                limit.as_secs_f64(),
                PROBE_TIMEOUT.as_secs()
            ))),
        }
    }

    /// A cache over any `object_store` backend (`url` names it in messages), with no probe.
    pub fn with_store(
        url: &str,
        prefix: &str,
        store: Arc<dyn ObjectStore>,
    ) -> Result<ObjectCache, CacheError> {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|e| CacheError::Remote {
                location: url.to_string(),
                reason: format!("cannot start the I/O runtime: {e}"),
            })?;
        let base = if prefix.is_empty() {
            "v3".to_string()
        } else {
            format!("{prefix}/v3")
        };
        Ok(ObjectCache {
            url: url.to_string(),
            prefix: ObjPath::from(base),
            store,
            rt,
            timeouts: Timeouts::default(),
        })
    }

    /// Run one operation to completion on the cache's runtime, within the operation limit.
    fn bounded<T>(
        &self,
        what: &str,
        op: impl std::future::Future<Output = Result<T, CacheError>>,
    ) -> Result<T, CacheError> {
        let limit = self.timeouts.operation;
        self.rt
            .block_on(async { tokio::time::timeout(limit, op).await })
            .unwrap_or_else(|_| {
                Err(CacheError::Remote {
                    location: self.url.clone(),
                    reason: format!(
                        "{what}: not done within {} s (SPECGRAPH_S3_OPERATION_TIMEOUT)",
                        limit.as_secs_f64()
                    ),
                })
            })
    }

    fn path(&self, key: &Key) -> ObjPath {
        self.prefix.clone().join(format!("{}.entry", key.hex()))
    }

    fn blob_path(&self, hash: &Hash) -> ObjPath {
        self.prefix
            .clone()
            .join("blobs")
            .join(format!("{}.blob", hash.hex()))
    }

    /// Put-if-absent of one object (see [`Store::put`]).
    fn put_object(&self, path: &ObjPath, bytes: &[u8]) -> Result<(), CacheError> {
        let opts = PutOptions {
            mode: PutMode::Create,
            ..PutOptions::default()
        };
        let payload = PutPayload::from(bytes.to_vec());
        self.bounded("write", async {
            // Put-if-absent in two steps: some S3 servers (Garage 2.5) ignore If-None-Match on
            // PUT, and a present object need not be uploaded again.
            if self.store.head(path).await.is_ok() {
                return Ok(());
            }
            match self.store.put_opts(path, payload.clone(), opts).await {
                Ok(_) | Err(object_store::Error::AlreadyExists { .. }) => Ok(()),
                // A server without conditional writes: the object is written whole either way,
                // and an existing one holds the same bytes.
                Err(object_store::Error::NotImplemented { .. })
                | Err(object_store::Error::NotSupported { .. }) => self
                    .store
                    .put(path, payload)
                    .await
                    .map(|_| ())
                    .map_err(|e| self.err("write", e)),
                Err(e) => Err(self.err("write", e)),
            }
        })
    }

    fn delete(&self, path: &ObjPath) -> Result<(), CacheError> {
        self.bounded("delete", async {
            match self.store.delete(path).await {
                Ok(()) | Err(object_store::Error::NotFound { .. }) => Ok(()),
                Err(e) => Err(self.err("delete", e)),
            }
        })
    }

    /// Every entry object and every blob object.
    fn all_objects(
        &self,
    ) -> Result<(Vec<object_store::ObjectMeta>, Vec<object_store::ObjectMeta>), CacheError> {
        self.bounded("list", async {
            let (mut entries, mut blobs) = (Vec::new(), Vec::new());
            let mut s = self.store.list(Some(&self.prefix));
            while let Some(m) = s.next().await {
                let m = m.map_err(|e| self.err("list", e))?;
                if m.location.as_ref().ends_with(".entry") {
                    entries.push(m);
                } else if m.location.as_ref().ends_with(".blob") {
                    blobs.push(m);
                }
            }
            Ok((entries, blobs))
        })
    }

    fn err(&self, what: &str, e: object_store::Error) -> CacheError {
        CacheError::Remote {
            location: self.url.clone(),
            reason: format!("{what}: {e}"),
        }
    }
}

/// A human reason for a failed request: which of the usual three it is.
fn explain(e: &object_store::Error, bucket: &str, endpoint: Option<&str>) -> String {
    // The whole chain of causes: the HTTP client's "connection refused" is a few levels down.
    let mut text = e.to_string();
    let mut cause = std::error::Error::source(e);
    while let Some(c) = cause {
        let t = c.to_string();
        if !text.contains(&t) {
            text = format!("{text}: {t}");
        }
        cause = c.source();
    }
    let at = endpoint.unwrap_or("the default AWS endpoint");
    if text.contains("NoSuchBucket") || matches!(e, object_store::Error::NotFound { .. }) {
        format!("bucket `{bucket}` does not exist at {at} (create it, or fix the URL)")
    } else if text.contains("InvalidAccessKeyId")
        || text.contains("SignatureDoesNotMatch")
        || text.contains("AccessDenied")
        || text.contains("403")
        || text.contains("Forbidden")
        || matches!(e, object_store::Error::Unauthenticated { .. })
        || matches!(e, object_store::Error::PermissionDenied { .. })
    {
        format!(
            "credentials refused by {at} (check AWS_ACCESS_KEY_ID / AWS_SECRET_ACCESS_KEY or \
             ~/.aws/credentials): {text}"
        )
    } else if text.contains("onnect")
        || text.contains("refused")
        || text.contains("dns")
        || text.contains("timed out")
        || text.contains("error sending request")
    {
        format!("cannot reach {at} (is the endpoint right and the server up?): {text}")
    } else {
        text
    }
}

/// The profile's settings from `~/.aws/credentials` and `~/.aws/config` (or the files that
/// `AWS_SHARED_CREDENTIALS_FILE` / `AWS_CONFIG_FILE` name).
fn aws_files(vars: &HashMap<String, String>) -> HashMap<String, String> {
    let home = vars.get("HOME").map(PathBuf::from);
    let file = |var: &str, name: &str| {
        vars.get(var)
            .map(PathBuf::from)
            .or_else(|| home.as_ref().map(|h| h.join(".aws").join(name)))
    };
    let profile = vars
        .get("AWS_PROFILE")
        .cloned()
        .unwrap_or_else(|| "default".into());
    let mut out = HashMap::new();
    // In `config`, a profile other than default is `[profile NAME]`.
    let sections = [
        (
            file("AWS_SHARED_CREDENTIALS_FILE", "credentials"),
            profile.clone(),
        ),
        (
            file("AWS_CONFIG_FILE", "config"),
            if profile == "default" {
                profile.clone()
            } else {
                format!("profile {profile}")
            },
        ),
    ];
    for (path, section) in sections {
        // Bounded like every input: a FIFO or /dev/zero named by AWS_CONFIG_FILE is skipped.
        let text = path.and_then(|p| crate::files::read_text_limited(&p, 1 << 20).ok());
        let Some(text) = text else {
            continue;
        };
        let mut inside = false;
        for line in text.lines().map(str::trim) {
            if let Some(s) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
                inside = s.trim() == section;
            } else if inside {
                if let Some((k, v)) = line.split_once('=') {
                    out.entry(k.trim().to_string())
                        .or_insert_with(|| v.trim().to_string());
                }
            }
        }
    }
    out
}

impl Store for ObjectCache {
    fn location(&self) -> String {
        self.url.clone()
    }

    fn location_of(&self, key: &Key) -> String {
        format!("{} (object {})", self.url, self.path(key))
    }

    fn get(&self, key: &Key) -> Result<Option<Vec<u8>>, CacheError> {
        let path = self.path(key);
        self.bounded("read", async {
            let r = match self.store.get(&path).await {
                Ok(r) => r,
                Err(object_store::Error::NotFound { .. }) => return Ok(None),
                Err(e) => return Err(self.err("read", e)),
            };
            // Check the size before allocating.
            if r.meta.size > MAX_ENTRY_BYTES {
                return Err(CacheError::Corrupt {
                    location: self.location_of(key),
                    reason: "object is larger than any entry specgraph writes".into(),
                });
            }
            let bytes = r.bytes().await.map_err(|e| self.err("read", e))?;
            Ok(Some(bytes.to_vec()))
        })
    }

    fn put(&self, key: &Key, entry: &[u8], _blobs: &[BlobRef]) -> Result<(), CacheError> {
        // No LRU here (a bucket's lifecycle rules, or `cache clear`, expire objects): nothing
        // to touch.
        self.put_object(&self.path(key), entry)
    }

    fn remove(&self, key: &Key) -> Result<(), CacheError> {
        let path = self.path(key);
        self.bounded("delete", async {
            match self.store.delete(&path).await {
                Ok(()) | Err(object_store::Error::NotFound { .. }) => Ok(()),
                Err(e) => Err(self.err("delete", e)),
            }
        })
    }

    fn stats(&self) -> Result<CacheStats, CacheError> {
        let mut s = CacheStats::default();
        let (entries, blobs) = self.all_objects()?;
        for m in entries {
            s.entries += 1;
            s.bytes += m.size;
            let t = SystemTime::from(m.last_modified);
            s.oldest = Some(s.oldest.map_or(t, |o| o.min(t)));
            s.newest = Some(s.newest.map_or(t, |n| n.max(t)));
        }
        for m in blobs {
            s.blobs += 1;
            s.blob_bytes += m.size;
            s.bytes += m.size;
        }
        Ok(s)
    }

    fn clear(&self, older_than: Option<Duration>) -> Result<Cleared, CacheError> {
        let now = SystemTime::now();
        let old = |m: &object_store::ObjectMeta| {
            let age = now
                .duration_since(SystemTime::from(m.last_modified))
                .unwrap_or_default();
            older_than.is_none_or(|d| age > d)
        };
        let mut c = Cleared::default();
        let (entries, blobs) = self.all_objects()?;
        // Objects are not touched on use here, so an old blob may be referred to by a recent
        // entry: the blobs the surviving entries list are kept.
        let mut kept = std::collections::HashSet::new();
        for m in &entries {
            if old(m) {
                self.delete(&m.location)?;
                c.entries += 1;
                c.bytes += m.size;
            } else if let Some(key) = m
                .location
                .filename()
                .and_then(|f| f.strip_suffix(".entry"))
                .and_then(Hash::from_hex)
            {
                let Some(bytes) = self.get(&key)? else {
                    continue;
                };
                // An entry that does not parse keeps nothing (it is a miss when read).
                if let Ok(e) = super::entry::parse(bytes, &key) {
                    kept.extend(e.blobs().into_iter().map(|r| r.hash));
                }
            }
        }
        for m in &blobs {
            let hash = m
                .location
                .filename()
                .and_then(|f| f.strip_suffix(".blob"))
                .and_then(Hash::from_hex);
            if old(m) && !hash.is_some_and(|h| kept.contains(&h)) {
                self.delete(&m.location)?;
                c.blobs += 1;
                c.bytes += m.size;
            }
        }
        Ok(c)
    }

    fn blob_location(&self, hash: &Hash) -> String {
        format!("{} (object {})", self.url, self.blob_path(hash))
    }

    fn get_blob(&self, hash: &Hash, out: &mut [u8]) -> Result<bool, CacheError> {
        let path = self.blob_path(hash);
        self.bounded("read", async {
            let r = match self.store.get(&path).await {
                Ok(r) => r,
                Err(object_store::Error::NotFound { .. }) => return Ok(false),
                Err(e) => return Err(self.err("read", e)),
            };
            if r.meta.size != out.len() as u64 {
                return Err(CacheError::Corrupt {
                    location: self.blob_location(hash),
                    reason: format!(
                        "blob holds {} bytes, its entry says {}",
                        r.meta.size,
                        out.len()
                    ),
                });
            }
            let bytes = r.bytes().await.map_err(|e| self.err("read", e))?;
            if bytes.len() != out.len() {
                return Err(CacheError::Corrupt {
                    location: self.blob_location(hash),
                    reason: "blob is truncated".into(),
                });
            }
            out.copy_from_slice(&bytes);
            Ok(true)
        })
    }

    fn put_blob(&self, hash: &Hash, bytes: &[u8]) -> Result<(), CacheError> {
        self.put_object(&self.blob_path(hash), bytes)
    }

    fn touch_blob(&self, hash: &Hash) -> Result<bool, CacheError> {
        // No LRU to feed: only whether it is there.
        let path = self.blob_path(hash);
        self.bounded("read", async {
            match self.store.head(&path).await {
                Ok(_) => Ok(true),
                Err(object_store::Error::NotFound { .. }) => Ok(false),
                Err(e) => Err(self.err("read", e)),
            }
        })
    }

    fn remove_blob(&self, hash: &Hash) -> Result<(), CacheError> {
        self.delete(&self.blob_path(hash))
    }
}

#[cfg(test)]
mod tests {
    use super::super::{entry, Hash, Layers};
    use super::*;

    /// `object_store`'s in-memory backend: the same trait the S3 client implements, so this
    /// exercises every request this cache makes (a real S3 server is in tests/cluster.rs).
    fn memory() -> (ObjectCache, Arc<dyn ObjectStore>) {
        let store: Arc<dyn ObjectStore> = Arc::new(object_store::memory::InMemory::new());
        let c = ObjectCache::with_store("s3://mem/pre", "pre", store.clone()).unwrap();
        (c, store)
    }

    fn entry_of(key: &Key, v: &[u8]) -> Vec<u8> {
        entry::encode(
            key,
            &[entry::OutputRef {
                name: "out",
                hash: Hash::of(v),
                byte_size: v.len() as u64,
                blobs: &[],
                bytes: v,
            }],
        )
    }

    #[test]
    fn put_get_stats_clear_and_put_if_absent() {
        let (c, store) = memory();
        let k = Hash::of(b"k");
        assert!(c.get(&k).unwrap().is_none());
        let e = entry_of(&k, b"value");
        c.put(&k, &e, &[]).unwrap();
        assert_eq!(c.get(&k).unwrap().unwrap(), e);
        // A second writer of the key leaves the first object alone.
        c.put(&k, &entry_of(&k, b"other"), &[]).unwrap();
        assert_eq!(c.get(&k).unwrap().unwrap(), e);
        let path = ObjPath::from(format!("pre/v3/{}.entry", k.hex()));
        assert!(
            c.rt.block_on(store.head(&path)).is_ok(),
            "the documented layout"
        );
        let s = c.stats().unwrap();
        assert_eq!((s.entries, s.bytes), (1, e.len() as u64));
        assert_eq!(
            c.clear(Some(Duration::from_secs(3600))).unwrap(),
            Cleared::default()
        );
        assert_eq!(c.clear(None).unwrap().bytes, e.len() as u64);
        assert_eq!(c.stats().unwrap().entries, 0);
    }

    #[test]
    fn a_truncated_remote_entry_is_reported_deleted_and_recomputed_never_trusted() {
        let (c, _) = memory();
        let k = Hash::of(b"k");
        let e = entry_of(&k, &[9u8; 1000]);
        c.put(&k, &e[..e.len() - 10], &[]).unwrap();
        let layers = Layers::new(vec![Box::new(c)]);
        let mut w = Vec::new();
        assert!(layers.get(&k, &mut w).is_none());
        assert!(
            w[0].contains("corrupt cache entry s3://mem/pre") && w[0].contains("deleted"),
            "{w:?}"
        );
        // Deleted: the recomputed entry can be written and is then read back whole.
        layers.put(&k, &e, &[], &mut w);
        assert!(layers.get(&k, &mut w).is_some());
        assert_eq!(w.len(), 1, "{w:?}");
    }

    #[test]
    fn a_remote_hit_is_copied_into_the_local_disk_cache() {
        let dir = tempfile::tempdir().unwrap();
        let (c, _) = memory();
        let k = Hash::of(b"k");
        let e = entry_of(&k, b"shared");
        c.put(&k, &e, &[]).unwrap();
        let local = super::super::disk::DiskCache::open(dir.path()).unwrap();
        let path = local.entry_path(&k);
        let layers = Layers::new(vec![Box::new(local), Box::new(c)]);
        let mut w = Vec::new();
        let hit = layers.get(&k, &mut w).unwrap();
        assert_eq!(hit.layer, 1);
        assert_eq!(std::fs::read(path).unwrap(), e, "read-through");
        assert_eq!(layers.get(&k, &mut w).unwrap().layer, 0);
        assert!(w.is_empty(), "{w:?}");
    }

    #[test]
    fn urls() {
        assert_eq!(
            parse_url("s3://bucket/a/b/").unwrap().unwrap(),
            ("bucket".into(), "a/b".into())
        );
        assert!(parse_url("s3://ab/x").unwrap().is_err());
        assert!(parse_url("/tmp/cache").is_none());
    }
}
