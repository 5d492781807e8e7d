//! Colorimetry: observers (CMFs), tristimulus integration, CIELAB, CCT, chromatic adaptation,
//! colour differences, and the nodes `to_xyz`, `illuminant_multiply`, `illuminant_cct`, `delta_e`.

pub mod adaptation;
pub mod cct;
pub mod difference;
pub mod lab;
pub mod observer;
pub mod xyz;

pub mod delta_e;
pub mod illuminant_cct;
pub mod illuminant_multiply;
pub mod to_xyz;
