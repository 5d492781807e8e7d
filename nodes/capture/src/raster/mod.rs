//! Reading integer-coded image files (8/16-bit PNG, JPEG, TIFF) as camera code values, with the
//! size checked from the header before the pixels are allocated, and their EXIF exposure time
//! and orientation.
//!
//! **Architecture Invariant:** every PNG, JPEG or TIFF specgraph reads is decoded here, by the
//! codec crates image 0.25 drove (`png`, `zune-jpeg`, `tiff`) with the options it gave them,
//! so the pixels are those image decoded (nodes/capture/tests/decode_matches_image.rs).
//! One file per format; [`read`] opens the file bounded, tells the format by its first bytes
//! and hands the stream to it.

mod codes;
mod error;
mod jpeg;
mod orient;
mod png;
mod read;
mod tiff;

pub use codes::{Codes, MAX_ALLOC, MAX_FILE_BYTES, MAX_SIDE};
pub use error::{DecodeError, RasterError, RasterReason};
pub use orient::{exif_orientation, orient, read_codes_oriented, Orientation};
pub use read::{decode_bytes, read_codes};
