//! Step A beyond one machine (issue 12), end to end with the real binary: a shared S3 cache on
//! a real S3 server (SeaweedFS under CI), sharded renders (three processes, two at once, one
//! killed with SIGKILL mid-render), and the `deploy/slurm` recipe submitted to a real
//! single-node Slurm cluster. The reference each time is a plain single-process run of the
//! same graph: the outputs must be the same bytes.
//!
//! The services come from `.ci/setup-cluster.sh`, which exports SPECGRAPH_TEST_S3_* and
//! SPECGRAPH_TEST_SLURM. Without them the tests that need them say so loudly and pass on a
//! developer machine; with CI=true they fail.

mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{bin, repo, status_of, statuses};

/// graphs/paper.ron at a test size (with common::PAPER_SMALL_CAPTURE): a 64×48 render is 3
/// tile rows, so it splits into 3.
const SMALL: &[&str] = common::PAPER_SMALL_TRACE;

/// The files paper.ron writes.
const OUTPUTS: &[&str] = &[
    "out/paper.png",
    "out/paper_bands.exr",
    "out/paper_chromaticity.png",
];

fn project() -> tempfile::TempDir {
    common::project_with("paper.ron")
}

struct Out {
    code: i32,
    stdout: String,
    stderr: String,
}

impl Out {
    fn ok(self) -> Out {
        assert_eq!(
            self.code, 0,
            "stdout:\n{}\nstderr:\n{}",
            self.stdout, self.stderr
        );
        self
    }
}

fn command(dir: &Path, env: &HashMap<String, String>, args: &[&str]) -> Command {
    let mut c = Command::new(bin());
    c.current_dir(dir).args(args);
    // Only the variables given: a developer's own AWS settings must not leak in.
    for k in [
        "AWS_ACCESS_KEY_ID",
        "AWS_SECRET_ACCESS_KEY",
        "AWS_ENDPOINT_URL",
        "AWS_PROFILE",
    ] {
        c.env_remove(k);
    }
    c.envs(env);
    c
}

/// `specgraph run graphs/paper.ron SMALL… EXTRA…` in `dir`.
fn run(dir: &Path, env: &HashMap<String, String>, extra: &[&str]) -> Out {
    let mut args = vec!["run", "graphs/paper.ron"];
    args.extend_from_slice(SMALL);
    args.extend_from_slice(common::PAPER_SMALL_CAPTURE);
    args.extend_from_slice(extra);
    let o = command(dir, env, &args).output().expect("specgraph runs");
    Out {
        code: o.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

fn outputs(dir: &Path) -> Vec<Vec<u8>> {
    OUTPUTS
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}")))
        .collect()
}

/// The reference: one plain process, no cache.
fn reference() -> Vec<Vec<u8>> {
    let p = project();
    run(p.path(), &HashMap::new(), &["--no-cache"]).ok();
    outputs(p.path())
}

fn same_outputs(dir: &Path, reference: &[Vec<u8>], what: &str) {
    for (f, (got, want)) in OUTPUTS.iter().zip(outputs(dir).iter().zip(reference)) {
        assert!(
            got == want,
            "{what}: {f} differs from the single-process run"
        );
    }
}

/// A service the test needs: `Some` when set up; else a loud skip, or a failure under CI.
fn service(what: &str, needed: &[&str]) -> Option<HashMap<String, String>> {
    let vars: HashMap<String, String> = needed
        .iter()
        .filter_map(|k| std::env::var(k).ok().map(|v| (k.to_string(), v)))
        .collect();
    if vars.len() == needed.len() {
        return Some(vars);
    }
    let msg = format!(
        "{what} is not running: {} not set. Start it with `source .ci/lib.sh; source \
         .ci/setup-cluster.sh` (as root).",
        needed.join(", ")
    );
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true: {msg}");
    }
    eprintln!("\n!!!!!!!! SKIPPED: {msg} !!!!!!!!\n");
    None
}

/// The AWS variables that point the binary at the test bucket (or with `tweak`, at a wrong
/// one), and a fresh `s3://` URL: every test gets its own prefix.
fn s3_bucket() -> Option<(HashMap<String, String>, String, String)> {
    if !cfg!(feature = "remote") {
        // The S3 backend is the CLI's opt-in `remote` feature; the README's test command
        // (`--all-features`) builds it. Without it these tests cannot run: never silently.
        let msg = "SKIPPED: the CLI was built without the `remote` feature, so the S3 tests \
                   cannot run (cargo test --workspace --release --all-features)";
        assert!(std::env::var("CI").as_deref() != Ok("true"), "{msg}");
        eprintln!("{msg}");
        return None;
    }
    let s = service(
        "An S3 server (SeaweedFS in CI; any S3-compatible store will do)",
        &[
            "SPECGRAPH_TEST_S3_ENDPOINT",
            "SPECGRAPH_TEST_S3_REGION",
            "SPECGRAPH_TEST_S3_BUCKET",
            "SPECGRAPH_TEST_S3_KEY_ID",
            "SPECGRAPH_TEST_S3_SECRET",
        ],
    )?;
    let env: HashMap<String, String> = [
        ("AWS_ENDPOINT_URL", "SPECGRAPH_TEST_S3_ENDPOINT"),
        ("AWS_REGION", "SPECGRAPH_TEST_S3_REGION"),
        ("AWS_ACCESS_KEY_ID", "SPECGRAPH_TEST_S3_KEY_ID"),
        ("AWS_SECRET_ACCESS_KEY", "SPECGRAPH_TEST_S3_SECRET"),
    ]
    .iter()
    .map(|(a, t)| (a.to_string(), s[*t].clone()))
    .collect();
    let bucket = s["SPECGRAPH_TEST_S3_BUCKET"].clone();
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    let url = format!("s3://{bucket}/test-{}-{nanos}", std::process::id());
    Some((env, url, bucket))
}

fn dir_arg(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn a_second_machine_computes_no_step_a_node_and_writes_the_same_bytes() {
    let Some((env, url, _)) = s3_bucket() else {
        return;
    };
    let want = reference();
    let (a, b) = (project(), project());
    let stats = a.path().join("stats.json");
    let first = run(
        a.path(),
        &env,
        &["--cache", &url, "--stats-json", dir_arg(&stats)],
    )
    .ok();
    // paper.ron holds the D65 illuminant twice (`capture_light` and `illuminant`): one key,
    // so whichever runs second is a memory hit within the run. Nothing else is cached.
    let cached: Vec<String> = statuses(&stats)
        .into_iter()
        .filter(|(_, s)| s == "cached")
        .map(|(id, _)| id)
        .collect();
    assert!(
        cached.is_empty() || cached == ["capture_light"] || cached == ["illuminant"],
        "{cached:?}: {}",
        first.stdout
    );
    same_outputs(a.path(), &want, "machine 1");
    // Machine 2: its own empty local cache, the same bucket.
    let stats = b.path().join("stats.json");
    let second = run(
        b.path(),
        &env,
        &["--cache", &url, "--stats-json", dir_arg(&stats)],
    )
    .ok();
    let st = statuses(&stats);
    for (id, s) in &st {
        // Only the sinks run: their files are not on this machine.
        let sink = ["bands", "output", "plot"].contains(&id.as_str());
        assert_eq!(s, if sink { "computed" } else { "cached" }, "{id}: {st:?}");
    }
    let hits = st.len() - 3;
    // Every hit is read from the bucket, but the duplicate illuminant may be a memory hit.
    assert!(
        second.stdout.contains(&format!("({hits} from {url})"))
            || second
                .stdout
                .contains(&format!("({} from {url})", hits - 1)),
        "every hit is read from the bucket: {}",
        second.stdout
    );
    assert!(!second.stderr.contains("warning"), "{}", second.stderr);
    same_outputs(b.path(), &want, "machine 2");

    // `cache stats` and `clear` on the bucket.
    let o = command(b.path(), &env, &["cache", "stats", "--cache", &url])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && text.contains(&url), "{text}");
    let n: usize = text
        .split(": ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{text}"));
    assert!(n >= hits, "{text}");
    let o = command(b.path(), &env, &["cache", "clear", "--cache", &url])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = command(b.path(), &env, &["cache", "stats", "--cache", &url])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains(": 0 entries"));
}

#[cfg(feature = "remote")]
#[test]
fn a_corrupt_remote_entry_is_reported_recomputed_and_replaced() {
    let Some((env, url, _)) = s3_bucket() else {
        return;
    };
    let want = reference();
    let a = project();
    let local = a.path().join("local");
    run(
        a.path(),
        &env,
        &["--cache", &url, "--local-cache", dir_arg(&local)],
    )
    .ok();
    // Truncate the bucket's copy of the largest entry (the render or the capture), through
    // the library's own client.
    let entries = walk(&local.join("v3"));
    let biggest = entries
        .iter()
        .max_by_key(|p| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0))
        .unwrap();
    let hex = biggest.file_stem().unwrap().to_str().unwrap();
    let key = specgraph_core::cache::Hash::from_hex(hex).unwrap();
    let mut vars: HashMap<String, String> = env.clone();
    vars.insert("HOME".into(), "/nonexistent".into());
    let remote = specgraph_core::cache::object::ObjectCache::open_with(&url, vars).unwrap();
    use specgraph_core::cache::Store;
    let good = remote
        .get(&key)
        .unwrap()
        .expect("the entry is in the bucket");
    remote.remove(&key).unwrap();
    remote.put(&key, &good[..good.len() / 2], &[]).unwrap();

    let b = project();
    let again = run(b.path(), &env, &["--cache", &url]).ok();
    assert!(
        again.stderr.contains("corrupt cache entry") && again.stderr.contains(&url),
        "{}",
        again.stderr
    );
    same_outputs(b.path(), &want, "after a corrupt remote entry");
    // The bucket holds a whole entry again.
    assert_eq!(remote.get(&key).unwrap().unwrap(), good);
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n != "tmp") {
                out.extend(walk(&p));
            }
        } else if p.extension().is_some_and(|x| x == "entry") {
            out.push(p);
        }
    }
    out
}

#[cfg(feature = "remote")]
#[test]
fn a_bad_remote_is_a_clear_error_and_leaves_the_local_cache_valid() {
    let p = project();
    let local = p.path().join("local");
    // A local run first: its cache must come out of every failure whole.
    run(p.path(), &HashMap::new(), &["--cache", dir_arg(&local)]).ok();
    let mut cases: Vec<(HashMap<String, String>, String, &str)> = vec![(
        // Port 9 (discard) on loopback: nothing listens there.
        [
            ("AWS_ENDPOINT_URL", "http://127.0.0.1:9"),
            ("AWS_REGION", "us-east-1"),
            ("AWS_ACCESS_KEY_ID", "GK0"),
            ("AWS_SECRET_ACCESS_KEY", "x"),
        ]
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect(),
        "s3://specgraph-test/x".into(),
        "cannot reach",
    )];
    if let Some((env, url, _)) = s3_bucket() {
        let mut wrong = env.clone();
        wrong.insert("AWS_SECRET_ACCESS_KEY".into(), "not-the-secret".into());
        cases.push((wrong, url.clone(), "credentials refused"));
        cases.push((env, "s3://no-such-bucket-here/x".into(), "does not exist"));
    }
    for (env, url, says) in &cases {
        let t0 = Instant::now();
        let r = run(
            p.path(),
            env,
            &["--cache", url, "--local-cache", dir_arg(&local)],
        );
        assert_eq!(r.code, 2, "{url}: {}", r.stderr);
        assert!(
            r.stderr.contains(says) && r.stderr.contains(url),
            "{}",
            r.stderr
        );
        assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "{url}: gave up in time"
        );
    }
    let stats = p.path().join("stats.json");
    run(
        p.path(),
        &HashMap::new(),
        &["--cache", dir_arg(&local), "--stats-json", dir_arg(&stats)],
    )
    .ok();
    assert!(statuses(&stats).iter().all(|(_, s)| s == "cached"));
}

#[test]
fn shard_specs_out_of_range_are_clear_errors() {
    let p = project();
    for (spec, says) in [
        (
            "3/3",
            "shard index 3 is out of range; 3 shards are numbered 0 to 2",
        ),
        ("0/0", "the shard count must be at least 1"),
        ("x/2", "is not a whole number"),
        ("auto", "no scheduler index in the environment"),
        // 48 rows are 3 tile rows.
        ("0/4", "node `trace` splits into at most 3 shards"),
    ] {
        let r = run(p.path(), &HashMap::new(), &["--shard", spec]);
        assert_eq!(r.code, 2, "{spec}: {}", r.stderr);
        assert!(r.stderr.contains(says), "{spec}: {}", r.stderr);
    }
    // A time budget's pass count depends on the clock: such a render does not shard.
    let budget = ["--set", "trace.time_budget_s=5", "--shard", "0/2"];
    let r = run(p.path(), &HashMap::new(), &budget);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("not with a `time_budget_s`"),
        "{}",
        r.stderr
    );
    assert!(!p.path().join("out").exists(), "nothing written");
}

/// Shard runs `specs` (each a list of extra args) at once, in `dir`; all must succeed.
fn at_once(dir: &Path, env: &HashMap<String, String>, specs: &[Vec<&str>]) {
    let children: Vec<_> = specs
        .iter()
        .map(|extra| {
            let mut args = vec!["run", "graphs/paper.ron"];
            args.extend_from_slice(SMALL);
            args.extend_from_slice(common::PAPER_SMALL_CAPTURE);
            args.extend_from_slice(extra);
            command(dir, env, &args)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .expect("specgraph starts")
        })
        .collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
}

#[test]
fn three_shards_two_at_once_then_assemble_give_the_single_process_bytes() {
    let want = reference();
    let p = project();
    let cache = p.path().join("shared");
    let c = dir_arg(&cache);
    let none = HashMap::new();
    at_once(
        p.path(),
        &none,
        &[
            vec!["--shard", "0/3", "--cache", c],
            vec!["--shard", "2/3", "--cache", c],
        ],
    );
    assert!(
        !p.path().join("out").exists(),
        "a shard run writes no output"
    );
    // Assembling now names the missing shard.
    let r = run(p.path(), &none, &["--assemble", "--cache", c]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr.contains("1 of 3 shards of node `trace`")
            && r.stderr.contains("shard 1/3 (key ")
            && !r.stderr.contains("shard 0/3"),
        "{}",
        r.stderr
    );
    run(p.path(), &none, &["--shard", "1/3", "--cache", c]).ok();
    let stats = p.path().join("stats.json");
    let r = run(
        p.path(),
        &none,
        &["--assemble", "--cache", c, "--stats-json", dir_arg(&stats)],
    )
    .ok();
    assert!(
        r.stderr
            .contains("assembled from 3 shards: 3 from the cache, 0 computed"),
        "{}",
        r.stderr
    );
    // Every node upstream of the render came from the shard runs' cache.
    let st = statuses(&stats);
    for id in ["capture", "merge", "background", "env", "paint"] {
        assert_eq!(status_of(&st, id), "cached", "{id}");
    }
    same_outputs(p.path(), &want, "assembled from 3 shards");
}

#[test]
fn a_plain_run_computes_the_missing_shards_and_assembles_the_same_bytes() {
    let want = reference();
    let p = project();
    let c = p.path().join("cache");
    let none = HashMap::new();
    run(p.path(), &none, &["--shard", "1/3", "--cache", dir_arg(&c)]).ok();
    let r = run(p.path(), &none, &["--cache", dir_arg(&c)]).ok();
    assert!(
        r.stderr
            .contains("assembled from 3 shards: 1 from the cache, 2 computed"),
        "{}",
        r.stderr
    );
    same_outputs(p.path(), &want, "plain run over one cached shard");
}

/// The entry files of a disk cache, by name, sorted.
fn entry_names(cache: &Path) -> Vec<String> {
    let mut names: Vec<String> = walk(&cache.join("v3"))
        .iter()
        .filter_map(|p| p.file_name()?.to_str().map(String::from))
        .collect();
    names.sort();
    names
}

/// `specgraph cache stats` of a cache folder: its one line.
fn cache_stats(dir: &Path, cache: &Path) -> String {
    let o = command(
        dir,
        &HashMap::new(),
        &["cache", "stats", "--cache", dir_arg(cache)],
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    // Entries and size, without the folder and the ages.
    text.split(": ")
        .nth(1)
        .and_then(|t| t.split(", oldest").next())
        .unwrap_or_else(|| panic!("{text}"))
        .to_string()
}

#[test]
fn after_an_assembly_the_cache_holds_step_a_once_and_a_shard_rerun_is_a_hit() {
    // The reference: a plain single-process run's cache, in the same project folder (the
    // sinks' cached file records hold the output paths) and with the same settings.
    let p = project();
    let none = HashMap::new();
    let plain = p.path().join("plain");
    run(p.path(), &none, &["--cache", dir_arg(&plain)]).ok();
    let want = outputs(p.path());
    std::fs::remove_dir_all(p.path().join("out")).unwrap();

    let shared = p.path().join("shared");
    let c = dir_arg(&shared);
    let mut shard_entries = Vec::new();
    for s in ["0/2", "1/2"] {
        let r = run(p.path(), &none, &["--shard", s, "--cache", c]).ok();
        let hex = r
            .stderr
            .split(&format!("shard {s} (key "))
            .nth(1)
            .and_then(|t| t.get(..64))
            .unwrap_or_else(|| panic!("{}", r.stderr))
            .to_string();
        shard_entries.push(format!("{hex}.entry"));
    }
    let before = entry_names(&shared);
    assert!(
        shard_entries.iter().all(|e| before.contains(e)),
        "{before:?}"
    );
    let r = run(p.path(), &none, &["--assemble", "--cache", c]).ok();
    assert!(
        r.stderr
            .contains("the shards and their plan are removed from the cache"),
        "{}",
        r.stderr
    );
    same_outputs(p.path(), &want, "assembled from 2 shards");
    // The shards and the plan are gone: the cache holds what the single-process run's does,
    // entry for entry, Step A once.
    let after = entry_names(&shared);
    assert!(
        shard_entries.iter().all(|e| !after.contains(e)),
        "{after:?}"
    );
    assert_eq!(after, entry_names(&plain));
    assert_eq!(
        cache_stats(p.path(), &shared),
        cache_stats(p.path(), &plain)
    );

    // Re-running a shard after the assembly renders nothing: the whole result is a hit.
    let stats = p.path().join("stats.json");
    let r = run(
        p.path(),
        &none,
        &[
            "--shard",
            "1/2",
            "--cache",
            c,
            "--stats-json",
            dir_arg(&stats),
        ],
    )
    .ok();
    assert!(
        r.stderr.contains("is cached: shard 1/2 is not needed"),
        "{}",
        r.stderr
    );
    assert_eq!(status_of(&statuses(&stats), "trace"), "cached");
    assert_eq!(entry_names(&shared), after, "no shard is written back");
    // And assembling again finds the whole result.
    std::fs::remove_dir_all(p.path().join("out")).unwrap();
    let r = run(
        p.path(),
        &none,
        &["--assemble", "--cache", c, "--stats-json", dir_arg(&stats)],
    )
    .ok();
    assert_eq!(
        status_of(&statuses(&stats), "trace"),
        "cached",
        "{}",
        r.stderr
    );
    same_outputs(p.path(), &want, "assembled again");
}

#[test]
fn a_shard_killed_mid_render_is_rerun_and_leaves_no_corrupt_entry() {
    // A longer render, so that the kill lands inside it.
    let slow = ["--set", "trace.spp=2048"];
    let p = project();
    let cache = p.path().join("cache");
    let c = dir_arg(&cache);
    let none = HashMap::new();
    let mut args = vec!["run", "graphs/paper.ron"];
    args.extend_from_slice(SMALL);
    args.extend_from_slice(common::PAPER_SMALL_CAPTURE);
    args.extend_from_slice(&slow);
    args.extend_from_slice(&["--shard", "1/3", "--cache", c]);
    let mut child = command(p.path(), &none, &args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the 12 nodes upstream of the render are cached (the render has begun), then
    // SIGKILL.
    let t0 = Instant::now();
    while walk(&cache.join("v3")).len() < 12 && t0.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    let still_running = child.try_wait().unwrap().is_none();
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    assert!(
        still_running,
        "the shard finished before it could be killed"
    );
    let mut rerun: Vec<&str> = slow.to_vec();
    rerun.extend_from_slice(&["--shard", "1/3", "--cache", c]);
    let r = run(p.path(), &none, &rerun).ok();
    assert!(!r.stderr.contains("corrupt"), "{}", r.stderr);
    assert!(r.stderr.contains("shard 1/3"), "{}", r.stderr);
    for s in ["0/3", "2/3"] {
        let mut a: Vec<&str> = slow.to_vec();
        a.extend_from_slice(&["--shard", s, "--cache", c]);
        run(p.path(), &none, &a).ok();
    }
    let mut a: Vec<&str> = slow.to_vec();
    a.extend_from_slice(&["--assemble", "--cache", c]);
    let r = run(p.path(), &none, &a).ok();
    assert!(!r.stderr.contains("corrupt"), "{}", r.stderr);
    // The same bytes as one process with the slow settings.
    let q = project();
    let mut a: Vec<&str> = slow.to_vec();
    a.push("--no-cache");
    run(q.path(), &none, &a).ok();
    same_outputs(p.path(), &outputs(q.path()), "after a killed shard");
}

#[test]
fn kubernetes_indexed_job_index_with_a_given_count() {
    // The manifest's `--shard auto/4`, as a pod of an Indexed Job sees it.
    let p = project();
    let mut env = HashMap::new();
    env.insert("JOB_COMPLETION_INDEX".to_string(), "2".to_string());
    let r = run(
        p.path(),
        &env,
        &["--shard", "auto/3", "--cache", dir_arg(&p.path().join("c"))],
    )
    .ok();
    assert!(r.stderr.contains("shard 2/3"), "{}", r.stderr);
    let r = run(p.path(), &env, &["--shard", "auto"]);
    assert_eq!(r.code, 2);
    assert!(
        r.stderr.contains("give the count as `--shard auto/N`"),
        "{}",
        r.stderr
    );
    let manifest = std::fs::read_to_string(repo().join("deploy/kubernetes/shards.yaml")).unwrap();
    assert!(manifest.contains("completionMode: Indexed") && manifest.contains("\"auto/4\""));
    assert!(manifest.contains("completions: 4"));
}

#[test]
fn the_slurm_recipe_runs_under_slurm_and_gives_the_local_bytes() {
    let Some(slurm) = service(
        "Slurm (slurmctld + slurmd)",
        &["SPECGRAPH_TEST_SLURM", "SLURM_CONF"],
    ) else {
        return;
    };
    let p = project();
    // The bucket when the S3 server runs (always under CI); else a folder, which the jobs of this
    // one-node cluster share as well.
    let (mut env, url) = match s3_bucket() {
        Some((env, url, _)) => (env, url),
        None => {
            eprintln!("!!!!!!!! the Slurm test shares a cache folder instead of a bucket !!!!!!!!");
            (
                HashMap::new(),
                p.path().join("shared").display().to_string(),
            )
        }
    };
    let want = reference();
    env.extend(slurm);
    env.insert("SPECGRAPH".into(), bin().display().to_string());
    env.insert("SPECGRAPH_CACHE".into(), url.clone());
    env.insert("SPECGRAPH_SHARDS".into(), "3".into());
    env.insert("SPECGRAPH_WORKDIR".into(), p.path().display().to_string());
    env.insert(
        "SPECGRAPH_LOCAL_CACHE".into(),
        p.path().join("local").display().to_string(),
    );
    env.insert("SPECGRAPH_ARGS".into(), SMALL_ARGS.into());
    let o = Command::new(repo().join("deploy/slurm/submit.sh"))
        .current_dir(p.path())
        .envs(&env)
        .output()
        .expect("submit.sh runs");
    let ids = String::from_utf8_lossy(&o.stdout).trim().to_string();
    assert!(
        o.status.success(),
        "{ids}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let (array, assemble) = ids.split_once(' ').expect("two job ids");
    // Wait for both jobs to leave the queue.
    let t0 = Instant::now();
    loop {
        let q = Command::new("squeue")
            .args(["-h", "-o", "%i %T %r", "-j", &format!("{array},{assemble}")])
            .envs(&env)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&q.stdout).to_string();
        if text.trim().is_empty() {
            break;
        }
        assert!(
            !text.contains("DependencyNeverSatisfied"),
            "a shard failed: {text}"
        );
        assert!(
            t0.elapsed() < Duration::from_secs(600),
            "jobs still queued: {text}"
        );
        std::thread::sleep(Duration::from_millis(500));
    }
    let log = std::fs::read_to_string(p.path().join(format!("specgraph-assemble-{assemble}.out")))
        .unwrap_or_default();
    assert!(
        log.contains("assembled from 3 shards: 3 from the cache, 0 computed"),
        "assemble job log:\n{log}"
    );
    for i in 0..3 {
        let shard_log =
            std::fs::read_to_string(p.path().join(format!("specgraph-shard-{array}_{i}.out")))
                .unwrap_or_default();
        assert!(
            shard_log.contains(&format!("shard {i}/3")),
            "shard {i} log:\n{shard_log}"
        );
    }
    same_outputs(p.path(), &want, "the Slurm recipe");
}

/// SMALL and common::PAPER_SMALL_CAPTURE as one string for SPECGRAPH_ARGS (split on spaces by the batch scripts).
const SMALL_ARGS: &str = "--set trace.width=64 --set trace.height=48 --set trace.spp=8 \
     --set capture.width=128 --set capture.height=64 \
     --set merge.white=Patch(x:0,y:31,width:3,height:3,reflectance:0.8866)";
