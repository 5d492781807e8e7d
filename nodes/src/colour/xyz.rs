//! Tristimulus integration (CIE 015:2018 §7.1, eq. 7.1–7.3):
//!
//! X = k Σ_λ S(λ) R(λ) x̄(λ) Δλ,  Y, Z likewise,  k = 100 / Σ_λ S(λ) ȳ(λ) Δλ,
//!
//! so that the perfect reflecting diffuser (R = 1) has Y = 100. Δλ cancels in the ratio.

use super::observer::Cmfs;

/// Per-wavelength weights `k S(λ) x̄(λ)` (and ȳ, z̄): tristimulus values are then one dot
/// product per channel, and the 3×L weight matrix is the linear map Step B composes with.
#[derive(Clone, Debug, PartialEq)]
pub struct TristimulusWeights {
    /// Row-major 3×L.
    pub w: Vec<f64>,
    /// XYZ of the perfect reflecting diffuser under this illuminant (Y = 100).
    pub white: [f64; 3],
}

impl TristimulusWeights {
    pub fn new(cmfs: &Cmfs, illuminant: &[f64]) -> TristimulusWeights {
        let l = cmfs.grid.len();
        let norm: f64 = (0..l).map(|i| illuminant[i] * cmfs.y[i]).sum();
        let k = if norm > 0.0 { 100.0 / norm } else { 0.0 };
        let mut w = Vec::with_capacity(3 * l);
        for bar in [&cmfs.x, &cmfs.y, &cmfs.z] {
            w.extend((0..l).map(|i| k * illuminant[i] * bar[i]));
        }
        let white = [0, 1, 2].map(|c| w[c * l..(c + 1) * l].iter().sum());
        TristimulusWeights { w, white }
    }

    /// XYZ of a reflectance sampled on the same grid.
    pub fn xyz(&self, r: &[f64]) -> [f64; 3] {
        let l = r.len();
        [0, 1, 2].map(|c| {
            self.w[c * l..(c + 1) * l]
                .iter()
                .zip(r)
                .map(|(a, b)| a * b)
                .sum()
        })
    }
}

/// Chromaticity (x, y) of XYZ; the white's chromaticity is undefined for black, so (0, 0).
pub fn chromaticity(xyz: [f64; 3]) -> (f64, f64) {
    let s = xyz[0] + xyz[1] + xyz[2];
    if s <= 0.0 {
        (0.0, 0.0)
    } else {
        (xyz[0] / s, xyz[1] / s)
    }
}
