//! `specgraph cache verify [--repair]` and the cache folder against what someone else put in
//! it (issue 23), through the real CLI: junk of every kind is reported with its path, a repair
//! leaves a folder that verifies clean without touching anything outside it, and the next run
//! gives the bytes of a run on a fresh cache.

mod common;

use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use common::*;
use specgraph_core::cache::{entry, Hash};

const GRAPH: &str = "graphs/colorimetry.ron";

fn run(dir: &Path, cache: &Path) -> Run {
    specgraph(dir, &["run", GRAPH, "--cache", cache.to_str().unwrap()])
}

fn verify(dir: &Path, cache: &Path, repair: bool) -> Run {
    let mut args = vec!["cache", "verify", "--cache", cache.to_str().unwrap()];
    if repair {
        args.push("--repair");
    }
    specgraph(dir, &args)
}

/// The entry files of a cache folder, by listing (the test's own, not the cache's).
fn entries(cache: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for d in std::fs::read_dir(cache.join("v3")).unwrap().flatten() {
        let name = d.file_name().to_string_lossy().into_owned();
        if name.len() == 2 && d.file_type().unwrap().is_dir() {
            for f in std::fs::read_dir(d.path()).unwrap().flatten() {
                out.push(f.path());
            }
        }
    }
    out.sort();
    out
}

fn listing(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            (name, std::fs::read(e.path()).unwrap())
        })
        .collect();
    v.sort();
    v
}

fn backdate(p: &Path, age: Duration) {
    let f = std::fs::File::options().append(true).open(p).unwrap();
    f.set_modified(SystemTime::now() - age).unwrap();
}

#[test]
fn verify_reports_every_kind_of_junk_and_repair_leaves_a_clean_cache_and_the_same_bytes() {
    let p = project();
    let cache = p.path().join("cache");
    run(p.path(), &cache).ok();
    let table = p.path().join("out/colorimetry.csv");
    let fresh = std::fs::read(&table).unwrap();
    let clean = verify(p.path(), &cache, false);
    clean.ok();
    assert!(clean.stdout.contains(" 0 problems"), "{}", clean.stdout);

    let es = entries(&cache);
    assert_eq!(es.len(), 5, "{es:?}");
    // 1. A bad checksum: one byte of an entry flipped.
    let mut b = std::fs::read(&es[0]).unwrap();
    let last = b.len() - 1;
    b[last] ^= 0x55;
    std::fs::write(&es[0], &b).unwrap();
    // 2. A value that does not decode under a valid checksum and key (another build's entry).
    let name = es[1].file_stem().unwrap().to_str().unwrap().to_string();
    let key = Hash::from_hex(&name).unwrap();
    let junk = vec![0xffu8; 40];
    let undecodable = entry::encode(
        &key,
        &[entry::OutputRef {
            name: "table",
            hash: Hash::of(&junk),
            byte_size: 40,
            blobs: &[],
            bytes: &junk,
        }],
    );
    std::fs::write(&es[1], undecodable).unwrap();
    // 3. Temporary files of a writer that was killed two hours ago.
    let folder = es[2].parent().unwrap().to_path_buf();
    let dead = folder.join(".specgraph-killed.tmp");
    std::fs::write(&dead, vec![7u8; 4096]).unwrap();
    backdate(&dead, Duration::from_secs(7200));
    // 4. Symlinks out of the cache, to a folder holding a canary and bait under the cache's
    //    own names.
    let outside = p.path().join("outside");
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::write(outside.join("canary"), b"do not touch").unwrap();
    std::fs::write(outside.join(format!("{}.entry", "ab".repeat(32))), b"bait").unwrap();
    let bait_tmp = outside.join(".specgraph-bait.tmp");
    std::fs::write(&bait_tmp, b"bait").unwrap();
    backdate(&bait_tmp, Duration::from_secs(7200));
    let before = listing(&outside);
    let linked_folder = (0..=255u8)
        .map(|i| cache.join("v3").join(format!("{i:02x}")))
        .find(|d| !d.exists())
        .unwrap();
    std::os::unix::fs::symlink(&outside, &linked_folder).unwrap();
    // An entry's name in its own folder (the folder is the key's first two digits).
    let shard = folder.file_name().unwrap().to_str().unwrap().to_string();
    let planted = (0u32..)
        .map(|i| Hash::of(&i.to_le_bytes()))
        .find(|h| h.hex().starts_with(&shard))
        .unwrap();
    let linked_entry = folder.join(format!("{}.entry", planted.hex()));
    std::os::unix::fs::symlink(outside.join("canary"), &linked_entry).unwrap();
    // 5. A name the cache never writes.
    let stray = folder.join("notes.txt");
    std::fs::write(&stray, b"stray").unwrap();

    let r = verify(p.path(), &cache, false);
    assert_eq!(r.code, 1, "{}\n{}", r.stdout, r.stderr);
    let problem = |path: &Path, what: &str| {
        let line = r
            .stdout
            .lines()
            .find(|l| l.starts_with(&format!("problem: {}:", path.display())))
            .unwrap_or_else(|| panic!("{} not reported:\n{}", path.display(), r.stdout));
        assert!(line.contains(what), "{line}");
    };
    problem(&es[0], "checksum mismatch");
    problem(&es[1], "does not decode");
    problem(&dead, "temporary file of a writer that died");
    problem(&linked_folder, "a symbolic link");
    problem(&linked_entry, "a symbolic link");
    problem(&stray, "a file the cache does not write");
    assert_eq!(r.stdout.matches("problem: ").count(), 6, "{}", r.stdout);
    assert_eq!(
        listing(&outside),
        before,
        "verify touched the folder a link points to"
    );

    let r = verify(p.path(), &cache, true);
    assert_eq!(r.code, 0, "{}\n{}", r.stdout, r.stderr);
    assert_eq!(r.stdout.matches("(removed)").count(), 6, "{}", r.stdout);
    let again = verify(p.path(), &cache, false);
    again.ok();
    assert!(again.stdout.contains(" 0 problems"), "{}", again.stdout);
    assert_eq!(
        listing(&outside),
        before,
        "the repair touched what a link points to"
    );

    // The repaired cache runs the graph to the bytes of a fresh cache, recomputing only what
    // was removed, and is whole afterwards.
    std::fs::remove_file(&table).unwrap();
    let r = run(p.path(), &cache);
    r.ok();
    assert_eq!(std::fs::read(&table).unwrap(), fresh);
    verify(p.path(), &cache, false).ok();
}

#[test]
fn stats_count_junk_apart_from_entries() {
    let p = project();
    let cache = p.path().join("cache");
    run(p.path(), &cache).ok();
    let es = entries(&cache);
    let folder = es[0].parent().unwrap();
    std::fs::write(folder.join("stray.entry"), b"not an entry").unwrap();
    let dead = folder.join(".specgraph-killed.tmp");
    std::fs::write(&dead, vec![0u8; 3000]).unwrap();
    let r = specgraph(
        p.path(),
        &["cache", "stats", "--cache", cache.to_str().unwrap()],
    );
    r.ok();
    assert!(r.stdout.contains(": 5 entries, "), "{}", r.stdout);
    assert!(
        r.stdout.contains("1 temporary files of 2.9 KiB"),
        "{}",
        r.stdout
    );
    assert!(
        r.stdout.contains("1 names that are not the cache's"),
        "{}",
        r.stdout
    );
}

#[test]
fn clear_older_than_a_huge_number_of_days_removes_nothing_and_does_not_panic() {
    let p = project();
    let cache = p.path().join("cache");
    run(p.path(), &cache).ok();
    let c = cache.to_str().unwrap();
    let r = specgraph(
        p.path(),
        &["cache", "clear", "--older-than", "1e99", "--cache", c],
    );
    r.ok();
    assert!(
        r.stdout.contains("removed 0 entries and 0 blobs"),
        "{}",
        r.stdout
    );
    assert_eq!(entries(&cache).len(), 5);
    let r = specgraph(
        p.path(),
        &["cache", "clear", "--older-than=-2", "--cache", c],
    );
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr
            .contains("--older-than `-2`: expected a non-negative number of days"),
        "{}",
        r.stderr
    );
}
