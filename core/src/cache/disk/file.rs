//! Opening a file of the cache folder as the cache's own: never through a symbolic link, never
//! anything but a regular file (a FIFO would hang the run, `/dev/zero` would fill memory), and
//! never reading more than a limit, whatever the metadata says.

use std::fs::File;
use std::io::Read;
use std::path::Path;

/// Why a cache file could not be opened as one.
#[derive(Debug)]
pub(super) enum Refused {
    Absent,
    /// A symbolic link, FIFO, device, socket or folder where the cache keeps a regular file.
    NotRegular(&'static str),
    Io(std::io::Error),
}

/// What a file that is not a regular one is, for messages.
pub(super) fn kind_of(t: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_symlink() {
        "a symbolic link"
    } else if t.is_dir() {
        "a folder"
    } else if t.is_file() {
        "a regular file"
    } else {
        "not a regular file"
    }
}

/// Open `path` for reading (and, with `write`, appending), refusing what is not a regular file.
///
/// On unix the open itself refuses a symlink (`O_NOFOLLOW`) and never waits for a FIFO's
/// writer (`O_NONBLOCK`, which changes nothing for a regular file); the opened file's own
/// metadata then decides, so nothing can be swapped in between a check and the open.
pub(super) fn open_regular(path: &Path, write: bool) -> Result<File, Refused> {
    let mut o = File::options();
    o.read(true);
    if write {
        o.append(true);
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        o.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
    }
    let f = match o.open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err(Refused::Absent),
        // ELOOP for a symlink under O_NOFOLLOW, ENXIO for a FIFO opened to write without a
        // reader, EISDIR for a folder: ask the link itself what it is.
        Err(e) => {
            return Err(match std::fs::symlink_metadata(path) {
                Ok(m) if !m.is_file() => Refused::NotRegular(kind_of(&m.file_type())),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => Refused::Absent,
                _ => Refused::Io(e),
            })
        }
    };
    let m = f.metadata().map_err(Refused::Io)?;
    if !m.is_file() {
        return Err(Refused::NotRegular(kind_of(&m.file_type())));
    }
    Ok(f)
}

/// Read all of `f`, at most `limit` bytes: `Ok(None)` when it holds more. Reads at most
/// `limit + 1` bytes, so a file that grows or lies about its length costs no more than that.
pub(super) fn read_bounded(f: &File, limit: u64) -> std::io::Result<Option<Vec<u8>>> {
    // The length is only a capacity hint, itself bounded (a sparse file may claim terabytes).
    let hint = f.metadata().map(|m| m.len()).unwrap_or(0);
    let hint = hint.min(limit).min(256 << 20) as usize;
    let mut buf = Vec::with_capacity(hint);
    let mut r = f.take(limit.saturating_add(1));
    r.read_to_end(&mut buf)?;
    if buf.len() as u64 > limit {
        return Ok(None);
    }
    Ok(Some(buf))
}

/// Read exactly `out.len()` bytes of `f` into `out`: `Ok(false)` when it holds fewer or more.
pub(super) fn read_exact_len(f: &File, out: &mut [u8]) -> std::io::Result<bool> {
    let mut r = f;
    let mut at = 0;
    while at < out.len() {
        match r.read(&mut out[at..]) {
            Ok(0) => return Ok(false),
            Ok(n) => at += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    let mut one = [0u8; 1];
    loop {
        match r.read(&mut one) {
            Ok(n) => return Ok(n == 0),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
}

/// What is at `dir`: `Ok(true)` a real folder, `Ok(false)` nothing; anything else (a symlink
/// to a folder elsewhere, a file) is refused with what it is.
pub(super) fn own_folder(dir: &Path) -> Result<bool, Refused> {
    match std::fs::symlink_metadata(dir) {
        Ok(m) if m.is_dir() => Ok(true),
        Ok(m) => Err(Refused::NotRegular(kind_of(&m.file_type()))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(Refused::Io(e)),
    }
}
