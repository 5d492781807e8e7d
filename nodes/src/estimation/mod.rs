//! The estimation stage (design.md §1, steps 2–3): camera and virtual-camera sensitivities,
//! Wiener estimation of spectra, and projection onto N virtual bands (Uchiyama et al. 2004).
//! Both `wiener_estimate` and `band_project` are per-pixel linear maps: on images they compose
//! into the image's pending map (design.md §3.3) instead of materialising.

// The maths is `specgraph_spectra::estimation`; re-exported for capture/ and trace/.
pub use specgraph_spectra::estimation::{camera, wiener};

pub mod band_project;
pub mod optimise_bands;
pub mod sensitivity;
pub mod wiener_estimate;
pub mod wiener_matrix;
