//! TIFF → codes, as image 0.25's `TiffDecoder` read them: 1-bit grey as 0/255, 8/16-bit grey,
//! RGB (alpha dropped), CMYK turned into RGB by image's formula, planar files interleaved;
//! image's buffer limits given to the decoder.

use std::io::{BufRead, Seek};

use ::tiff::decoder::{Decoder, DecodingResult, Limits};
use ::tiff::tags::{SampleFormat, Tag};
use ::tiff::ColorType;

use super::codes::{check_size, Codes, MAX_ALLOC};
use super::error::{DecodeError, RasterReason};
use super::png::drop_alpha;

fn tiff_error(e: ::tiff::TiffError) -> RasterReason {
    RasterReason::Decode(DecodeError::Tiff(e))
}

fn unsupported(what: String) -> RasterReason {
    RasterReason::Decode(DecodeError::Unsupported {
        format: "TIFF",
        what,
    })
}

/// How the file's samples become codes.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    /// 1-bit grey, 8 pixels a byte, rows byte-aligned.
    Bilevel,
    /// `stored` samples a pixel, of which the first `channels` are kept.
    Plain {
        stored: usize,
        channels: usize,
    },
    Cmyk,
}

pub(super) fn decode<R: BufRead + Seek>(stream: R) -> Result<Codes, RasterReason> {
    let mut decoder = Decoder::new(stream).map_err(tiff_error)?;
    let (width, height) = decoder.dimensions().map_err(tiff_error)?;
    let colour = decoder.colortype().map_err(tiff_error)?;
    if let Some(formats) = decoder
        .find_tag_unsigned_vec::<u16>(Tag::SampleFormat)
        .map_err(tiff_error)?
    {
        for format in formats {
            check_sample_format(format, colour)?;
        }
    }
    let (kind, sixteen) = match colour {
        ColorType::Gray(1) => (Kind::Bilevel, false),
        ColorType::Gray(b @ (8 | 16)) => (plain(1, 1), b == 16),
        ColorType::GrayA(b @ (8 | 16)) => (plain(2, 1), b == 16),
        ColorType::RGB(b @ (8 | 16)) => (plain(3, 3), b == 16),
        ColorType::RGBA(b @ (8 | 16)) => (plain(4, 3), b == 16),
        ColorType::CMYK(b @ (8 | 16)) => (Kind::Cmyk, b == 16),
        ColorType::RGB(32) => return Err(RasterReason::NotCodes("Rgb32F".into())),
        ColorType::RGBA(32) => return Err(RasterReason::NotCodes("Rgba32F".into())),
        other => return Err(unsupported(format!("colour type {other:?}"))),
    };
    let sample_bytes: u64 = if sixteen { 2 } else { 1 };
    // image's two sizes: the output (CMYK is written as RGB) checked against the allocation
    // limit, and the decoder's own buffer (4 samples for CMYK) given to it as its limit.
    let (out_samples, buffer_samples) = match kind {
        Kind::Bilevel => (1, 1),
        Kind::Plain { stored, .. } => (stored as u64, stored as u64),
        Kind::Cmyk => (3, 4),
    };
    check_size(width, height, out_samples * sample_bytes)?;
    let buffer_bytes = u64::from(width) * u64::from(height) * buffer_samples * sample_bytes;
    let intermediate = MAX_ALLOC.saturating_sub(buffer_bytes);
    let mut limits = Limits::default();
    limits.decoding_buffer_size = usize::try_from(MAX_ALLOC - intermediate).unwrap_or(usize::MAX);
    limits.intermediate_buffer_size = usize::try_from(intermediate).unwrap_or(usize::MAX);
    limits.ifd_value_size = limits.intermediate_buffer_size;
    let mut decoder = decoder.with_limits(limits);

    let mut result = DecodingResult::U8(Vec::new());
    let layout = decoder
        .read_image_to_buffer(&mut result)
        .map_err(tiff_error)?;
    if result.as_buffer(0).as_bytes().len() < layout.complete_len {
        // Only the first plane fitted the decoder's limit.
        return Err(RasterReason::TooMuchMemory {
            bytes: layout.complete_len as u64,
            max: MAX_ALLOC,
        });
    }
    let samples: Vec<u16> = match result {
        DecodingResult::U8(v) => v.into_iter().map(u16::from).collect(),
        DecodingResult::U16(v) => v,
        _ => return Err(unsupported(format!("{colour:?} samples"))),
    };
    let (w, h) = (width as usize, height as usize);
    let (channels, data) = match kind {
        _ if layout.planes > 1 => {
            let Kind::Plain { stored, channels } = kind else {
                return Err(unsupported(format!("planar {colour:?}")));
            };
            let plane = layout.plane_stride.map_or(0, |n| n.get()) / sample_bytes as usize;
            (
                channels,
                interleave(&samples, plane, w * h, stored, channels)?,
            )
        }
        Kind::Bilevel => (1, expand_bits(&samples, w)),
        Kind::Plain { stored, channels } => (channels, drop_alpha(samples, stored, channels)),
        Kind::Cmyk => (3, cmyk_to_rgb(&samples, sixteen)),
    };
    Ok(Codes {
        width: w,
        height: h,
        channels,
        bit_depth: if sixteen { 16 } else { 8 },
        data,
    })
}

fn plain(stored: usize, channels: usize) -> Kind {
    Kind::Plain { stored, channels }
}

/// image's check of the `SampleFormat` tag: unsigned up to 16 bits, or 32-bit floats.
fn check_sample_format(format: u16, colour: ColorType) -> Result<(), RasterReason> {
    let bits = match colour {
        ColorType::CMYK(k)
        | ColorType::Gray(k)
        | ColorType::RGB(k)
        | ColorType::RGBA(k)
        | ColorType::GrayA(k) => k,
        other => return Err(unsupported(format!("colour type {other:?}"))),
    };
    match SampleFormat::from_u16(format) {
        Some(SampleFormat::Uint) if bits <= 16 => Ok(()),
        Some(SampleFormat::IEEEFP) if bits == 32 => Ok(()),
        _ => Err(unsupported(format!(
            "sample format {format} at {bits} bits"
        ))),
    }
}

/// The planes of a planar file (`plane` samples apart) as interleaved pixels, the first
/// `channels` of `stored` planes.
fn interleave(
    samples: &[u16],
    plane: usize,
    pixels: usize,
    stored: usize,
    channels: usize,
) -> Result<Vec<u16>, RasterReason> {
    if plane == 0 || samples.len() / plane < stored.max(channels) {
        return Err(unsupported("a planar file with too few planes".into()));
    }
    let mut out = vec![0u16; pixels * channels];
    for (c, plane) in samples.chunks_exact(plane).take(channels).enumerate() {
        for (i, &v) in plane.iter().take(pixels).enumerate() {
            out[i * channels + c] = v;
        }
    }
    Ok(out)
}

/// 1-bit rows (most significant bit first, each row starting on a byte) as 0/255 codes.
fn expand_bits(packed: &[u16], width: usize) -> Vec<u16> {
    let row_bytes = width.div_ceil(8);
    packed
        .chunks_exact(row_bytes.max(1))
        .flat_map(|row| (0..width).map(move |x| ((row[x / 8] >> (7 - x % 8)) & 1) * 255))
        .collect()
}

/// image's CMYK → RGB: `(max − c) · (1 − k/max)`, truncated.
fn cmyk_to_rgb(samples: &[u16], sixteen: bool) -> Vec<u16> {
    samples
        .chunks_exact(4)
        .flat_map(|p| {
            let k = if sixteen {
                1. - f32::from(p[3]) / 65535.
            } else {
                1. - f32::from(p[3]) / 255.
            };
            let max = if sixteen { 65535. } else { 255. };
            [0, 1, 2].map(|i| {
                let v = (max - f32::from(p[i])) * k;
                if sixteen {
                    v as u16
                } else {
                    u16::from(v as u8)
                }
            })
        })
        .collect()
}
