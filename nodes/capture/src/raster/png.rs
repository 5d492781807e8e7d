//! PNG → codes, as image 0.25's `PngDecoder` read them: `EXPAND` only (palettes become RGB(A),
//! depths below 8 become 8, 16 bits stay 16), text chunks read, alpha dropped afterwards.

use std::io::{BufRead, Seek};

use super::codes::{check_size, Codes, MAX_ALLOC};
use super::error::{DecodeError, RasterReason};

pub(super) fn decode<R: BufRead + Seek>(stream: R) -> Result<Codes, RasterReason> {
    let png_error = |e| RasterReason::Decode(DecodeError::Png(e));
    let limits = ::png::Limits {
        bytes: usize::try_from(MAX_ALLOC).unwrap_or(usize::MAX),
    };
    let mut decoder = ::png::Decoder::new_with_limits(stream, limits);
    decoder.set_ignore_text_chunk(false);
    let info = decoder.read_header_info().map_err(png_error)?;
    // The sides, before the decoder reads on (the buffer is checked once its layout is known).
    check_size(info.width, info.height, 0)?;
    decoder.set_transformations(::png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(png_error)?;
    let (colour, depth) = reader.output_color_type();
    let (stored, sixteen) = match depth {
        ::png::BitDepth::Eight => (colour.samples(), false),
        ::png::BitDepth::Sixteen => (colour.samples(), true),
        other => {
            return Err(DecodeError::Unsupported {
                format: "PNG",
                what: format!("{colour:?} at {} bits", other as u8),
            }
            .into())
        }
    };
    let channels = match colour {
        ::png::ColorType::Grayscale | ::png::ColorType::GrayscaleAlpha => 1,
        ::png::ColorType::Rgb | ::png::ColorType::Rgba => 3,
        ::png::ColorType::Indexed => {
            return Err(DecodeError::Unsupported {
                format: "PNG",
                what: "an indexed image".into(),
            }
            .into())
        }
    };
    let (width, height) = reader.info().size();
    let sample_bytes = if sixteen { 2 } else { 1 };
    check_size(width, height, (stored * sample_bytes) as u64)?;
    let mut buf = vec![0u8; width as usize * height as usize * stored * sample_bytes];
    reader.next_frame(&mut buf).map_err(png_error)?;
    let samples: Vec<u16> = if sixteen {
        buf.chunks_exact(2)
            .map(|b| u16::from_be_bytes([b[0], b[1]]))
            .collect()
    } else {
        buf.into_iter().map(u16::from).collect()
    };
    Ok(Codes {
        width: width as usize,
        height: height as usize,
        channels,
        bit_depth: if sixteen { 16 } else { 8 },
        data: drop_alpha(samples, stored, channels),
    })
}

/// Keep the first `keep` of every `stored` samples (the colour, not the alpha).
pub(super) fn drop_alpha(samples: Vec<u16>, stored: usize, keep: usize) -> Vec<u16> {
    if stored == keep {
        return samples;
    }
    samples
        .chunks_exact(stored)
        .flat_map(|p| p[..keep].iter().copied())
        .collect()
}
