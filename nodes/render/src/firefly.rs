//! Firefly control: two biased estimators a user may turn on to trade a little energy (or a
//! little sharpness of caustics) for far less noise. Both are off by default, and off they
//! leave every bit of a render as it was.
//!
//! - **Indirect clamp** (`clamp_indirect`): a path's indirect radiance — the light that reached
//!   the camera by way of two or more surfaces — is scaled down so that its band-mean is at most
//!   the limit. The scale is one factor for all N bands, so the band ratios (the colour, after
//!   Step B) are kept; a per-band clamp would bleach a bright coloured caustic towards grey.
//!   Direct light (the first hit's NEE and the environment its BSDF-sampled ray sees, the
//!   background) is never clamped, so an image with no indirect light is unchanged. The energy
//!   removed is reported. Cycles' "Clamp Indirect" works per contribution; this clamps the sum
//!   of a path's indirect contributions, so no sample's indirect light exceeds the limit.
//! - **Path regularisation** (`regularise`, Kaplanyan & Dachsbacher 2013, "Path Space
//!   Regularization for Holistic and Robust Light Transport", CGF 32(2)): once a path has left a
//!   rough vertex (diffuse, or a lobe of roughness ≥ the minimum), every later near-specular
//!   vertex is shaded with its GGX roughness raised to the minimum. A mirror seen from a diffuse
//!   floor then has a lobe next-event estimation can reach, so a caustic of a small bright lamp
//!   is estimated by light sampling instead of by the rare BSDF sample that hits the lamp. The
//!   caustic is blurred by the roughened lobe (the bias); mirrors seen directly stay sharp.

use crate::bands::Bands;
use crate::error::RenderError;

/// The two biased firefly controls of a render; `None` = off (the default).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FireflyControl {
    /// The largest band-mean a path's indirect radiance may have.
    pub clamp_indirect: Option<f32>,
    /// The GGX roughness α near-specular vertices are raised to after a rough vertex.
    pub regularise: Option<f32>,
}

impl FireflyControl {
    /// Either control on.
    pub fn any(&self) -> bool {
        self.clamp_indirect.is_some() || self.regularise.is_some()
    }

    pub fn check(&self) -> Result<(), RenderError> {
        if let Some(c) = self.clamp_indirect {
            if !(c.is_finite() && c > 0.0) {
                return Err(RenderError::Invalid(format!(
                    "clamp_indirect must be a finite band-mean radiance > 0 (or None), got {c}"
                )));
            }
        }
        if let Some(r) = self.regularise {
            if !(r.is_finite() && r > crate::bsdf::DELTA_ALPHA && r <= 1.0) {
                return Err(RenderError::Invalid(format!(
                    "regularise must be a GGX roughness in ({}, 1] (or None), got {r}",
                    crate::bsdf::DELTA_ALPHA
                )));
            }
        }
        Ok(())
    }
}

/// `c` scaled by one factor so that its band-mean over the first `n` bands is at most `limit`,
/// and the band-mean that scaling removed (0 when `c` was within the limit).
#[inline]
pub fn clamp_band_mean<const C: usize>(c: Bands<C>, n: usize, limit: f32) -> (Bands<C>, f32) {
    let mean = c.sum() / n.max(1) as f32;
    if mean > limit {
        (c.scale(limit / mean), mean - limit)
    } else {
        (c, 0.0)
    }
}

/// Fixed-point scale of the energy tallies: integer sums are exact in any order, so a render's
/// tallies are the same bits whatever its tiles, threads or shards.
const ENERGY_UNIT: f64 = (1u64 << 20) as f64;

#[inline]
fn fixed(v: f32) -> u128 {
    // `as` saturates: a non-finite or negative value (never a kept sample's) adds nothing.
    (v as f64 * ENERGY_UNIT).round().max(0.0) as u128
}

/// What the firefly controls did in one render (or shard): what the run report prints.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FireflyStats {
    /// Paths (samples) traced.
    pub paths: u64,
    /// Paths whose indirect radiance was clamped.
    pub clamped: u64,
    /// Vertices shaded with a raised roughness.
    pub regularised: u64,
    /// Σ band-mean of every path's radiance before the clamp, in 2⁻²⁰ units.
    pub energy: u128,
    /// Σ band-mean the clamp removed, in 2⁻²⁰ units.
    pub removed: u128,
}

impl FireflyStats {
    /// One path: its radiance's band-mean before the clamp, what the clamp removed, and how
    /// many of its vertices were regularised.
    #[inline]
    pub fn add_path(&mut self, mean_before: f32, removed: f32, regularised: u32) {
        self.paths += 1;
        self.clamped += (removed > 0.0) as u64;
        self.regularised += regularised as u64;
        self.energy += fixed(mean_before);
        self.removed += fixed(removed);
    }

    pub fn merge(&mut self, o: &FireflyStats) {
        self.paths += o.paths;
        self.clamped += o.clamped;
        self.regularised += o.regularised;
        self.energy += o.energy;
        self.removed += o.removed;
    }

    /// The fraction of the unclamped image's energy the clamp removed.
    pub fn removed_fraction(&self) -> f64 {
        if self.energy == 0 {
            0.0
        } else {
            self.removed as f64 / self.energy as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_clamp_keeps_band_ratios_and_caps_the_mean() {
        // c = (1, 2, 6): mean 3. A limit of 1.5 halves every band: (0.5, 1, 3), ratios 1:2:6,
        // mean 1.5, 1.5 removed. A limit above the mean changes nothing.
        let c = Bands::<4>::from_slice(&[1.0, 2.0, 6.0]);
        let (k, removed) = clamp_band_mean(c, 3, 1.5);
        assert_eq!(&k.0[..3], &[0.5, 1.0, 3.0]);
        assert_eq!(removed, 1.5);
        assert_eq!(clamp_band_mean(c, 3, 3.0), (c, 0.0));
    }

    #[test]
    fn tallies_sum_exactly_in_any_order() {
        let paths = [
            (0.3f32, 0.0f32, 0u32),
            (12.5, 10.5, 1),
            (1e-3, 0.0, 2),
            (7.0, 2.0, 0),
        ];
        let mut forward = FireflyStats::default();
        for &(m, r, g) in &paths {
            forward.add_path(m, r, g);
        }
        let (mut a, mut b) = (FireflyStats::default(), FireflyStats::default());
        for &(m, r, g) in paths.iter().rev().take(2) {
            a.add_path(m, r, g);
        }
        for &(m, r, g) in paths.iter().take(2) {
            b.add_path(m, r, g);
        }
        b.merge(&a);
        assert_eq!(forward, b);
        assert_eq!(
            (forward.paths, forward.clamped, forward.regularised),
            (4, 2, 3)
        );
        // 12.5/19.801 of the energy was removed: (10.5 + 2) / (0.3 + 12.5 + 0.001 + 7).
        let want = 12.5 / 19.801;
        assert!(
            (forward.removed_fraction() - want).abs() < 1e-6,
            "{}",
            forward.removed_fraction()
        );
    }

    #[test]
    fn bad_limits_are_clear_errors() {
        for (f, needle) in [
            (
                FireflyControl {
                    clamp_indirect: Some(0.0),
                    regularise: None,
                },
                "clamp_indirect",
            ),
            (
                FireflyControl {
                    clamp_indirect: Some(f32::NAN),
                    regularise: None,
                },
                "clamp_indirect",
            ),
            (
                FireflyControl {
                    clamp_indirect: None,
                    regularise: Some(0.0),
                },
                "regularise",
            ),
            (
                FireflyControl {
                    clamp_indirect: None,
                    regularise: Some(1.5),
                },
                "regularise",
            ),
        ] {
            let e = f.check().unwrap_err().to_string();
            assert!(e.contains(needle), "{f:?}: {e}");
        }
        FireflyControl {
            clamp_indirect: Some(4.0),
            regularise: Some(0.2),
        }
        .check()
        .unwrap();
    }
}
