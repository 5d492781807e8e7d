//! PNG bytes for the nodes that draw pictures (heat maps, chromaticity diagrams), the sinks
//! (`write_image`) and the PNG of a deferred display image, all through one encoder.
//!
//! **Architecture Invariant:** every PNG specgraph writes is encoded by [`encode_png`], with
//! the settings image 0.25's `PngEncoder` passed to the `png` crate (fast deflate; the
//! adaptive filter, or `Sub` for the relight path), so the bytes are those written before
//! the `image` crate was dropped (issue 22): tests/golden_outputs.rs holds them.

use specgraph_spectra::display::deferred::{
    encode_f32, encode_u16, encode_u8, DeferredError, DisplayEncoding, Encoding,
};
use specgraph_types::Image;

/// Why samples could not become PNG bytes.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PngError {
    #[error("{bytes} bytes for a {width}×{height} RGB image")]
    Size {
        bytes: usize,
        width: usize,
        height: usize,
    },
    #[error("{samples} samples for a {width}×{height} image of {channels} channels")]
    Samples {
        samples: usize,
        width: u32,
        height: u32,
        channels: usize,
    },
    #[error("image too wide")]
    TooWide,
    #[error("image too tall")]
    TooTall,
    #[error("cannot encode PNG: {0}")]
    Encode(String),
}

/// The channels of a PNG written here.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PngChannels {
    Grey,
    Rgb,
    Rgba,
}

impl PngChannels {
    pub fn count(self) -> usize {
        match self {
            PngChannels::Grey => 1,
            PngChannels::Rgb => 3,
            PngChannels::Rgba => 4,
        }
    }
}

/// Interleaved samples, row by row, at 8 or 16 bits.
#[derive(Clone, Copy, Debug)]
pub enum PngSamples<'a> {
    Eight(&'a [u8]),
    Sixteen(&'a [u16]),
}

/// The row filter: `Adaptive` is what image's `PngEncoder::new` chose (smaller files); `Sub`
/// what the relight path asked for (faster, written on every relight).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PngFilter {
    Adaptive,
    Sub,
}

/// Encode samples as PNG with fast deflate and `filter`.
pub fn encode_png(
    width: u32,
    height: u32,
    channels: PngChannels,
    samples: PngSamples<'_>,
    filter: PngFilter,
) -> Result<Vec<u8>, PngError> {
    let given = match samples {
        PngSamples::Eight(s) => s.len(),
        PngSamples::Sixteen(s) => s.len(),
    };
    let expected = (width as usize)
        .checked_mul(height as usize)
        .and_then(|p| p.checked_mul(channels.count()));
    if expected != Some(given) {
        return Err(PngError::Samples {
            samples: given,
            width,
            height,
            channels: channels.count(),
        });
    }
    // PNG stores 16-bit samples big-endian.
    let wide;
    let (data, depth) = match samples {
        PngSamples::Eight(s) => (s, ::png::BitDepth::Eight),
        PngSamples::Sixteen(s) => {
            wide = s.iter().flat_map(|v| v.to_be_bytes()).collect::<Vec<u8>>();
            (wide.as_slice(), ::png::BitDepth::Sixteen)
        }
    };
    let colour = match channels {
        PngChannels::Grey => ::png::ColorType::Grayscale,
        PngChannels::Rgb => ::png::ColorType::Rgb,
        PngChannels::Rgba => ::png::ColorType::Rgba,
    };
    let encode = |e: ::png::EncodingError| PngError::Encode(e.to_string());
    let mut out = Vec::new();
    // The calls image 0.25's `PngEncoder::encode_inner` made, in its order: the compression
    // sets a filter of its own, which the explicit filter then replaces.
    let mut encoder = ::png::Encoder::with_info(&mut out, ::png::Info::with_size(width, height))
        .map_err(encode)?;
    encoder.set_color(colour);
    encoder.set_depth(depth);
    encoder.set_compression(::png::Compression::Fast);
    encoder.set_filter(match filter {
        PngFilter::Adaptive => ::png::Filter::Adaptive,
        PngFilter::Sub => ::png::Filter::Sub,
    });
    let mut writer = encoder.write_header().map_err(encode)?;
    writer.write_image_data(data).map_err(encode)?;
    writer.finish().map_err(encode)?;
    Ok(out)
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
    encode_png(
        w,
        h,
        PngChannels::Rgb,
        PngSamples::Eight(rgb),
        PngFilter::Adaptive,
    )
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
    enum Quantised {
        Eight(Vec<u8>),
        Sixteen(Vec<u16>),
    }
    let (samples, oog) = match (bits, enc.encoding) {
        (8, Encoding::U8 | Encoding::U16) => {
            let (c, n) = encode_u8(image, enc)?;
            (Quantised::Eight(c), n)
        }
        (16, Encoding::U8 | Encoding::U16) => {
            let (c, n) = encode_u16(image, enc)?;
            (Quantised::Sixteen(c), n)
        }
        (8 | 16, _) => {
            let f = encode_f32(image, enc)?;
            let max = if bits == 8 { 255.0 } else { 65535.0 };
            let q = |v: f32| (v.clamp(0.0, 1.0) * max).round();
            if bits == 8 {
                (Quantised::Eight(f.iter().map(|&v| q(v) as u8).collect()), 0)
            } else {
                (
                    Quantised::Sixteen(f.iter().map(|&v| q(v) as u16).collect()),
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
    let samples = match &samples {
        Quantised::Eight(s) => PngSamples::Eight(s),
        Quantised::Sixteen(s) => PngSamples::Sixteen(s),
    };
    // Fast deflate and the Sub filter: the PNG is written on every relight, and zlib's default
    // level costs far more than the whole colour pipeline (still lossless and deterministic).
    let out = encode_png(w, h, PngChannels::Rgb, samples, PngFilter::Sub)
        .map_err(|e| DeferredError::Png(e.to_string()))?;
    Ok((out, oog))
}
