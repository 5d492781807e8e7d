//! The capture stage (design.md §1, capture side of Step A): bracketed exposures → HDR camera
//! RGB (Debevec & Malik 1997), image files in, and a synthetic capture with known ground truth.
//! The maths is the crate specgraph-capture (`nodes/capture/`, re-exported as [`maths`]); these
//! are its nodes, and what needs core's values, the camera models, EXR or the spectral tables.

/// The capture maths (specgraph-capture).
pub use specgraph_capture as maths;

pub mod adapt;
pub mod file_pattern;
pub mod response;
pub mod response_csv;
pub mod synthetic_files;

pub mod hdr_merge;
pub mod load_exposures;
pub mod load_image;
pub mod synthetic_capture;
