//! The merge (Debevec & Malik 1997, eq. 6), per pixel and channel:
//! ln E = Σ_j w(Z_j) (g(Z_j) − ln Δt_j) / Σ_j w(Z_j), with the weights of [`crate::weights`].
//! A pixel whose codes all have weight 0 is saturated (some code at Zmax: its value is taken
//! from the shortest exposure, a lower bound) or black (from the longest, an upper bound);
//! both are counted, never NaN or 0. Ghost suppression and sub-pixel remainders: [`merge`].

use serde::{Deserialize, Serialize};

use crate::weights::{slope_table, weight_table, Weights};
use crate::Frame;

/// Ghost suppression.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub enum Ghosts {
    /// Every usable exposure of a pixel is merged.
    #[default]
    Off,
    /// An exposure whose ln radiance at a pixel differs from the reference exposure's by more
    /// than `tolerance` (plus two codes of noise of each) is left out of that pixel.
    Suppress { tolerance: f64 },
}

impl Ghosts {
    /// The tolerance in ln radiance, if suppressing.
    pub fn tolerance(self) -> Option<f64> {
        match self {
            Ghosts::Off => None,
            Ghosts::Suppress { tolerance } => Some(tolerance),
        }
    }
}

/// Counts of the pixels no exposure saw properly, and of those where ghost suppression left
/// an exposure out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MergeStats {
    pub saturated: usize,
    pub black: usize,
    pub ghosts: usize,
}

/// D&M eq. 6 per pixel and channel (module doc), deterministic for any thread count: the
/// interleaved linear radiance (e^ln E as `f32`) and the counts. `g[c][z]` is the response in
/// use; `fractions[j]` the sub-pixel remainder (dx, dy) of exposure j's shift, whose weights
/// and weighted ln E are interpolated bilinearly from the 4 pixels around the source point
/// (missing entries: none). With `ghost_tolerance`, each pixel first picks its reference: the
/// exposure nearest the middle one that is usable (weight > 0) in every channel; an exposure
/// whose ln E differs from the reference's in some channel by more than the tolerance plus two
/// codes' worth of each (2·|g′|, the quantisation and noise allowance) is left out of that
/// pixel. `frames` must pass [`crate::frame::check_stack`].
pub fn merge(
    frames: &[Frame<'_>],
    fractions: &[(f64, f64)],
    g: &[Vec<f64>],
    weights: Weights,
    ghost_tolerance: Option<f64>,
) -> (Vec<f32>, MergeStats) {
    use rayon::prelude::*;
    let first = &frames[0];
    let (w, h, ch) = (first.width, first.height, first.channels);
    let max = first.max_code();
    let n = frames.len();
    let ln_t: Vec<f64> = frames.iter().map(|e| e.time.ln()).collect();
    let (shortest, longest) = (0, n - 1);
    let wtab: Vec<Vec<f64>> = g.iter().map(|g| weight_table(g, max, weights)).collect();
    let dg: Vec<Vec<f64>> = g.iter().map(|g| slope_table(g)).collect();
    // Candidate references, nearest the middle exposure first (shorter first on ties).
    let pivot = n / 2;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&j| (j.abs_diff(pivot), j));
    let mut out = vec![0f32; w * h * ch];
    let flags: Vec<(bool, bool, bool)> = out
        .par_chunks_mut(w * ch)
        .enumerate()
        .flat_map_iter(|(y, row)| {
            let mut f = Vec::with_capacity(w);
            let mut keep = vec![true; n];
            for x in 0..w {
                let p = y * w + x;
                let (mut sat, mut blk, mut ghost) = (false, false, false);
                keep.iter_mut().for_each(|k| *k = true);
                let code = |j: usize, c: usize| usize::from(frames[j].codes[p * ch + c]);
                if let Some(tol) = ghost_tolerance {
                    let usable = |j: usize| (0..ch).all(|c| wtab[c][code(j, c)] > 0.0);
                    if let Some(&r) = order.iter().find(|&&j| usable(j)) {
                        for (j, k) in keep.iter_mut().enumerate() {
                            if j == r {
                                continue;
                            }
                            *k = (0..ch).all(|c| {
                                let (zj, zr) = (code(j, c), code(r, c));
                                if wtab[c][zj] == 0.0 {
                                    return true;
                                }
                                let d = (g[c][zj] - ln_t[j]) - (g[c][zr] - ln_t[r]);
                                d.abs() <= tol + 2.0 * (dg[c][zj] + dg[c][zr])
                            });
                            ghost |= !*k;
                        }
                    }
                }
                for c in 0..ch {
                    let (mut num, mut den) = (0.0, 0.0);
                    let mut any_max = false;
                    for (j, &kept) in keep.iter().enumerate() {
                        let z = code(j, c);
                        any_max |= z as u32 >= max;
                        if !kept {
                            continue;
                        }
                        let (fx, fy) = fractions.get(j).copied().unwrap_or((0.0, 0.0));
                        if (fx, fy) == (0.0, 0.0) {
                            let wz = wtab[c][z];
                            num += wz * (g[c][z] - ln_t[j]);
                            den += wz;
                        } else {
                            // Sub-pixel remainder: the weight and the weighted ln E of the
                            // source point (x − fx, y − fy) interpolated bilinearly from its 4
                            // pixels, so a clipped or black neighbour adds nothing (its weight
                            // is 0) and outside the frame is no data.
                            let (sx, sy) = (x as f64 - fx, y as f64 - fy);
                            let (x0, y0) = (sx.floor(), sy.floor());
                            let (tx, ty) = (sx - x0, sy - y0);
                            for (qx, qy, b) in [
                                (x0, y0, (1.0 - tx) * (1.0 - ty)),
                                (x0 + 1.0, y0, tx * (1.0 - ty)),
                                (x0, y0 + 1.0, (1.0 - tx) * ty),
                                (x0 + 1.0, y0 + 1.0, tx * ty),
                            ] {
                                if b == 0.0
                                    || qx < 0.0
                                    || qy < 0.0
                                    || qx >= w as f64
                                    || qy >= h as f64
                                {
                                    continue;
                                }
                                let q = qy as usize * w + qx as usize;
                                let zq = usize::from(frames[j].codes[q * ch + c]);
                                let wz = b * wtab[c][zq];
                                num += wz * (g[c][zq] - ln_t[j]);
                                den += wz;
                            }
                        }
                    }
                    let ln_e = if den > 0.0 {
                        num / den
                    } else if any_max {
                        sat = true;
                        g[c][code(shortest, c)] - ln_t[shortest]
                    } else {
                        blk = true;
                        g[c][code(longest, c)] - ln_t[longest]
                    };
                    row[x * ch + c] = ln_e.exp() as f32;
                }
                f.push((sat, blk, ghost));
            }
            f
        })
        .collect();
    let stats = MergeStats {
        saturated: flags.iter().filter(|f| f.0).count(),
        black: flags.iter().filter(|f| f.1 && !f.0).count(),
        ghosts: flags.iter().filter(|f| f.2).count(),
    };
    (out, stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grey<'a>(codes: &'a [u16], time: f64) -> Frame<'a> {
        Frame {
            time,
            width: codes.len(),
            height: 1,
            channels: 1,
            bit_depth: 8,
            codes,
        }
    }

    /// g = ln(z / 255) (a linear camera), code 0 as half a code.
    fn linear() -> Vec<Vec<f64>> {
        vec![(0..256)
            .map(|z| (f64::from(z).max(0.5) / 255.0).ln())
            .collect()]
    }

    #[test]
    fn consistent_exposures_merge_to_their_radiance_and_clipped_ones_are_counted() {
        // Pixel 0: codes 51 at 1 s and 102 at 2 s, both E = 0.2 (analytic). Pixel 1: 255 in
        // both, saturated, from the shortest: 1/1. Pixel 2: 0 in both, black, from the
        // longest: (0.5/255)/2.
        let (a, b) = ([51u16, 255, 0], [102u16, 255, 0]);
        let (img, stats) = merge(
            &[grey(&a, 1.0), grey(&b, 2.0)],
            &[],
            &linear(),
            Weights::Snr,
            None,
        );
        assert!((img[0] - 0.2).abs() < 1e-6, "{}", img[0]);
        assert!((img[1] - 1.0).abs() < 1e-6);
        assert!((f64::from(img[2]) - 0.5 / 255.0 / 2.0).abs() < 1e-9);
        assert_eq!(
            stats,
            MergeStats {
                saturated: 1,
                black: 1,
                ghosts: 0
            }
        );
    }

    #[test]
    fn an_exposure_that_disagrees_with_the_reference_is_left_out() {
        // Three exposures of E = 0.2 (codes 26, 51, 102 at 0.5, 1, 2 s) but the last sees an
        // object (code 200, E = 0.39): suppressed it leaves the reference's 0.2, kept it pulls
        // the merge up.
        let (a, b, c) = ([26u16], [51u16], [200u16]);
        let f = [grey(&a, 0.5), grey(&b, 1.0), grey(&c, 2.0)];
        let (kept, s) = merge(&f, &[], &linear(), Weights::Hat, None);
        assert_eq!(s.ghosts, 0);
        assert!(kept[0] > 0.25, "{}", kept[0]);
        let (fixed, s) = merge(
            &f,
            &[],
            &linear(),
            Weights::Hat,
            Ghosts::Suppress { tolerance: 0.1 }.tolerance(),
        );
        assert_eq!(s.ghosts, 1);
        assert!((fixed[0] - 0.2).abs() < 0.01, "{}", fixed[0]);
    }

    #[test]
    fn a_half_pixel_remainder_averages_the_two_neighbours_weights() {
        // Exposure 1 shifted by half a pixel: pixel 1 reads its pixels 0 and 1 (codes 51 and
        // 153) with weight ½ each, as one value of the bilinear interpolation; exposure 0 is
        // held out by its code 0 (weight 0). With `Hat` weights, ln E is the hat-weighted mean
        // of ln(51/255) and ln(153/255) (hats 51 and 102).
        let (a, b) = ([0u16, 0], [51u16, 153]);
        let (img, _) = merge(
            &[grey(&a, 1.0), grey(&b, 1.0)],
            &[(0.0, 0.0), (0.5, 0.0)],
            &linear(),
            Weights::Hat,
            None,
        );
        let expect = (51.0 * 0.2f64.ln() + 102.0 * 0.6f64.ln()) / 153.0;
        assert!(
            (f64::from(img[1]) - expect.exp()).abs() < 1e-6,
            "{}",
            img[1]
        );
    }
}
