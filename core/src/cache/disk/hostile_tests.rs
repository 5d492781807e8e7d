//! The disk cache against a folder someone else wrote into (issue 23): symlinks out of it,
//! FIFOs and devices where files should be, temporary files of killed writers, future-dated
//! files, names it never writes. Each test plants the thing on a temp folder and checks, against
//! what was planted, that the cache neither follows nor trusts it.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, SystemTime};

use super::super::{Hash, Key, NodeResult, Output, Store};
use super::DiskCache;
use crate::value::{Cell, Table, Value};

/// A real entry of `key` (a decodable one-cell table), as the engine writes it.
fn real_entry(key: &Key, n: f64) -> Vec<u8> {
    let v = Value::Table(Table {
        columns: vec!["x".into()],
        rows: vec![vec![Cell::Num(n)]],
    });
    let mut r = NodeResult::default();
    r.outputs
        .insert("out".into(), Output::of(Arc::new(v)).unwrap());
    r.to_entry(key).unwrap().0
}

/// A folder outside the cache holding files under the names the cache uses, and a canary.
fn outside_with_bait(dir: &Path, key: &Key) -> PathBuf {
    let out = dir.join("outside");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(
        out.join(format!("{}.entry", key.hex())),
        real_entry(key, 1.0),
    )
    .unwrap();
    std::fs::write(out.join(".specgraph-x.tmp"), b"not the cache's").unwrap();
    set_age(&out.join(".specgraph-x.tmp"), Duration::from_secs(7200));
    std::fs::write(out.join("canary"), b"canary").unwrap();
    out
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn set_age(p: &Path, age: Duration) {
    let f = std::fs::File::options().append(true).open(p).unwrap();
    f.set_modified(SystemTime::now() - age).unwrap();
}

fn set_time(p: &Path, t: SystemTime) {
    let f = std::fs::File::options().append(true).open(p).unwrap();
    f.set_modified(t).unwrap();
}

/// A key whose entry folder is `ab` (the folder the tests plant a link as).
fn key_in_ab(seed: u8) -> Key {
    (0u32..)
        .map(|i| Hash::of(&[seed, (i >> 8) as u8, i as u8]))
        .find(|h| h.hex().starts_with("ab"))
        .unwrap()
}

#[test]
fn clear_and_eviction_never_delete_through_a_symlinked_folder() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("cache");
    let k = key_in_ab(1);
    let out = outside_with_bait(dir.path(), &k);
    let before = names(&out);
    let c = DiskCache::open_with_cap(&root, 2000).unwrap();
    std::os::unix::fs::symlink(&out, root.join("v3/ab")).unwrap();
    std::fs::create_dir_all(root.join("v3/blobs")).unwrap();
    std::os::unix::fs::symlink(&out, root.join("v3/blobs/cd")).unwrap();
    // Eviction: enough writes to pass the cap many times over.
    for i in 0..20u8 {
        let k = Hash::of(&[i, 9]);
        if !k.hex().starts_with("ab") {
            c.put(&k, &real_entry(&k, f64::from(i)), &[]).unwrap();
        }
    }
    assert_eq!(
        names(&out),
        before,
        "eviction deleted files through the link"
    );
    let cleared = c.clear(None).unwrap();
    assert_eq!(names(&out), before, "clear deleted files through the link");
    assert_eq!(std::fs::read(out.join("canary")).unwrap(), b"canary");
    // The links themselves are gone, as links.
    assert!(std::fs::symlink_metadata(root.join("v3/ab")).is_err());
    assert!(std::fs::symlink_metadata(root.join("v3/blobs/cd")).is_err());
    assert_eq!(cleared.links, 2);
}

#[test]
fn an_entry_read_through_a_symlinked_folder_or_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("cache");
    let k = key_in_ab(2);
    let out = outside_with_bait(dir.path(), &k);
    let c = DiskCache::open(&root).unwrap();
    // The folder a link: nothing read from it, nothing written into it.
    std::os::unix::fs::symlink(&out, root.join("v3/ab")).unwrap();
    assert!(c.get(&k).is_err());
    let other = key_in_ab(3);
    assert!(c.put(&other, &real_entry(&other, 2.0), &[]).is_err());
    assert!(!out.join(format!("{}.entry", other.hex())).exists());
    // The entry a link to a good entry elsewhere: refused, and the link (only) removed.
    std::fs::remove_file(root.join("v3/ab")).unwrap();
    std::fs::create_dir_all(root.join("v3/ab")).unwrap();
    let target = out.join(format!("{}.entry", k.hex()));
    std::os::unix::fs::symlink(&target, c.entry_path(&k)).unwrap();
    let e = c.get(&k).unwrap_err().to_string();
    assert!(e.contains("a symbolic link, not a regular file"), "{e}");
    assert!(std::fs::symlink_metadata(c.entry_path(&k)).is_err());
    assert_eq!(std::fs::read(&target).unwrap(), real_entry(&k, 1.0));
}

/// `f` on another thread, which must end within `secs` (a blocked read would hang the test).
fn within<T: Send + 'static>(secs: u64, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(Duration::from_secs(secs))
        .expect("the cache read did not return: it blocked on the file")
}

#[test]
fn an_entry_or_blob_that_is_a_fifo_or_a_device_is_corrupt_not_read() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().to_path_buf();
    let c = DiskCache::open(&root).unwrap();
    let k = Hash::of(b"fifo");
    let p = c.entry_path(&k);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    let cp = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(cp.as_ptr(), 0o644) }, 0);
    let r = within(10, move || {
        DiskCache::open(&root)
            .unwrap()
            .get(&k)
            .map_err(|e| e.to_string())
    });
    let e = r.unwrap_err();
    assert!(e.contains("a FIFO, not a regular file"), "{e}");
    assert!(
        std::fs::symlink_metadata(&p).is_err(),
        "the FIFO is removed"
    );

    // A link to /dev/zero (whose metadata says 0 bytes) as an entry and as a blob.
    let k = Hash::of(b"zero");
    std::os::unix::fs::symlink("/dev/zero", c.entry_path(&k)).unwrap_or_else(|_| {
        std::fs::create_dir_all(c.entry_path(&k).parent().unwrap()).unwrap();
        std::os::unix::fs::symlink("/dev/zero", c.entry_path(&k)).unwrap()
    });
    let root = dir.path().to_path_buf();
    let e = within(10, move || {
        DiskCache::open(&root)
            .unwrap()
            .get(&k)
            .map_err(|e| e.to_string())
    })
    .unwrap_err();
    assert!(e.contains("a symbolic link"), "{e}");
    let h = Hash::of(b"zero blob");
    std::fs::create_dir_all(c.blob_path(&h).parent().unwrap()).unwrap();
    std::os::unix::fs::symlink("/dev/zero", c.blob_path(&h)).unwrap();
    let mut buf = vec![0u8; 1 << 20];
    assert!(c.get_blob(&h, &mut buf).is_err());
    // A blob longer than its entry says is corrupt, not truncated to fit.
    let h = Hash::of(b"long");
    std::fs::write(c.blob_path(&h), vec![1u8; 100]).unwrap_or_else(|_| {
        std::fs::create_dir_all(c.blob_path(&h).parent().unwrap()).unwrap();
        std::fs::write(c.blob_path(&h), vec![1u8; 100]).unwrap()
    });
    assert!(c.get_blob(&h, &mut [0u8; 64]).is_err());
}

#[test]
fn the_ledger_is_never_written_through_a_link() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("cache");
    let c = DiskCache::open(&root).unwrap();
    let victim = dir.path().join("victim");
    std::fs::write(&victim, b"precious").unwrap();
    std::os::unix::fs::symlink(&victim, root.join("v3/size")).unwrap();
    let k = Hash::of(b"k");
    c.put(&k, &real_entry(&k, 1.0), &[]).unwrap();
    c.clear(None).unwrap();
    assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
}

#[test]
fn temporary_files_of_dead_writers_are_counted_and_reclaimed_by_eviction() {
    let dir = tempfile::tempdir().unwrap();
    let one = real_entry(&Hash::of(b"x"), 0.0).len() as u64;
    let c = DiskCache::open_with_cap(dir.path(), 20 * one).unwrap();
    let keys: Vec<Key> = (0..10u8).map(|i| Hash::of(&[i])).collect();
    for (i, k) in keys.iter().enumerate() {
        c.put(k, &real_entry(k, i as f64), &[]).unwrap();
    }
    // What killed writers left: three times the cap, an hour and more ago; and one young
    // temporary file of a writer still at it.
    let folder = c.entry_path(&keys[0]).parent().unwrap().to_path_buf();
    for i in 0..6 {
        let p = folder.join(format!(".specgraph-dead{i}.tmp"));
        std::fs::write(&p, vec![0u8; (10 * one) as usize]).unwrap();
        set_age(&p, Duration::from_secs(2 * 3600));
    }
    let live = folder.join(".specgraph-live.tmp");
    std::fs::write(&live, b"half").unwrap();
    let s = c.stats().unwrap();
    assert_eq!(
        (s.entries, s.temps),
        (10, 7),
        "junk is not counted as entries"
    );
    assert_eq!(s.temp_bytes, 60 * one + 4);
    // A write that takes the ledger over the cap evicts: the dead writers' files go first,
    // and then no entry needs to.
    for (i, k) in (10..20u8).map(|i| Hash::of(&[i])).enumerate() {
        c.put(&k, &real_entry(&k, i as f64), &[]).unwrap();
        if i == 0 {
            std::fs::write(c.layout().ledger_path(), format!("{:020}\n", 21 * one)).unwrap();
        }
    }
    let s = c.stats().unwrap();
    assert_eq!(s.temps, 1, "only the live writer's file is left");
    assert!(live.exists());
    assert!(s.bytes <= 20 * one, "{} > {}", s.bytes, 20 * one);
    assert!(keys.iter().filter(|k| c.entry_path(k).exists()).count() >= 7);
}

#[test]
fn stats_count_only_the_caches_own_names_as_entries() {
    let dir = tempfile::tempdir().unwrap();
    let c = DiskCache::open(dir.path()).unwrap();
    let k = Hash::of(b"k");
    c.put(&k, &real_entry(&k, 1.0), &[]).unwrap();
    let folder = c.entry_path(&k).parent().unwrap().to_path_buf();
    std::fs::write(folder.join("notes.entry"), b"mine").unwrap();
    let other = Hash::of(b"elsewhere");
    std::fs::write(
        folder.join(format!("{}.entry", other.hex())),
        b"wrong folder",
    )
    .unwrap();
    std::os::unix::fs::symlink(
        "/etc/hostname",
        folder.join(format!("{}.entry", "ab".repeat(32))),
    )
    .unwrap();
    let s = c.stats().unwrap();
    assert_eq!((s.entries, s.junk), (1, 3));
}

#[test]
fn a_file_dated_in_the_future_does_not_make_eviction_take_the_fresh_ones() {
    let dir = tempfile::tempdir().unwrap();
    let one = real_entry(&Hash::of(b"x"), 0.0).len() as u64;
    // Room for three entries.
    let c = DiskCache::open_with_cap(dir.path(), 3 * one + one / 2).unwrap();
    let keys: Vec<Key> = (0..4u8).map(|i| Hash::of(&[i])).collect();
    let now = SystemTime::now();
    for (i, k) in keys.iter().take(3).enumerate() {
        c.put(k, &real_entry(k, i as f64), &[]).unwrap();
    }
    // Key 0 was last used by a machine whose clock is a day ahead; keys 1 and 2 today.
    set_time(&c.entry_path(&keys[0]), now + Duration::from_secs(86400));
    set_time(&c.entry_path(&keys[1]), now - Duration::from_secs(20));
    set_time(&c.entry_path(&keys[2]), now - Duration::from_secs(10));
    c.put(&keys[3], &real_entry(&keys[3], 3.0), &[]).unwrap();
    let present: Vec<bool> = keys.iter().map(|k| c.entry_path(k).exists()).collect();
    assert_eq!(present, [false, true, true, true]);
}

#[test]
fn opening_needs_no_tmp_folder_and_makes_none() {
    let dir = tempfile::tempdir().unwrap();
    let c = DiskCache::open(dir.path()).unwrap();
    let k = Hash::of(b"k");
    c.put(&k, &real_entry(&k, 1.0), &[]).unwrap();
    assert!(!dir.path().join("v3/tmp").exists());
    let again = DiskCache::open(dir.path()).unwrap();
    assert!(again.get(&k).unwrap().is_some());
}
