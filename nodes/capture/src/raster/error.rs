//! Why a file could not be read as camera codes.

use std::path::PathBuf;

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
    /// Not a regular file (a FIFO, a device, a folder) or larger than
    /// [`MAX_FILE_BYTES`](super::MAX_FILE_BYTES) (`specgraph_types::files`): the reason
    /// without the path.
    #[error("cannot read: {0}")]
    Refused(String),
    #[error("cannot read: {0}")]
    Read(std::io::Error),
    #[error("not a PNG, JPEG or TIFF image (unrecognised content)")]
    UnknownFormat,
    #[error("cannot decode: {0}")]
    Decode(DecodeError),
    /// The header says more than `max_side` ([`MAX_SIDE`](super::MAX_SIDE)) pixels on a side.
    #[error("a {width}×{height} image is larger than {max_side} pixels on a side")]
    TooLarge {
        width: u32,
        height: u32,
        max_side: u32,
    },
    /// The pixels would need more than `max` ([`MAX_ALLOC`](super::MAX_ALLOC)) bytes.
    #[error("its pixels need {bytes} bytes, more than the {max} allowed")]
    TooMuchMemory { bytes: u64, max: u64 },
    /// A codec filled a buffer of another size than the header's (a codec bug or a file it
    /// misread), caught before the codes are used.
    #[error("decoded {samples} samples for a {width}×{height} image of {channels} channels")]
    WrongLength {
        samples: usize,
        width: usize,
        height: usize,
        channels: usize,
    },
    /// The pixel type the file decodes to (float or otherwise not 8/16-bit integers).
    #[error("{0} pixels are not integer camera codes (8/16-bit expected)")]
    NotCodes(String),
}

/// What a codec said about a file's content.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    #[error("PNG: {0}")]
    Png(::png::DecodingError),
    #[error("JPEG: {0}")]
    Jpeg(zune_jpeg::errors::DecodeErrors),
    #[error("TIFF: {0}")]
    Tiff(::tiff::TiffError),
    /// A layout the format allows but camera codes are not read from (palette PNG at low
    /// depth, YCbCr or planar CMYK TIFF, …).
    #[error("{format}: {what} is not supported")]
    Unsupported { format: &'static str, what: String },
}

impl From<DecodeError> for RasterReason {
    fn from(e: DecodeError) -> Self {
        RasterReason::Decode(e)
    }
}
