//! How much the merge trusts each code: D&M's hat and the `Snr` weight (the hat over the
//! response's squared slope), and the response levels the solve works on.
//!
//! D&M's weight is the hat h(z) = z − Zmin for z ≤ Zmid, Zmax − z above (`Hat`). It treats
//! every code as equally trustworthy, but a code's share of the error in ln E is not uniform:
//! one quantisation step moves ln E by g′(z), which for a gamma-like response is ~γ/z, ten
//! times more at code 20 than at 200, and the relative shot noise falls as 1/√exposure too.
//! `Snr` weighs each code by the inverse of that variance, w(z) = h(z) / g′(z)² (g′ by central
//! differences of the response in use), in the spirit of Robertson, Borman & Stevenson (2003)
//! and Granados et al. (2010): the longest exposure below the knee dominates, the hat still
//! takes w to 0 at Zmin and Zmax, and a response's shoulder (large g′) is trusted less.

use serde::{Deserialize, Serialize};

/// The merge's weight per code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Weights {
    /// w(z) = h(z) / g′(z)²: the hat times the inverse of the quantisation variance of ln E.
    #[default]
    Snr,
    /// D&M 1997's hat h(z) alone.
    Hat,
}

/// Number of response levels solved for by the response recovery (8-bit codes; 16-bit codes
/// are binned).
pub const LEVELS: usize = 256;

/// The hat weight of D&M §2.1 on codes 0..=max.
pub fn hat(z: u32, max: u32) -> f64 {
    let z = z.min(max);
    if 2 * z <= max {
        f64::from(z)
    } else {
        f64::from(max - z)
    }
}

/// The response level of code `z` at `bit_depth` (16-bit codes binned by 256).
pub fn level(z: u16, bit_depth: u32) -> usize {
    if bit_depth == 8 {
        usize::from(z).min(LEVELS - 1)
    } else {
        usize::from(z >> 8)
    }
}

/// The weight of every code 0..=max of one channel's response `g` (module doc).
pub fn weight_table(g: &[f64], max: u32, weights: Weights) -> Vec<f64> {
    (0..=max as usize)
        .map(|z| {
            let h = hat(z as u32, max);
            if weights == Weights::Hat || h == 0.0 {
                return h;
            }
            let (a, b) = (z.saturating_sub(1), (z + 1).min(g.len() - 1));
            let slope = (g[b] - g[a]) / (b - a) as f64;
            if slope.is_finite() && slope > 0.0 {
                h / (slope * slope)
            } else {
                0.0
            }
        })
        .collect()
}

/// |g′(z)| by central differences (one-sided at the ends): ln E per code.
pub fn slope_table(g: &[f64]) -> Vec<f64> {
    (0..g.len())
        .map(|z| {
            let (a, b) = (z.saturating_sub(1), (z + 1).min(g.len() - 1));
            if b > a {
                ((g[b] - g[a]) / (b - a) as f64).abs()
            } else {
                0.0
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hat_is_zero_at_the_ends_and_peaks_at_the_middle() {
        // D&M §2.1: h(z) = z for z ≤ 127.5, 255 − z above (exact small integers).
        assert_eq!(
            (hat(0, 255), hat(127, 255), hat(128, 255)),
            (0.0, 127.0, 127.0)
        );
        assert_eq!((hat(255, 255), hat(300, 255)), (0.0, 0.0));
        assert_eq!(
            (level(255, 8), level(65535, 16), level(255, 16)),
            (255, 255, 0)
        );
    }

    #[test]
    fn snr_weights_are_the_hat_over_the_squared_slope() {
        // g(z) = 2z: slope 2 everywhere, so Snr = hat / 4 (analytic); Hat is the hat itself.
        let g: Vec<f64> = (0..256).map(|z| 2.0 * z as f64).collect();
        let snr = weight_table(&g, 255, Weights::Snr);
        let plain = weight_table(&g, 255, Weights::Hat);
        for z in 0..256 {
            assert_eq!(plain[z], hat(z as u32, 255));
            assert_eq!(snr[z], plain[z] / 4.0, "code {z}");
        }
        // A flat (or falling) stretch of the response gets no weight: its slope is not > 0.
        let flat = vec![0.0; 256];
        assert!(weight_table(&flat, 255, Weights::Snr)
            .iter()
            .all(|&w| w == 0.0));
        let s = slope_table(&g);
        assert!(s.iter().all(|&v| v == 2.0));
        assert_eq!(slope_table(&[1.0]), vec![0.0]);
    }
}
