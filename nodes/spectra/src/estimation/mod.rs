//! Spectral estimation maths: camera sensitivities (measured, display-referred, virtual) the
//! Wiener estimation matrix, the training sets of its prior, and the spectra of the synthetic
//! capture's known scene.

pub mod camera;
pub mod synthetic_scene;
pub mod training;
pub mod wiener;
