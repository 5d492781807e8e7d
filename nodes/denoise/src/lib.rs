//! specgraph-denoise: Intel Open Image Denoise 2.x on N-band images, as plain maths.
//!
//! - `library.rs`: finding the library at run time (`SPECGRAPH_OIDN_LIB`, else
//!   `libOpenImageDenoise.so.2` / `libOpenImageDenoise.so` on the loader path); nothing is
//!   linked at build time.
//! - `ffi.rs`: the few C functions of OIDN 2.x this crate calls, with the header's signatures;
//!   `device.rs`: a CPU device and the errors OIDN records on it.
//! - `filter.rs`: one three-channel image through the "RT" filter (`hdr`, optional albedo and
//!   normal, `cleanAux`), and the [`DenoiseTriple`] trait the band grouping calls.
//! - `bands.rs`: N bands in groups of three with the same features; sizes and NaN checked.
//!
//! It depends on no specgraph crate: the node `denoise` in `specgraph-nodes` is the adapter.

pub mod bands;
mod device;
pub mod error;
mod ffi;
pub mod filter;
pub mod library;

pub use bands::{band_groups, check, denoise_bands, negatives, BandImages};
pub use error::DenoiseError;
pub use filter::{DenoiseTriple, OidnDenoiser};
pub use library::{open, open_from_environment, Oidn, LIBRARY_NAMES, LIBRARY_VARIABLE};
