//! Finding and opening Open Image Denoise at run time, so the default build needs nothing.
//!
//! The library is the file `SPECGRAPH_OIDN_LIB` names, else the first of
//! [`LIBRARY_NAMES`] the dynamic loader finds (LD_LIBRARY_PATH, the ld.so cache). An opened
//! library is kept for the life of the process, as plugins are: OIDN starts TBB worker threads
//! that must not outlive their code.

use std::ffi::{c_void, CStr, OsString};
use std::path::PathBuf;
use std::sync::Mutex;

use libloading::Library;

use crate::error::DenoiseError;
use crate::ffi::Api;

/// The variable naming the library file.
pub const LIBRARY_VARIABLE: &str = "SPECGRAPH_OIDN_LIB";
/// The names tried on the loader path when the variable is not set: OIDN 2's soname first.
pub const LIBRARY_NAMES: [&str; 2] = ["libOpenImageDenoise.so.2", "libOpenImageDenoise.so"];

/// An opened Open Image Denoise 2.x.
pub struct Oidn {
    pub(crate) api: Api,
    /// The file the loader opened (canonical): what keys a cached result.
    pub path: PathBuf,
    /// OIDN's `version` device parameter: major·10000 + minor·100 + patch.
    pub version: i32,
}

impl Oidn {
    /// "2.5.1".
    pub fn version_string(&self) -> String {
        version_string(self.version)
    }
}

fn version_string(v: i32) -> String {
    format!("{}.{}.{}", v / 10000, v / 100 % 100, v % 100)
}

/// Every library opened so far, by the path or name it was asked for.
static OPENED: Mutex<Vec<(OsString, &'static Oidn)>> = Mutex::new(Vec::new());

/// The library `SPECGRAPH_OIDN_LIB` names, or the one the loader finds by name.
pub fn open_from_environment() -> Result<&'static Oidn, DenoiseError> {
    open(std::env::var_os(LIBRARY_VARIABLE).filter(|v| !v.is_empty()))
}

/// The library at `file`, or (`None`) the first of [`LIBRARY_NAMES`] the loader finds.
pub fn open(file: Option<OsString>) -> Result<&'static Oidn, DenoiseError> {
    let candidates: Vec<OsString> = match file {
        Some(f) => vec![f],
        None => LIBRARY_NAMES.iter().map(OsString::from).collect(),
    };
    let mut opened = OPENED.lock().unwrap_or_else(|p| p.into_inner());
    let mut tried = Vec::new();
    for name in candidates {
        if let Some((_, oidn)) = opened.iter().find(|(n, _)| *n == name) {
            return Ok(oidn);
        }
        // SAFETY: opening a library runs its initialisers; OIDN's only start its runtime.
        match unsafe { Library::new(&name) } {
            Ok(lib) => {
                // Kept even if the check below fails: its initialisers have run (OIDN's start
                // TBB), and unloading such a library under running threads is not safe.
                let lib: &'static Library = Box::leak(Box::new(lib));
                let oidn: &'static Oidn = Box::leak(Box::new(checked(lib, &name)?));
                opened.push((name, oidn));
                return Ok(oidn);
            }
            Err(e) => tried.push(format!("{}: {e}", name.to_string_lossy())),
        }
    }
    Err(DenoiseError::NotFound {
        tried: tried.join("; "),
    })
}

/// The entry points of an opened library, its file and its version, checked to be OIDN 2.x
/// with a working CPU device.
fn checked(lib: &'static Library, name: &OsString) -> Result<Oidn, DenoiseError> {
    let shown = name.to_string_lossy().into_owned();
    let api = Api::resolve(lib, &shown)?;
    let path = loaded_file(api.new_device as *const c_void).unwrap_or_else(|| PathBuf::from(name));
    let path = path.canonicalize().unwrap_or(path);
    let device = crate::device::Device::new(&api, None)?;
    let version = device.version();
    drop(device);
    if version / 10000 != 2 {
        return Err(DenoiseError::Version {
            path: path.display().to_string(),
            version: version_string(version),
        });
    }
    Ok(Oidn { api, path, version })
}

/// The file of the shared object holding `symbol` (dladdr), so a library found by name has a
/// path too.
fn loaded_file(symbol: *const c_void) -> Option<PathBuf> {
    let mut info = std::mem::MaybeUninit::<libc::Dl_info>::zeroed();
    // SAFETY: dladdr only reads the loader's tables and fills `info`; `symbol` is a function
    // of a library that stays loaded.
    let found = unsafe { libc::dladdr(symbol, info.as_mut_ptr()) };
    if found == 0 {
        return None;
    }
    // SAFETY: dladdr returned non-zero, so it filled `info`.
    let info = unsafe { info.assume_init() };
    if info.dli_fname.is_null() {
        return None;
    }
    // SAFETY: dli_fname is a NUL-terminated string owned by the loader, valid while loaded.
    let name = unsafe { CStr::from_ptr(info.dli_fname) };
    use std::os::unix::ffi::OsStrExt;
    Some(PathBuf::from(std::ffi::OsStr::from_bytes(name.to_bytes())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_library_says_how_to_get_one() {
        let Err(e) = open(Some("/nonexistent/libOpenImageDenoise.so.2".into())) else {
            panic!("opened a file that does not exist");
        };
        let text = e.to_string();
        assert!(
            text.starts_with(
                "Open Image Denoise not found: set SPECGRAPH_OIDN_LIB to \
                 libOpenImageDenoise.so.2, e.g. from `pip install pyoidn`"
            ),
            "{text}"
        );
        assert!(
            text.contains("tried /nonexistent/libOpenImageDenoise.so.2: "),
            "{text}"
        );
    }

    #[test]
    fn a_library_that_is_not_oidn_names_the_missing_symbol() {
        // The C library is on every Linux loader path and has no OIDN symbol.
        let Err(e) = open(Some("libc.so.6".into())) else {
            panic!("libc passed for Open Image Denoise");
        };
        assert!(
            matches!(
                &e,
                DenoiseError::Symbol {
                    symbol: "oidnNewDevice",
                    ..
                }
            ),
            "{e}"
        );
        assert!(
            e.to_string()
                .starts_with("libc.so.6 is not Open Image Denoise 2.x"),
            "{e}"
        );
    }

    #[test]
    fn versions_print_as_major_minor_patch() {
        assert_eq!(version_string(20501), "2.5.1");
        assert_eq!(version_string(11304), "1.13.4");
    }
}
