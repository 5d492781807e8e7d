//! Spectral estimation maths: camera sensitivities (measured, display-referred, virtual) the
//! Wiener estimation matrix, and the training sets of its prior.

pub mod camera;
pub mod training;
pub mod wiener;
