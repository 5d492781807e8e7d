//! The relight as data: the composed maps and the encoding, for `specgraph view`.

use std::path::Path;

use specgraph_core::{ChannelLayout, Image};
use specgraph_spectra::display::deferred::DisplayEncoding;

use super::step_b::step_b;
use super::{RelightError, RelightOptions};

/// The whole per-pixel work of a relight as data, for a per-pixel evaluator that is not the
/// CPU kernel (`specgraph view`'s WebGL shader): the composed 3×C maps and the encoding.
///
/// The maps are the very pending maps [`relight_image`] composes (display ∘ CMF ∘ diag(E) ∘ W_v,
/// with the same adaptation, `y_white` and observer), taken from a ONE-pixel image with the
/// input's layout and metadata: a pending map never depends on the pixel values, so this costs
/// the matrix products only, whatever the image size.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RelightPlan {
    /// The illuminant spec this plan relights under.
    pub illuminant: String,
    /// Stored channels of the input (N bands, or L spectral samples).
    pub channels: usize,
    /// Columns of the maps: `channels`, + 1 for an affine (mean-centred) W_v whose last column
    /// multiplies the constant 1.
    pub cols: usize,
    /// Row-major 3 × `cols`, f32 as the kernel uses it: stored values → linear display RGB
    /// (before gamut handling; 1 = display white).
    pub rgb: Vec<f32>,
    /// Row-major 3 × `cols`: stored values → CIE XYZ (Y = 100 for the perfect diffuser).
    pub xyz: Vec<f64>,
    /// XYZ of the illuminant's white (Y = 100): CIELAB's reference white.
    pub white: [f64; 3],
    /// Gamut mode, luminance row, transfer (as the PNG writer gets them).
    pub encoding: DisplayEncoding,
    /// Per channel, the 8-bit decision thresholds t_1 … t_255 of the transfer curve: the code
    /// of a clamped linear value v is #{k : v ≥ t_k} (`encode::CodeTable`), so an evaluator
    /// that counts them gives the kernel's codes exactly.
    pub thresholds: [Vec<f32>; 3],
    pub warnings: Vec<String>,
}

/// The [`RelightPlan`] of `image` (any size; only its layout and attrs are read) under `opts`.
pub fn relight_plan(
    image: &Image,
    opts: &RelightOptions,
    base_dir: &Path,
) -> Result<RelightPlan, RelightError> {
    let channels = image.stored_channels();
    let mut one = Image::new(1, 1, image.layout.clone(), vec![0.0; channels]);
    one.attrs = image.attrs.clone();
    let (xyz, out, warnings) = step_b(&one, opts, base_dir, true)?;
    let xyz = xyz.ok_or_else(|| RelightError::Step("to_xyz gave no image".into()))?;
    let enc = DisplayEncoding::of(&out)
        .map_err(|e| RelightError::Step(e.to_string()))?
        .ok_or_else(|| RelightError::Step("display did not defer its encoding".into()))?;
    let map = |i: &Image| -> Result<Vec<f64>, RelightError> {
        let cols = i.stored_channels();
        match &i.pending {
            Some(p) if p.rows() == 3 && p.cols() == cols => Ok(p.data.clone()),
            None if cols == 3 => Ok((0..9).map(|k| f64::from(k / 3 == k % 3)).collect()),
            _ => Err(RelightError::Step(
                "the chain did not compose into one 3-row map".into(),
            )),
        }
    };
    let white = match xyz.logical_layout() {
        ChannelLayout::Xyz { white, .. } => *white,
        _ => return Err(RelightError::Step("to_xyz did not give XYZ".into())),
    };
    let encoder = enc.encoder();
    Ok(RelightPlan {
        illuminant: opts.illuminant.clone(),
        channels,
        cols: out.stored_channels(),
        rgb: map(&out)?.iter().map(|&v| v as f32).collect(),
        xyz: map(&xyz)?,
        white,
        thresholds: [0, 1, 2].map(|c| encoder.table(c).thresholds().to_vec()),
        encoding: enc,
        warnings,
    })
}
