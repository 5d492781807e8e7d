//! Where specgraph-core's values meet specgraph-capture's plain inputs: an `ExposureStack` as
//! borrowed [`Frame`]s, codes moved back into `Exposure`s, and the maths' errors as
//! `NodeError`s naming the file they are about.

use specgraph_capture::align::shift_codes;
use specgraph_capture::raster::RasterError;
use specgraph_capture::{Error, Frame};
use specgraph_core::{Exposure, ExposureStack, NodeError};

/// One exposure as the maths takes it (its codes borrowed).
pub fn frame(e: &Exposure) -> Frame<'_> {
    Frame {
        time: e.time,
        width: e.width,
        height: e.height,
        channels: e.channels,
        bit_depth: e.bit_depth,
        codes: &e.data,
    }
}

/// The stack as the maths takes it.
pub fn frames(stack: &ExposureStack) -> Vec<Frame<'_>> {
    stack.exposures.iter().map(frame).collect()
}

/// `e` moved by (dx, dy): pixel (x − dx, y − dy) lands on (x, y); pixels from outside are 0
/// (`specgraph_capture::align::shift_codes`).
pub fn shift_exposure(e: &Exposure, s: (i64, i64)) -> Exposure {
    Exposure {
        data: shift_codes(&frame(e), s).into_owned(),
        ..e.clone()
    }
}

/// The stack with every exposure moved by its shift.
pub fn apply_shifts(stack: &ExposureStack, shifts: &[(i64, i64)]) -> ExposureStack {
    ExposureStack {
        exposures: stack
            .exposures
            .iter()
            .zip(shifts)
            .map(|(e, &s)| shift_exposure(e, s))
            .collect(),
        camera: stack.camera.clone(),
    }
}

/// A maths error on `stack`: about one exposure, an error naming its file; else invalid input.
pub fn stack_error(stack: &ExposureStack, e: Error) -> NodeError {
    match e.exposure().and_then(|j| stack.exposures.get(j)) {
        Some(x) => NodeError::file(&x.path, e),
        None => NodeError::Invalid(e.to_string()),
    }
}

/// A file that could not be read as codes, as the node error naming it.
pub fn raster_error(e: RasterError) -> NodeError {
    NodeError::file(e.path, e.reason)
}
