//! Refining a recovered 8-bit response on many pixels, in the manner of Robertson, Borman &
//! Stevenson (2003, "Estimation-theoretic approach to dynamic range enhancement using multiple
//! exposures"), in the log domain: alternate merging with the current curve and re-estimating
//! g per code from every observation of it.

use serde::{Deserialize, Serialize};

use crate::weights::{weight_table, Weights, LEVELS};
use crate::Frame;

/// Refinement of a recovered response on many pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Refine {
    /// D&M's solve on its samples alone.
    #[default]
    None,
    /// Robertson-style alternation: `iterations` rounds of merging `pixels` grid pixels with
    /// the current curve, then setting g(z) to the mean of ln(E·Δt) over every observation of
    /// code z.
    Robertson { iterations: u32, pixels: usize },
}

/// Robertson-style refinement of 8-bit curves `g[c]` (module doc): `pixels` pixels on a
/// regular grid; each round merges them with the current curves and the merge weights, then
/// sets g(z), for the codes 1..=254, to the mean of ln E + ln Δt over the observations of z
/// (codes seen fewer than 8 times keep their value), and re-anchors g(128) = 0 as D&M do.
/// Sequential sums in a fixed order: deterministic. `frames` must pass
/// [`crate::frame::check_stack`] and be 8-bit.
pub fn refine_robertson(
    frames: &[Frame<'_>],
    g: &mut [Vec<f64>],
    weights: Weights,
    iterations: u32,
    pixels: usize,
) {
    let first = &frames[0];
    let (w, h, ch) = (first.width, first.height, first.channels);
    let stride = (((w * h) as f64 / pixels.max(1) as f64).sqrt().floor() as usize).max(1);
    let grid: Vec<usize> = (stride / 2..h)
        .step_by(stride)
        .flat_map(|y| (stride / 2..w).step_by(stride).map(move |x| y * w + x))
        .collect();
    let ln_t: Vec<f64> = frames.iter().map(|e| e.time.ln()).collect();
    for _ in 0..iterations {
        for (c, gc) in g.iter_mut().enumerate() {
            let wt = weight_table(gc, 255, weights);
            let mut sum = vec![0.0f64; LEVELS];
            let mut count = vec![0usize; LEVELS];
            for &p in &grid {
                let (mut num, mut den) = (0.0, 0.0);
                for (j, e) in frames.iter().enumerate() {
                    let z = usize::from(e.codes[p * ch + c]);
                    num += wt[z] * (gc[z] - ln_t[j]);
                    den += wt[z];
                }
                if den <= 0.0 {
                    continue;
                }
                let ln_e = num / den;
                for (j, e) in frames.iter().enumerate() {
                    let z = usize::from(e.codes[p * ch + c]);
                    sum[z] += ln_e + ln_t[j];
                    count[z] += 1;
                }
            }
            for ((v, s), &n) in gc.iter_mut().zip(&sum).zip(&count).take(LEVELS - 1).skip(1) {
                if n >= 8 {
                    *v = s / n as f64;
                }
            }
            let mid = gc[LEVELS / 2];
            gc.iter_mut().for_each(|v| *v -= mid);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_camera_keeps_its_exact_curve() {
        // Codes z = E·t on a noiseless grey bracket (E = 1..=120, t = 1 and 2: exact integers), with g(z) = ln(z/128) the exact inverse:
        // every observation of code z has ln E + ln t = ln(z/128) + const, the merge of a
        // pixel is exact, so the re-estimate equals g up to rounding (and is re-anchored at
        // code 128).
        let times = [1.0, 2.0];
        let codes: Vec<Vec<u16>> = times
            .iter()
            .map(|&t| {
                (0..128 * 16)
                    .map(|p| ((1 + p % 120) as f64 * t) as u16)
                    .collect()
            })
            .collect();
        let frames: Vec<Frame> = codes
            .iter()
            .zip(times)
            .map(|(c, time)| Frame {
                time,
                width: 128,
                height: 16,
                channels: 1,
                bit_depth: 8,
                codes: c,
            })
            .collect();
        let exact: Vec<f64> = (0..256)
            .map(|z| (f64::from(z).max(0.5) / 128.0).ln())
            .collect();
        let mut g = vec![exact.clone()];
        refine_robertson(&frames, &mut g, Weights::Hat, 3, 2048);
        for z in 1..=240 {
            assert!((g[0][z] - exact[z]).abs() < 1e-9, "code {z}: {}", g[0][z]);
        }
    }
}
