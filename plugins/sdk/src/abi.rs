//! The C ABI between the specgraph host and a plugin library. Everything here is `#[repr(C)]`
//! and made only of integers, floats, raw pointers and `extern "C"` function pointers: no Rust
//! type with an unspecified layout ever crosses the boundary (the mistake that made bevy's
//! dynamic plugins unsound).
//!
//! A plugin exports one symbol, [`ENTRY_SYMBOL`], of type [`EntryFn`], returning a pointer to
//! a static [`SgPluginDescriptor`]. The host checks, in order: the magic, the ABI major version
//! (must be equal), the minor version (the plugin's must not be newer than the host's), the size
//! field (at least the host's), and the layout fingerprint (every boundary struct's size,
//! alignment and field offsets hashed at compile time; a struct changed without a version bump
//! changes it).
//!
//! Values cross as tensors: `kind` says what the host value is, `shape` is
//! `[height, width, channels]` for images (f32), `[samples, channels, 1]` for sample sets (f64)
//! and `[1, L, 1]` for an illuminant (f64). `layout_json` is the channel layout as JSON (the
//! host's `ChannelLayout` serde form), `names_json` the sample names as a JSON array, and
//! `attrs_json` a JSON object of string attributes.
//!
//! This file is also compiled, with `cfg(sg_abi_drift)`, by the ABI-drift test fixture.

use core::ffi::c_void;

/// `"SPGRPLUG"` as a little-endian u64.
pub const MAGIC: u64 = u64::from_le_bytes(*b"SPGRPLUG");
/// Incompatible changes bump the major version; the host refuses any other major.
pub const ABI_MAJOR: u32 = 1;
/// Compatible additions bump the minor version; the host refuses plugins newer than itself.
/// 1.1 added the port type `ImageOrSamples` (a new name in `ports_json`; 1.0 plugins load
/// unchanged).
pub const ABI_MINOR: u32 = 1;
/// The one symbol a plugin library exports (NUL-terminated for libloading).
pub const ENTRY_SYMBOL: &[u8] = b"specgraph_plugin_entry\0";

pub type EntryFn = unsafe extern "C" fn() -> *const SgPluginDescriptor;

/// A borrowed UTF-8 string: pointer and length, no terminator.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct SgStr {
    pub ptr: *const u8,
    pub len: usize,
}

impl SgStr {
    pub const EMPTY: SgStr = SgStr {
        ptr: core::ptr::null(),
        len: 0,
    };
    pub fn new(s: &str) -> SgStr {
        SgStr {
            ptr: s.as_ptr(),
            len: s.len(),
        }
    }
    /// # Safety
    /// `ptr` must point to `len` readable bytes that live as long as `'a`.
    pub unsafe fn as_str<'a>(&self) -> Result<&'a str, core::str::Utf8Error> {
        if self.ptr.is_null() || self.len == 0 {
            return Ok("");
        }
        core::str::from_utf8(core::slice::from_raw_parts(self.ptr, self.len))
    }
}

/// What a tensor is on the host side.
pub const KIND_IMAGE: u32 = 1;
pub const KIND_SAMPLES: u32 = 2;
pub const KIND_ILLUMINANT: u32 = 3;

pub const DTYPE_F32: u32 = 1;
pub const DTYPE_F64: u32 = 2;

/// An input value, borrowed from the host for the duration of one call.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct SgValue {
    pub kind: u32,
    pub dtype: u32,
    pub shape: [usize; 3],
    pub data: *const c_void,
    pub layout_json: SgStr,
    pub names_json: SgStr,
    pub attrs_json: SgStr,
    #[cfg(sg_abi_drift)]
    pub drift: u32,
}

#[repr(C)]
#[derive(Clone, Copy)]
pub struct SgInput {
    pub port: SgStr,
    pub value: SgValue,
}

/// Describes an output the plugin is about to hand over.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct SgOutputSpec {
    pub port: SgStr,
    pub kind: u32,
    pub dtype: u32,
    pub shape: [usize; 3],
    pub layout_json: SgStr,
    pub names_json: SgStr,
    pub attrs_json: SgStr,
}

/// Releases a plugin-owned output buffer once the host has taken what it needs.
pub type ReleaseFn = extern "C" fn(release_ctx: *mut c_void);
/// One iteration of a host parallel-for.
pub type ForBodyFn = extern "C" fn(user: *mut c_void, index: usize);

/// Services the host offers during `configure` and `evaluate`. `ctx` is the host's, opaque.
#[repr(C)]
pub struct SgHost {
    pub ctx: *mut c_void,
    /// Log a message (level: 0 debug, 1 info, 2 warning, 3 error) into the host's report.
    pub log: extern "C" fn(ctx: *mut c_void, level: u32, msg: SgStr),
    /// True once the run is being cancelled; long loops should return `STATUS_CANCELLED`.
    pub cancelled: extern "C" fn(ctx: *mut c_void) -> bool,
    /// Run `body(user, i)` for i in 0..n on the host's thread pool; returns when all are done.
    pub parallel_for: extern "C" fn(ctx: *mut c_void, n: usize, body: ForBodyFn, user: *mut c_void),
    /// Report the error behind a non-OK status; line/col (1-based, 0 = unknown) locate a
    /// params error inside the params text.
    pub set_error: extern "C" fn(ctx: *mut c_void, msg: SgStr, line: u32, col: u32),
    /// `configure` hands back the canonical params text here.
    pub set_text: extern "C" fn(ctx: *mut c_void, text: SgStr),
    /// Allocate a zeroed host-owned output buffer for `spec`; null if refused (the error is
    /// then already recorded by the host).
    pub alloc_output: extern "C" fn(ctx: *mut c_void, spec: *const SgOutputSpec) -> *mut c_void,
    /// Hand over a plugin-owned buffer; the host copies it and calls `release(release_ctx)`
    /// before returning (also when it refuses the output). Returns false if refused.
    pub put_output: extern "C" fn(
        ctx: *mut c_void,
        spec: *const SgOutputSpec,
        data: *const c_void,
        release: ReleaseFn,
        release_ctx: *mut c_void,
    ) -> bool,
}

/// One call of a node.
#[repr(C)]
pub struct SgCall {
    pub params: SgStr,
    /// The run's wavelength grid: start, end, step in nm.
    pub grid: [f64; 3],
    pub inputs: *const SgInput,
    pub n_inputs: usize,
}

pub const STATUS_OK: u32 = 0;
pub const STATUS_ERROR: u32 = 1;
pub const STATUS_PANIC: u32 = 2;
pub const STATUS_CANCELLED: u32 = 3;

pub const PANIC_UNWIND: u32 = 0;
pub const PANIC_ABORT: u32 = 1;

#[repr(C)]
pub struct SgNodeDescriptor {
    pub type_name: SgStr,
    pub version: u32,
    pub doc: SgStr,
    /// `{"inputs": [{"name", "ty", "required", "doc"}], "outputs": [...]}` with `ty` one of
    /// `Samples`, `Illuminant`, `Image`, and since 1.1 `ImageOrSamples`.
    pub ports_json: SgStr,
    /// The default params as RON.
    pub default_params: SgStr,
}

pub type ConfigureFn = extern "C" fn(node: usize, params: SgStr, host: *const SgHost) -> u32;
pub type EvaluateFn = extern "C" fn(node: usize, call: *const SgCall, host: *const SgHost) -> u32;

#[repr(C)]
pub struct SgPluginDescriptor {
    pub magic: u64,
    pub abi_major: u32,
    pub abi_minor: u32,
    /// `size_of::<SgPluginDescriptor>()` as the plugin was compiled.
    pub size: usize,
    pub layout_fingerprint: u64,
    pub panic_strategy: u32,
    pub name: SgStr,
    pub version: SgStr,
    pub nodes: *const SgNodeDescriptor,
    pub n_nodes: usize,
    pub configure: ConfigureFn,
    pub evaluate: EvaluateFn,
}

const fn fnv(mut h: u64, v: usize) -> u64 {
    let bytes = (v as u64).to_le_bytes();
    let mut i = 0;
    while i < 8 {
        h ^= bytes[i] as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
        i += 1;
    }
    h
}

macro_rules! fingerprint {
    ($h:ident; $($ty:ty { $($field:ident),* })*) => {{
        $(
            $h = fnv($h, core::mem::size_of::<$ty>());
            $h = fnv($h, core::mem::align_of::<$ty>());
            $( $h = fnv($h, core::mem::offset_of!($ty, $field)); )*
        )*
        $h
    }};
}

/// FNV-1a over size, alignment and every field offset of every boundary struct.
pub const LAYOUT_FINGERPRINT: u64 = {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    fingerprint!(h;
        SgStr { ptr, len }
        SgValue { kind, dtype, shape, data, layout_json, names_json, attrs_json }
        SgInput { port, value }
        SgOutputSpec { port, kind, dtype, shape, layout_json, names_json, attrs_json }
        SgHost { ctx, log, cancelled, parallel_for, set_error, set_text, alloc_output, put_output }
        SgCall { params, grid, inputs, n_inputs }
        SgNodeDescriptor { type_name, version, doc, ports_json, default_params }
        SgPluginDescriptor { magic, abi_major, abi_minor, size, layout_fingerprint, panic_strategy,
                             name, version, nodes, n_nodes, configure, evaluate }
    )
};

/// This build's panic strategy, reported to the host (a plugin built with `panic = "abort"`
/// takes the process down on a panic; the host warns about it on load).
pub const PANIC_STRATEGY: u32 = if cfg!(panic = "abort") {
    PANIC_ABORT
} else {
    PANIC_UNWIND
};
