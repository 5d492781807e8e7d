//! The folder's running size, `v3/size` (the module doc of [`super`] says why): a zero-padded
//! decimal byte count and a newline, rewritten in place under an exclusive file lock (a torn
//! write reads as garbage, which means "count again").

use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::Path;
use std::sync::{Mutex, MutexGuard};

#[derive(Default)]
pub(super) struct Ledger {
    file: Option<File>,
    /// Where the ledger cannot be opened (a read-only folder, a ledger that is not a regular
    /// file): this process's own running total, scanned once.
    local: Option<u64>,
}

const LEDGER_WIDTH: usize = 20;

impl Ledger {
    pub(super) fn read(&self) -> Option<u64> {
        let Some(f) = &self.file else {
            return self.local;
        };
        let mut buf = [0u8; LEDGER_WIDTH + 1];
        let n = f.read_at(&mut buf, 0).ok()?;
        std::str::from_utf8(&buf[..n]).ok()?.trim().parse().ok()
    }

    pub(super) fn write(&mut self, total: u64) {
        match &self.file {
            Some(f) => {
                let text = format!("{total:0LEDGER_WIDTH$}\n");
                // Best effort: a failed update is drift, corrected at the next eviction. The
                // length is set too, in case a longer text was there (written by hand).
                let _ = f.write_all_at(text.as_bytes(), 0);
                let _ = f.set_len(text.len() as u64);
            }
            None => self.local = Some(total),
        }
    }
}

/// The ledger locked for this process (mutex) and against others (exclusive file lock, released
/// on drop).
pub(super) struct LockedLedger<'a>(pub(super) MutexGuard<'a, Ledger>);

impl Drop for LockedLedger<'_> {
    fn drop(&mut self) {
        if let Some(f) = &self.0.file {
            let _ = f.unlock();
        }
    }
}

/// The ledger at `path`, opened if need be and locked. It is opened without following a
/// symlink and only as a regular file: a link planted there must not make the cache write
/// its count into another file.
pub(super) fn lock_ledger<'a>(ledger: &'a Mutex<Ledger>, path: &Path) -> LockedLedger<'a> {
    let mut g = ledger.lock().unwrap_or_else(|e| e.into_inner());
    if g.file.is_none() && g.local.is_none() {
        let mut o = File::options();
        o.read(true).write(true).create(true).truncate(false);
        #[cfg(unix)]
        {
            use std::os::unix::fs::OpenOptionsExt;
            o.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
        }
        g.file = o
            .open(path)
            .ok()
            .filter(|f| f.metadata().is_ok_and(|m| m.is_file()));
    }
    // A lock that cannot be taken (a file system without locks) leaves the count racy
    // between processes, never the cache invalid.
    if let Some(f) = &g.file {
        let _ = f.lock();
    }
    LockedLedger(g)
}
