//! Colorimetry: observers (CMFs), tristimulus weights and chromaticities, CIELAB, correlated
//! colour temperature, chromatic adaptation transforms and colour differences.

pub mod adaptation;
pub mod cct;
pub mod difference;
pub mod lab;
pub mod observer;
pub mod xyz;
