//! Cluster figures (issue 12), each against a baseline measured in the same run:
//! - remote-cache read throughput of a 49.8 MB entry (GET + checksum + decode, from an S3
//!   server) as a ratio to the local disk cache's read of the same entry;
//! - wall time of the sharded render of `graphs/paper.ron` by 2 worker processes (one core
//!   each, as two machines) as a ratio to 1 worker process (goal ≤ 0.55 on 2 cores); it needs
//!   no S3 server (the workers share a local disk cache, as machines share a bucket), and
//!   `cluster-shards` runs it alone;
//! - the per-shard overhead (process start, reading the upstream entries, writing the shard,
//!   and assembling) as a fraction of the render;
//! - the relight run against the fully cached run, for this build and, when
//!   SPECGRAPH_BENCH_BASELINE_EXE names an older `specgraph` binary, for that one (issue 14's
//!   lazy decoding: before/after in one run).
//!
//! The S3 figure needs a server: it reads SPECGRAPH_TEST_S3_* as `.ci/setup-cluster.sh`
//! exports them (`source .ci/lib.sh; source .ci/setup-cluster.sh`), else it says it skipped.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Instant;

use crate::timing::repo;

/// The sharded-render figure alone (`cluster-shards`): no S3 server, no relight runs; for this
/// build and, when SPECGRAPH_BENCH_BASELINE_EXE names an older `specgraph`, for that one.
pub fn run_shards() {
    println!("== cluster: sharded render ==");
    sharded_render(&repo().join("target/release/specgraph"), " (this build)");
    if let Some(before) = std::env::var_os("SPECGRAPH_BENCH_BASELINE_EXE") {
        sharded_render(Path::new(&before), " (SPECGRAPH_BENCH_BASELINE_EXE)");
    }
}

pub fn run() {
    println!("== cluster ==");
    remote_throughput();
    let exe = repo().join("target/release/specgraph");
    sharded_render(&exe, "");
    let before = std::env::var_os("SPECGRAPH_BENCH_BASELINE_EXE").map(std::path::PathBuf::from);
    let mut builds = vec![(exe.as_path(), " (this build)")];
    if let Some(b) = &before {
        builds.push((b.as_path(), " (SPECGRAPH_BENCH_BASELINE_EXE)"));
    }
    crate::relight::cli_relight_rounds(&builds, 9);
}

#[cfg(not(feature = "remote"))]
fn remote_throughput() {
    println!("remote-cache throughput: SKIPPED, built without the `remote` feature");
}

#[cfg(feature = "remote")]
fn remote_throughput() {
    use crate::engine::{image_entry, read_and_decode};
    use crate::timing::median_ms;
    use specgraph_core::cache::disk::DiskCache;
    use specgraph_core::cache::object::ObjectCache;
    use specgraph_core::cache::Layers;

    let var = |k: &str| std::env::var(k).ok();
    let (Some(endpoint), Some(bucket), Some(id), Some(secret)) = (
        var("SPECGRAPH_TEST_S3_ENDPOINT"),
        var("SPECGRAPH_TEST_S3_BUCKET"),
        var("SPECGRAPH_TEST_S3_KEY_ID"),
        var("SPECGRAPH_TEST_S3_SECRET"),
    ) else {
        println!(
            "remote-cache throughput: SKIPPED, no S3 server (SPECGRAPH_TEST_S3_* unset; `source \
             .ci/lib.sh; source .ci/setup-cluster.sh` starts SeaweedFS)"
        );
        return;
    };
    let vars: std::collections::HashMap<String, String> = [
        ("AWS_ENDPOINT_URL", endpoint.clone()),
        ("AWS_ACCESS_KEY_ID", id),
        ("AWS_SECRET_ACCESS_KEY", secret),
        (
            "AWS_REGION",
            var("SPECGRAPH_TEST_S3_REGION").unwrap_or_else(|| "us-east-1".into()),
        ),
        ("HOME", "/nonexistent".into()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    let url = format!("s3://{bucket}/bench-{}", std::process::id());
    let remote = match ObjectCache::open_with(&url, vars) {
        Ok(r) => r,
        Err(e) => {
            println!("remote-cache throughput: cannot open {url}: {e}");
            return;
        }
    };
    let tmp = tempfile::tempdir().expect("temp dir");
    let local = DiskCache::open(tmp.path()).expect("disk cache");
    let (key, entry, blobs) = image_entry(b"remote throughput");
    let mb = (entry.len() as u64 + blobs.iter().map(|b| b.0.len).sum::<u64>()) as f64 / 1e6;
    let local = Layers::new(vec![Box::new(local)]);
    let remote = Layers::new(vec![Box::new(remote)]);
    let mut w = Vec::new();
    local.put(&key, &entry, &blobs, &mut w);
    let t = Instant::now();
    remote.put(&key, &entry, &blobs, &mut w);
    let put_ms = t.elapsed().as_secs_f64() * 1e3;
    assert!(w.is_empty(), "{w:?}");
    // Interleaved medians, so both see the same load.
    let (mut l, mut r) = (Vec::new(), Vec::new());
    for _ in 0..7 {
        l.push(median_ms(1, || read_and_decode(&local, &key)));
        r.push(median_ms(1, || read_and_decode(&remote, &key)));
    }
    let med = |mut v: Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    };
    let (l, r) = (med(l), med(r));
    println!(
        "remote-cache read of a {mb:.1} MB entry (GET from the S3 server at {endpoint} + \
         checksum + decode): {r:.1} ms = {:.0} MB/s; local disk cache: {l:.1} ms = {:.0} MB/s; remote/local \
         time ratio {:.2} (throughput {:.2} of local); one PUT {put_ms:.0} ms",
        mb / r * 1e3,
        mb / l * 1e3,
        r / l,
        l / r
    );
    if let Some(store) = remote.stores().first() {
        let _ = store.clear(None);
    }
}

/// `specgraph run graphs/paper.ron ARGS…` in `dir`, started.
fn spawn(exe: &Path, dir: &Path, args: &[&str]) -> Child {
    Command::new(exe)
        .current_dir(dir)
        .args(["run", "graphs/paper.ron", "--set", "trace.spp=32"])
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("specgraph starts")
}

fn wait_ok(c: Child) {
    let o = c.wait_with_output().expect("waits");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The `ms` of node `id` in a stats file.
fn node_ms(stats: &Path, id: &str) -> f64 {
    let text = std::fs::read_to_string(stats).unwrap_or_default();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
    v["nodes"]
        .as_array()
        .and_then(|n| n.iter().find(|n| n["id"] == id))
        .and_then(|n| n["ms"].as_f64())
        .unwrap_or(f64::NAN)
}

fn sharded_render(exe: &Path, label: &str) {
    if !exe.is_file() {
        println!(
            "({} is missing: build it for the sharded render with cargo build --release)",
            exe.display()
        );
        return;
    }
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path();
    std::fs::create_dir_all(dir.join("graphs")).expect("graphs folder");
    std::fs::copy(
        repo().join("graphs/paper.ron"),
        dir.join("graphs/paper.ron"),
    )
    .expect("copy paper.ron");
    // Every node upstream of the render, cached once; each measured run starts from a copy
    // of that cache, so its time is the render, its process and its cache traffic.
    let upstream_only = dir.join("upstream");
    wait_ok(spawn(
        exe,
        dir,
        &[
            "--cache",
            upstream_only.to_str().unwrap_or_default(),
            "--target",
            "env",
            "--target",
            "paint",
        ],
    ));
    let copy = |name: &str| {
        let d = dir.join(name);
        let _ = std::fs::remove_dir_all(&d);
        copy_dir(&upstream_only, &d);
        d
    };
    // Paired rounds: each round times the 1-worker run and the 2 workers back to back, so
    // both see the same load; the ratio's spread over the rounds is printed with its median.
    let reps = 5;
    let (mut one, mut two, mut seq_sum, mut assemble, mut render, mut ratio) = (
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
    );
    for i in 0..reps {
        // 1 worker: the whole render in one process on one core.
        let c1 = copy(&format!("one{i}"));
        let stats = dir.join(format!("one{i}.json"));
        let t = Instant::now();
        wait_ok(spawn(
            exe,
            dir,
            &[
                "-j",
                "1",
                "--shard",
                "0/1",
                "--cache",
                c1.to_str().unwrap_or_default(),
                "--stats-json",
                stats.to_str().unwrap_or_default(),
            ],
        ));
        one.push(t.elapsed().as_secs_f64() * 1e3);
        render.push(node_ms(&stats, "trace"));
        // 2 workers at once, one core each, sharing a cache folder (as two machines share a
        // bucket).
        let c2 = copy(&format!("two{i}"));
        let c = c2.to_str().unwrap_or_default();
        let t = Instant::now();
        let a = spawn(exe, dir, &["-j", "1", "--shard", "0/2", "--cache", c]);
        let b = spawn(exe, dir, &["-j", "1", "--shard", "1/2", "--cache", c]);
        wait_ok(a);
        wait_ok(b);
        two.push(t.elapsed().as_secs_f64() * 1e3);
        if let (Some(a), Some(b)) = (one.last(), two.last()) {
            ratio.push(b / a);
        }
        // The same two shards one after the other: their total against the single worker is
        // the overhead of splitting, and the assembly's `trace` node is the joining.
        let c3 = copy(&format!("seq{i}"));
        let c = c3.to_str().unwrap_or_default();
        let t = Instant::now();
        wait_ok(spawn(
            exe,
            dir,
            &["-j", "1", "--shard", "0/2", "--cache", c],
        ));
        wait_ok(spawn(
            exe,
            dir,
            &["-j", "1", "--shard", "1/2", "--cache", c],
        ));
        seq_sum.push(t.elapsed().as_secs_f64() * 1e3);
        let stats = dir.join(format!("asm{i}.json"));
        wait_ok(spawn(
            exe,
            dir,
            &[
                "-j",
                "1",
                "--assemble",
                "--cache",
                c,
                "--stats-json",
                stats.to_str().unwrap_or_default(),
            ],
        ));
        assemble.push(node_ms(&stats, "trace"));
    }
    let med = |mut v: Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    };
    let lo = ratio.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = ratio.iter().copied().fold(0.0, f64::max);
    let (one, two, seq_sum, assemble, render, ratio) = (
        med(one),
        med(two),
        med(seq_sum),
        med(assemble),
        med(render),
        med(ratio),
    );
    let overhead = (seq_sum - one) + assemble;
    println!(
        "sharded render of graphs/paper.ron{label} (640x360, spp 32, median of {reps} paired rounds): \
         2 worker processes at once {two:.0} ms vs 1 worker process {one:.0} ms (render alone \
         {render:.0} ms): ratio {ratio:.2}, range {lo:.2}-{hi:.2} (goal <= 0.55)"
    );
    println!(
        "  per-shard overhead: 2 shards one after the other {seq_sum:.0} ms - 1 worker {one:.0} \
         ms + assembling the shards {assemble:.1} ms = {overhead:.0} ms for 2 shards: {:.3} of \
         the render per shard",
        overhead / 2.0 / render
    );
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("mkdir");
    for e in std::fs::read_dir(from).into_iter().flatten().flatten() {
        let p = e.path();
        let q = to.join(e.file_name());
        if p.is_dir() {
            copy_dir(&p, &q);
        } else {
            std::fs::copy(&p, &q).expect("copy");
        }
    }
}
