//! The one font of the plots (DejaVu Sans, shipped in `nodes/spectra/data/fonts`, Bitstream Vera
//! licence), registered with plotters once per process.

use std::sync::OnceLock;

use plotters::style::FontStyle;

/// DejaVu Sans, embedded.
pub const FONT: &[u8] = include_bytes!("../../spectra/data/fonts/DejaVuSans.ttf");

/// Register [`FONT`] as plotters' `sans-serif` (once; later calls give the first result).
pub fn register_font() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .map_err(|_| "the shipped DejaVu Sans font did not load".to_string())
    })
    .clone()
}
