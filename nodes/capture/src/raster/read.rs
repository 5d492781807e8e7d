//! A raster file opened bounded, its format told by its first bytes (as image's
//! `with_guessed_format` did, never by the extension), and decoded by that format's file.

use std::io::{BufRead, BufReader, Cursor, Read, Seek, SeekFrom};
use std::path::Path;

use specgraph_types::files::{open_limited, LimitedFile, ReadError};

use super::codes::{Codes, MAX_FILE_BYTES};
use super::error::{RasterError, RasterReason};
use super::{jpeg, png, tiff};

/// The file at `path` as a buffered reader of at most [`MAX_FILE_BYTES`], if it is a regular
/// file: a FIFO or a device given as a bracket is refused at once, not read forever.
pub(super) fn open_bounded(path: &Path) -> Result<BufReader<LimitedFile>, RasterReason> {
    match open_limited(path, MAX_FILE_BYTES) {
        Ok(f) => Ok(BufReader::new(f)),
        Err(ReadError::Io { source, .. }) => Err(RasterReason::Open(source)),
        Err(e) => Err(RasterReason::Refused(e.reason())),
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Png,
    Jpeg,
    Tiff,
}

/// The format whose signature starts `head`.
fn sniff(head: &[u8]) -> Option<Format> {
    const SIGNATURES: &[(&[u8], Format)] = &[
        (b"\x89PNG\r\n\x1a\n", Format::Png),
        (b"\xff\xd8\xff", Format::Jpeg),
        (b"II*\0", Format::Tiff),
        (b"MM\0*", Format::Tiff),
        // BigTIFF.
        (b"II+\0", Format::Tiff),
        (b"MM\0+", Format::Tiff),
    ];
    SIGNATURES
        .iter()
        .find(|(magic, _)| head.starts_with(magic))
        .map(|&(_, f)| f)
}

/// Decode a PNG, JPEG or TIFF stream into code values.
fn decode_stream<R: BufRead + Seek>(mut stream: R) -> Result<Codes, RasterReason> {
    let mut head = Vec::with_capacity(16);
    (&mut stream)
        .take(16)
        .read_to_end(&mut head)
        .map_err(RasterReason::Read)?;
    stream
        .seek(SeekFrom::Start(0))
        .map_err(RasterReason::Read)?;
    let codes = match sniff(&head).ok_or(RasterReason::UnknownFormat)? {
        Format::Png => png::decode(&mut stream)?,
        Format::Jpeg => jpeg::decode(&mut stream)?,
        Format::Tiff => tiff::decode(&mut stream)?,
    };
    // Every decoder sized its buffer from the header; a codec that filled a different one is
    // a decoding failure, never a short or long image downstream.
    if codes.data.len() != codes.width * codes.height * codes.channels {
        return Err(RasterReason::WrongLength {
            samples: codes.data.len(),
            width: codes.width,
            height: codes.height,
            channels: codes.channels,
        });
    }
    Ok(codes)
}

/// Decode a PNG, JPEG or TIFF file into code values. Errors name the file.
pub fn read_codes(path: &Path) -> Result<Codes, RasterError> {
    let fail = |reason| RasterError {
        path: path.to_path_buf(),
        reason,
    };
    let mut file = open_bounded(path).map_err(fail)?;
    decode_stream(&mut file).map_err(|reason| {
        // A codec reports the limit's refusal as its own I/O error; the limit is the reason.
        if file.get_ref().exceeded() {
            fail(RasterReason::Refused(file.get_ref().too_large().reason()))
        } else {
            fail(reason)
        }
    })
}

/// Decode the bytes of a PNG, JPEG or TIFF read from `path` (already bounded by the caller).
pub fn decode_bytes(path: &Path, bytes: &[u8]) -> Result<Codes, RasterError> {
    decode_stream(Cursor::new(bytes)).map_err(|reason| RasterError {
        path: path.to_path_buf(),
        reason,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn a_header_larger_than_the_limits_is_refused_before_the_pixels_are_allocated() {
        // An 8×8 JPEG whose frame header (SOF0) is rewritten to 65535×65535: 12.9 GB of RGB,
        // more than MAX_ALLOC, so the decoder must stop at the header.
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90)
            .encode_image(&image::RgbImage::new(8, 8))
            .unwrap();
        let sof = jpeg.windows(2).position(|m| m == [0xFF, 0xC0]).unwrap();
        // Marker, length (2), precision (1), then height and width.
        jpeg[sof + 5..sof + 9].copy_from_slice(&[0xFF, 0xFF, 0xFF, 0xFF]);
        let tmp = tempfile::tempdir().unwrap();
        let huge = tmp.path().join("huge.jpg");
        std::fs::write(&huge, &jpeg).unwrap();
        let e = read_codes(&huge).unwrap_err();
        assert!(
            matches!(e.reason, RasterReason::TooMuchMemory { bytes, .. } if bytes == 65535 * 65535 * 3),
            "{e}"
        );
        assert!(e.to_string().contains("huge.jpg"), "{e}");
    }
}
