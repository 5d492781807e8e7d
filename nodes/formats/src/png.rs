//! PNG bytes for the nodes that draw pictures (heat maps, chromaticity diagrams).

use image::ImageEncoder;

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
