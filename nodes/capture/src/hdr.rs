//! The whole merge of a bracket once its shifts are known: move each exposure's codes by the
//! whole-pixel part of its shift, make the response's curves on the moved stack, merge with
//! the sub-pixel remainders interpolated. Measuring the shifts is [`crate::align::measure`];
//! the exposure scale after it, [`crate::white`].

use std::borrow::Cow;

use crate::align::{shift_codes, split_shift};
use crate::curves::{curves, Model};
use crate::frame::{check_stack, reframe};
use crate::merge::{merge, Ghosts, MergeStats};
use crate::weights::Weights;
use crate::{Error, Frame};

/// A merged bracket.
#[derive(Clone, Debug, PartialEq)]
pub struct Merged {
    /// Interleaved linear radiance, `height × width × channels`, in the response's relative
    /// units.
    pub data: Vec<f32>,
    /// The response used: g = ln(relative exposure) per channel and code 0..=max.
    pub g: Vec<Vec<f64>>,
    pub stats: MergeStats,
    /// The whole-pixel part of each exposure's shift, as applied to its codes.
    pub shifts: Vec<(i64, i64)>,
}

/// Merge `frames` moved by `totals` (dx, dy per exposure, in stack order; a shift (dx, dy)
/// moves pixel (x − dx, y − dy) onto (x, y)): whole pixels move the codes
/// ([`shift_codes`]), the remainders are interpolated by the merge; the response from `model`
/// on the moved stack; `weights` and `ghosts` as [`merge`] takes them.
pub fn merge_shifted(
    frames: &[Frame<'_>],
    totals: &[(f64, f64)],
    model: Model,
    weights: Weights,
    ghosts: Ghosts,
) -> Result<Merged, Error> {
    check_stack(frames)?;
    if totals.len() != frames.len() {
        return Err(Error::ShiftCount {
            shifts: totals.len(),
            exposures: frames.len(),
        });
    }
    let split: Vec<_> = totals.iter().map(|&t| split_shift(t)).collect();
    let shifts: Vec<(i64, i64)> = split.iter().map(|s| s.0).collect();
    let fractions: Vec<(f64, f64)> = split.iter().map(|s| s.1).collect();
    let codes: Vec<Cow<'_, [u16]>> = frames
        .iter()
        .zip(&shifts)
        .map(|(f, &s)| shift_codes(f, s))
        .collect();
    let moved = reframe(frames, &codes);
    let g = curves(&moved, model, weights)?;
    let (data, stats) = merge(&moved, &fractions, &g, weights, ghosts.tolerance());
    Ok(Merged {
        data,
        g,
        stats,
        shifts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_whole_pixel_shift_moves_the_merge_and_a_wrong_count_is_an_error() {
        // A 4×1 grey bracket of a linear camera, the second exposure one pixel to the left of
        // the first: shifted back by (1, 0) its codes line up, so pixel 1..4 merge E exactly
        // as the first alone would see them (analytic: code z at t is E = z/255/t).
        let (a, b) = ([20u16, 40, 60, 80], [80u16, 120, 160, 0]);
        let f = |codes, time| Frame {
            time,
            width: 4,
            height: 1,
            channels: 1,
            bit_depth: 8,
            codes,
        };
        let frames = [f(&a[..], 1.0), f(&b[..], 2.0)];
        let m = merge_shifted(
            &frames,
            &[(0.0, 0.0), (1.0, 0.0)],
            Model::Power(1.0),
            Weights::Snr,
            Ghosts::Off,
        )
        .unwrap();
        assert_eq!(m.shifts, vec![(0, 0), (1, 0)]);
        for (x, (&z, &v)) in a.iter().zip(&m.data).enumerate().skip(1) {
            let e = f64::from(z) / 255.0;
            assert!((f64::from(v) - e).abs() < 1e-6 * e, "pixel {x}");
        }
        let e = merge_shifted(
            &frames,
            &[(0.0, 0.0)],
            Model::Power(1.0),
            Weights::Snr,
            Ghosts::Off,
        );
        assert_eq!(
            e,
            Err(Error::ShiftCount {
                shifts: 1,
                exposures: 2
            })
        );
    }
}
