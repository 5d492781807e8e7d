//! The disk cache's own behaviour: corruption, counting, the LRU, the ledger.

use std::time::{Duration, SystemTime};

use super::super::{entry, Cleared, Hash, Key, Layers, Store};
use super::DiskCache;

fn entry_of(key: &Key, len: usize) -> Vec<u8> {
    let v = vec![3u8; len];
    entry::encode(
        key,
        &[entry::OutputRef {
            name: "out",
            hash: Hash::of(&v),
            byte_size: len as u64,
            blobs: &[],
            bytes: &v,
        }],
    )
}

#[test]
fn a_truncated_entry_is_reported_deleted_and_missed() {
    let dir = tempfile::tempdir().unwrap();
    let c = DiskCache::open(dir.path()).unwrap();
    let key = Hash::of(b"key");
    let full = entry_of(&key, 100);
    c.put(&key, &full, &[]).unwrap();
    let layers = Layers::new(vec![Box::new(DiskCache::open(dir.path()).unwrap())]);
    let mut w = Vec::new();
    assert!(layers.get(&key, &mut w).is_some() && w.is_empty());
    std::fs::write(c.entry_path(&key), &full[..full.len() - 1]).unwrap();
    assert!(layers.get(&key, &mut w).is_none());
    assert!(w[0].contains("corrupt cache entry"), "{w:?}");
    assert!(!c.entry_path(&key).exists(), "the corrupt entry is deleted");
}

#[test]
fn stats_and_clear_count_entries() {
    let dir = tempfile::tempdir().unwrap();
    let c = DiskCache::open(dir.path()).unwrap();
    for i in 0..5u8 {
        let k = Hash::of(&[i]);
        c.put(&k, &entry_of(&k, 10), &[]).unwrap();
    }
    assert_eq!(c.stats().unwrap().entries, 5);
    assert_eq!(
        c.clear(Some(Duration::from_secs(3600))).unwrap(),
        Cleared::default()
    );
    assert_eq!(c.clear(None).unwrap().entries, 5);
    assert_eq!(c.stats().unwrap().entries, 0);
}

#[test]
fn over_the_cap_the_least_recently_used_entries_go_first() {
    let dir = tempfile::tempdir().unwrap();
    let one = entry_of(&Hash::of(b"x"), 1000).len() as u64;
    // Room for three entries.
    let c = DiskCache::open_with_cap(dir.path(), 3 * one + one / 2).unwrap();
    let keys: Vec<Key> = (0..5u8).map(|i| Hash::of(&[i])).collect();
    let base = SystemTime::now() - Duration::from_secs(1000);
    for (i, k) in keys.iter().take(3).enumerate() {
        c.put(k, &entry_of(k, 1000), &[]).unwrap();
        // Distinct, ordered last-use times (file systems may have coarse clocks).
        let f = std::fs::File::options()
            .append(true)
            .open(c.entry_path(k))
            .unwrap();
        f.set_modified(base + Duration::from_secs(10 * i as u64))
            .unwrap();
    }
    // Use key 0: it becomes the most recently used, so key 1 is now the oldest.
    assert!(c.get(&keys[0]).unwrap().is_some());
    c.put(&keys[3], &entry_of(&keys[3], 1000), &[]).unwrap();
    let present: Vec<bool> = keys.iter().map(|k| c.entry_path(k).exists()).collect();
    assert_eq!(present, [true, false, true, true, false]);
    let s = c.stats().unwrap();
    assert_eq!(s.entries, 3);
    assert!(s.bytes <= s.cap.unwrap());
    // Whatever is left is whole.
    let layers = Layers::new(vec![Box::new(DiskCache::open(dir.path()).unwrap())]);
    let mut w = Vec::new();
    for (k, p) in keys.iter().zip(&present) {
        assert_eq!(layers.get(k, &mut w).is_some(), *p);
    }
    assert!(w.is_empty(), "{w:?}");
}

/// The ledger's figure, read as a later process would.
fn ledger_of(c: &DiskCache) -> Option<u64> {
    std::fs::read_to_string(c.layout().ledger_path())
        .ok()?
        .trim()
        .parse()
        .ok()
}

#[test]
fn the_size_ledger_counts_every_writer_and_agrees_with_a_scan() {
    // Two handles on one folder stand for two processes (each has its own ledger file
    // handle and lock); the reference is a full scan (`stats`), which the ledger replaces.
    let dir = tempfile::tempdir().unwrap();
    let a = DiskCache::open(dir.path()).unwrap();
    let b = DiskCache::open(dir.path()).unwrap();
    let blob_bytes = vec![7u8; 4096];
    for i in 0..40u8 {
        let k = Hash::of(&[i]);
        let (c, other) = if i % 2 == 0 { (&a, &b) } else { (&b, &a) };
        if i % 5 == 0 {
            let h = Hash::of(&[i, 1]);
            c.put_blob(&h, &blob_bytes).unwrap();
            // The same blob again from the other writer: already there, not counted twice.
            other.put_blob(&h, &blob_bytes).unwrap();
        }
        c.put(&k, &entry_of(&k, 100 + i as usize), &[]).unwrap();
        // A put of a present entry writes nothing.
        other.put(&k, &entry_of(&k, 100 + i as usize), &[]).unwrap();
    }
    assert_eq!(ledger_of(&a), Some(a.stats().unwrap().bytes));
    // Removals are taken off, by whichever handle removes.
    a.remove(&Hash::of(&[3u8])).unwrap();
    b.remove_blob(&Hash::of(&[10u8, 1])).unwrap();
    a.remove(&Hash::of(&[200u8])).unwrap(); // absent: nothing to take off
    assert_eq!(ledger_of(&a), Some(a.stats().unwrap().bytes));
    // `cache clear` leaves the ledger at what is left.
    a.clear(None).unwrap();
    assert_eq!(ledger_of(&a), Some(0));
}

#[test]
fn a_torn_or_missing_ledger_is_counted_again_by_a_scan() {
    let dir = tempfile::tempdir().unwrap();
    let c = DiskCache::open(dir.path()).unwrap();
    let k = Hash::of(b"k");
    c.put(&k, &entry_of(&k, 500), &[]).unwrap();
    let one = c.stats().unwrap().bytes;
    for torn in ["", "12x\n", "99999999999999999999999999\n"] {
        std::fs::write(c.layout().ledger_path(), torn).unwrap();
        let d = DiskCache::open(dir.path()).unwrap();
        let k2 = Hash::of(torn.as_bytes());
        d.put(&k2, &entry_of(&k2, 300), &[]).unwrap();
        assert_eq!(ledger_of(&d), Some(d.stats().unwrap().bytes), "{torn:?}");
        d.remove(&k2).unwrap();
        assert_eq!(ledger_of(&d), Some(one));
    }
    std::fs::remove_file(c.layout().ledger_path()).unwrap();
    let d = DiskCache::open(dir.path()).unwrap();
    let k3 = Hash::of(b"k3");
    d.put(&k3, &entry_of(&k3, 300), &[]).unwrap();
    assert_eq!(ledger_of(&d), Some(d.stats().unwrap().bytes));
}

#[test]
fn a_ledger_that_undercounts_still_leaves_the_cache_within_its_cap() {
    // Drift (a process killed between its write and its count): the ledger says less than
    // the folder holds. The write that takes it past the cap scans, and the scan decides.
    let dir = tempfile::tempdir().unwrap();
    let one = entry_of(&Hash::of(b"x"), 1000).len() as u64;
    let c = DiskCache::open_with_cap(dir.path(), 3 * one + one / 2).unwrap();
    for i in 0..3u8 {
        let k = Hash::of(&[i]);
        c.put(&k, &entry_of(&k, 1000), &[]).unwrap();
    }
    std::fs::write(c.layout().ledger_path(), format!("{:020}\n", 3 * one)).unwrap();
    // Two more entries written behind the ledger's back (another process, killed).
    for i in 3..5u8 {
        let k = Hash::of(&[i]);
        std::fs::write(c.entry_path(&k), entry_of(&k, 1000)).unwrap_or_else(|_| {
            std::fs::create_dir_all(c.entry_path(&k).parent().unwrap()).unwrap();
            std::fs::write(c.entry_path(&k), entry_of(&k, 1000)).unwrap()
        });
    }
    let k = Hash::of(&[9u8]);
    c.put(&k, &entry_of(&k, 1000), &[]).unwrap();
    let s = c.stats().unwrap();
    assert!(
        s.bytes <= s.cap.unwrap(),
        "{} > {}",
        s.bytes,
        s.cap.unwrap()
    );
    assert_eq!(ledger_of(&c), Some(s.bytes));
}
