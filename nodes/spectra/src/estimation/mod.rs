//! Spectral estimation maths: camera sensitivities (measured, display-referred, virtual) and
//! the Wiener estimation matrix.

pub mod camera;
pub mod wiener;
