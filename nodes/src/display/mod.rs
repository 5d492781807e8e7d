//! The display stage of Step B: display profiles (primaries + white + response), the fused
//! XYZ → display RGB → code value kernel, and the nodes `display` and `chromaticity_plot`.

// The maths is `specgraph_spectra::display`; re-exported for capture/, trace/ and bench.
pub use specgraph_spectra::display::{deferred, encode, profile};
pub mod relight;

pub mod chromaticity_plot;
pub mod contact_sheet;
pub mod to_display;
pub mod tone_map;
