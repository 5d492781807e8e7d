//! The errors of the capture maths. Messages name what is wrong; one about a given exposure
//! carries its index in the stack, and the caller, who knows the file, names it.

/// What went wrong in a merge, a response solve or a white scale.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Error {
    #[error("the exposure stack is empty")]
    EmptyStack,
    #[error("an HDR merge needs at least 2 exposures")]
    TooFewExposures,
    /// Exposure `index` differs from the first in size, channels or bit depth, or its codes
    /// are not `width × height × channels`.
    #[error("does not match the first exposure's size, channels or bit depth")]
    Mismatch { index: usize },
    /// Exposure `index` has a time that is not a positive finite number of seconds.
    #[error("exposure time {time} is not positive")]
    BadTime { index: usize, time: f64 },
    #[error("{shifts} shifts for {exposures} exposures")]
    ShiftCount { shifts: usize, exposures: usize },
    #[error("Recover needs lambda ≥ 0 and samples ≥ 2")]
    BadRecover,
    #[error("Gamma must be positive, got {0}")]
    BadGamma(f64),
    /// A response given as a table does not have one curve per channel, each with a value
    /// per code.
    #[error("the response has {curves} curve(s) of {codes} code(s); {channels} channel(s) of {expected} codes expected")]
    BadCurves {
        curves: usize,
        codes: usize,
        channels: usize,
        expected: usize,
    },
    #[error("too few usable pixels to recover the response (the stack is flat or clipped)")]
    TooFewSamples,
    #[error("cannot solve for the response: {0}")]
    Solve(String),
    #[error("the recovered response is not finite")]
    NotFinite,
    #[error("white: Scale must be positive, got {0}")]
    WhiteScale(f64),
    #[error("white: Auto percentile must be in 0..=100, got {0}")]
    WhitePercentile(f64),
    #[error("white: reflectance must be positive, got {0}")]
    WhiteReflectance(f64),
    #[error("white: the Patch is empty (width and height must be ≥ 1)")]
    WhiteEmptyPatch,
    #[error("white: Auto on an empty image")]
    WhiteEmptyImage,
    #[error("white: the {percentile}th percentile of the merged image is {value}; it cannot set the scale")]
    WhiteDarkPercentile { percentile: f64, value: f64 },
    #[error("white: Patch x {x}..{x1}, y {y}..{y1} is outside the {width}×{height} image")]
    WhiteOutside {
        x: usize,
        x1: usize,
        y: usize,
        y1: usize,
        width: usize,
        height: usize,
    },
    #[error("white: the Patch at x {x}, y {y} is black ({brightest}); it cannot set the scale")]
    WhiteBlackPatch { x: usize, y: usize, brightest: f64 },
}

impl Error {
    /// The exposure (index in the stack) the error is about, if one.
    pub fn exposure(&self) -> Option<usize> {
        match self {
            Error::Mismatch { index } | Error::BadTime { index, .. } => Some(*index),
            _ => None,
        }
    }
}
