//! The persistent, content-addressed cache on disk (default `.specgraph-cache/` beside the
//! graph): a size-bounded LRU, as sccache's local cache.
//!
//! Layout: `<root>/v3/<kk>/<key>.entry`, where `<key>` is the node's cache key in hex and
//! `<kk>` its first two digits; the file holds one [`super::entry`]. Pixel blobs
//! ([`super::blob`]) are `<root>/v3/blobs/<hh>/<hash>.blob`, the raw bytes whose blake3 is
//! `<hash>`. Folders of older formats (`v1/`, `v2/`) are ignored; `cache clear` removes them.
//!
//! **Architecture Invariant:** an entry is never trusted without its checksum, nor a blob
//! without its hash. Writes go through [`crate::atomic::write_atomic`] (a temporary file beside
//! the file, fsynced, renamed into place; `DiskCache::write_file` is the one place a cache
//! file is written), so a reader sees a whole file or none, and two processes writing the same
//! key at once each rename a complete, identical file. A blob is written before the entry that
//! refers to it, so a killed process never leaves an entry whose blob is missing. A corrupt or
//! truncated entry or blob is reported, deleted and recomputed by the scheduler. Small
//! entries are written without fsync (see `DiskCache::write_file` for why that is safe).
//!
//! **Architecture Invariant:** the cache owns its folder and nothing else. It never follows a
//! symbolic link: listing, eviction and `clear` take each name's kind from the listing itself
//! (`scan`) and remove a link as a link; every file is opened refusing links and anything
//! but a regular file, and read with a limit (`file`); a folder of the layout that is a link
//! is refused. A link, FIFO or device where an entry or blob should be is corrupt: reported,
//! removed (the link), recomputed. `cache verify` (`verify.rs`) checks all of it.
//!
//! LRU: a read touches the entry's modification time, then its blobs'; a write touches its
//! blobs after the entry. So a blob is never older than an entry that refers to it, and
//! eviction — oldest first, entries before blobs on a tie — deletes a blob only after every
//! entry that refers to it. A modification time in the future (clock skew) counts as the
//! oldest, not the newest ((`evict::last_use`)). The size of the folder is kept as a running
//! total in a ledger, `<root>/v3/size` (as ccache keeps its size in counters rather than
//! walking the cache): every write adds its bytes and every removal subtracts them,
//! read-modify-write under an exclusive file lock, so processes writing at once count each
//! other. When the total passes the cap an eviction scans the folder, reclaims the temporary
//! files of writers that died (untouched for an hour, (`evict::STALE_TEMP`)), and deletes down
//! to a low-water mark of 90 % of the cap, holding the lock, and the scan's figure (entries,
//! blobs and temporary files) replaces the ledger's. So no write walks the folder (a relight
//! that writes five entries costs the same with 10 entries or 100 000), and the ledger's
//! drift — a process killed between a write and its count, a file removed by hand — lasts
//! only until the next eviction. A missing or unreadable ledger is rebuilt by one scan.
//!
//! One concept per file: `layout.rs` (paths and names), `file.rs` (opening a file as the
//! cache's own), `scan.rs` (the listing), `ledger.rs` (the running size), `evict.rs` (eviction
//! and `clear`), `cache.rs` (the [`Store`](super::Store)), `verify.rs` (`cache verify`).

mod cache;
mod evict;
mod file;
mod layout;
mod ledger;
mod scan;
mod verify;

pub use cache::{DiskCache, DEFAULT_CAP};
pub use verify::{Problem, VerifyReport};

#[cfg(test)]
mod hostile_tests;
#[cfg(test)]
mod tests;
