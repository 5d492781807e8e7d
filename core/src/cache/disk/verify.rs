//! `specgraph cache verify [--repair]`: every file of the cache folder checked, each problem
//! reported with its path, and on request removed — after which the folder verifies clean.
//!
//! Checked: every entry (read as a regular file with a limit, its checksum and key, every
//! output's value decoded, every blob it refers to present with the length it says), every
//! blob (its content against the hash it is named by; referred to by some good entry),
//! temporary files of writers that died, and every name that is not the cache's (symlinks,
//! FIFOs, devices, files and folders it never writes). A repair removes each bad file — a link
//! as a link, never what it points to — and sets the size ledger to what is left. A blob is
//! written before its entry, so a repair while a run writes may take a blob whose entry is
//! about to come: that entry is then a miss, recomputed (never a wrong result).

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::SystemTime;

use super::super::blob::{decode_refs, BlobRef};
use super::super::entry::{parse, value_bytes, MAX_ENTRY_BYTES};
use super::super::Hash;
use super::cache::DiskCache;
use super::evict::{is_stale_temp, STALE_TEMP};
use super::file::{open_regular, read_bounded, Refused};
use super::scan::scan;

/// One problem `verify` found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    pub path: PathBuf,
    pub what: String,
    /// Removed by `--repair`.
    pub removed: bool,
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.what)?;
        if self.removed {
            write!(f, " (removed)")?;
        }
        Ok(())
    }
}

/// What `verify` found.
#[derive(Debug, Default)]
pub struct VerifyReport {
    /// Good entries and blobs.
    pub entries: u64,
    pub blobs: u64,
    /// Temporary files young enough to belong to a live writer: not problems.
    pub live_temps: u64,
    pub problems: Vec<Problem>,
}

/// Why a file could not be read as the cache's own, in words.
fn unreadable(r: Refused) -> String {
    match r {
        Refused::Absent => "vanished while it was checked".into(),
        Refused::NotRegular(what) => format!("{what}, not a regular file"),
        Refused::Io(e) => format!("cannot be read: {e}"),
    }
}

/// Read a cache file whole, as the cache would.
fn read_own(path: &Path) -> Result<Vec<u8>, String> {
    let f = open_regular(path, false).map_err(unreadable)?;
    read_bounded(&f, MAX_ENTRY_BYTES)
        .map_err(|e| format!("cannot be read: {e}"))?
        .ok_or_else(|| "larger than any file specgraph writes".to_string())
}

/// What is wrong with the entry of `key` in `bytes`, given the blobs found (hash → length);
/// `Ok` with the blobs it refers to.
fn check_entry(
    bytes: Vec<u8>,
    key: &Hash,
    blobs: &HashMap<Hash, u64>,
) -> Result<Vec<BlobRef>, String> {
    let e = parse(bytes, key)?;
    for o in &e.outputs {
        let mut held = HashMap::with_capacity(o.blobs.len());
        for r in &o.blobs {
            match blobs.get(&r.hash) {
                None => {
                    return Err(format!(
                        "output `{}` refers to blob {}, which is missing",
                        o.name,
                        r.hash.hex()
                    ))
                }
                Some(&len) if len != r.len => {
                    return Err(format!(
                        "output `{}` refers to blob {} of {} bytes, which holds {len}",
                        o.name,
                        r.hash.hex(),
                        r.len
                    ))
                }
                Some(_) if !r.len.is_multiple_of(4) => {
                    return Err(format!(
                        "output `{}` refers to a blob of impossible length {}",
                        o.name, r.len
                    ))
                }
                // The value's structure is what is checked here (each blob's content is
                // checked against its own hash): zeros of the blob's length stand in for it.
                Some(_) => held.insert(r.hash, Arc::new(vec![0f32; (r.len / 4) as usize])),
            };
        }
        let v = value_bytes(&e.bytes, o.range.clone(), o.deflated)
            .map_err(|why| format!("output `{}` does not decode: {why}", o.name))?;
        decode_refs(&v, held).map_err(|why| {
            format!(
                "output `{}` does not decode (written by another build?): {why}",
                o.name
            )
        })?;
    }
    Ok(e.blobs())
}

impl DiskCache {
    /// Check every file of the folder; with `repair`, remove each bad one and recount the
    /// ledger.
    pub fn verify(&self, repair: bool) -> VerifyReport {
        let now = SystemTime::now();
        let s = scan(self.layout());
        let mut rep = VerifyReport::default();
        let bad = |path: &Path, what: String, dir: bool, rep: &mut VerifyReport| {
            let removed = repair
                && if dir {
                    // remove_dir_all removes a link inside as a link, never what it points to.
                    std::fs::remove_dir_all(path).is_ok()
                } else {
                    std::fs::remove_file(path).is_ok()
                };
            rep.problems.push(Problem {
                path: path.to_path_buf(),
                what,
                removed,
            });
        };
        for j in &s.junk {
            let what = if j.special {
                format!("{} (the cache never follows or opens one)", j.what)
            } else {
                j.what.clone()
            };
            bad(&j.path, what, j.dir, &mut rep);
        }
        for (p, m) in &s.temps {
            if is_stale_temp(m, now) {
                let what = format!(
                    "temporary file of a writer that died (untouched for over {} min, {} bytes)",
                    STALE_TEMP.as_secs() / 60,
                    m.len()
                );
                bad(p, what, false, &mut rep);
            } else {
                rep.live_temps += 1;
            }
        }
        // Blobs first: an entry is good only if its blobs are.
        let mut good_blobs = HashMap::new();
        for (h, (p, _)) in &s.blobs {
            match read_own(p) {
                Ok(b) if Hash::of(&b) == *h => {
                    good_blobs.insert(*h, (b.len() as u64, p));
                }
                Ok(_) => bad(
                    p,
                    "blob whose content does not match its hash".into(),
                    false,
                    &mut rep,
                ),
                Err(why) => bad(p, format!("blob {why}"), false, &mut rep),
            }
        }
        let lengths: HashMap<Hash, u64> = good_blobs.iter().map(|(h, (l, _))| (*h, *l)).collect();
        let mut referred = HashSet::new();
        for (key, (p, _)) in &s.entries {
            match read_own(p).and_then(|b| check_entry(b, key, &lengths)) {
                Ok(refs) => {
                    rep.entries += 1;
                    referred.extend(refs.into_iter().map(|r| r.hash));
                }
                Err(why) => bad(p, format!("entry {why}"), false, &mut rep),
            }
        }
        for (h, (_, p)) in &good_blobs {
            if referred.contains(h) {
                rep.blobs += 1;
            } else {
                bad(
                    p,
                    "orphan blob: no entry refers to it".into(),
                    false,
                    &mut rep,
                );
            }
        }
        rep.problems.sort_by(|a, b| a.path.cmp(&b.path));
        if repair {
            self.recount();
        }
        rep
    }
}
