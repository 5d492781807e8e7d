//! Spectral estimation maths: camera sensitivities (measured, display-referred, virtual) the
//! Wiener estimation matrix, the training sets of its prior, the optimiser of virtual cameras
//! (Gaussian bands minimising the ΔE00 of relighting: `optimise`, `bands_model`, `products`),
//! and the spectra of the synthetic capture's known scene.

pub mod accuracy;
pub mod bands_model;
pub mod camera;
pub mod global_search;
pub mod optimise;
pub mod products;
pub mod synthetic_scene;
pub mod training;
pub mod wiener;
