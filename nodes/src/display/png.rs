//! PNG bytes for the nodes that draw pictures (heat maps, chromaticity diagrams).

use image::ImageEncoder;

/// Encode interleaved 8-bit RGB as PNG.
pub fn rgb8_png(width: usize, height: usize, rgb: &[u8]) -> Result<Vec<u8>, String> {
    if rgb.len() != width * height * 3 {
        return Err(format!(
            "{} bytes for a {width}×{height} RGB image",
            rgb.len()
        ));
    }
    let (w, h) = (
        u32::try_from(width).map_err(|_| "image too wide")?,
        u32::try_from(height).map_err(|_| "image too tall")?,
    );
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(rgb, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| format!("cannot encode PNG: {e}"))?;
    Ok(bytes)
}
