//! PNG bytes for the nodes that draw pictures (heat maps, chromaticity diagrams).

use image::ImageEncoder;
use specgraph_spectra::display::deferred::{
    encode_f32, encode_u16, encode_u8, DeferredError, DisplayEncoding, Encoding,
};
use specgraph_types::Image;

/// Why interleaved RGB could not become PNG bytes.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PngError {
    #[error("{bytes} bytes for a {width}×{height} RGB image")]
    Size {
        bytes: usize,
        width: usize,
        height: usize,
    },
    #[error("image too wide")]
    TooWide,
    #[error("image too tall")]
    TooTall,
    #[error("cannot encode PNG: {0}")]
    Encode(String),
}

/// Encode interleaved 8-bit RGB as PNG.
pub fn rgb8_png(width: usize, height: usize, rgb: &[u8]) -> Result<Vec<u8>, PngError> {
    if rgb.len() != width * height * 3 {
        return Err(PngError::Size {
            bytes: rgb.len(),
            width,
            height,
        });
    }
    let (w, h) = (
        u32::try_from(width).map_err(|_| PngError::TooWide)?,
        u32::try_from(height).map_err(|_| PngError::TooTall)?,
    );
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(rgb, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| PngError::Encode(e.to_string()))?;
    Ok(bytes)
}

/// PNG bytes of a deferred display image. `bits`: 0 = as the display's encoding says (U8 → 8,
/// U16 → 16, F32/Linear → 16), or 8/16 to force. The 8-bit path is the fused kernel.
pub fn png_bytes(
    image: &Image,
    enc: &DisplayEncoding,
    bits: u32,
) -> Result<(Vec<u8>, usize), DeferredError> {
    let bits = match (bits, enc.encoding) {
        (0, Encoding::U8) => 8,
        (0, _) => 16,
        (b, _) => b,
    };
    let (w, h) = (
        u32::try_from(image.width).map_err(|_| DeferredError::Png("image too wide".into()))?,
        u32::try_from(image.height).map_err(|_| DeferredError::Png("image too tall".into()))?,
    );
    let (raw, color, oog): (Vec<u8>, _, usize) = match (bits, enc.encoding) {
        (8, Encoding::U8 | Encoding::U16) => {
            let (c, n) = encode_u8(image, enc)?;
            (c, image::ExtendedColorType::Rgb8, n)
        }
        (16, Encoding::U8 | Encoding::U16) => {
            let (c, n) = encode_u16(image, enc)?;
            // PNG stores 16-bit samples big-endian; the encoder takes native-endian bytes.
            let bytes = c.iter().flat_map(|v| v.to_ne_bytes()).collect();
            (bytes, image::ExtendedColorType::Rgb16, n)
        }
        (8 | 16, _) => {
            let f = encode_f32(image, enc)?;
            let max = if bits == 8 { 255.0 } else { 65535.0 };
            let q = |v: f32| (v.clamp(0.0, 1.0) * max).round();
            if bits == 8 {
                (
                    f.iter().map(|&v| q(v) as u8).collect(),
                    image::ExtendedColorType::Rgb8,
                    0,
                )
            } else {
                (
                    f.iter()
                        .flat_map(|&v| (q(v) as u16).to_ne_bytes())
                        .collect(),
                    image::ExtendedColorType::Rgb16,
                    0,
                )
            }
        }
        (b, _) => {
            return Err(DeferredError::Png(format!(
                "PNG bits must be 8 or 16, not {b}"
            )))
        }
    };
    let mut out = Vec::new();
    // Fast deflate: the PNG is written on every relight, and zlib's default level costs far
    // more than the whole colour pipeline (still lossless and deterministic).
    image::codecs::png::PngEncoder::new_with_quality(
        &mut out,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Sub,
    )
    .write_image(&raw, w, h, color)
    .map_err(|e| DeferredError::Png(format!("cannot encode PNG: {e}")))?;
    Ok((out, oog))
}
