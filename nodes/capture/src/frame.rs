//! One exposure of a bracket as the maths sees it: its codes and its time, borrowed from
//! whoever holds the pixels (the nodes' `ExposureStack`), so handing a stack to the maths
//! copies nothing.

use std::borrow::Cow;

use crate::Error;

/// One exposure: interleaved `height × width × channels` integer codes and a time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame<'a> {
    /// Exposure time in seconds.
    pub time: f64,
    pub width: usize,
    pub height: usize,
    /// 1 (grey) or 3 (RGB).
    pub channels: usize,
    /// 8 or 16.
    pub bit_depth: u32,
    pub codes: &'a [u16],
}

impl Frame<'_> {
    /// The largest code of the bit depth (255 or 65535).
    pub fn max_code(&self) -> u32 {
        if self.bit_depth == 8 {
            255
        } else {
            65535
        }
    }

    /// The same exposure with other codes (of the same size).
    pub fn with_codes<'b>(&self, codes: &'b [u16]) -> Frame<'b> {
        Frame {
            time: self.time,
            width: self.width,
            height: self.height,
            channels: self.channels,
            bit_depth: self.bit_depth,
            codes,
        }
    }
}

/// Frames over owned or borrowed codes (`codes[j]` for `frames[j]`).
pub fn reframe<'a>(frames: &[Frame<'_>], codes: &'a [Cow<'_, [u16]>]) -> Vec<Frame<'a>> {
    frames
        .iter()
        .zip(codes)
        .map(|(f, c)| f.with_codes(c))
        .collect()
}

/// A stack the merge can use: at least 2 exposures, all of the first one's size, channel
/// count and bit depth, with `width × height × channels` codes and a positive finite time.
pub fn check_stack(frames: &[Frame<'_>]) -> Result<(), Error> {
    let first = frames.first().ok_or(Error::EmptyStack)?;
    if frames.len() < 2 {
        return Err(Error::TooFewExposures);
    }
    let shape = (first.width, first.height, first.channels, first.bit_depth);
    for (index, f) in frames.iter().enumerate() {
        if (f.width, f.height, f.channels, f.bit_depth) != shape
            || f.codes.len() != f.width * f.height * f.channels
        {
            return Err(Error::Mismatch { index });
        }
        if !(f.time > 0.0 && f.time.is_finite()) {
            return Err(Error::BadTime {
                index,
                time: f.time,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(codes: &[u16], w: usize, time: f64) -> Frame<'_> {
        Frame {
            time,
            width: w,
            height: 1,
            channels: 1,
            bit_depth: 8,
            codes,
        }
    }

    #[test]
    fn a_stack_is_checked_exposure_by_exposure() {
        // Each rule of `check_stack`, broken once; the index names the exposure.
        let (a, b) = ([1u16, 2], [3u16]);
        assert_eq!(check_stack(&[]), Err(Error::EmptyStack));
        assert_eq!(
            check_stack(&[frame(&a, 2, 1.0)]),
            Err(Error::TooFewExposures)
        );
        let bad_size = [frame(&a, 2, 1.0), frame(&b, 1, 2.0)];
        assert_eq!(check_stack(&bad_size), Err(Error::Mismatch { index: 1 }));
        let short = [frame(&a, 2, 1.0), frame(&b, 2, 2.0)];
        assert_eq!(check_stack(&short), Err(Error::Mismatch { index: 1 }));
        let bad_time = [frame(&a, 2, 1.0), frame(&a, 2, 0.0)];
        assert_eq!(
            check_stack(&bad_time),
            Err(Error::BadTime {
                index: 1,
                time: 0.0
            })
        );
        assert_eq!(check_stack(&[frame(&a, 2, 1.0), frame(&a, 2, 2.0)]), Ok(()));
    }
}
