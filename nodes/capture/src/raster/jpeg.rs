//! JPEG → codes, as image 0.25's `JpegDecoder` drove zune-jpeg: not strict, grey and RGB(A)
//! files out in their own colour space, every other one (YCbCr, CMYK, YCCK) converted to RGB
//! by zune-jpeg. The EXIF orientation is not applied here ([`super::orient`]).

use std::io::Read;

use zune_jpeg::zune_core::bytestream::ZCursor;
use zune_jpeg::zune_core::colorspace::ColorSpace;
use zune_jpeg::zune_core::options::DecoderOptions;

use super::codes::{check_size, Codes, MAX_SIDE};
use super::error::{DecodeError, RasterReason};
use super::png::drop_alpha;

pub(super) fn decode<R: Read>(mut stream: R) -> Result<Codes, RasterReason> {
    // zune-jpeg decodes from memory (image read the whole file first too); the stream is
    // bounded by the caller.
    let mut input = Vec::new();
    stream.read_to_end(&mut input).map_err(RasterReason::Read)?;
    let jpeg_error = |e| RasterReason::Decode(DecodeError::Jpeg(e));
    let options = DecoderOptions::default()
        .set_strict_mode(false)
        .set_max_width(MAX_SIDE as usize)
        .set_max_height(MAX_SIDE as usize);
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(&input), options);
    decoder.decode_headers().map_err(jpeg_error)?;
    let (width, height) = decoder
        .dimensions()
        .ok_or_else(|| DecodeError::Unsupported {
            format: "JPEG",
            what: "a file without a frame header".into(),
        })?;
    let input_space = decoder.input_colorspace().unwrap_or(ColorSpace::RGB);
    let out_space = match input_space {
        ColorSpace::RGB | ColorSpace::RGBA | ColorSpace::Luma | ColorSpace::LumaA => input_space,
        _ => ColorSpace::RGB,
    };
    let stored = out_space.num_components();
    check_size(width as u32, height as u32, stored as u64)?;
    // A fresh decoder told its output space up front, as image's `read_image` made one.
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(
        ZCursor::new(&input),
        options.jpeg_set_out_colorspace(out_space),
    );
    let mut buf = vec![0u8; width * height * stored];
    decoder.decode_into(&mut buf).map_err(jpeg_error)?;
    let channels = match out_space {
        ColorSpace::Luma | ColorSpace::LumaA => 1,
        _ => 3,
    };
    Ok(Codes {
        width,
        height,
        channels,
        bit_depth: 8,
        data: drop_alpha(buf.into_iter().map(u16::from).collect(), stored, channels),
    })
}
