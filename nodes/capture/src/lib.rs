//! specgraph's capture maths (design.md §1, the capture side of Step A): from bracketed
//! camera codes to linear camera RGB. Plain inputs (code slices in [`Frame`]s, `f32` pixel
//! buffers), plain outputs, typed errors ([`Error`], [`raster::RasterError`]); the graph nodes
//! that use it are `specgraph-nodes`' `capture/` (README.md: the rules).
//!
//! One concept per file:
//! - [`frame`] — one exposure's codes and time, borrowed; the stack's consistency check.
//! - [`weights`] — D&M's hat, the `Snr` and `Hat` merge weights, response slopes.
//! - [`recover`] — the Debevec & Malik 1997 response solve and its sample pixels.
//! - [`robertson`] — Robertson-style refinement of a recovered response.
//! - [`monotone`] — the least-squares non-decreasing fit (pool adjacent violators).
//! - [`curves`] — a response model → ln exposure per code, per channel.
//! - [`merge`] — the weighted log-domain merge (D&M eq. 6), ghost suppression.
//! - [`align`] — Ward's MTB alignment, sub-pixel refinement, shifting codes.
//! - [`hdr`] — the whole merge of a bracket: shifts, response, merge.
//! - [`white`] — the exposure scale after the merge (`white: Patch/Scale/Auto`).
//! - [`raster`] — decoding PNG/JPEG/TIFF into codes (one file a format, the codec crates
//!   image 0.25 used), EXIF orientation.
//! - [`exif_exposure`] — relative exposure t · ISO / N² from the EXIF, referred to one frame.
//! - [`synthetic`] — a synthetic camera: knee response, counter-based noise, the test scene's
//!   layout.
//! - [`metrics`] — relative errors of a merge against a ground truth.

pub mod align;
pub mod curves;
pub mod error;
pub mod exif_exposure;
pub mod frame;
pub mod hdr;
pub mod merge;
pub mod metrics;
pub mod monotone;
pub mod raster;
pub mod recover;
pub mod robertson;
pub mod synthetic;
pub mod weights;
pub mod white;

pub use error::Error;
pub use frame::Frame;
