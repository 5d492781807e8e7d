//! Reading integer-coded image files (8/16-bit PNG, JPEG, TIFF) as camera code values, with the
//! size checked from the header before the pixels are allocated, and their EXIF exposure time.

use std::io::BufReader;
use std::path::{Path, PathBuf};

use specgraph_types::files::{open_limited, LimitedFile, ReadError};

/// A file that could not be read as camera codes: its path and why.
#[derive(Debug, thiserror::Error)]
#[error("{}: {reason}", path.display())]
pub struct RasterError {
    pub path: PathBuf,
    pub reason: RasterReason,
}

/// Why a file could not be read as camera codes.
#[derive(Debug, thiserror::Error)]
pub enum RasterReason {
    #[error("cannot open: {0}")]
    Open(std::io::Error),
    /// Not a regular file (a FIFO, a device, a folder) or larger than [`MAX_FILE_BYTES`]
    /// (`specgraph_types::files`): the reason without the path.
    #[error("cannot read: {0}")]
    Refused(String),
    #[error("cannot read: {0}")]
    Read(std::io::Error),
    #[error("not a PNG, JPEG or TIFF image (unrecognised content)")]
    UnknownFormat,
    #[error("cannot decode: {0}")]
    Decode(image::ImageError),
    /// The pixel type the file decodes to (float or otherwise not 8/16-bit integers).
    #[error("{0} pixels are not integer camera codes (8/16-bit expected)")]
    NotCodes(String),
}

/// Largest width or height of an input raster.
pub const MAX_SIDE: u32 = 1 << 16;
/// Largest decoder allocation for one input raster.
pub const MAX_ALLOC: u64 = 2 << 30;
/// Largest input raster file read (an uncompressed 16-bit TIFF at the allocation limit).
pub const MAX_FILE_BYTES: u64 = MAX_ALLOC;

/// The file at `path` as a buffered reader of at most [`MAX_FILE_BYTES`], if it is a regular
/// file: a FIFO or a device given as a bracket is refused at once, not read forever.
fn open_bounded(path: &Path) -> Result<BufReader<LimitedFile>, RasterReason> {
    match open_limited(path, MAX_FILE_BYTES) {
        Ok(f) => Ok(BufReader::new(f)),
        Err(ReadError::Io { source, .. }) => Err(RasterReason::Open(source)),
        Err(e) => Err(RasterReason::Refused(e.reason())),
    }
}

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
}

/// Decode a PNG, JPEG or TIFF into code values. Errors name the file.
pub fn read_codes(path: &Path) -> Result<Codes, RasterError> {
    use image::DynamicImage as D;
    let fail = |reason| RasterError {
        path: path.to_path_buf(),
        reason,
    };
    let file = open_bounded(path).map_err(fail)?;
    let reader = image::ImageReader::new(file)
        .with_guessed_format()
        .map_err(|e| fail(RasterReason::Read(e)))?;
    if reader.format().is_none() {
        return Err(fail(RasterReason::UnknownFormat));
    }
    let mut reader = reader;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_SIDE);
    limits.max_image_height = Some(MAX_SIDE);
    limits.max_alloc = Some(MAX_ALLOC);
    reader.limits(limits);
    let img = reader.decode().map_err(|e| match e {
        image::ImageError::IoError(io) if io.kind() == std::io::ErrorKind::FileTooLarge => {
            fail(RasterReason::Refused(io.to_string()))
        }
        e => fail(RasterReason::Decode(e)),
    })?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    let (channels, bit_depth, data): (usize, u32, Vec<u16>) = match img {
        D::ImageLuma8(b) => (1, 8, b.into_raw().into_iter().map(u16::from).collect()),
        D::ImageLumaA8(b) => (
            1,
            8,
            b.into_raw()
                .chunks_exact(2)
                .map(|p| u16::from(p[0]))
                .collect(),
        ),
        D::ImageRgb8(b) => (3, 8, b.into_raw().into_iter().map(u16::from).collect()),
        D::ImageRgba8(b) => (
            3,
            8,
            b.into_raw()
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]].map(u16::from))
                .collect(),
        ),
        D::ImageLuma16(b) => (1, 16, b.into_raw()),
        D::ImageLumaA16(b) => (1, 16, b.into_raw().chunks_exact(2).map(|p| p[0]).collect()),
        D::ImageRgb16(b) => (3, 16, b.into_raw()),
        D::ImageRgba16(b) => (
            3,
            16,
            b.into_raw()
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect(),
        ),
        other => return Err(fail(RasterReason::NotCodes(format!("{:?}", other.color())))),
    };
    Ok(Codes {
        width: w,
        height: h,
        channels,
        bit_depth,
        data,
    })
}

/// The EXIF `ExposureTime` of a file in seconds, if it has one.
pub fn exif_exposure_time(path: &Path) -> Option<f64> {
    let mut buf = open_bounded(path).ok()?;
    let exif = exif::Reader::new().read_from_container(&mut buf).ok()?;
    let field = exif.get_field(exif::Tag::ExposureTime, exif::In::PRIMARY)?;
    match &field.value {
        exif::Value::Rational(v) if !v.is_empty() && v[0].denom != 0 => {
            let t = v[0].to_f64();
            (t > 0.0 && t.is_finite()).then_some(t)
        }
        _ => None,
    }
}

/// Whether a loader applies the file's EXIF/TIFF `Orientation` tag.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
pub enum Orientation {
    /// Turn the pixels the way the tag says, as OpenCV's `imread`, browsers and viewers do.
    #[default]
    Apply,
    /// The pixels as stored (before issue 14).
    Ignore,
}

/// The EXIF `Orientation` of a file (1–8), if it has a valid one.
pub fn exif_orientation(path: &Path) -> Option<u16> {
    let mut buf = open_bounded(path).ok()?;
    let exif = exif::Reader::new().read_from_container(&mut buf).ok()?;
    let field = exif.get_field(exif::Tag::Orientation, exif::In::PRIMARY)?;
    let v = field.value.get_uint(0)?;
    (1..=8).contains(&v).then_some(v as u16)
}

/// The codes as displayed under EXIF orientation `tag` (TIFF 6.0 / EXIF 2.3 §4.6.4: the tag
/// says where the stored 0th row and 0th column go). 1 (or an unknown value) is unchanged;
/// 5–8 swap width and height.
pub fn orient(codes: Codes, tag: u16) -> Codes {
    if !(2..=8).contains(&tag) {
        return codes;
    }
    let (w, h, ch) = (codes.width, codes.height, codes.channels);
    let (ow, oh) = if tag >= 5 { (h, w) } else { (w, h) };
    let mut data = vec![0u16; codes.data.len()];
    for y in 0..oh {
        for x in 0..ow {
            // The stored pixel shown at display position (x, y).
            let (sx, sy) = match tag {
                2 => (w - 1 - x, y),         // mirrored left–right
                3 => (w - 1 - x, h - 1 - y), // turned 180°
                4 => (x, h - 1 - y),         // mirrored top–bottom
                5 => (y, x),                 // transposed
                6 => (y, h - 1 - x),         // turned 90° clockwise to view
                7 => (w - 1 - y, h - 1 - x), // transverse
                _ => (w - 1 - y, x),         // 8: turned 90° anticlockwise to view
            };
            let (d, s) = ((y * ow + x) * ch, (sy * w + sx) * ch);
            data[d..d + ch].copy_from_slice(&codes.data[s..s + ch]);
        }
    }
    Codes {
        width: ow,
        height: oh,
        data,
        ..codes
    }
}

/// [`read_codes`], turned per `orientation`; also returns the tag applied (1 when none).
pub fn read_codes_oriented(
    path: &Path,
    orientation: Orientation,
) -> Result<(Codes, u16), RasterError> {
    let codes = read_codes(path)?;
    let tag = match orientation {
        Orientation::Apply => exif_orientation(path).unwrap_or(1),
        Orientation::Ignore => 1,
    };
    Ok((orient(codes, tag), tag))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_orientation_puts_the_stored_corner_where_exif_says() {
        // A 2×1 grey raster [a, b]; EXIF 2.3 §4.6.4: 2 mirrors (b, a), 3 turns 180° (b, a),
        // 4 flips rows (a, b), 6 turns clockwise (1×2: a over b), 8 anticlockwise (b over a).
        let codes = Codes {
            width: 2,
            height: 1,
            channels: 1,
            bit_depth: 8,
            data: vec![10, 20],
        };
        let o = |tag| {
            let c = orient(codes.clone(), tag);
            ((c.width, c.height), c.data)
        };
        assert_eq!(o(1), ((2, 1), vec![10, 20]));
        assert_eq!(o(2), ((2, 1), vec![20, 10]));
        assert_eq!(o(3), ((2, 1), vec![20, 10]));
        assert_eq!(o(4), ((2, 1), vec![10, 20]));
        assert_eq!(o(6), ((1, 2), vec![10, 20]));
        assert_eq!(o(8), ((1, 2), vec![20, 10]));
        assert_eq!(o(9), ((2, 1), vec![10, 20]));
        assert_eq!(codes.max_code(), 255);
    }

    #[test]
    fn unreadable_files_name_the_file_and_the_reason() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        let junk = dir.join("junk.bin");
        std::fs::write(&junk, b"not an image at all").unwrap();
        let e = read_codes(&junk).unwrap_err().to_string();
        assert!(e.contains("junk.bin") && e.contains("unrecognised"), "{e}");
        let e = read_codes(&dir.join("absent.png")).unwrap_err().to_string();
        assert!(e.contains("absent.png") && e.contains("cannot open"), "{e}");
    }
}
