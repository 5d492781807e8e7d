//! The capture stage (design.md §1, capture side of Step A): bracketed exposures → HDR camera
//! RGB (Debevec & Malik 1997), image files in, and a synthetic capture with known ground truth.

pub mod align;
pub mod evaluation;
pub mod raster;

pub mod hdr_merge;
pub mod load_exposures;
pub mod load_image;
pub mod synthetic_capture;
