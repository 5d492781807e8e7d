//! Spectral estimation maths: camera sensitivities (measured, display-referred, virtual) the
//! Wiener estimation matrix, the training sets of its prior, and the optimiser of virtual cameras
//! (Gaussian bands minimising the ΔE00 of relighting: `optimise`, `bands_model`, `products`).

pub mod bands_model;
pub mod camera;
pub mod optimise;
pub mod products;
pub mod training;
pub mod wiener;
