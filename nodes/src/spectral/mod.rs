//! The spectral stage: wavelength-domain data (shipped tables, users' CSVs), resampling onto
//! the run's grid, and the nodes that produce spectra: `spectra` (reflectance sets) and
//! `illuminant` (E(λ)).

pub mod builtin;
pub mod data;
pub mod illuminants;
pub mod resample;
pub mod table;

pub mod illuminant;
pub mod spectra;
