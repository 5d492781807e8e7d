//! Making room (eviction, when the ledger passes the cap) and `cache clear`: which files go,
//! in which order, judged from a [`Scan`] (which never follows a symlink) and by a clock that
//! another machine's, or this machine's before a correction, cannot turn against fresh files.

use std::sync::Mutex;
use std::time::{Duration, SystemTime};

use super::super::Cleared;
use super::scan::Scan;

/// Serialises evictions within a process: a file lock is held per open file, so two
/// `DiskCache`s of one folder in a process are kept apart by this instead.
pub(super) static EVICTION: Mutex<()> = Mutex::new(());

/// An eviction deletes down to this fraction of the cap (in percent).
const LOW_WATER_PERCENT: u64 = 90;

/// A temporary file untouched for this long belongs to a writer that died: a live one writes
/// one file at a time and keeps its temporary file's modification time moving (a 50 MB blob
/// takes well under a second), so an hour is far beyond any write, however long its run.
pub(super) const STALE_TEMP: Duration = Duration::from_secs(3600);

/// Modification times up to this far ahead of the clock are taken as "now" (two machines on
/// one shared folder, a few seconds apart); further ahead they say nothing.
const CLOCK_SKEW: Duration = Duration::from_secs(60);

/// A file's last use as eviction and `clear --older-than` see it: its modification time, but a
/// time in the future (a machine whose clock ran ahead, this one before its clock was set
/// back) is no evidence of a recent use, and is taken as the oldest possible instead. Taken
/// at face value it would outrank every fresh file for as long as the skew lasts, and each
/// eviction would delete what the runs of today use while keeping the future-dated ones.
pub(super) fn last_use(m: &std::fs::Metadata, now: SystemTime) -> SystemTime {
    match m.modified() {
        Ok(t) if t <= now => t,
        Ok(t) if t <= now + CLOCK_SKEW => now,
        _ => SystemTime::UNIX_EPOCH,
    }
}

fn age(m: &std::fs::Metadata, now: SystemTime) -> Duration {
    now.duration_since(last_use(m, now)).unwrap_or_default()
}

pub(super) fn is_stale_temp(m: &std::fs::Metadata, now: SystemTime) -> bool {
    age(m, now) > STALE_TEMP
}

/// Remove one file, never through a link (`remove_file` removes a link itself); `true` when it
/// is gone (another process may have removed it first).
fn gone(p: &std::path::Path) -> bool {
    match std::fs::remove_file(p) {
        Ok(()) => true,
        Err(e) => e.kind() == std::io::ErrorKind::NotFound,
    }
}

/// Delete what a killed writer left, then least recently used entries and blobs, until the
/// folder is within `cap` (down to the low-water mark). Each deletion removes a whole file;
/// an entry goes before any blob it refers to (see the module doc of [`super`]), so the cache
/// stays valid at every step. Returns the bytes left.
pub(super) fn evict(scan: Scan, cap: u64, now: SystemTime) -> u64 {
    let mut total = scan.bytes();
    if total <= cap {
        return total;
    }
    let low = (u128::from(cap) * u128::from(LOW_WATER_PERCENT) / 100) as u64;
    for (p, m) in &scan.temps {
        if is_stale_temp(m, now) && gone(p) {
            total -= m.len();
        }
    }
    let mut files: Vec<(SystemTime, bool, std::path::PathBuf, u64)> = scan
        .entries
        .into_iter()
        .map(|(_, f)| (f, false))
        .chain(scan.blobs.into_iter().map(|(_, f)| (f, true)))
        .map(|((p, m), blob)| (last_use(&m, now), blob, p, m.len()))
        .collect();
    // Oldest first; on a tie an entry (false) before a blob (true).
    files.sort_by_key(|f| (f.0, f.1));
    for (_, _, p, len) in files {
        if total <= low {
            break;
        }
        match std::fs::remove_file(&p) {
            Ok(()) => total -= len,
            // Another process evicted it first: it is gone all the same.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => total -= len,
            Err(_) => {}
        }
    }
    total
}

/// `cache clear`: entries and blobs last used more than `older_than` ago (all when `None`),
/// the temporary files of dead writers, and every symlink or special file found in the folder
/// (the link itself; what it points to is not the cache's and is never touched).
pub(super) fn clear(scan: &Scan, older_than: Option<Duration>, now: SystemTime) -> Cleared {
    let old = |m: &std::fs::Metadata| older_than.is_none_or(|d| age(m, now) > d);
    let mut c = Cleared::default();
    // Entries first: a blob is never older than an entry that refers to it, so every
    // entry of an old blob is old too and goes before it.
    for (_, (p, m)) in &scan.entries {
        if old(m) && std::fs::remove_file(p).is_ok() {
            c.entries += 1;
            c.bytes += m.len();
        }
    }
    for (_, (p, m)) in &scan.blobs {
        if old(m) && std::fs::remove_file(p).is_ok() {
            c.blobs += 1;
            c.bytes += m.len();
        }
    }
    // A temporary file of a live writer is left to it (it is renamed into place soon); an
    // empty one is nobody's once everything goes.
    for (p, m) in &scan.temps {
        let dead = is_stale_temp(m, now) || older_than.is_none() && m.len() == 0;
        if dead && std::fs::remove_file(p).is_ok() {
            c.temps += 1;
            c.bytes += m.len();
        }
    }
    for j in &scan.junk {
        if j.special && gone(&j.path) {
            c.links += 1;
        }
    }
    c
}
