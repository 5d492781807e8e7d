//! Issue 21's disk-cache figure: the time of a `put` against the number of entries already in
//! the cache, 100 → 1 000 → 10 000 → 100 000 small entries. The cache keeps its size in a
//! ledger (`v3/size`; eviction scans only past the cap), so the figures must be flat within
//! noise, the first put of a process included; before, every put listed and stat-ed the whole
//! folder, and then (until the ledger) the first put of every process did.
//!
//! The folder is pre-filled quickly (valid entry files written directly, without fsync or
//! ledger: the figure is about the puts, not the filling); the ledger is then deleted and
//! rebuilt by one put (its scan, timed apart: what the first put after an upgrade costs), and
//! a fresh `DiskCache` — a new process, as far as the cache knows — makes one put (timed
//! apart) and a batch of real puts of new small entries, timed. Each size is measured in 3 rounds (a new batch each), interleaved
//! with nothing else; the median per-put time is printed with its ratio to the 100-entry one.

use std::path::Path;
use std::time::Instant;

use specgraph_core::cache::disk::DiskCache;
use specgraph_core::cache::{entry, Hash, Store};

fn small_entry(key: &Hash) -> Vec<u8> {
    let v = vec![7u8; 200];
    entry::encode(
        key,
        &[entry::OutputRef {
            name: "out",
            hash: Hash::of(&v),
            byte_size: 200,
            blobs: &[],
            bytes: &v,
        }],
    )
}

/// Write entries `from..to` straight into the folder layout (no fsync, no size bookkeeping).
fn fill(cache: &DiskCache, from: u64, to: u64) {
    for i in from..to {
        let key = Hash::of(format!("fill-{i}").as_bytes());
        let path = cache.entry_path(&key);
        if let Some(d) = path.parent() {
            let _ = std::fs::create_dir_all(d);
        }
        std::fs::write(&path, small_entry(&key)).expect("pre-fill");
    }
}

pub fn run() {
    println!("== cache-put (disk-cache put time against the entries already there) ==");
    let tmp = tempfile::tempdir().expect("temp dir");
    let root: &Path = tmp.path();
    let sizes = [100u64, 1_000, 10_000, 100_000];
    let batch = 200;
    let mut filled = 0;
    let mut n = 0u64;
    let mut base = None;
    for &size in &sizes {
        let t = Instant::now();
        fill(&DiskCache::open(root).expect("cache"), filled, size);
        let fill_s = t.elapsed().as_secs_f64();
        filled = size;
        let _ = std::fs::remove_file(root.join("v3/size"));
        let t = Instant::now();
        n += 1;
        let key = Hash::of(format!("put-{n}").as_bytes());
        DiskCache::open(root)
            .expect("cache")
            .put(&key, &small_entry(&key), &[])
            .expect("put");
        let rebuild = t.elapsed().as_secs_f64() * 1e3;
        let mut per_put = Vec::new();
        let mut first = Vec::new();
        for _ in 0..3 {
            let cache = DiskCache::open(root).expect("cache");
            let mut put = || {
                n += 1;
                let key = Hash::of(format!("put-{n}").as_bytes());
                cache.put(&key, &small_entry(&key), &[]).expect("put");
            };
            let t = Instant::now();
            put();
            first.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            for _ in 0..batch {
                put();
            }
            per_put.push(t.elapsed().as_secs_f64() * 1e6 / batch as f64);
        }
        let med = |mut v: Vec<f64>| {
            v.sort_by(|a, b| a.total_cmp(b));
            v[v.len() / 2]
        };
        let (us, first) = (med(per_put), med(first));
        let b = *base.get_or_insert(us);
        println!(
            "{size:>7} entries: put {us:.1} µs (median of 3 batches of {batch}), ratio to 100 \
             entries {:.2}; the first put of a process {first:.2} ms; the put that rebuilds a \
             missing ledger (one scan of the folder) {rebuild:.1} ms; pre-fill {fill_s:.1} s",
            us / b
        );
    }
}
