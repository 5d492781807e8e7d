//! The few C functions of Open Image Denoise 2.x this crate calls, with the signatures of its
//! header `include/OpenImageDenoise/oidn.h` (OIDN 2.0–2.5; the same in the cffi declarations
//! of PyPI's `pyoidn` 2.5.1, `pyoidn/capi.py`), resolved from a library opened at run time.
//!
//! Nothing else in the project declares OIDN symbols; `library.rs` opens the file and
//! `device.rs` and `filter.rs` are the only callers of these pointers.

use std::ffi::{c_char, c_void};

use libloading::Library;

use crate::error::DenoiseError;

/// `typedef struct OIDNDeviceImpl* OIDNDevice;`
pub type OidnDevice = *mut c_void;
/// `typedef struct OIDNFilterImpl* OIDNFilter;`
pub type OidnFilter = *mut c_void;

/// `OIDN_DEVICE_TYPE_CPU = 1` of `typedef enum { … } OIDNDeviceType;`
pub const OIDN_DEVICE_TYPE_CPU: i32 = 1;
/// `OIDN_ERROR_NONE = 0` of `typedef enum { … } OIDNError;`
pub const OIDN_ERROR_NONE: i32 = 0;
/// `OIDN_FORMAT_FLOAT3` (= 3) of `typedef enum { … } OIDNFormat;`
pub const OIDN_FORMAT_FLOAT3: i32 = 3;

/// The resolved entry points. C enums are `int` on every ABI OIDN supports.
pub struct Api {
    /// `OIDNDevice oidnNewDevice(OIDNDeviceType type);`
    pub new_device: unsafe extern "C" fn(i32) -> OidnDevice,
    /// `void oidnCommitDevice(OIDNDevice device);`
    pub commit_device: unsafe extern "C" fn(OidnDevice),
    /// `void oidnReleaseDevice(OIDNDevice device);`
    pub release_device: unsafe extern "C" fn(OidnDevice),
    /// `OIDNError oidnGetDeviceError(OIDNDevice device, const char** outMessage);`
    pub get_device_error: unsafe extern "C" fn(OidnDevice, *mut *const c_char) -> i32,
    /// `OIDNFilter oidnNewFilter(OIDNDevice device, const char* type);`
    pub new_filter: unsafe extern "C" fn(OidnDevice, *const c_char) -> OidnFilter,
    /// `void oidnSetSharedFilterImage(OIDNFilter filter, const char* name, void* devPtr,
    /// OIDNFormat format, size_t width, size_t height, size_t byteOffset,
    /// size_t pixelByteStride, size_t rowByteStride);`
    #[allow(clippy::type_complexity)]
    pub set_shared_filter_image: unsafe extern "C" fn(
        OidnFilter,
        *const c_char,
        *mut c_void,
        i32,
        usize,
        usize,
        usize,
        usize,
        usize,
    ),
    /// `void oidnSetFilterBool(OIDNFilter filter, const char* name, bool value);`
    pub set_filter_bool: unsafe extern "C" fn(OidnFilter, *const c_char, bool),
    /// `void oidnCommitFilter(OIDNFilter filter);`
    pub commit_filter: unsafe extern "C" fn(OidnFilter),
    /// `void oidnExecuteFilter(OIDNFilter filter);`
    pub execute_filter: unsafe extern "C" fn(OidnFilter),
    /// `void oidnReleaseFilter(OIDNFilter filter);`
    pub release_filter: unsafe extern "C" fn(OidnFilter),
    /// `int oidnGetDeviceInt(OIDNDevice device, const char* name);` (the `"version"`)
    pub get_device_int: unsafe extern "C" fn(OidnDevice, *const c_char) -> i32,
    /// `void oidnSetDeviceInt(OIDNDevice device, const char* name, int value);`
    /// (`"numThreads"`)
    pub set_device_int: unsafe extern "C" fn(OidnDevice, *const c_char, i32),
}

impl Api {
    /// Resolve every entry point, or say which one the library lacks.
    pub fn resolve(lib: &'static Library, path: &str) -> Result<Api, DenoiseError> {
        // SAFETY (every `sym` below): the names are OIDN 2.x's and each pointer type is the
        // header's signature quoted on its field; a library that exports the name with another
        // type is not Open Image Denoise 2.x, which `library.rs` checks by the version it reports.
        macro_rules! sym {
            ($name:literal) => {
                *unsafe { lib.get(concat!($name, "\0").as_bytes()) }.map_err(|e| {
                    DenoiseError::Symbol {
                        path: path.to_string(),
                        symbol: $name,
                        message: e.to_string(),
                    }
                })?
            };
        }
        Ok(Api {
            new_device: sym!("oidnNewDevice"),
            commit_device: sym!("oidnCommitDevice"),
            release_device: sym!("oidnReleaseDevice"),
            get_device_error: sym!("oidnGetDeviceError"),
            new_filter: sym!("oidnNewFilter"),
            set_shared_filter_image: sym!("oidnSetSharedFilterImage"),
            set_filter_bool: sym!("oidnSetFilterBool"),
            commit_filter: sym!("oidnCommitFilter"),
            execute_filter: sym!("oidnExecuteFilter"),
            release_filter: sym!("oidnReleaseFilter"),
            get_device_int: sym!("oidnGetDeviceInt"),
            set_device_int: sym!("oidnSetDeviceInt"),
        })
    }
}
