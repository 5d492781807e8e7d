//! Bounded reads (issue 23): every file the project reads is opened here.
//!
//! **Architecture Invariant:** an input file is opened by [`open_limited`] or read by
//! [`read_limited`] / [`read_text_limited`], never by `std::fs::read`, `File::open` or
//! `read_to_string` on a path. The three promises:
//!
//! 1. **Only a regular file.** The opened handle's own metadata (`fstat`, not a second `stat`
//!    of the path, which a swap between the two calls would fool) must say "regular file": a
//!    FIFO, a device (`/dev/zero`, `/dev/stdin`), a socket or a folder is refused with a
//!    message naming it. On Unix the file is opened with `O_NONBLOCK`, so opening a FIFO that
//!    no one writes returns at once (and is then refused) instead of blocking the run forever.
//! 2. **At most `limit + 1` bytes.** The size in the metadata is never trusted (`/proc` files
//!    say 0, a file can grow while it is read): the reader counts what it actually reads and
//!    fails as soon as it has more than `limit`, having read one byte past it at most.
//! 3. **The file is named.** Every error carries the path, and [`ReadError::reason`] is the
//!    message without it, for error types that print the path themselves.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Why a bounded read failed.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened or read.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The path names something other than a regular file.
    #[error("{}: {what}, not a regular file", path.display())]
    NotAFile { path: PathBuf, what: &'static str },
    /// The file holds more than `limit` bytes.
    #[error("{}: larger than {limit} bytes, the most that is read", path.display())]
    TooLarge { path: PathBuf, limit: u64 },
    /// A text file that is not UTF-8.
    #[error("{}: not UTF-8 text", path.display())]
    NotText { path: PathBuf },
}

impl ReadError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            ReadError::Io { path, .. }
            | ReadError::NotAFile { path, .. }
            | ReadError::TooLarge { path, .. }
            | ReadError::NotText { path } => path,
        }
    }

    /// The message without the path (for error types that print the path themselves).
    pub fn reason(&self) -> String {
        match self {
            ReadError::Io { source, .. } => source.to_string(),
            ReadError::NotAFile { what, .. } => format!("{what}, not a regular file"),
            ReadError::TooLarge { limit, .. } => {
                format!("larger than {limit} bytes, the most that is read")
            }
            ReadError::NotText { .. } => "not UTF-8 text".to_string(),
        }
    }
}

/// A regular file opened for reading, that fails a read once more than `limit` bytes have
/// been read from it. Seeking is passed through (image decoders seek); the count is the
/// position, so seeking past the limit and reading there fails too.
#[derive(Debug)]
pub struct LimitedFile {
    file: File,
    path: PathBuf,
    limit: u64,
    pos: u64,
    exceeded: bool,
}

impl LimitedFile {
    /// The path it was opened from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether a read was refused for going past the limit: a parser that wraps the reader's
    /// errors in its own can be asked afterwards, and [`LimitedFile::too_large`] said instead.
    pub fn exceeded(&self) -> bool {
        self.exceeded
    }

    /// The error of a file over the limit.
    pub fn too_large(&self) -> ReadError {
        ReadError::TooLarge {
            path: self.path.clone(),
            limit: self.limit,
        }
    }
}

impl Read for LimitedFile {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if buf.is_empty() {
            return Ok(0);
        }
        if self.pos >= self.limit {
            // At the limit: one byte more is asked for, only to tell the end of a file of
            // exactly `limit` bytes from a larger one.
            let mut probe = [0u8; 1];
            return match self.file.read(&mut probe)? {
                0 => Ok(0),
                _ => {
                    self.exceeded = true;
                    Err(too_large_io(self.limit))
                }
            };
        }
        let room = self.limit - self.pos;
        let want = usize::try_from(room).map_or(buf.len(), |r| r.min(buf.len()));
        let n = self.file.read(&mut buf[..want])?;
        self.pos += n as u64;
        Ok(n)
    }
}

impl Seek for LimitedFile {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        self.pos = self.file.seek(to)?;
        Ok(self.pos)
    }
}

fn too_large_io(limit: u64) -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::FileTooLarge,
        format!("larger than {limit} bytes, the most that is read"),
    )
}

/// Open `path` for reading if it is a regular file (see the module doc), as a reader of at
/// most `limit` bytes.
pub fn open_limited(path: &Path, limit: u64) -> Result<LimitedFile, ReadError> {
    let io = |source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // Without it, opening a FIFO blocks until a writer appears. A regular file ignores
        // the flag (its reads never block), so it need not be cleared.
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    if !meta.is_file() {
        return Err(ReadError::NotAFile {
            path: path.to_path_buf(),
            what: what_it_is(&meta),
        });
    }
    Ok(LimitedFile {
        file,
        path: path.to_path_buf(),
        limit,
        pos: 0,
        exceeded: false,
    })
}

/// The whole of the regular file at `path`, if it holds at most `limit` bytes.
pub fn read_limited(path: &Path, limit: u64) -> Result<Vec<u8>, ReadError> {
    let mut f = open_limited(path, limit)?;
    let mut bytes = Vec::new();
    match f.read_to_end(&mut bytes) {
        Ok(_) => Ok(bytes),
        Err(e) if e.kind() == std::io::ErrorKind::FileTooLarge => Err(f.too_large()),
        Err(source) => Err(ReadError::Io {
            path: path.to_path_buf(),
            source,
        }),
    }
}

/// As [`read_limited`], as UTF-8 text.
pub fn read_text_limited(path: &Path, limit: u64) -> Result<String, ReadError> {
    String::from_utf8(read_limited(path, limit)?).map_err(|_| ReadError::NotText {
        path: path.to_path_buf(),
    })
}

/// What a non-regular file is, in words (the metadata of the thing itself).
pub(crate) fn what_it_is(meta: &std::fs::Metadata) -> &'static str {
    if meta.is_dir() {
        return "a folder";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = meta.file_type();
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "a special file"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_of_the_limit_reads_whole_and_one_byte_more_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a.csv");
        std::fs::write(&p, b"0123456789").unwrap();
        assert_eq!(read_limited(&p, 10).unwrap(), b"0123456789");
        let e = read_limited(&p, 9).unwrap_err();
        assert!(matches!(e, ReadError::TooLarge { limit: 9, .. }), "{e}");
        assert!(e.to_string().starts_with(&p.display().to_string()), "{e}");
    }

    #[test]
    fn a_folder_is_refused_by_name() {
        let d = tempfile::tempdir().unwrap();
        let e = read_limited(d.path(), 100).unwrap_err();
        assert_eq!(e.reason(), "a folder, not a regular file");
        assert_eq!(e.path(), d.path());
    }

    /// /dev/zero's metadata says 0 bytes and it never ends: refused as a device before any
    /// read, which an unbounded read would never finish.
    #[cfg(unix)]
    #[test]
    fn a_device_is_refused_without_reading_it() {
        let e = read_limited(Path::new("/dev/zero"), 1 << 40).unwrap_err();
        assert_eq!(e.reason(), "a character device, not a regular file");
    }

    /// A FIFO no one writes: a plain open would block forever; this one returns at once.
    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_at_once() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("pipe.obj");
        let c = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path; mkfifo only creates a file.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = read_limited(&p, 100).unwrap_err();
        assert_eq!(e.reason(), "a FIFO (named pipe), not a regular file");
    }

    #[test]
    fn a_streaming_reader_stops_past_the_limit_and_seeks() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("m.ply");
        std::fs::write(&p, vec![7u8; 5000]).unwrap();
        let mut f = open_limited(&p, 4096).unwrap();
        let mut sink = Vec::new();
        let e = f.read_to_end(&mut sink).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::FileTooLarge);
        assert!(f.exceeded());
        assert_eq!(
            sink.len(),
            4096,
            "the limit's bytes, then the one past it refused"
        );
        f.seek(SeekFrom::Start(4000)).unwrap();
        let mut four = [0u8; 4];
        f.read_exact(&mut four).unwrap();
        assert_eq!(four, [7; 4]);
    }
}
