//! Colorimetry: observers (CMFs), tristimulus integration, CIELAB, CCT, chromatic adaptation,
//! colour differences, and the nodes `to_xyz`, `illuminant_multiply`, `illuminant_cct`, `delta_e`.

// The maths is `specgraph_spectra::colour`; re-exported for capture/ and trace/.
pub use specgraph_spectra::colour::{adaptation, cct, difference, lab, observer, xyz};

pub mod delta_e;
pub mod illuminant_cct;
pub mod illuminant_multiply;
pub mod to_xyz;
