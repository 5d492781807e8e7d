//! A committed OIDN CPU device and the errors it records: what the filter and the library
//! check share.

use std::ffi::{c_char, CStr};

use crate::error::DenoiseError;
use crate::ffi::{Api, OidnDevice, OIDN_DEVICE_TYPE_CPU, OIDN_ERROR_NONE};

/// A committed CPU device, released on drop.
pub(crate) struct Device<'a> {
    pub(crate) api: &'a Api,
    pub(crate) raw: OidnDevice,
}

impl<'a> Device<'a> {
    /// `threads`: OIDN's `numThreads` (None: every hardware thread, its default).
    pub(crate) fn new(api: &'a Api, threads: Option<i32>) -> Result<Device<'a>, DenoiseError> {
        // SAFETY: the header's contract; a null device reports through the thread's error.
        let raw = unsafe { (api.new_device)(OIDN_DEVICE_TYPE_CPU) };
        if raw.is_null() {
            return Err(last_error(api, raw, "creating the CPU device")
                .unwrap_or_else(|| library_error("creating the CPU device", "no device")));
        }
        let device = Device { api, raw };
        // SAFETY: `raw` is a live, not yet committed device; the name is NUL-terminated.
        unsafe {
            if let Some(n) = threads {
                (api.set_device_int)(raw, c"numThreads".as_ptr(), n);
            }
            (api.commit_device)(raw);
        }
        device.check("committing the CPU device")?;
        Ok(device)
    }

    /// OIDN's `version` parameter (major·10000 + minor·100 + patch).
    pub(crate) fn version(&self) -> i32 {
        // SAFETY: a live device and a NUL-terminated name.
        unsafe { (self.api.get_device_int)(self.raw, c"version".as_ptr()) }
    }

    pub(crate) fn check(&self, during: &'static str) -> Result<(), DenoiseError> {
        match last_error(self.api, self.raw, during) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

impl Drop for Device<'_> {
    fn drop(&mut self) {
        // SAFETY: the device is live and released once; its filters were released before.
        unsafe { (self.api.release_device)(self.raw) };
    }
}

pub(crate) fn library_error(during: &'static str, message: &str) -> DenoiseError {
    DenoiseError::Library {
        during,
        message: message.to_string(),
    }
}

/// The error OIDN recorded on `device` (or the thread, for a null one), which reading clears.
fn last_error(api: &Api, device: OidnDevice, during: &'static str) -> Option<DenoiseError> {
    let mut message: *const c_char = std::ptr::null();
    // SAFETY: `message` receives a string owned by OIDN, valid until the next call on `device`.
    let code = unsafe { (api.get_device_error)(device, &mut message) };
    if code == OIDN_ERROR_NONE {
        return None;
    }
    let text = if message.is_null() {
        format!("error code {code}")
    } else {
        // SAFETY: non-null, NUL-terminated, read before any other call on the device.
        unsafe { CStr::from_ptr(message) }
            .to_string_lossy()
            .into_owned()
    };
    Some(library_error(during, &text))
}
