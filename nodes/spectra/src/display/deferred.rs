//! Deferred display encoding: how the transfer curve of a `display` node reaches the file
//! writer (design.md §3.3, issue 6 "Step B at memory speed").
//!
//! On an **image**, `display` computes nothing per pixel. It composes its linear part
//! (XYZ → linear display RGB, adaptation, 1/Y_white; or the CMFs too for a spectral input) into
//! the image's pending map, so the whole Step B chain — reconstruction W_v, × E(λ), CMFs, RGB —
//! is ONE pending 3×N (or 3×(N+1) for an affine Wiener matrix) map on the stored N-band
//! pixels. The output's layout is `DisplayRgb { encoded: false }` (its logical values are
//! linear, un-gamut-mapped display RGB, which is what `materialize` gives), and the non-linear
//! rest travels in the image attr [`ATTR`] (`display_encoding`) as JSON: the profile id, the
//! full transfer curve (a measured LUT is embedded, so the attr is content, not a path, and
//! the cache keys stay right), the gamut mode, the luminance row and the encoding.
//!
//! The writer (`write_image` with a `.png` path, or `specgraph relight`) calls
//! [`encode_u8`]/[`png_bytes`]: the pending map, the gamut handling, the transfer curve and
//! the quantisation run in one pass over the N-band pixels (`encode::encode_image_u8`),
//! writing u8 codes directly.

use serde::{Deserialize, Serialize};
use specgraph_types::{ChannelLayout, Image};

use super::encode::{
    encode_image_f32, encode_image_u16, encode_image_u8, DisplayEncoder, EncodeError, Gamut,
};
use super::profile::{ResponseLut, Transfer};

/// The image attr that carries a deferred display encoding.
pub const ATTR: &str = "display_encoding";

/// Output encoding. In RON a bare identifier: `encoding: U16`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Encoding {
    #[default]
    U8,
    U16,
    F32,
    Linear,
}

/// A serialisable copy of a [`Transfer`] (LUTs embedded).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum TransferData {
    Linear,
    Srgb,
    Gamma(f64),
    Bt1886 {
        gamma: f64,
        lw: f64,
        lb: f64,
    },
    Lut {
        source: String,
        drive: Vec<f64>,
        luminance: [Vec<f64>; 3],
    },
}

impl From<&Transfer> for TransferData {
    fn from(t: &Transfer) -> Self {
        match t {
            Transfer::Linear => TransferData::Linear,
            Transfer::Srgb => TransferData::Srgb,
            Transfer::Gamma(g) => TransferData::Gamma(*g),
            Transfer::Bt1886 { gamma, lw, lb } => TransferData::Bt1886 {
                gamma: *gamma,
                lw: *lw,
                lb: *lb,
            },
            Transfer::Lut(l) => TransferData::Lut {
                source: l.source.clone(),
                drive: l.drive.clone(),
                luminance: l.luminance.clone(),
            },
        }
    }
}

impl TransferData {
    pub fn to_transfer(&self) -> Transfer {
        match self {
            TransferData::Linear => Transfer::Linear,
            TransferData::Srgb => Transfer::Srgb,
            TransferData::Gamma(g) => Transfer::Gamma(*g),
            TransferData::Bt1886 { gamma, lw, lb } => Transfer::Bt1886 {
                gamma: *gamma,
                lw: *lw,
                lb: *lb,
            },
            TransferData::Lut {
                source,
                drive,
                luminance,
            } => Transfer::Lut(std::sync::Arc::new(ResponseLut {
                source: source.clone(),
                drive: drive.clone(),
                luminance: luminance.clone(),
            })),
        }
    }
}

/// Everything non-linear a writer needs to finish a deferred display image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DisplayEncoding {
    /// Display profile id (`srgb`, …).
    pub profile: String,
    pub transfer: TransferData,
    pub gamut: Gamut,
    /// Luminance row of RGB → XYZ (for `PreserveHue`).
    pub luminance: [f64; 3],
    pub encoding: Encoding,
}

/// Why a deferred image could not be encoded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeferredError {
    #[error("attr `{ATTR}` is not a display encoding: {0}")]
    Attr(String),
    #[error("a display image has 3 logical channels; this one has {0}")]
    Channels(usize),
    #[error(transparent)]
    Encode(#[from] EncodeError),
    #[error("{0}")]
    Png(String),
}

impl DisplayEncoding {
    pub fn to_json(&self) -> String {
        // Plain data (numbers, strings, enums): serialisation cannot fail.
        serde_json::to_string(self).unwrap_or_default()
    }

    /// The encoding an image defers, if any.
    pub fn of(image: &Image) -> Result<Option<DisplayEncoding>, DeferredError> {
        match image.attrs.get(ATTR) {
            None => Ok(None),
            Some(j) => serde_json::from_str(j)
                .map(Some)
                .map_err(|e| DeferredError::Attr(e.to_string())),
        }
    }

    pub fn encoder(&self) -> DisplayEncoder {
        let transfer = match self.encoding {
            Encoding::Linear => Transfer::Linear,
            _ => self.transfer.to_transfer(),
        };
        DisplayEncoder::new(transfer, self.gamut, self.luminance)
    }
}

/// The image's whole pending map (identity when none) as f32, row-major 3 × stored channels.
fn full_matrix(image: &Image) -> Result<Vec<f32>, DeferredError> {
    if image.channels() != 3 {
        return Err(DeferredError::Channels(image.channels()));
    }
    Ok(match &image.pending {
        Some(p) => p.data.iter().map(|&v| v as f32).collect(),
        None => (0..9).map(|k| f32::from(k / 3 == k % 3)).collect(),
    })
}

/// 8-bit codes (interleaved RGB) of a deferred display image: pending map, gamut, transfer and
/// quantisation in one pass. Returns the codes and the out-of-gamut pixel count.
pub fn encode_u8(image: &Image, enc: &DisplayEncoding) -> Result<(Vec<u8>, usize), DeferredError> {
    let m = full_matrix(image)?;
    let mut codes = vec![0u8; image.pixels() * 3];
    let n = encode_image_u8(
        &image.data,
        image.stored_channels(),
        &m,
        &enc.encoder(),
        &mut codes,
    )?;
    Ok((codes, n))
}

/// 16-bit codes of a deferred display image (exact curve, no table).
pub fn encode_u16(
    image: &Image,
    enc: &DisplayEncoding,
) -> Result<(Vec<u16>, usize), DeferredError> {
    let m = full_matrix(image)?;
    let mut codes = vec![0u16; image.pixels() * 3];
    let n = encode_image_u16(
        &image.data,
        image.stored_channels(),
        &m,
        &enc.encoder(),
        &mut codes,
    )?;
    Ok((codes, n))
}

/// Encoded floats in [0, 1] (unquantised) of a deferred display image.
pub fn encode_f32(image: &Image, enc: &DisplayEncoding) -> Result<Vec<f32>, DeferredError> {
    let m = full_matrix(image)?;
    let mut out = vec![0f32; image.pixels() * 3];
    encode_image_f32(
        &image.data,
        image.stored_channels(),
        &m,
        &enc.encoder(),
        &mut out,
    )?;
    Ok(out)
}

/// The values the eager `display` node used to store: codes/255 (U8), codes/65535 (U16),
/// encoded floats (F32) or gamut-mapped linear RGB (Linear), as a materialised image with an
/// encoded `DisplayRgb` layout. For consumers that want display values as numbers.
pub fn encoded_image(image: &Image, enc: &DisplayEncoding) -> Result<Image, DeferredError> {
    let data: Vec<f32> = match enc.encoding {
        Encoding::U8 => encode_u8(image, enc)?
            .0
            .iter()
            .map(|&c| c as f32 / 255.0)
            .collect(),
        Encoding::U16 => encode_u16(image, enc)?
            .0
            .iter()
            .map(|&c| c as f32 / 65535.0)
            .collect(),
        Encoding::F32 | Encoding::Linear => encode_f32(image, enc)?,
    };
    let mut out = Image::new(
        image.width,
        image.height,
        ChannelLayout::DisplayRgb {
            space: enc.profile.clone(),
            encoded: enc.encoding != Encoding::Linear,
        },
        data,
    );
    out.attrs = image.attrs.clone();
    out.attrs.remove(ATTR);
    Ok(out)
}
