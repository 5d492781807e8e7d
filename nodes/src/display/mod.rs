//! The display stage of Step B: display profiles (primaries + white + response), the fused
//! XYZ → display RGB → code value kernel, and the nodes `display` and `chromaticity_plot`.

pub mod deferred;
pub mod encode;
pub mod profile;
pub mod relight;

pub mod chromaticity_plot;
pub mod contact_sheet;
pub mod to_display;
pub mod tone_map;
