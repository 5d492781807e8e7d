//! One three-channel image through OIDN's "RT" filter (with `device.rs`, the only caller of the C functions).

use std::ffi::{c_void, CStr};

use crate::device::{library_error, Device};
use crate::error::DenoiseError;
use crate::ffi::OIDN_FORMAT_FLOAT3;
use crate::library::Oidn;

/// Denoises three-channel pixel-interleaved images (`width`·`height`·3 floats each).
pub trait DenoiseTriple {
    fn denoise(
        &mut self,
        width: usize,
        height: usize,
        colour: &[f32],
        albedo: Option<&[f32]>,
        normal: Option<&[f32]>,
    ) -> Result<Vec<f32>, DenoiseError>;
}

/// OIDN's "RT" filter on one CPU device, `hdr` on (the bands are linear radiance).
pub struct OidnDenoiser<'a> {
    device: Device<'a>,
    clean_aux: bool,
}

impl<'a> OidnDenoiser<'a> {
    /// `clean_aux`: the albedo and normal are noise-free (OIDN's `cleanAux`), so the filter
    /// keeps more of their detail; leave it off for features traced with few samples.
    pub fn new(oidn: &'a Oidn, clean_aux: bool) -> Result<OidnDenoiser<'a>, DenoiseError> {
        Self::with_threads(oidn, clean_aux, None)
    }

    /// [`OidnDenoiser::new`] with OIDN's own thread count (`numThreads`; `None` = every
    /// hardware thread). The bits do not depend on it (tests/with_library.rs).
    pub fn with_threads(
        oidn: &'a Oidn,
        clean_aux: bool,
        threads: Option<i32>,
    ) -> Result<OidnDenoiser<'a>, DenoiseError> {
        Ok(OidnDenoiser {
            device: Device::new(&oidn.api, threads)?,
            clean_aux,
        })
    }
}

impl DenoiseTriple for OidnDenoiser<'_> {
    fn denoise(
        &mut self,
        width: usize,
        height: usize,
        colour: &[f32],
        albedo: Option<&[f32]>,
        normal: Option<&[f32]>,
    ) -> Result<Vec<f32>, DenoiseError> {
        let floats = width * height * 3;
        for (port, image) in [
            ("image", Some(colour)),
            ("albedo", albedo),
            ("normal", normal),
        ] {
            if image.is_some_and(|i| i.len() != floats) {
                return Err(DenoiseError::Input {
                    port,
                    message: format!("a band group is not {width}×{height}×3 floats"),
                });
            }
        }
        let mut output = vec![0.0f32; floats];
        let api = self.device.api;
        // SAFETY: a live device and a NUL-terminated filter type.
        let filter = unsafe { (api.new_filter)(self.device.raw, c"RT".as_ptr()) };
        self.device.check("creating the RT filter")?;
        if filter.is_null() {
            return Err(library_error("creating the RT filter", "no filter"));
        }
        let set = |name: &CStr, data: *mut c_void| {
            // SAFETY: `data` holds width·height tightly packed FLOAT3 pixels (checked above)
            // and outlives the filter, which is released before this function returns. OIDN
            // only reads the inputs; strides 0 mean "packed".
            unsafe {
                (api.set_shared_filter_image)(
                    filter,
                    name.as_ptr(),
                    data,
                    OIDN_FORMAT_FLOAT3,
                    width,
                    height,
                    0,
                    0,
                    0,
                )
            }
        };
        set(c"color", colour.as_ptr() as *mut c_void);
        if let Some(a) = albedo {
            set(c"albedo", a.as_ptr() as *mut c_void);
        }
        if let Some(n) = normal {
            set(c"normal", n.as_ptr() as *mut c_void);
        }
        set(c"output", output.as_mut_ptr() as *mut c_void);
        // SAFETY: a live filter and NUL-terminated parameter names.
        unsafe {
            (api.set_filter_bool)(filter, c"hdr".as_ptr(), true);
            (api.set_filter_bool)(filter, c"cleanAux".as_ptr(), self.clean_aux);
            (api.commit_filter)(filter);
        }
        let committed = self.device.check("committing the RT filter");
        if committed.is_ok() {
            // SAFETY: a committed filter whose images are alive; the call is synchronous.
            unsafe { (api.execute_filter)(filter) };
        }
        let executed = committed.and_then(|()| self.device.check("denoising"));
        // SAFETY: released once, after its last use.
        unsafe { (api.release_filter)(filter) };
        executed.map(|()| output)
    }
}
