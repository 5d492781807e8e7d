//! specgraph-spectra: the colour science of specgraph as plain functions over
//! `specgraph-types` values — spectral tables, resampling and the shipped data
//! ([`spectral`]), colorimetry ([`colour`]), cameras and the Wiener matrix ([`estimation`]), display
//! profiles and encoding ([`display`]), the ΔE study's table format ([`evaluation`]). See README.md.
//!
//! **Architecture Invariant:** this crate depends on `specgraph-types` and never on
//! `specgraph-core` or `specgraph-nodes`: it knows no node, no evaluation context and no cache,
//! so the node adapters in `specgraph-nodes` are thin and the maths is testable alone.

pub mod colour;
pub mod display;
pub mod estimation;
pub mod evaluation;
pub mod spectral;
