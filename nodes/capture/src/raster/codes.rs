//! Decoded code values and the size limits checked before a decoder allocates them.

use super::error::RasterReason;

/// Largest width or height of an input raster.
pub const MAX_SIDE: u32 = 1 << 16;
/// Largest decoder allocation for one input raster.
pub const MAX_ALLOC: u64 = 2 << 30;
/// Largest input raster file read (an uncompressed 16-bit TIFF at the allocation limit).
pub const MAX_FILE_BYTES: u64 = MAX_ALLOC;

/// Code values of one file: interleaved `height × width × channels`, alpha dropped.
#[derive(Clone, Debug, PartialEq)]
pub struct Codes {
    pub width: usize,
    pub height: usize,
    /// 1 (grey) or 3 (RGB).
    pub channels: usize,
    /// 8 or 16.
    pub bit_depth: u32,
    pub data: Vec<u16>,
}

impl Codes {
    pub fn max_code(&self) -> u16 {
        if self.bit_depth == 8 {
            255
        } else {
            u16::MAX
        }
    }

    /// Interleaved 8-bit RGB, as image 0.25's `to_rgb8` made it (the contact sheet's tiles):
    /// RGB codes are scaled by rounding (`(c + 128) / 257` from 16 bits), grey goes through
    /// `f32` as image's luma-to-RGB cast does (`round(c / max · 255)`).
    pub fn to_rgb8(&self) -> Vec<u8> {
        let sixteen = self.bit_depth == 16;
        if self.channels == 3 {
            return self
                .data
                .iter()
                .map(|&c| {
                    if sixteen {
                        ((u32::from(c) + 128) / 257) as u8
                    } else {
                        c as u8
                    }
                })
                .collect();
        }
        let scale = 1.0 / f32::from(self.max_code());
        self.data
            .iter()
            .flat_map(|&c| [((f32::from(c) * scale) * 255.0).round() as u8; 3])
            .collect()
    }
}

/// The header's size against [`MAX_SIDE`] and the pixel buffer of `bytes_per_pixel` against
/// [`MAX_ALLOC`], before anything that size is allocated.
pub(super) fn check_size(
    width: u32,
    height: u32,
    bytes_per_pixel: u64,
) -> Result<(), RasterReason> {
    if width > MAX_SIDE || height > MAX_SIDE {
        return Err(RasterReason::TooLarge {
            width,
            height,
            max_side: MAX_SIDE,
        });
    }
    let bytes = u64::from(width) * u64::from(height) * bytes_per_pixel;
    if bytes > MAX_ALLOC {
        return Err(RasterReason::TooMuchMemory {
            bytes,
            max: MAX_ALLOC,
        });
    }
    Ok(())
}
