//! The one way specgraph writes a file: [`write_atomic`] (and [`write_atomic_with`] for writers
//! that stream). Every output a node writes, the CLI's own files (`--stats-json`, contact
//! sheets) and every disk-cache entry go through here, so the three promises hold everywhere:
//!
//! 1. **Whole or nothing.** The bytes go to a temporary file in the destination's own folder
//!    (same file system, so the rename is atomic), which is renamed over the destination. A
//!    failed or interrupted run never leaves a half-written file; a reader sees the old file or
//!    the new one.
//! 2. **Durable.** The temporary file is fsynced before the rename and the folder after it, as
//!    SQLite and git do: without the first, a power loss after the rename can leave an empty
//!    "written" file (the rename reached the disk before the data); without the second, the
//!    rename itself may be lost. [`set_durable`] turns both off, for the benchmark that measures
//!    their cost.
//! 3. **The user's mode.** The file gets `0o666` minus the process umask, as `cp`, `touch` and
//!    every image tool give a new file — not the temporary file's private `0o600`, which made
//!    a PNG written to a web folder or a shared drive unreadable to everyone else.
//! 4. **Only a regular file is replaced** (issue 23). A rename replaces whatever stands at the
//!    path, so `--stats-json` onto a symlink, a FIFO or `/dev/stdout` replaced it with a
//!    regular file (as root, the system's device node). What stands there is looked at without
//!    following a symlink, before the write and again just before the rename; anything but a
//!    regular file is an error of kind `InvalidInput` saying what it is, and is left as it was.
//!    Writing *through* a symlink or to a device is never done; the CLI takes `-` for stdout.

use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

static DURABLE: AtomicBool = AtomicBool::new(true);

/// Whether writes fsync the file and its folder (default `true`). Only the cache benchmark
/// turns this off, to print the cost of durability beside the figure with it.
pub fn set_durable(on: bool) {
    DURABLE.store(on, Ordering::Relaxed);
}

/// See [`set_durable`].
pub fn durable() -> bool {
    DURABLE.load(Ordering::Relaxed)
}

/// Write `bytes` to `path` atomically and durably, creating its folder if needed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Like [`write_atomic`], whole or nothing but without the fsyncs: only for files whose reader
/// verifies them and treats a bad one as absent (the disk cache's small entries, checksummed:
/// after a power loss such a file may be missing, empty or torn, and is then reported, deleted
/// and recomputed, never trusted). A process killed at any moment still leaves the old file
/// or the new one: the page cache outlives the process.
pub fn write_atomic_unsynced(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_impl(path, false, |w| w.write_all(bytes))
}

/// Like [`write_atomic`], with the content produced by `fill` into a buffered writer (the disk
/// cache streams an entry's parts instead of concatenating them first).
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    write_atomic_impl(path, durable(), fill)
}

fn write_atomic_impl(
    path: &Path,
    durable: bool,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    refuse_special(path)?;
    std::fs::create_dir_all(dir)?;
    let mut builder = tempfile::Builder::new();
    builder.prefix(".specgraph-").suffix(".tmp");
    // Created with 0o666 the kernel applies the umask, exactly as for a plain `File::create`;
    // reading the umask instead would need `umask(2)`, which sets it process-wide (a race).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(dir)?;
    {
        let mut w = std::io::BufWriter::new(tmp.as_file_mut());
        fill(&mut w)?;
        w.flush()?;
    }
    if durable {
        tmp.as_file().sync_all()?;
    }
    refuse_special(path)?;
    tmp.persist(path).map_err(|e| e.error)?;
    if durable {
        sync_dir(dir)?;
    }
    Ok(())
}

/// An error if something other than a regular file stands at `path` (the symlink itself is
/// looked at, not what it points to). Nothing there, or a regular file, is fine.
fn refuse_special(path: &Path) -> std::io::Result<()> {
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(e),
    };
    if meta.is_file() {
        return Ok(());
    }
    let what = if meta.file_type().is_symlink() {
        "a symbolic link"
    } else {
        crate::files::what_it_is(&meta)
    };
    Err(std::io::Error::new(
        std::io::ErrorKind::InvalidInput,
        format!("{what} stands there, and only a regular file is replaced (remove it, or write elsewhere)"),
    ))
}

/// fsync a folder, so a rename into it survives a power loss (POSIX: the entry lives in the
/// folder). Windows cannot open a folder as a file and its renames are metadata-journaled.
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        std::fs::File::open(dir)?.sync_all()
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_the_destination_whole_and_leaves_no_temporary_file() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("sub/out.txt");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second, longer").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second, longer");
        let names: Vec<_> = std::fs::read_dir(p.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("out.txt")]);
    }

    #[test]
    fn a_failing_writer_leaves_the_old_file() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("out.txt");
        write_atomic(&p, b"old").unwrap();
        let e = write_atomic_with(&p, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("disk full"))
        })
        .unwrap_err();
        assert_eq!(e.to_string(), "disk full");
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }

    /// The mode is what a plain `File::create` gets under the same umask (the kernel's own
    /// answer, an independent expectation), not the temporary file's 0o600.
    #[cfg(unix)]
    #[test]
    fn the_file_gets_the_mode_the_umask_gives_a_new_file() {
        use std::os::unix::fs::PermissionsExt;
        let d = tempfile::tempdir().unwrap();
        let reference = d.path().join("plain");
        std::fs::File::create(&reference).unwrap();
        let want = std::fs::metadata(&reference).unwrap().permissions().mode() & 0o777;
        let p = d.path().join("atomic");
        write_atomic(&p, b"x").unwrap();
        let got = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        assert_eq!(got, want, "{got:o} vs {want:o}");
    }

    /// A symlink, a FIFO and a folder at the destination are refused, and stay what they were:
    /// the symlink still points where it did (its target untouched), the FIFO is still a FIFO.
    #[cfg(unix)]
    #[test]
    fn only_a_regular_file_is_replaced() {
        use std::os::unix::fs::FileTypeExt;
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("target.txt");
        std::fs::write(&target, b"keep").unwrap();
        let link = d.path().join("stats.json");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let e = write_atomic(&link, b"{}").unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
        assert!(
            e.to_string().starts_with("a symbolic link stands there"),
            "{e}"
        );
        assert_eq!(std::fs::read_link(&link).unwrap(), target);
        assert_eq!(std::fs::read(&target).unwrap(), b"keep");

        let fifo = d.path().join("fifo.json");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path; mkfifo only creates a file.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = write_atomic(&fifo, b"{}").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("a FIFO (named pipe) stands there"),
            "{e}"
        );
        let meta = std::fs::symlink_metadata(&fifo).unwrap();
        assert!(meta.file_type().is_fifo());

        let e = write_atomic(d.path(), b"{}").unwrap_err();
        assert!(e.to_string().starts_with("a folder stands there"), "{e}");
        // Nothing left behind: the target, the link and the FIFO only.
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 3);
    }
}
