//! Relighting a rendered N-band image file with no graph and no renderer — the seed paper's
//! "changing rendering illumination can be done without CG rendering software" — behind
//! `specgraph relight FILE.exr --illuminant SPEC [--display srgb] -o out.png`.
//!
//! **What a relightable file is.** An OpenEXR written by `write_image` whose header holds
//! - `specgraph.layout`: the channel layout; for N bands a `Bands(BandSet)` with the virtual
//!   camera (spec, band names, centres, the grid and the N×L sensitivity S_v);
//! - `specgraph.reconstruction`: the Wiener matrix W_v of that camera as a JSON `LinearMap`
//!   (bands → `Spectral(grid)`; an affine estimate is homogeneous, input
//!   `Named([bands…, "1"])`, the last input the constant 1 — `estimation::wiener`). The grid of
//!   the relit spectra is the map's output grid.
//!
//! A spectral EXR (Fichet et al. 2021 channels, e.g. a full-spectral N = L render, or a file
//! from another tool) needs no matrix: it is relit directly (`T.` reflective channels are
//! multiplied by E(λ); `S0.` emissive ones are already radiance).
//!
//! **Same bytes as the graph.** The relight runs the very nodes of the graph's Step B in the
//! same order — `wiener_estimate` → `illuminant_multiply` → `to_xyz` → `display` → the PNG
//! writer's fused kernel — so the matrices are composed in the same order and a PNG relit from
//! the EXR is byte-identical to the one the graph writes under the same illuminant (tested in
//! `tests/relight.rs`).
//!
//! One concept per file: `step_b.rs` (the nodes of Step B wired by hand on an image in memory),
//! `plan.rs` (the same chain as data, for `specgraph view`), `file.rs` (EXR in, PNG out).

use std::path::PathBuf;

use specgraph_core::FileRecord;

use super::to_display::Display;
use specgraph_spectra::colour::adaptation::Cat;
use specgraph_spectra::colour::observer::Observer;
use specgraph_spectra::colour::xyz::Integration;
use specgraph_spectra::display::encode::Gamut;

mod file;
mod plan;
mod step_b;

pub use file::relight_file;
pub use plan::{relight_plan, RelightPlan};
pub use step_b::relight_image;

/// How to relight: the parameters of the Step B nodes (defaults = the nodes' defaults, so a
/// relight equals a graph using default `to_xyz` and `display` params).
#[derive(Clone, Debug)]
pub struct RelightOptions {
    /// An illuminant spec (`spectral::illuminants` grammar: `D65`, `A`, `daylight:3000`, …).
    pub illuminant: String,
    /// A display profile spec (`srgb`, `display_p3`, …, `primaries:<csv>`).
    pub display: String,
    /// Transfer override ("" = the profile's).
    pub transfer: String,
    pub observer: Observer,
    pub integration: Integration,
    pub gamut: Gamut,
    pub adaptation: Cat,
    /// The Y that maps to display white (`display`'s `y_white`; 100 = the perfect diffuser).
    pub y_white: f64,
    /// PNG bits: 0 (= 8 for the default U8 encoding), 8 or 16.
    pub bits: u32,
}

impl Default for RelightOptions {
    fn default() -> Self {
        let d = Display::default();
        RelightOptions {
            illuminant: "D65".into(),
            display: d.profile,
            transfer: d.transfer,
            observer: Observer::default(),
            integration: Integration::default(),
            gamut: d.gamut,
            adaptation: d.adaptation,
            y_white: d.y_white,
            bits: 0,
        }
    }
}

/// Why a relight failed. File errors name the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RelightError {
    #[error("{}: {message}", file.display())]
    Input { file: PathBuf, message: String },
    #[error("{0}")]
    Illuminant(String),
    #[error("{0}")]
    Display(String),
    #[error("{}: {message}", file.display())]
    Output { file: PathBuf, message: String },
    #[error("{0}")]
    Step(String),
}

/// What a relight did.
#[derive(Clone, Debug, PartialEq)]
pub struct RelightReport {
    pub width: usize,
    pub height: usize,
    /// Stored channels of the input (N bands, or L spectral samples).
    pub channels: usize,
    pub out_of_gamut: usize,
    pub warnings: Vec<String>,
    pub file: Option<FileRecord>,
}

#[cfg(test)]
mod tests;
