//! The EXR sink's file side: the format is `specgraph_formats::exr` (bytes in, bytes out); this
//! file reads and writes files for the nodes, with `NodeError`s naming the file.

use std::path::Path;

use specgraph_core::{FileRecord, Image, NodeError};
pub use specgraph_formats::exr::*;

/// Write an image to `path` atomically (temporary file + rename).
pub fn write(
    path: &Path,
    image: &Image,
    compression: ExrCompression,
) -> Result<FileRecord, NodeError> {
    let bytes = encode(image, compression).map_err(|e| NodeError::file(path, e))?;
    super::write_atomic(path, &bytes)
}

/// Write an image with `layers` beside it (`specgraph_formats::exr::encode_with_layers`)
/// atomically.
pub fn write_with_layers(
    path: &Path,
    image: &Image,
    layers: &[AuxLayer<'_>],
    compression: ExrCompression,
) -> Result<FileRecord, NodeError> {
    let bytes =
        encode_with_layers(image, layers, compression).map_err(|e| NodeError::file(path, e))?;
    super::write_atomic(path, &bytes)
}

/// Read an OpenEXR file (`specgraph_formats::exr::read`), its error as `NodeError::File`.
pub fn read(path: &Path) -> Result<Image, NodeError> {
    specgraph_formats::exr::read(path).map_err(|e| NodeError::file(e.path, e.message))
}
