//! Spectral data: the CSV table format, resampling onto a run's grid, the embedded tables and
//! the names of the shipped sets, and the illuminant `spec` grammar with CIE daylight and Planck.

pub mod builtin;
pub mod data;
pub mod illuminants;
pub mod resample;
pub mod table;
