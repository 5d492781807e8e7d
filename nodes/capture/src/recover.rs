//! Recovering a camera's response from a bracket (Debevec & Malik 1997, "Recovering High
//! Dynamic Range Radiance Maps from Photographs", §2.1): g = ln f⁻¹ on [`LEVELS`] levels, up to
//! an additive constant fixed by g(Zmid) = 0 (the middle code at 1 s is 1).

use nalgebra::{DMatrix, DVector};

use crate::weights::{hat, level, LEVELS};
use crate::{Error, Frame};

/// Deterministic, well-spread sample pixels for channel `c`: candidates on a regular grid
/// (about 4096 of them), bucketed by their code in the middle exposure, then taken round-robin
/// over the buckets in code order so every part of the response gets samples (D&M §2.1 asks for
/// pixels spread over the range). Candidates with fewer than two usable (non-zero weight) codes
/// are skipped: they would leave their ln E unconstrained. `frames` must pass
/// [`crate::frame::check_stack`].
pub fn select_samples(frames: &[Frame<'_>], c: usize, n: usize) -> Vec<usize> {
    let first = &frames[0];
    let (w, h, ch) = (first.width, first.height, first.channels);
    let max = u32::from(if first.bit_depth == 8 {
        255u16
    } else {
        u16::MAX
    });
    let stride = (((w * h) as f64 / 4096.0).sqrt().floor() as usize).max(1);
    let mid = &frames[frames.len() / 2];
    let mut buckets: Vec<Vec<usize>> = vec![Vec::new(); LEVELS];
    let mut y = stride / 2;
    while y < h {
        let mut x = stride / 2;
        while x < w {
            let p = y * w + x;
            let usable = frames
                .iter()
                .filter(|e| hat(u32::from(e.codes[p * ch + c]), max) > 0.0)
                .count();
            if usable >= 2 {
                buckets[level(mid.codes[p * ch + c], first.bit_depth)].push(p);
            }
            x += stride;
        }
        y += stride;
    }
    let mut out = Vec::with_capacity(n);
    let mut round = 0;
    while out.len() < n {
        let mut any = false;
        for b in &buckets {
            if let Some(&p) = b.get(round) {
                any = true;
                out.push(p);
                if out.len() == n {
                    break;
                }
            }
        }
        if !any {
            break;
        }
        round += 1;
    }
    out
}

/// Solve D&M eq. 3 for one channel: minimise
/// Σ_ij [w(Z_ij)(g(Z_ij) − ln E_i − ln Δt_j)]² + λ Σ_z [w(z) g''(z)]², with g(Zmid) = 0,
/// by the normal equations (assembled from the sparse rows) and Cholesky, SVD as a fallback.
/// Returns g on the [`LEVELS`] levels. `frames` must pass [`crate::frame::check_stack`].
pub fn recover_response(
    frames: &[Frame<'_>],
    c: usize,
    lambda: f64,
    samples: usize,
) -> Result<Vec<f64>, Error> {
    let first = &frames[0];
    let ch = first.channels;
    let bit = first.bit_depth;
    let pix = select_samples(frames, c, samples);
    if pix.len() < 2 {
        return Err(Error::TooFewSamples);
    }
    let n = LEVELS;
    let m = n + pix.len();
    let mut ata = DMatrix::<f64>::zeros(m, m);
    let mut atb = DVector::<f64>::zeros(m);
    let mut add_row = |entries: &[(usize, f64)], rhs: f64| {
        for &(i, vi) in entries {
            atb[i] += vi * rhs;
            for &(j, vj) in entries {
                ata[(i, j)] += vi * vj;
            }
        }
    };
    let wl = |lv: usize| hat(lv as u32, (n - 1) as u32);
    for (i, &p) in pix.iter().enumerate() {
        for e in frames {
            let lv = level(e.codes[p * ch + c], bit);
            let wz = wl(lv);
            if wz > 0.0 {
                add_row(&[(lv, wz), (n + i, -wz)], wz * e.time.ln());
            }
        }
    }
    add_row(&[(n / 2, 1.0)], 0.0);
    for z in 1..n - 1 {
        let s = lambda * wl(z);
        add_row(&[(z - 1, s), (z, -2.0 * s), (z + 1, s)], 0.0);
    }
    let x = match ata.clone().cholesky() {
        Some(chol) => chol.solve(&atb),
        None => {
            let svd = ata.svd(true, true);
            let tol = 1e-12 * svd.singular_values.max();
            svd.solve(&atb, tol)
                .map_err(|e| Error::Solve(e.to_string()))?
        }
    };
    let g: Vec<f64> = x.iter().take(n).copied().collect();
    if g.iter().any(|v| !v.is_finite()) {
        return Err(Error::NotFinite);
    }
    Ok(g)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grey 8-bit bracket of a 64×64 ramp of radiances seen through code = 255·(E·t)^(1/2)
    /// (a square-root response, no noise): `times` per exposure.
    fn bracket(times: &[f64]) -> Vec<Vec<u16>> {
        times
            .iter()
            .map(|&t| {
                (0..64 * 64i32)
                    .map(|p| {
                        let e = 0.002 * 1.0016f64.powi(p);
                        (255.0 * (e * t).min(1.0).sqrt()).round() as u16
                    })
                    .collect()
            })
            .collect()
    }

    fn frames<'a>(codes: &'a [Vec<u16>], times: &[f64]) -> Vec<Frame<'a>> {
        codes
            .iter()
            .zip(times)
            .map(|(c, &time)| Frame {
                time,
                width: 64,
                height: 64,
                channels: 1,
                bit_depth: 8,
                codes: c,
            })
            .collect()
    }

    #[test]
    fn samples_are_spread_over_the_codes_and_usable() {
        let times = [0.25, 1.0, 4.0];
        let codes = bracket(&times);
        let f = frames(&codes, &times);
        let s = select_samples(&f, 0, 100);
        assert_eq!(s.len(), 100);
        // Round-robin over code buckets: the first 100 samples have distinct middle codes.
        let mut mid: Vec<u16> = s.iter().map(|&p| codes[1][p]).collect();
        mid.sort_unstable();
        mid.dedup();
        assert_eq!(mid.len(), 100);
        // Each has at least two codes of non-zero hat weight.
        for &p in &s {
            let usable = codes
                .iter()
                .filter(|c| hat(u32::from(c[p]), 255) > 0.0)
                .count();
            assert!(usable >= 2, "pixel {p}");
        }
    }

    #[test]
    fn a_square_root_response_is_recovered_up_to_its_constant() {
        // Ground truth by construction: code z stands for exposure (z/255)², so
        // g(z) − g(128) = 2 ln(z/128).
        let times = [1.0 / 16.0, 0.25, 1.0, 4.0, 16.0];
        let codes = bracket(&times);
        let g = recover_response(&frames(&codes, &times), 0, 10.0, 300).unwrap();
        for z in (30..=240).step_by(15) {
            let d = (g[z] - g[128]) - 2.0 * (z as f64 / 128.0).ln();
            assert!(d.abs() < 0.03, "code {z}: {d}");
        }
    }

    #[test]
    fn a_flat_stack_cannot_be_solved() {
        // Every code 0: no pixel has a usable code.
        let codes = vec![vec![0u16; 64 * 64]; 2];
        let e = recover_response(&frames(&codes, &[1.0, 2.0]), 0, 50.0, 300);
        assert_eq!(e, Err(Error::TooFewSamples));
    }
}
