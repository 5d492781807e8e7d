//! `specgraph cache stats|clear`.

use std::path::PathBuf;
use std::time::{Duration, SystemTime};

use clap::Subcommand;
use specgraph_core::cache::disk::DiskCache;

#[derive(Subcommand)]
pub enum CacheAction {
    /// Entries, size, oldest and newest use.
    Stats {
        /// Cache folder (default: `.specgraph-cache/` beside GRAPH, or in the current folder).
        #[arg(long, value_name = "DIR")]
        cache: Option<PathBuf>,
        /// A graph whose default cache to inspect.
        graph: Option<PathBuf>,
    },
    /// Delete entries (all, or those unused for more than DAYS days).
    Clear {
        #[arg(long, value_name = "DIR")]
        cache: Option<PathBuf>,
        #[arg(long, value_name = "DAYS")]
        older_than: Option<f64>,
        graph: Option<PathBuf>,
    },
}

fn dir(cache: &Option<PathBuf>, graph: &Option<PathBuf>) -> PathBuf {
    match (cache, graph) {
        (Some(c), _) => c.clone(),
        (None, Some(g)) => crate::run_cmd::default_cache_dir(g),
        (None, None) => PathBuf::from(".specgraph-cache"),
    }
}

fn age(t: Option<SystemTime>) -> String {
    match t.and_then(|t| SystemTime::now().duration_since(t).ok()) {
        Some(d) if d.as_secs() < 120 => format!("{} s ago", d.as_secs()),
        Some(d) if d.as_secs() < 7200 => format!("{} min ago", d.as_secs() / 60),
        Some(d) => format!("{:.1} days ago", d.as_secs_f64() / 86400.0),
        None => "-".into(),
    }
}

pub fn cache(action: &CacheAction) -> u8 {
    match action {
        CacheAction::Stats { cache, graph } => {
            let d = dir(cache, graph);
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
            let s = c.stats();
            println!(
                "{}: {} entries, {:.2} MiB, oldest used {}, newest used {}",
                d.display(),
                s.entries,
                s.bytes as f64 / (1 << 20) as f64,
                age(s.oldest),
                age(s.newest)
            );
            0
        }
        CacheAction::Clear {
            cache,
            older_than,
            graph,
        } => {
            let d = dir(cache, graph);
            if !d.exists() {
                println!("{}: no cache", d.display());
                return 0;
            }
            let older = match older_than {
                Some(days) if !(days.is_finite() && *days >= 0.0) => {
                    eprintln!("error: --older-than must be a non-negative number of days");
                    return 2;
                }
                Some(days) => Some(Duration::from_secs_f64(days * 86400.0)),
                None => None,
            };
            let c = match DiskCache::open(&d) {
                Ok(c) => c,
                Err(e) => {
                    eprintln!("error: {e}");
                    return 2;
                }
            };
            let (n, bytes) = c.clear(older);
            println!(
                "{}: removed {n} entries, {:.2} MiB",
                d.display(),
                bytes as f64 / (1 << 20) as f64
            );
            0
        }
    }
}
