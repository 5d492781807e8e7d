//! `specgraph cache stats|clear|verify`, on a cache folder or an `s3://bucket/prefix` object
//! store (`verify` on a folder only).

use std::path::PathBuf;
use std::time::SystemTime;

use clap::Subcommand;
use specgraph_app::age as app_age;
use specgraph_app::cache as app;
use specgraph_core::cache::disk::DiskCache;
use specgraph_core::cache::Store;

#[derive(Subcommand)]
pub enum CacheAction {
    /// Entries, pixel blobs, size (and the disk cache's cap), oldest and newest use.
    Stats {
        /// Cache folder or `s3://bucket/prefix` (default: `.specgraph-cache/` beside GRAPH, or
        /// in the current folder).
        #[arg(long, value_name = "DIR|s3://BUCKET/PREFIX")]
        cache: Option<PathBuf>,
        /// The disk cache's cap, as `run --cache-size` (default 10GiB or SPECGRAPH_CACHE_SIZE).
        #[arg(long, value_name = "SIZE")]
        cache_size: Option<String>,
        /// A graph whose default cache to inspect.
        graph: Option<PathBuf>,
    },
    /// Delete entries (all, or those unused for more than DAYS days).
    Clear {
        #[arg(long, value_name = "DIR|s3://BUCKET/PREFIX")]
        cache: Option<PathBuf>,
        #[arg(long, value_name = "DAYS")]
        older_than: Option<String>,
        graph: Option<PathBuf>,
    },
    /// Check every entry and blob of a cache folder (checksum, value decodes, blobs present
    /// and matching their hash) and report every problem with its path: symlinks, FIFOs and
    /// devices, names the cache never writes, temporary files of writers that died, orphan
    /// blobs. Exit code 1 if there is any problem.
    Verify {
        #[arg(long, value_name = "DIR")]
        cache: Option<PathBuf>,
        /// Delete what is bad (links as links, never what they point to) and recount the
        /// size ledger; exit code 0 when every problem was removed.
        #[arg(long)]
        repair: bool,
        graph: Option<PathBuf>,
    },
}

fn age(t: Option<SystemTime>) -> String {
    match t.and_then(|t| SystemTime::now().duration_since(t).ok()) {
        Some(d) if d.as_secs() < 120 => format!("{} s ago", d.as_secs()),
        Some(d) if d.as_secs() < 7200 => format!("{} min ago", d.as_secs() / 60),
        Some(d) => format!("{:.1} days ago", d.as_secs_f64() / 86400.0),
        None => "-".into(),
    }
}

/// A size for people: B, KiB, MiB, GiB.
fn human(bytes: u64) -> String {
    let b = bytes as f64;
    match bytes {
        0..1024 => format!("{bytes} B"),
        1024..1048576 => format!("{:.1} KiB", b / 1024.0),
        1048576..1073741824 => format!("{:.1} MiB", b / 1048576.0),
        _ => format!("{:.1} GiB", b / 1073741824.0),
    }
}

/// The cache folder `--cache` names, else the graph's default one, else `.specgraph-cache` in
/// the current folder.
fn cache_dir(cache: &Option<PathBuf>, graph: &Option<PathBuf>) -> PathBuf {
    match (cache, graph) {
        (Some(c), _) => c.clone(),
        (None, Some(g)) => app::default_cache_dir(g),
        (None, None) => PathBuf::from(".specgraph-cache"),
    }
}

/// The store named by `--cache` or a graph; `Ok(None)`: a folder that does not exist.
fn open(
    cache: &Option<PathBuf>,
    graph: &Option<PathBuf>,
    size: Option<&str>,
) -> Result<Option<Box<dyn Store>>, String> {
    if let Some(url) = cache.as_deref().and_then(app::remote_url) {
        return app::open_remote(url).map(Some).map_err(|e| e.to_string());
    }
    let d = cache_dir(cache, graph);
    if !d.exists() {
        println!("{}: no cache", d.display());
        return Ok(None);
    }
    let cap = app::cache_cap(size, &|k| std::env::var(k).ok()).map_err(|e| e.to_string())?;
    DiskCache::open_with_cap(&d, cap)
        .map(|c| Some(Box::new(c) as Box<dyn Store>))
        .map_err(|e| e.to_string())
}

pub fn cache(action: &CacheAction) -> u8 {
    let result = match action {
        CacheAction::Stats {
            cache,
            cache_size,
            graph,
        } => open(cache, graph, cache_size.as_deref()).and_then(|store| {
            let Some(c) = store else { return Ok(()) };
            let s = c.stats().map_err(|e| e.to_string())?;
            let size = match s.cap {
                Some(cap) => format!(
                    "{} of a {} cap ({} of {cap} bytes)",
                    human(s.bytes),
                    human(cap),
                    s.bytes
                ),
                None => format!("{} ({} bytes)", human(s.bytes), s.bytes),
            };
            let mut extra = String::new();
            if s.temps > 0 {
                extra += &format!(", {} temporary files of {}", s.temps, human(s.temp_bytes));
            }
            if s.junk > 0 {
                extra += &format!(
                    ", {} names that are not the cache's (see `specgraph cache verify`)",
                    s.junk
                );
            }
            println!(
                "{}: {} entries, {} blobs of {}{extra}, {size}, oldest used {}, newest used {}",
                c.location(),
                s.entries,
                s.blobs,
                human(s.blob_bytes),
                age(s.oldest),
                age(s.newest)
            );
            Ok(())
        }),
        CacheAction::Clear {
            cache,
            older_than,
            graph,
        } => {
            let older = older_than
                .as_deref()
                .map(app_age::parse_days)
                .transpose()
                .map_err(|e| e.to_string());
            older.and_then(|older| {
                let Some(c) = open(cache, graph, None)? else {
                    return Ok(());
                };
                let r = c.clear(older).map_err(|e| e.to_string())?;
                let mut extra = String::new();
                if r.temps > 0 {
                    extra += &format!(", {} temporary files of dead writers", r.temps);
                }
                if r.links > 0 {
                    extra += &format!(", {} symlinks or special files (the links only)", r.links);
                }
                println!(
                    "{}: removed {} entries and {} blobs{extra}, {}",
                    c.location(),
                    r.entries,
                    r.blobs,
                    human(r.bytes)
                );
                Ok(())
            })
        }
        CacheAction::Verify {
            cache,
            repair,
            graph,
        } => return verify(cache, graph, *repair),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}

/// `cache verify [--repair]`: every problem on its own line; 1 when the folder is not clean
/// (after a repair: when something could not be removed), 2 when it cannot be checked.
fn verify(cache: &Option<PathBuf>, graph: &Option<PathBuf>, repair: bool) -> u8 {
    if let Some(url) = cache.as_deref().and_then(app::remote_url) {
        eprintln!("error: {url}: `cache verify` checks a cache folder, not an object store");
        return 2;
    }
    let d = cache_dir(cache, graph);
    if !d.exists() {
        println!("{}: no cache", d.display());
        return 0;
    }
    let c = match DiskCache::open(&d) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    let r = c.verify(repair);
    for p in &r.problems {
        println!("problem: {p}");
    }
    let left = r.problems.iter().filter(|p| !p.removed).count();
    println!(
        "{}: {} good entries, {} good blobs, {} problems{}",
        c.location(),
        r.entries,
        r.blobs,
        r.problems.len(),
        if repair {
            format!(", {} removed", r.problems.len() - left)
        } else {
            String::new()
        }
    );
    let clean = if repair {
        left == 0
    } else {
        r.problems.is_empty()
    };
    if clean {
        0
    } else {
        1
    }
}
