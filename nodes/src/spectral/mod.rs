//! The spectral stage: wavelength-domain data (shipped tables, users' CSVs), resampling onto
//! the run's grid, and the nodes that produce spectra: `spectra` (reflectance sets) and
//! `illuminant` (E(λ)), and `reflectance_products` (their products of two and three).

// The maths is `specgraph_spectra::spectral`; re-exported for capture/ and trace/.
pub use specgraph_spectra::spectral::{builtin, data, illuminants, resample, table};

pub mod illuminant;
pub mod reflectance_products;
pub mod spectra;
