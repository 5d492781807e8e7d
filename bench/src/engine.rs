//! Engine figures (issue: the engine):
//! - the overhead of a fully cached run of `graphs/colorimetry.ron`, in process (a fresh engine
//!   reading every node from the disk cache) and through the CLI (process start included),
//!   beside the uncached run;
//! - disk-cache read throughput (read + verify + decode of a 1920×1080×6 float image) as a
//!   ratio to `std::fs::read` of the same entry file;
//! - the cost of durable writes (issue 14): an uncached run of `colorimetry.ron` storing every
//!   node in the disk cache, and a cache write of the 1920×1080×6 image entry, each with the
//!   fsyncs of `specgraph_core::atomic` (the default) beside the same without them.

use std::process::Command;
use std::sync::Arc;

use specgraph_core::cache::blob::BlobData;
use specgraph_core::cache::disk::DiskCache;
use specgraph_core::cache::{Hash, Layers, NodeResult, Output, Store};
use specgraph_core::exec::{Engine, Quiet, RunOptions};
use specgraph_core::graph;
use specgraph_core::{ChannelLayout, Image, Value};

use crate::timing::{median_ms, repo};

pub fn run() {
    println!("== engine ==");
    let reg = specgraph_nodes::builtin_registry();
    let tmp = tempfile::tempdir().expect("temp dir");
    let gdir = tmp.path().join("graphs");
    std::fs::create_dir_all(&gdir).expect("graphs dir");
    let gpath = gdir.join("colorimetry.ron");
    std::fs::copy(repo().join("graphs/colorimetry.ron"), &gpath).expect("copy graph");
    let g = graph::load_file(&gpath, &reg, &[]).expect("graph loads");
    let cache_dir = tmp.path().join("cache");
    let opts = RunOptions::default();

    let uncached = median_ms(5, || Engine::new(None).run(&g, &opts, &Quiet).expect("run"));
    Engine::new(DiskCache::open(&cache_dir).ok())
        .run(&g, &opts, &Quiet)
        .expect("run");
    let cached = median_ms(20, || {
        let e = Engine::new(DiskCache::open(&cache_dir).ok());
        let r = e.run(&g, &opts, &Quiet).expect("run");
        assert!(r.nodes.iter().all(|n| n.status.word() == "cached"));
        r
    });
    println!(
        "colorimetry.ron fully cached run (in process, disk cache): {cached:.2} ms  (uncached: {uncached:.2} ms, ratio {:.2})",
        cached / uncached
    );

    let exe = repo().join("target/release/specgraph");
    if exe.exists() {
        let cli = |extra: &[&str]| {
            median_ms(7, || {
                let out = Command::new(&exe)
                    .args(["run", gpath.to_str().unwrap_or_default(), "--cache"])
                    .arg(&cache_dir)
                    .args(extra)
                    .output()
                    .expect("specgraph runs");
                assert!(out.status.success());
            })
        };
        let cached_cli = cli(&[]);
        let version = median_ms(7, || {
            Command::new(&exe).arg("--version").output().expect("runs")
        });
        println!(
            "colorimetry.ron fully cached run (CLI, wall): {cached_cli:.2} ms  (process start `specgraph --version`: {version:.2} ms; overhead beyond start {:.2} ms)",
            cached_cli - version
        );
    } else {
        println!("(build target/release/specgraph for the CLI figure: cargo build --release)");
    }

    // Disk-cache read throughput: the entry and its pixel blob.
    let (key, entry, blobs) = image_entry(b"throughput");
    let cache = DiskCache::open(&tmp.path().join("tp")).expect("cache");
    let path = cache.blob_path(&blobs[0].0.hash);
    let mut w = Vec::new();
    let layers = Layers::new(vec![Box::new(cache)]);
    layers.put(&key, &entry, &blobs, &mut w);
    assert!(w.is_empty(), "{w:?}");
    let mb = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0) as f64 / 1e6;
    let raw = median_ms(9, || std::fs::read(&path).expect("read"));
    let via_cache = median_ms(9, || read_and_decode(&layers, &key));
    println!(
        "disk-cache read of a {mb:.1} MB image (entry + blob: read + checksum + blob hash + decode): {via_cache:.2} ms = {:.0} MB/s; std::fs::read of the blob: {raw:.2} ms = {:.0} MB/s; ratio {:.2}",
        mb / via_cache * 1e3,
        mb / raw * 1e3,
        via_cache / raw
    );

    // Durability: the same cache writes with and without fsync (file before the rename,
    // folder after it). Each write is the image's blob under a fresh name, so every one
    // really writes 49.8 MB.
    let bytes = specgraph_core::cache::blob::le_bytes(&blobs[0].1).into_owned();
    let writer = DiskCache::open(&tmp.path().join("tp")).expect("cache");
    let mut n = 0u32;
    let mut put_ms = |durable: bool| {
        specgraph_core::atomic::set_durable(durable);
        let mut times: Vec<f64> = (0..9)
            .map(|_| {
                n += 1;
                let name = Hash::of(format!("put-{n}").as_bytes());
                let t = std::time::Instant::now();
                writer.put_blob(&name, &bytes).expect("put");
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        specgraph_core::atomic::set_durable(true);
        times.sort_by(|a, b| a.total_cmp(b));
        times[times.len() / 2]
    };
    let (put_sync, put_nosync) = (put_ms(true), put_ms(false));
    println!(
        "disk-cache write of the {mb:.1} MB image blob: {put_sync:.2} ms with fsync, {put_nosync:.2} ms without; ratio {:.2}",
        put_sync / put_nosync
    );
    let run_ms = |durable: bool| {
        specgraph_core::atomic::set_durable(durable);
        let ms = median_ms(5, || {
            let dir = tempfile::tempdir_in(tmp.path()).expect("temp dir");
            let e = Engine::new(DiskCache::open(dir.path()).ok());
            e.run(&g, &opts, &Quiet).expect("run")
        });
        specgraph_core::atomic::set_durable(true);
        ms
    };
    let (run_sync, run_nosync) = (run_ms(true), run_ms(false));
    println!(
        "colorimetry.ron uncached run into an empty disk cache: {run_sync:.2} ms with fsync, {run_nosync:.2} ms without; ratio {:.2}",
        run_sync / run_nosync
    );
}

/// A cache entry of one 1920×1080×6 float image (its 49.8 MB of pixels one blob), under a key
/// made from `tag`: (key, entry, blobs).
pub fn image_entry(tag: &[u8]) -> (Hash, Vec<u8>, Vec<BlobData>) {
    let (w, h, c) = (1920, 1080, 6);
    let data: Vec<f32> = (0..w * h * c).map(|i| (i % 977) as f32 * 0.001).collect();
    let img = Value::Image(Image::new(
        w,
        h,
        ChannelLayout::Named((0..c).map(|i| format!("b{i}")).collect()),
        data,
    ));
    let mut r = NodeResult::default();
    r.outputs.insert(
        "out".into(),
        Output::of(Arc::new(img)).expect("the image encodes"),
    );
    let key = Hash::of(tag);
    let (entry, blobs) = r.to_entry(&key).expect("entry");
    (key, entry, blobs)
}

/// Read `key` through `layers` (verify the checksum) and decode its value.
pub fn read_and_decode(layers: &Layers, key: &Hash) -> Arc<Value> {
    let mut warnings = Vec::new();
    let hit = layers.get(key, &mut warnings).expect("hit");
    assert!(warnings.is_empty(), "{warnings:?}");
    let v = hit.result.outputs["out"].value().expect("decodes").clone();
    v
}
