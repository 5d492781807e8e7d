//! Hostile inputs through the real binary (issue 23): graphs too deep for recursion, special
//! files where a file is read, values too long to echo, outputs onto what is not a regular
//! file, shard runs whose shard is not stored, assemblies of the second plan, malformed cache
//! URLs and an S3 endpoint that never answers. Every run is bounded by a deadline: a hang is a
//! failure, not a stuck test.

mod common;

use std::collections::HashMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::bin;

struct Out {
    code: i32,
    stdout: String,
    stderr: String,
    took: Duration,
}

/// `specgraph ARGS…` in `dir` with `env`, killed (and the test failed) after `limit`.
fn run_within(dir: &Path, args: &[&str], env: &HashMap<&str, String>, limit: Duration) -> Out {
    let t0 = Instant::now();
    let mut child = Command::new(bin())
        .current_dir(dir)
        .args(args)
        .env_remove("AWS_PROFILE")
        .envs(env.iter().map(|(k, v)| (*k, v.as_str())))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the specgraph binary runs");
    // Read the pipes on threads, so a large output cannot block the child.
    let mut so = child.stdout.take().expect("stdout");
    let mut se = child.stderr.take().expect("stderr");
    let t_out = std::thread::spawn(move || {
        let mut b = Vec::new();
        std::io::Read::read_to_end(&mut so, &mut b).ok();
        b
    });
    let t_err = std::thread::spawn(move || {
        let mut b = Vec::new();
        std::io::Read::read_to_end(&mut se, &mut b).ok();
        b
    });
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if t0.elapsed() > limit {
            child.kill().ok();
            child.wait().ok();
            panic!("specgraph {args:?} did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Out {
        code: status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&t_out.join().unwrap_or_default()).into_owned(),
        stderr: String::from_utf8_lossy(&t_err.join().unwrap_or_default()).into_owned(),
        took: t0.elapsed(),
    }
}

fn run(dir: &Path, args: &[&str]) -> Out {
    run_within(dir, args, &HashMap::new(), Duration::from_secs(60))
}

fn mkfifo(p: &Path) {
    let c = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path; mkfifo only creates a file.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
}

/// A chain of `n` Step B nodes (each `band_project` follows its `image` input, so the kinds
/// step walks the whole chain) or, with `cycle`, the same nodes closed into one cycle.
fn long_graph(n: usize, cycle: bool) -> String {
    let mut g = String::from(
        "(nodes: [\n(id: \"s\", type: \"sensitivity\", params: (camera: \"builtin:nikon_d5100\")),\n",
    );
    if !cycle {
        g +=
            "(id: \"n0\", type: \"spectra\", params: (source: \"builtin:colorchecker_n_ohta\")),\n";
    }
    for i in usize::from(!cycle)..n {
        let from = if cycle { (i + 1) % n } else { i - 1 };
        g += &format!(
            "(id: \"n{i}\", type: \"band_project\", inputs: {{\"image\": \"n{from}\", \"sensitivity\": \"s\"}}),\n"
        );
    }
    g + "])\n"
}

/// The must-show of issue 23: a 200 000-node chain is ok and a 200 000-node cycle a located
/// error, neither a stack overflow (SIGABRT on the old recursive Tarjan) nor quadratic.
#[test]
fn a_200_000_node_chain_and_cycle_validate_without_overflowing_the_stack() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("chain.ron"), long_graph(200_000, false)).unwrap();
    std::fs::write(d.path().join("cycle.ron"), long_graph(200_000, true)).unwrap();
    let limit = Duration::from_secs(60);
    let r = run_within(d.path(), &["validate", "chain.ron"], &HashMap::new(), limit);
    assert_eq!(r.code, 0, "{}", &r.stderr[..r.stderr.len().min(2000)]);
    assert_eq!(r.stdout, "chain.ron: ok, 200001 nodes\n");
    let r = run_within(d.path(), &["validate", "cycle.ron"], &HashMap::new(), limit);
    assert_eq!(r.code, 2, "{}", &r.stderr[..r.stderr.len().min(2000)]);
    // Line 3 is n0's, column 52 its `"n1"`; the cycle is named by its first nodes only.
    let first = r.stderr.lines().next().unwrap_or_default();
    assert_eq!(
        first,
        "cycle.ron:3:52: error[cycle]: node `n0`: the graph has a cycle: n0 → n199999 → \
         n199998 → n199997 → n199996 → n199995 → n199994 → n199993 → … (199992 nodes) … → n0"
    );
    assert!(r.stderr.len() < 2000, "{} bytes of stderr", r.stderr.len());
}

#[test]
fn deeply_nested_ron_is_a_syntax_error_not_a_stack_overflow() {
    let d = tempfile::tempdir().unwrap();
    let deep = format!(
        "(nodes: [(id: \"a\", type: \"illuminant\", params: (spec: {}))])",
        "[".repeat(100_000)
    );
    std::fs::write(d.path().join("deep.ron"), deep).unwrap();
    let r = run(d.path(), &["validate", "deep.ron"]);
    assert_eq!(r.code, 2, "{}", &r.stderr[..r.stderr.len().min(2000)]);
    assert!(
        r.stderr.starts_with(
            "deep.ron:1:180: error[syntax]: expected a value nested at most 128 levels deep"
        ),
        "{}",
        &r.stderr[..r.stderr.len().min(2000)]
    );
    // The 100 000-character line is shown around the error only.
    assert!(r.stderr.len() < 1000, "{} bytes of stderr", r.stderr.len());
}

/// A 1 MB string param is quoted by 200 characters and its length, once: the message, the
/// help and the source line used to carry it whole (3 MB on stderr).
#[test]
fn a_1_mb_string_param_is_echoed_as_a_short_excerpt() {
    let d = tempfile::tempdir().unwrap();
    let value = "Q".repeat(1 << 20);
    let g = format!("(nodes: [(id: \"a\", type: \"illuminant\", params: (spec: \"{value}\"))])");
    std::fs::write(d.path().join("long.ron"), g).unwrap();
    let r = run(d.path(), &["validate", "long.ron"]);
    assert_eq!(r.code, 2);
    let want = format!(
        "long.ron:1:48: error[bad-param]: node `a`: bad params for `a` (illuminant): unknown \
         illuminant `{}… (1048576 characters)`",
        "Q".repeat(200)
    );
    assert_eq!(r.stderr.lines().next(), Some(want.as_str()));
    assert!(r.stderr.len() < 1500, "{} bytes of stderr", r.stderr.len());
}

/// A graph that reads `mesh` (a trace's scene), `illuminant` (a CSV) and `image` (an EXR).
fn graph_reading(mesh: &str, illuminant: &str, image: &str) -> String {
    format!(
        r#"(nodes: [
        (id: "capture", type: "synthetic_capture", params: (folder: "", width: 32, height: 16)),
        (id: "virtual", type: "sensitivity", params: (camera: "gaussian:3:420-680:60")),
        (id: "env", type: "band_project", inputs: {{"image": "capture.reflectance", "sensitivity": "virtual"}}),
        (id: "chart", type: "spectra", params: (source: "builtin:colorchecker_n_ohta", select: ["red"])),
        (id: "paint", type: "band_project", inputs: {{"image": "chart", "sensitivity": "virtual"}}),
        (id: "trace", type: "nband_trace", params: (width: 8, height: 8, spp: 1, max_depth: 1,
            scene: (camera: (look_from: (0, 0, 4), look_at: (0, 0, 0), vfov_deg: 30),
                    materials: {{"m": Diffuse(reflectance: Sample("red"))}},
                    objects: [(shape: Obj(path: "{mesh}"), material: "m")])),
         inputs: {{"env": "env", "materials": "paint"}}),
        (id: "write", type: "write_image", params: (path: "out/t.exr"), inputs: {{"image": "trace.image"}}),
        (id: "lamp", type: "illuminant", params: (spec: "csv:{illuminant}")),
        (id: "cct", type: "illuminant_cct", inputs: {{"illuminant": "lamp"}}),
        (id: "cct_out", type: "write_table", params: (path: "out/cct.csv"), inputs: {{"colours": "cct"}}),
        (id: "photo", type: "load_image", params: (path: "{image}")),
        (id: "photo_out", type: "write_image", params: (path: "out/p.exr"), inputs: {{"image": "photo"}}),
    ])"#
    )
}

/// A FIFO and /dev/zero as a mesh, a CSV illuminant and an EXR: each a clear error naming the
/// file, at once. Before, the FIFO blocked the run forever (a plain open of a FIFO waits for a
/// writer) and /dev/zero (whose metadata says 0 bytes) was read until memory ran out.
#[cfg(unix)]
#[test]
fn fifos_and_devices_as_inputs_are_refused_naming_the_file() {
    let d = tempfile::tempdir().unwrap();
    for name in ["pipe.obj", "pipe.csv", "pipe.exr"] {
        mkfifo(&d.path().join(name));
    }
    for name in ["zero.obj", "zero.csv", "zero.exr"] {
        std::os::unix::fs::symlink("/dev/zero", d.path().join(name)).unwrap();
    }
    for (kind, what) in [
        ("pipe", "a FIFO (named pipe), not a regular file"),
        ("zero", "a character device, not a regular file"),
    ] {
        let (mesh, csv, exr) = (
            format!("{kind}.obj"),
            format!("{kind}.csv"),
            format!("{kind}.exr"),
        );
        std::fs::write(d.path().join("g.ron"), graph_reading(&mesh, &csv, &exr)).unwrap();
        let r = run_within(
            d.path(),
            &["validate", "g.ron"],
            &HashMap::new(),
            Duration::from_secs(20),
        );
        assert_eq!(r.code, 2, "{}", r.stderr);
        for f in [&mesh, &csv, &exr] {
            let want = format!("cannot read {}: {what}", d.path().join(f).display());
            assert!(r.stderr.contains(&want), "{want}\n{}", r.stderr);
        }
        let r = run_within(
            d.path(),
            &["run", "g.ron", "--no-cache"],
            &HashMap::new(),
            Duration::from_secs(30),
        );
        assert_eq!(r.code, 1, "{}", r.stderr);
        for (node, f) in [("trace", &mesh), ("lamp", &csv), ("photo", &exr)] {
            let line = r
                .stderr
                .lines()
                .find(|l| l.starts_with(&format!("error: node `{node}`")))
                .unwrap_or_else(|| panic!("no error for `{node}`:\n{}", r.stderr));
            assert!(line.contains(f) && line.contains(what), "{line}");
        }
        assert!(r.took < Duration::from_secs(30));
    }
}

/// `--stats-json` onto a symlink or a FIFO is refused and leaves it as it was (before, the
/// rename replaced either by a regular file); `-` writes the JSON alone to stdout.
#[cfg(unix)]
#[test]
fn stats_json_replaces_only_a_regular_file_and_dash_is_stdout() {
    use std::os::unix::fs::FileTypeExt;
    let p = common::project();
    let dir = p.path();
    let target = dir.join("elsewhere.json");
    std::fs::write(&target, b"keep").unwrap();
    std::os::unix::fs::symlink(&target, dir.join("link.json")).unwrap();
    mkfifo(&dir.join("fifo.json"));
    for (name, what) in [
        ("link.json", "a symbolic link"),
        ("fifo.json", "a FIFO (named pipe)"),
    ] {
        let r = run(
            dir,
            &[
                "run",
                "graphs/colorimetry.ron",
                "--no-cache",
                "--stats-json",
                name,
            ],
        );
        assert_eq!(r.code, 2, "{}", r.stderr);
        let want = format!("error: {name}: cannot write stats: {what} stands there");
        assert!(r.stderr.contains(&want), "{want}\n{}", r.stderr);
    }
    assert_eq!(std::fs::read_link(dir.join("link.json")).unwrap(), target);
    assert_eq!(std::fs::read(&target).unwrap(), b"keep");
    let fifo = std::fs::symlink_metadata(dir.join("fifo.json")).unwrap();
    assert!(fifo.file_type().is_fifo());

    let r = run(
        dir,
        &[
            "run",
            "graphs/colorimetry.ron",
            "--no-cache",
            "--stats-json",
            "-",
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).expect("stdout is the JSON alone");
    assert_eq!(v["nodes"].as_array().map(Vec::len), Some(5));
    assert!(r.stderr.contains("5 computed, 0 cached"), "{}", r.stderr);
    assert!(!dir.join("-").exists());
}

fn shard_graph() -> String {
    // 48 pixels high: 3 tile rows, so the render splits into 1, 2 or 3 shards.
    r#"(nodes: [
        (id: "capture", type: "synthetic_capture", params: (folder: "", width: 32, height: 16)),
        (id: "virtual", type: "sensitivity", params: (camera: "gaussian:3:420-680:60")),
        (id: "env", type: "band_project", inputs: {"image": "capture.reflectance", "sensitivity": "virtual"}),
        (id: "chart", type: "spectra", params: (source: "builtin:colorchecker_n_ohta", select: ["red"])),
        (id: "paint", type: "band_project", inputs: {"image": "chart", "sensitivity": "virtual"}),
        (id: "trace", type: "nband_trace", params: (width: 16, height: 48, spp: 1, max_depth: 1,
            scene: (camera: (look_from: (0, 0, 4), look_at: (0, 0, 0), vfov_deg: 30),
                    materials: {"m": Diffuse(reflectance: Sample("red"))},
                    objects: [(shape: UvSphere(radius: 1, segments: 12, rings: 6), material: "m")])),
         inputs: {"env": "env", "materials": "paint"}),
        (id: "write", type: "write_image", params: (path: "out/t.exr"), inputs: {"image": "trace.image"}),
    ])"#
    .to_string()
}

/// A shard run whose shard the cache cannot store fails, naming why (before: exit 0 with
/// warnings, so Slurm's `afterok` started an assembly that then failed). The cache is made
/// unwritable by files standing where its entry folders go (chmod does not stop root).
#[test]
fn a_shard_run_whose_shard_cannot_be_stored_fails() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("g.ron"), shard_graph()).unwrap();
    let v3 = d.path().join("cache/v3");
    std::fs::create_dir_all(&v3).unwrap();
    for b in 0..=255u8 {
        std::fs::write(v3.join(format!("{b:02x}")), b"not a folder").unwrap();
    }
    let r = run(
        d.path(),
        &["run", "g.ron", "--shard", "0/3", "--cache", "cache"],
    );
    assert_ne!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stderr.contains(
            "error: node `trace` (nband_trace): shard 0/3 was computed but could not be stored \
             in the cache, so an assembly would not find it: could not write the cache"
        ),
        "{}",
        r.stderr
    );
}

/// `--assemble` uses any complete plan: a 3-shard plan recorded first and left incomplete no
/// longer hides a complete 2-shard plan; when none is complete, what is missing of each is
/// named. The assembled bytes are a plain run's.
#[test]
fn assemble_uses_any_complete_plan_and_names_what_each_lacks() {
    let d = tempfile::tempdir().unwrap();
    let g = d.path().join("g.ron");
    std::fs::write(&g, shard_graph()).unwrap();
    run(d.path(), &["run", "g.ron", "--no-cache"]);
    let want = std::fs::read(d.path().join("out/t.exr")).expect("the plain run's EXR");
    std::fs::remove_file(d.path().join("out/t.exr")).unwrap();
    let c = ["--cache", "cache"];
    for s in ["0/3", "0/2"] {
        let r = run(
            d.path(),
            &[&["run", "g.ron", "--shard", s][..], &c].concat(),
        );
        assert_eq!(r.code, 0, "{}", r.stderr);
    }
    let r = run(
        d.path(),
        &[&["run", "g.ron", "--assemble"][..], &c].concat(),
    );
    assert_ne!(r.code, 0);
    for lack in [
        "2 of 3 shards of node `trace`",
        "shard 1/3 (key ",
        "shard 2/3 (key ",
        "1 of 2 shards of node `trace`",
        "shard 1/2 (key ",
    ] {
        assert!(r.stderr.contains(lack), "{lack}\n{}", r.stderr);
    }
    let r = run(
        d.path(),
        &[&["run", "g.ron", "--shard", "1/2"][..], &c].concat(),
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let r = run(
        d.path(),
        &[&["run", "g.ron", "--assemble"][..], &c].concat(),
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stderr
            .contains("assembled from 2 shards: 2 from the cache, 0 computed"),
        "{}",
        r.stderr
    );
    assert!(std::fs::read(d.path().join("out/t.exr")).unwrap() == want);
}

/// Mis-cased, malformed and unusable cache URLs are errors with a did-you-mean, before any
/// folder is made (before: `S3://` and `s3:/` were folders `S3:` and `s3:`, and a bucket name
/// with a space panicked in object_store, exit 101).
#[test]
fn malformed_cache_urls_are_errors_not_folders_or_panics() {
    let p = common::project();
    let dir = p.path();
    for (url, want) in [
        (
            "S3://bucket/x",
            "error: --cache `S3://bucket/x`: an object-store URL is written exactly \
             `s3://bucket/prefix` (did you mean `s3://bucket/x`?)",
        ),
        (
            "s3:/bucket/x",
            "error: --cache `s3:/bucket/x`: an object-store URL is written exactly \
             `s3://bucket/prefix` (did you mean `s3://bucket/x`?)",
        ),
        (
            "s3://bucket with space/x",
            "error: --cache `s3://bucket with space/x`: bucket name `bucket with space` has ` `, \
             but a bucket name has only letters, digits, `.`, `-` and `_`",
        ),
    ] {
        let r = run(dir, &["run", "graphs/colorimetry.ron", "--cache", url]);
        assert_eq!(r.code, 2, "{url}: {}", r.stderr);
        assert_eq!(r.stderr.trim_end(), want);
    }
    let names: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["graphs".to_string()], "no folder was made");
}

/// An endpoint that accepts connections and never answers: the run fails within 10 s, before
/// any node runs, with the default limits (before: 300 s).
#[cfg(feature = "remote")]
#[test]
fn a_silent_s3_endpoint_fails_within_seconds() {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    std::thread::spawn(move || {
        let mut held = Vec::new();
        for s in listener.incoming().flatten() {
            held.push(s);
        }
    });
    let p = common::project();
    let home = tempfile::tempdir().unwrap();
    let env: HashMap<&str, String> = HashMap::from([
        ("AWS_ENDPOINT_URL", format!("http://127.0.0.1:{port}")),
        ("AWS_ACCESS_KEY_ID", "test".to_string()),
        ("AWS_SECRET_ACCESS_KEY", "test".to_string()),
        ("AWS_REGION", "us-east-1".to_string()),
        ("HOME", home.path().display().to_string()),
    ]);
    let r = run_within(
        p.path(),
        &["run", "graphs/colorimetry.ron", "--cache", "s3://bucket/x"],
        &env,
        Duration::from_secs(30),
    );
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.took <= Duration::from_secs(10), "took {:?}", r.took);
    assert!(
        r.stderr.contains("no answer from http://127.0.0.1:") && r.stderr.contains("within 5 s"),
        "{}",
        r.stderr
    );
    assert!(!p.path().join("out").exists(), "no node ran");
}

/// Numeric arguments out of range are clap's errors (exit 2), at once: `-j 100000` spent
/// minutes starting threads and `-j 18446744073709551615` never started.
#[test]
fn numeric_arguments_out_of_range_are_errors_at_once() {
    let p = common::project();
    for j in ["100000", "18446744073709551615", "1e3", "x"] {
        let r = run_within(
            p.path(),
            &["run", "graphs/colorimetry.ron", "--no-cache", "-j", j],
            &HashMap::new(),
            Duration::from_secs(20),
        );
        assert_eq!(r.code, 2, "-j {j}: {}", r.stderr);
        assert!(r.stderr.contains("'--threads <THREADS>'"), "{}", r.stderr);
    }
    let r = run(
        p.path(),
        &["run", "graphs/colorimetry.ron", "--no-cache", "-j", "2"],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
}
