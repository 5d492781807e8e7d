//! Aligning handheld brackets and finding ghosts, for `hdr_merge`.
//!
//! Alignment is Ward's median threshold bitmaps (Ward 2003, "Fast, Robust Image Registration for
//! Compositing High Dynamic Range Photographs from Hand-Held Exposures"), as OpenCV's `AlignMTB`
//! does it: each exposure's grey image is thresholded at its own median, which is (nearly)
//! invariant to the exposure time and the camera's response, so two exposures of one scene give
//! the same bitmap up to the shift between them. Pixels within `exclude` codes of the median are
//! left out (noise flips them). On an image pyramid of `max_bits` levels (2×2 box averages, the
//! coarsest at least 8 px on its short side), the shift is doubled going down a level and refined
//! by the best of the 9 neighbouring offsets, the cost being the fraction of differing bits among
//! those in both exclusion masks: shifts up to ±(2^max_bits − 1) pixels. The reference is the middle exposure (as OpenCV's pivot). Translation only, to a whole
//! pixel: the codes are moved, never resampled, so an aligned frame's codes are its own.
//!
//! Pixels shifted in from outside a frame get code 0, whose merge weight is 0: the merge there
//! uses the exposures that saw the pixel. A tripod series measures zero shift and is unchanged.
//!
//! Optionally (`align: Mtb(.., subpixel: true)`) each whole-pixel shift is refined to a fraction
//! of a pixel ([`subpixel_shifts`]): the mean squared difference of the full-resolution grey
//! images, the moving frame's grey mapped onto the reference's by a least-squares look-up table
//! (exposure and tone curve differ), on a fixed set of mid-tone pixels, is evaluated at the
//! neighbouring whole-pixel offsets and the vertex of a parabola per axis gives the fraction
//! (the classic parabolic sub-pixel peak fit of block matching). The codes are still moved by
//! the nearest whole pixel; `hdr_merge` interpolates the remainder bilinearly in its weighted
//! sums. Handheld frames are rarely a whole number of pixels apart: on canon_550d the
//! remainders reach 0.45 px, and the edges and foliage they blur dominate the leave-one-out
//! error.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use crate::Frame;

/// Alignment of handheld brackets before the merge.
///
/// On by default (OpenCV's AlignMTB settings), as in the HDR merges of photo tools: a tripod
/// series measures zero shift and is unchanged. Frames no shift can be trusted for (the
/// nearly black shortest exposure of a bracket, whose plain MTB shift is spurious) are kept in
/// place, with a warning.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Align {
    /// The exposures are used as they are (a tripod, or aligned elsewhere).
    None,
    /// Ward's median threshold bitmaps, as OpenCV's AlignMTB: `max_bits` pyramid levels (shifts
    /// up to ±(2^max_bits − 1) px), pixels within `exclude` codes of the median left out.
    Mtb {
        max_bits: u32,
        exclude: u8,
        /// Refine each whole-pixel shift to a fraction of a pixel ([`subpixel_shifts`]) and
        /// interpolate the merge bilinearly there.
        #[serde(default)]
        subpixel: bool,
    },
}

impl Default for Align {
    fn default() -> Self {
        Align::OPENCV_DEFAULTS
    }
}

impl Align {
    /// OpenCV AlignMTB's defaults.
    pub const OPENCV_DEFAULTS: Align = Align::Mtb {
        max_bits: 6,
        exclude: 4,
        subpixel: false,
    };
}

/// The shifts [`measure`] found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Measured {
    /// The shift (dx, dy) of each exposure (in stack order) onto the reference, whole pixels
    /// unless `subpixel`; (0, 0) for the frames left in place.
    pub totals: Vec<(f64, f64)>,
    /// Exposures left in place: no shift could be trusted ([`mtb_shifts`]'s `None`).
    pub unaligned: Vec<usize>,
}

/// The shifts `align` measures on the stack: none for `Align::None`, else [`mtb_shifts`]
/// (refined by [`subpixel_shifts`] with `subpixel`). `frames` must pass
/// [`crate::frame::check_stack`].
pub fn measure(frames: &[Frame<'_>], align: Align) -> Measured {
    match align {
        Align::None => Measured {
            totals: vec![(0.0, 0.0); frames.len()],
            unaligned: Vec::new(),
        },
        Align::Mtb {
            max_bits,
            exclude,
            subpixel,
        } => {
            let measured = mtb_shifts(frames, max_bits, exclude);
            let unaligned = (0..measured.len())
                .filter(|&j| measured[j].is_none())
                .collect();
            let totals = if subpixel {
                subpixel_shifts(frames, &measured)
            } else {
                let whole = measured.into_iter().map(|s| s.unwrap_or((0, 0)));
                whole.map(|(x, y)| (x as f64, y as f64)).collect()
            };
            Measured { totals, unaligned }
        }
    }
}

/// Grey value of pixel `p` (ITU-R BT.601 luma on 8-bit codes, as OpenCV's `cvtColor` to grey).
fn grey_of(e: &Frame<'_>) -> Vec<u8> {
    let ch = e.channels;
    let shift = if e.bit_depth == 8 { 0 } else { 8 };
    (0..e.width * e.height)
        .map(|p| {
            let c = |k: usize| u32::from(e.codes[p * ch + k] >> shift);
            if ch == 1 {
                c(0) as u8
            } else {
                // OpenCV's fixed-point weights (R 4899, G 9617, B 1868; sum 2^14).
                ((c(0) * 4899 + c(1) * 9617 + c(2) * 1868 + (1 << 13)) >> 14) as u8
            }
        })
        .collect()
}

/// One pyramid level of a grey image.
struct Level {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

fn downsample(l: &Level) -> Level {
    let (w, h) = (l.w / 2, l.h / 2);
    let mut px = vec![0u8; w * h];
    for y in 0..h {
        for x in 0..w {
            let s = |dx: usize, dy: usize| u32::from(l.px[(2 * y + dy) * l.w + 2 * x + dx]);
            px[y * w + x] = ((s(0, 0) + s(1, 0) + s(0, 1) + s(1, 1) + 2) / 4) as u8;
        }
    }
    Level { w, h, px }
}

/// The median grey value (the lowest value with more than half the pixels at or below it).
fn median_of(px: &[u8]) -> u8 {
    let mut hist = [0usize; 256];
    for &v in px {
        hist[usize::from(v)] += 1;
    }
    let half = px.len() / 2;
    let mut acc = 0;
    for (v, n) in hist.iter().enumerate() {
        acc += n;
        if acc > half {
            return v as u8;
        }
    }
    0
}

/// The threshold bitmap (above the median) and the exclusion mask (farther than `exclude`).
fn bitmaps(l: &Level, exclude: u8) -> (Vec<bool>, Vec<bool>) {
    let median = median_of(&l.px);
    let tb = l.px.iter().map(|&v| v > median).collect();
    let eb = l.px.iter().map(|&v| v.abs_diff(median) > exclude).collect();
    (tb, eb)
}

/// The fraction of differing, non-excluded bits between the reference bitmaps and the moving
/// one shifted by (dx, dy) (moving pixel (x − dx, y − dy) lands on (x, y)) over the pixels
/// compared; outside the frame is not compared, and no overlap at all is the worst cost. (A raw
/// count, as OpenCV's, rewards shifting the images apart at the small pyramid levels of small
/// images: no overlap, no differing bits.)
fn cost(
    w: usize,
    h: usize,
    (tb0, eb0): (&[bool], &[bool]),
    (tb1, eb1): (&[bool], &[bool]),
    (dx, dy): (i64, i64),
) -> f64 {
    let (mut diff, mut compared) = (0usize, 0usize);
    for y in 0..h as i64 {
        let sy = y - dy;
        if sy < 0 || sy >= h as i64 {
            continue;
        }
        for x in 0..w as i64 {
            let sx = x - dx;
            if sx < 0 || sx >= w as i64 {
                continue;
            }
            let (p, q) = ((y * w as i64 + x) as usize, (sy * w as i64 + sx) as usize);
            let both = eb0[p] && eb1[q];
            compared += usize::from(both);
            diff += usize::from(both && tb0[p] != tb1[q]);
        }
    }
    if compared == 0 {
        f64::INFINITY
    } else {
        diff as f64 / compared as f64
    }
}

fn pyramid(grey: Vec<u8>, w: usize, h: usize, levels: usize) -> Vec<Level> {
    let mut pyr = vec![Level { w, h, px: grey }];
    while pyr.len() < levels {
        // The coarsest level keeps at least 8 px on its short side (16 before halving), so
        // its bitmaps still hold structure; a 1350×900 photograph keeps all 6 of OpenCV's.
        let last = &pyr[pyr.len() - 1];
        if last.w < 16 || last.h < 16 {
            break;
        }
        let next = downsample(last);
        pyr.push(next);
    }
    pyr
}

/// The whole-pixel shift that maps `moving` onto `reference` (Ward 2003, module doc), with its
/// cost and the zero shift's at the finest level.
fn mtb_shift(reference: &[Level], moving: &[Level], exclude: u8) -> ((i64, i64), f64, f64) {
    let (mut final_cost, mut zero_cost) = (f64::INFINITY, f64::INFINITY);
    let mut shift = (0i64, 0i64);
    for lv in (0..reference.len().min(moving.len())).rev() {
        let (a, b) = (&reference[lv], &moving[lv]);
        let (tb0, eb0) = bitmaps(a, exclude);
        let (tb1, eb1) = bitmaps(b, exclude);
        let base = (shift.0 * 2, shift.1 * 2);
        let mut best = (f64::INFINITY, base);
        // Candidates in a fixed order, first minimum kept: deterministic.
        for dy in -1..=1 {
            for dx in -1..=1 {
                let s = (base.0 + dx, base.1 + dy);
                let c = cost(a.w, a.h, (&tb0, &eb0), (&tb1, &eb1), s);
                if c < best.0 {
                    best = (c, s);
                }
            }
        }
        shift = best.1;
        final_cost = best.0;
        if lv == 0 {
            zero_cost = cost(a.w, a.h, (&tb0, &eb0), (&tb1, &eb1), (0, 0));
        }
    }
    (shift, final_cost, zero_cost)
}

/// The codes of `e` moved by (dx, dy): pixel (x − dx, y − dy) lands on (x, y); pixels from
/// outside are 0. No move borrows the codes as they are.
pub fn shift_codes<'a>(e: &Frame<'a>, (dx, dy): (i64, i64)) -> Cow<'a, [u16]> {
    if (dx, dy) == (0, 0) {
        return Cow::Borrowed(e.codes);
    }
    let (w, h, ch) = (e.width as i64, e.height as i64, e.channels);
    let mut data = vec![0u16; e.codes.len()];
    for y in 0..h {
        let sy = y - dy;
        if sy < 0 || sy >= h {
            continue;
        }
        let x0 = dx.max(0);
        let x1 = (w + dx).min(w);
        if x0 >= x1 {
            continue;
        }
        let dst = ((y * w + x0) as usize) * ch;
        let src = ((sy * w + x0 - dx) as usize) * ch;
        let n = (x1 - x0) as usize * ch;
        data[dst..dst + n].copy_from_slice(&e.codes[src..src + n]);
    }
    Cow::Owned(data)
}

/// Least share of a frame's pixels that must lie clearly (farther than `exclude` codes) on each
/// side of its median that can hold any, for its bitmap to carry a shift. A nearly black
/// exposure of a tripod bracket, code 0 but for a few bright specks, has its median at code 0
/// and nothing below it: its bitmap is the specks alone, and MTB lines them up with whatever
/// (such a frame measured (−12, −9) and (−25, −25) on an unmoved tripod bracket). A short
/// exposure of a real scene is dark too (canon_550d's 1/640 s: median 0, 6.3 % of its pixels
/// clearly above) but its bright part is the scene's structure, and it aligns crisply (cost 0.005
/// at its shift against 0.09 unshifted). So a side the median leaves empty (the median within
/// `exclude` codes of 0 or of the top) is not asked for; the other one must hold 5 %.
const MIN_SIDE_SHARE: f64 = 0.05;

/// Most a measured shift's cost may be, as a fraction of the zero shift's, for the shift to be
/// trusted. A frame whose bitmap is noise matches about as badly at any shift (a ratio within
/// a few 0.1 % of 1 over a megapixel) and is better left where it is; a real move lowers the
/// cost clearly: the synthetic bracket moved by up to 20 px gives 0.000–0.026 aligned against
/// 0.11–0.42 unshifted, and the long exposures of handheld canon_550d, whose bitmaps differ
/// from the reference's also by the tone curve's shoulder and leaves in the wind, 0.79–0.86
/// (their shifts are OpenCV AlignMTB's too). 0.5 (before) kept 9 of canon_550d's 11 frames in
/// place.
const MAX_COST_RATIO: f64 = 0.95;

/// Whether `l`'s threshold bitmap has structure ([`MIN_SIDE_SHARE`]).
fn alignable(l: &Level, exclude: u8) -> bool {
    // The pixels `bitmaps` would mark clearly above and clearly below the median, counted
    // without building the bitmaps.
    let median = median_of(&l.px);
    let clear = |v: u8| v.abs_diff(median) > exclude;
    let above = l.px.iter().filter(|&&v| clear(v) && v > median).count();
    let below = l.px.iter().filter(|&&v| clear(v) && v < median).count();
    let min = MIN_SIDE_SHARE * l.px.len() as f64;
    // Sides the median leaves no room for are not asked for.
    let below_possible = median > exclude;
    let above_possible = u16::from(median) + u16::from(exclude) < 255;
    let ok = |n: usize, possible: bool| !possible || n as f64 >= min;
    (above_possible || below_possible) && ok(above, above_possible) && ok(below, below_possible)
}

/// Measure every exposure's shift against the middle one (module doc); `shifts[j]` moves
/// exposure j onto the reference. `None` where no shift can be trusted: frame j (or the
/// reference) is too dark or too bright ([`alignable`]), or its best shift is not clearly better
/// than none ([`MAX_COST_RATIO`]); the caller keeps such a frame in place and says so. A search
/// that ends worse than the zero shift gives the zero shift. `max_bits` levels, `exclude` codes
/// around the median. `frames` must pass [`crate::frame::check_stack`].
pub fn mtb_shifts(frames: &[Frame<'_>], max_bits: u32, exclude: u8) -> Vec<Option<(i64, i64)>> {
    use rayon::prelude::*;
    let pivot = frames.len() / 2;
    let levels = max_bits.max(1) as usize;
    let pyr = |e: &Frame<'_>| pyramid(grey_of(e), e.width, e.height, levels);
    let reference = pyr(&frames[pivot]);
    let reference_ok = alignable(&reference[0], exclude);
    frames
        .par_iter()
        .enumerate()
        .map(|(j, e)| {
            if j == pivot {
                return Some((0, 0));
            }
            let moving = pyr(e);
            if !(reference_ok && alignable(&moving[0], exclude)) {
                return None;
            }
            let (shift, cost, zero_cost) = mtb_shift(&reference, &moving, exclude);
            if zero_cost <= cost {
                // Coarse to fine can go astray on a frame whose small levels hold little: the
                // dark frame of the synthetic tripod bracket ended at (−25, −25), cost 0.16,
                // where the unshifted frame costs 0.0001. Never return worse than no shift.
                Some((0, 0))
            } else {
                (cost <= MAX_COST_RATIO * zero_cost).then_some(shift)
            }
        })
        .collect()
}

/// Grey codes a frame must have (in both frames compared) for sub-pixel refinement to use a
/// pixel: away from black, where JPEG noise and quantisation dominate, and from clipping.
const SUBPIXEL_CODES: std::ops::RangeInclusive<u8> = 12..=243;

/// The cost of moving `moving` (grey, already on its whole-pixel shift) by (dx, dy) more:
/// the mean squared difference to `reference` after mapping the moving frame's grey values
/// onto the reference's by `lut` (the exposure and tone curve differ), over the pixels of
/// `mask` (the same set at every offset, so the cost is smooth in the offset).
fn ssd(
    w: usize,
    reference: &[u8],
    moving: &[u8],
    lut: &[f64; 256],
    mask: &[usize],
    (dx, dy): (i64, i64),
) -> f64 {
    let mut sum = 0.0;
    for &p in mask {
        let q = (p as i64 - dy * w as i64 - dx) as usize;
        let d = f64::from(reference[p]) - lut[usize::from(moving[q])];
        sum += d * d;
    }
    sum / mask.len().max(1) as f64
}

/// Sub-pixel refinement of one frame's whole-pixel shift: the cost [`ssd`] on the 3×3
/// neighbouring whole-pixel offsets (moving to the lowest neighbour once, as MTB's cost is
/// coarse: on canon_550d's long exposures it was a pixel off), then per axis the vertex of the
/// parabola through the lowest offset and its two neighbours, at most half a pixel away.
/// `lut` is the least-squares map of the moving frame's grey onto the reference's (the mean
/// reference grey per moving grey value, over the pixels in [`SUBPIXEL_CODES`] in both) at the
/// whole-pixel shift. None when too few pixels (100) are usable or the cost has no minimum.
fn refine_one(w: usize, h: usize, reference: &[u8], moving: &[u8]) -> Option<(f64, f64)> {
    // Offsets up to ±2 from the whole-pixel shift (one move and its neighbours), so every
    // pixel of the mask is compared at every offset tried.
    const R: i64 = 2;
    let ok = |v: u8| SUBPIXEL_CODES.contains(&v);
    let mut mask = Vec::new();
    for y in R..h as i64 - R {
        for x in R..w as i64 - R {
            let p = (y * w as i64 + x) as usize;
            if !ok(reference[p]) {
                continue;
            }
            let all = (-R..=R)
                .all(|dy| (-R..=R).all(|dx| ok(moving[(p as i64 - dy * w as i64 - dx) as usize])));
            if all {
                mask.push(p);
            }
        }
    }
    if mask.len() < 100 {
        return None;
    }
    let (mut sum, mut count) = ([0.0f64; 256], [0usize; 256]);
    for &p in &mask {
        sum[usize::from(moving[p])] += f64::from(reference[p]);
        count[usize::from(moving[p])] += 1;
    }
    let mut lut = [0.0f64; 256];
    for v in 0..256 {
        lut[v] = if count[v] > 0 {
            sum[v] / count[v] as f64
        } else {
            v as f64
        };
    }
    let cost = |d: (i64, i64)| ssd(w, reference, moving, &lut, &mask, d);
    let mut centre = (0i64, 0i64);
    for _ in 0..2 {
        let mut best = (cost(centre), centre);
        // Candidates in a fixed order, first minimum kept: deterministic.
        for dy in -1..=1 {
            for dx in -1..=1 {
                let d = (centre.0 + dx, centre.1 + dy);
                if d.0.abs() > R - 1 || d.1.abs() > R - 1 {
                    continue;
                }
                let c = cost(d);
                if c < best.0 {
                    best = (c, d);
                }
            }
        }
        if best.1 == centre {
            break;
        }
        centre = best.1;
    }
    let c0 = cost(centre);
    let vertex = |cm: f64, cp: f64| {
        let curv = cm - 2.0 * c0 + cp;
        if curv > 0.0 {
            Some((0.5 * (cm - cp) / curv).clamp(-0.5, 0.5))
        } else {
            None
        }
    };
    let fx = vertex(
        cost((centre.0 - 1, centre.1)),
        cost((centre.0 + 1, centre.1)),
    )?;
    let fy = vertex(
        cost((centre.0, centre.1 - 1)),
        cost((centre.0, centre.1 + 1)),
    )?;
    Some((centre.0 as f64 + fx, centre.1 as f64 + fy))
}

/// Sub-pixel shifts (`align: Mtb(.., subpixel: true)`): each frame's whole-pixel MTB shift
/// refined by [`refine_one`] against the middle exposure, on the full-resolution grey images.
/// A frame MTB left in place (`None`), or whose refinement finds no minimum, keeps its
/// whole-pixel shift. A shift (dx, dy) moves pixel (x − dx, y − dy) onto (x, y), as
/// [`shift_codes`]'s. `frames` must pass [`crate::frame::check_stack`].
pub fn subpixel_shifts(frames: &[Frame<'_>], shifts: &[Option<(i64, i64)>]) -> Vec<(f64, f64)> {
    use rayon::prelude::*;
    let pivot = frames.len() / 2;
    let reference = grey_of(&frames[pivot]);
    frames
        .par_iter()
        .zip(shifts)
        .enumerate()
        .map(|(j, (e, s))| {
            let whole = s.unwrap_or((0, 0));
            let as_f = (whole.0 as f64, whole.1 as f64);
            if j == pivot || s.is_none() {
                return as_f;
            }
            let moved = grey_of(&e.with_codes(&shift_codes(e, whole)));
            match refine_one(e.width, e.height, &reference, &moved) {
                Some((fx, fy)) => (as_f.0 + fx, as_f.1 + fy),
                None => as_f,
            }
        })
        .collect()
}

/// A real shift split into the whole-pixel part [`shift_codes`] applies (the nearest
/// integer) and the remainder (within ±0.5) the merge interpolates. A whole shift has a
/// remainder of exactly 0.
pub fn split_shift((dx, dy): (f64, f64)) -> ((i64, i64), (f64, f64)) {
    let (ix, iy) = (dx.round(), dy.round());
    ((ix as i64, iy as i64), (dx - ix, dy - iy))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An owned 8-bit RGB exposure of a test: its time and codes.
    struct Shot {
        time: f64,
        w: usize,
        h: usize,
        data: Vec<u16>,
    }

    impl Shot {
        fn frame(&self) -> Frame<'_> {
            Frame {
                time: self.time,
                width: self.w,
                height: self.h,
                channels: 3,
                bit_depth: 8,
                codes: &self.data,
            }
        }
    }

    fn frames(shots: &[Shot]) -> Vec<Frame<'_>> {
        shots.iter().map(Shot::frame).collect()
    }

    /// A textured 8-bit RGB exposure: smooth gradients plus blocks, so the MTB has edges.
    fn scene(w: usize, h: usize, gain: f64) -> Shot {
        let mut data = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                let block = ((x / 9 + y / 7) % 3) as f64 * 0.25;
                let wave = 0.5 + 0.4 * ((x as f64 * 0.11).sin() * (y as f64 * 0.07).cos());
                for c in 0..3 {
                    let v = (block + wave) * (0.8 + 0.1 * c as f64) * gain;
                    data.push((255.0 * v.min(1.0).powf(1.0 / 2.2)).round() as u16);
                }
            }
        }
        Shot {
            time: gain,
            w,
            h,
            data,
        }
    }

    #[test]
    fn known_shifts_are_measured_exactly_and_undo_the_move() {
        // Frames moved by known offsets (ground truth by construction) must measure the
        // opposite offset, whatever their exposure. 320×240 keeps 5 pyramid levels (±31 px).
        let moves = [(7, -3), (-20, 20), (0, 0), (13, 5), (20, -20)];
        let base: Vec<Shot> = (0..5)
            .map(|j| scene(320, 240, 0.3 + 0.2 * j as f64))
            .collect();
        let moved: Vec<Shot> = base
            .iter()
            .zip(moves)
            .map(|(e, m)| Shot {
                data: shift_codes(&e.frame(), m).into_owned(),
                ..*e
            })
            .collect();
        // The reference is the middle exposure (index 2, not moved).
        let shifts = mtb_shifts(&frames(&moved), 6, 4);
        for (j, (s, m)) in shifts.iter().zip(moves).enumerate() {
            assert_eq!(*s, Some((-m.0, -m.1)), "exposure {j}");
        }
    }

    #[test]
    fn a_nearly_black_frame_is_left_in_place_not_given_a_spurious_shift() {
        // The shortest exposure of a bracket: code 0 but for a few bright specks (1 pixel in 37,
        // under the 5 % floor), on a tripod. Its bitmap is the specks alone and MTB would pick
        // whatever shift lines them up with the reference's structure; it must measure nothing.
        let mut dark = scene(320, 240, 0.7);
        for (p, px) in dark.data.chunks_exact_mut(3).enumerate() {
            let keep = p % 37 == 0;
            for v in px {
                *v = if keep { 200 } else { 0 };
            }
        }
        let stack = [dark, scene(320, 240, 0.5), scene(320, 240, 0.7)];
        assert_eq!(
            mtb_shifts(&frames(&stack), 6, 4),
            vec![None, Some((0, 0)), Some((0, 0))]
        );
    }

    /// [`scene`]'s picture moved by (dx, dy) (a real offset: pixel (x, y) shows the scene at
    /// (x − dx, y − dy)), each pixel the mean of 4×4 point samples over its area, as a sensor
    /// integrates, so a fractional move is what a camera would record.
    fn scene_moved(w: usize, h: usize, gain: f64, (dx, dy): (f64, f64)) -> Shot {
        let value = |x: f64, y: f64, c: usize| {
            let block = (((x / 9.0).floor() + (y / 7.0).floor()).rem_euclid(3.0)) * 0.25;
            let wave = 0.5 + 0.4 * ((x * 0.11).sin() * (y * 0.07).cos());
            (block + wave) * (0.8 + 0.1 * c as f64) * gain
        };
        let mut data = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                for c in 0..3 {
                    let mut v = 0.0;
                    for s in 0..16 {
                        let (sx, sy) = ((s % 4) as f64 / 4.0 + 0.125, (s / 4) as f64 / 4.0 + 0.125);
                        v += value(x as f64 + sx - dx, y as f64 + sy - dy, c) / 16.0;
                    }
                    data.push((255.0 * v.min(1.0).powf(1.0 / 2.2)).round() as u16);
                }
            }
        }
        Shot {
            time: gain,
            w,
            h,
            data,
        }
    }

    #[test]
    fn fractional_moves_are_measured_to_a_quarter_of_a_pixel() {
        // Frames rendered at known real offsets (ground truth by construction), different
        // exposures, the middle one unmoved: the sub-pixel shifts must undo the moves within
        // 0.25 px, and a whole-pixel move must keep its whole part exactly.
        let moves = [
            (0.3, -0.4),
            (-7.6, 3.2),
            (0.0, 0.0),
            (5.0, -2.0),
            (12.5, 9.75),
        ];
        let shots: Vec<Shot> = moves
            .iter()
            .enumerate()
            .map(|(j, &m)| scene_moved(320, 240, 0.3 + 0.2 * j as f64, m))
            .collect();
        let stack = frames(&shots);
        let whole = mtb_shifts(&stack, 6, 4);
        let fine = subpixel_shifts(&stack, &whole);
        // A parabola through whole-pixel costs is drawn towards whole pixels ("pixel locking"
        // of block matching), the more so the sharper the image: a quarter pixel is its bound
        // here, half what whole pixels alone leave.
        let errs: Vec<f64> = fine
            .iter()
            .zip(moves)
            .map(|(s, m)| ((s.0 + m.0).powi(2) + (s.1 + m.1).powi(2)).sqrt())
            .collect();
        assert!(
            errs.iter().all(|&e| e <= 0.25),
            "errors {errs:?}: measured {fine:?} for moves {moves:?}"
        );
        assert_eq!(split_shift(fine[3]).0, (-5, 2));
        assert_eq!(fine[2], (0.0, 0.0));
        // The whole-pixel MTB alone is off by up to half a pixel: the check can fail.
        let whole_err = whole
            .iter()
            .zip(moves)
            .map(|(s, m)| {
                let s = s.unwrap_or((0, 0));
                ((s.0 as f64 + m.0).powi(2) + (s.1 as f64 + m.1).powi(2)).sqrt()
            })
            .fold(0.0, f64::max);
        assert!(whole_err > 0.45, "{whole_err}");
    }

    #[test]
    fn codes_move_by_whole_pixels_and_the_edge_fills_with_zero() {
        // A 3×2 grey frame moved by (1, −1): pixel (x − 1, y + 1) lands on (x, y) (by hand).
        let codes = [1u16, 2, 3, 4, 5, 6];
        let f = Frame {
            time: 1.0,
            width: 3,
            height: 2,
            channels: 1,
            bit_depth: 8,
            codes: &codes,
        };
        assert_eq!(&*shift_codes(&f, (1, -1)), &[0, 4, 5, 0, 0, 0]);
        assert!(matches!(shift_codes(&f, (0, 0)), Cow::Borrowed(_)));
        assert_eq!(split_shift((2.25, -0.5)), ((2, -1), (0.25, 0.5)));
        let m = measure(&[f, f], Align::None);
        assert_eq!((m.totals, m.unaligned), (vec![(0.0, 0.0); 2], vec![]));
    }
}
