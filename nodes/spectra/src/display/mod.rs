//! Display maths: display profiles and transfer curves, the fused matrix → gamut → curve → code
//! kernel, and the deferred display encoding an image carries to its writer.

pub mod deferred;
pub mod encode;
pub mod gamut_table;
pub mod profile;
