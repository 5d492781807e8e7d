//! What a request may choose (issue 23): no request value names a file.
//!
//! The illuminants are the shipped CIE tables and the computed `daylight:<K>` / `blackbody:<K>`
//! (compiled in or calculated, never read from disk at request time), plus the files given on
//! the command line (`--illuminant FILE`), read and checked once at start-up and offered under
//! their stem. Those files are copied into a private temporary folder at start-up and relit
//! from there, so what is served is what was checked, whatever happens to the originals. The
//! display profiles are the page's fixed list. Every answer about a refused value cuts it to a
//! short excerpt: a request never gets back more than it could read in its own URL.

use std::io::Read as _;
use std::path::{Path, PathBuf};

use specgraph_spectra::spectral::illuminants::IlluminantSpec;
use specgraph_spectra::spectral::table::SpectralTable;

use super::error::ViewError;

/// The display profiles the page offers (the `--display` ids of `specgraph relight`).
pub const PROFILES: &[(&str, &str)] = &[
    ("srgb", "sRGB"),
    ("display_p3", "Display P3"),
    ("rec2020", "Rec. 2020"),
];

/// Largest illuminant file taken at start-up: a 1 nm table of a few columns is ~30 KiB.
const MAX_FILE_BYTES: u64 = 4 << 20;
/// Longest request value looked at; every name offered is shorter.
const MAX_VALUE_CHARS: usize = 64;
/// Longest name a file is offered under.
const MAX_NAME_CHARS: usize = 48;
/// How much of a refused value an error repeats.
const EXCERPT_CHARS: usize = 24;

/// An illuminant file given on the command line.
pub struct FileIlluminant {
    /// What the page and the requests call it (the file stem).
    pub name: String,
    /// The file as given, for start-up errors.
    pub source: PathBuf,
    /// The relight spec of its private copy (relative to [`Choices::base`]).
    pub spec: String,
}

/// The illuminants and display profiles this server was started with.
pub struct Choices {
    files: Vec<FileIlluminant>,
    /// The private copies of the files; also the base folder of every relight, so that no
    /// relative path can resolve against the folder the server was started in.
    dir: tempfile::TempDir,
}

/// `s` cut to a short excerpt, control characters shown as `?`.
pub fn excerpt(s: &str) -> String {
    let mut out: String = s
        .chars()
        .take(EXCERPT_CHARS)
        .map(|c| if c.is_control() { '?' } else { c })
        .collect();
    if s.chars().nth(EXCERPT_CHARS).is_some() {
        out.push('…');
    }
    out
}

/// The bytes of a regular file, at most `limit`; FIFOs, devices and folders are refused before
/// they are read (opened non-blocking, so a FIFO without a writer cannot hang the start).
fn read_regular(path: &Path, limit: u64) -> Result<String, String> {
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        return Err("not a regular file (a FIFO, a device or a folder is not a table)".into());
    }
    let mut opts = std::fs::OpenOptions::new();
    opts.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt as _;
        opts.custom_flags(libc::O_NONBLOCK);
    }
    let file = opts.open(path).map_err(|e| e.to_string())?;
    // The path may have been replaced between the two looks: trust what was opened.
    if !file.metadata().map_err(|e| e.to_string())?.is_file() {
        return Err("not a regular file".into());
    }
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > limit {
        return Err(format!(
            "larger than {} MiB: not an illuminant table",
            limit >> 20
        ));
    }
    String::from_utf8(bytes).map_err(|_| "not UTF-8 text".into())
}

/// The name a file is offered under, or why it cannot be.
fn offered_name(path: &Path, taken: &[FileIlluminant]) -> Result<String, String> {
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .ok_or("the file name is not UTF-8 text")?
        .to_string();
    if name.is_empty()
        || name.chars().count() > MAX_NAME_CHARS
        || name.chars().any(|c| c.is_control() || c == ':')
    {
        return Err(format!(
            "`{}` cannot name an illuminant (1–{MAX_NAME_CHARS} characters, no `:`); \
             rename the file",
            excerpt(&name)
        ));
    }
    if IlluminantSpec::parse(&name).is_ok() {
        return Err(format!(
            "`{name}` is also a shipped illuminant; rename the file"
        ));
    }
    if let Some(other) = taken.iter().find(|f| f.name.eq_ignore_ascii_case(&name)) {
        return Err(format!(
            "its name `{name}` is also that of {}; rename one of them",
            other.source.display()
        ));
    }
    Ok(name)
}

impl Choices {
    /// Read and check the `--illuminant` files; every error names the file and happens before
    /// anything is served.
    pub fn load(files: &[PathBuf]) -> Result<Choices, ViewError> {
        let dir = tempfile::Builder::new()
            .prefix("specgraph-view-")
            .tempdir()
            .map_err(|e| ViewError::Server(format!("cannot make a temporary folder: {e}")))?;
        let mut out: Vec<FileIlluminant> = Vec::new();
        for (i, source) in files.iter().enumerate() {
            let bad = |message: String| ViewError::Input {
                file: source.clone(),
                message,
            };
            let name = offered_name(source, &out).map_err(bad)?;
            let text = read_regular(source, MAX_FILE_BYTES).map_err(bad)?;
            SpectralTable::parse(&text, &source.display().to_string()).map_err(|e| {
                ViewError::Input {
                    file: source.clone(),
                    message: format!("not an illuminant table: {e}"),
                }
            })?;
            let copy = format!("{i}.csv");
            std::fs::write(dir.path().join(&copy), &text)
                .map_err(|e| ViewError::Server(format!("cannot copy {}: {e}", source.display())))?;
            out.push(FileIlluminant {
                name,
                source: source.clone(),
                spec: format!("csv:{copy}"),
            });
        }
        Ok(Choices { files: out, dir })
    }

    pub fn files(&self) -> &[FileIlluminant] {
        &self.files
    }

    /// The folder every relight resolves against: the private copies only.
    pub fn base(&self) -> &Path {
        self.dir.path()
    }

    /// The relight spec of a requested illuminant, or why it is refused.
    pub fn illuminant(&self, requested: &str) -> Result<String, String> {
        let refused = || {
            let names: Vec<&str> = self.files.iter().map(|f| f.name.as_str()).take(8).collect();
            format!(
                "illuminant `{}` is not one this viewer offers: a shipped CIE name (A, D65, \
                 F11, …), E, daylight:<K> or blackbody:<K>{}",
                excerpt(requested),
                if names.is_empty() {
                    String::new()
                } else {
                    format!(", or a file it was started with ({})", names.join(", "))
                }
            )
        };
        if requested.chars().count() > MAX_VALUE_CHARS || requested.chars().any(char::is_control) {
            return Err(refused());
        }
        if let Some(f) = self
            .files
            .iter()
            .find(|f| f.name.eq_ignore_ascii_case(requested))
        {
            return Ok(f.spec.clone());
        }
        match IlluminantSpec::parse(requested) {
            Ok(
                IlluminantSpec::Table { .. }
                | IlluminantSpec::Equal
                | IlluminantSpec::Daylight { .. }
                | IlluminantSpec::Blackbody { .. },
            ) => Ok(requested.to_string()),
            Ok(IlluminantSpec::Csv { .. }) | Err(_) => Err(refused()),
        }
    }

    /// The profile id of a requested display, or why it is refused.
    pub fn display(&self, requested: &str) -> Result<&'static str, String> {
        PROFILES
            .iter()
            .find(|(id, _)| *id == requested)
            .map(|(id, _)| *id)
            .ok_or_else(|| {
                let ids: Vec<&str> = PROFILES.iter().map(|(id, _)| *id).collect();
                format!(
                    "display `{}` is not one this viewer offers ({})",
                    excerpt(requested),
                    ids.join(", ")
                )
            })
    }
}
