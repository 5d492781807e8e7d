//! `led_illuminant` — an LED spectrum from its peak wavelength and width, with an optional
//! phosphor, on the run's wavelength grid (example plugin: a lab's own illuminant model).
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `peak_nm` | `450.0` | peak wavelength of the LED chip |
//! | `fwhm_nm` | `20.0` | full width at half maximum of the chip's emission |
//! | `phosphor` | `Some((peak_nm: 560.0, fwhm_nm: 110.0, ratio: 1.6))` | a broad phosphor band; `ratio` is its peak relative to the chip's; `None` for a bare LED |
//!
//! Output `out`: the SPD, normalised to 100 at 560 nm (or to a peak of 100 when the spectrum
//! is essentially zero at 560 nm), like the CIE tables.
//!
//! The chip's band is Ohno's (2005) model of an LED spectrum:
//! S(λ) = [g(λ) + 2 g(λ)⁵] / 3 with g(λ) = exp(−((λ − λ₀)/Δλ)²), where Δλ is chosen so that
//! S falls to one half at λ₀ ± FWHM/2. The phosphor is a Gaussian of the given FWHM.

use serde::{Deserialize, Serialize};
use specgraph_plugin_sdk::*;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phosphor {
    pub peak_nm: f64,
    pub fwhm_nm: f64,
    pub ratio: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LedIlluminant {
    pub peak_nm: f64,
    pub fwhm_nm: f64,
    pub phosphor: Option<Phosphor>,
}

impl Default for LedIlluminant {
    fn default() -> Self {
        LedIlluminant {
            peak_nm: 450.0,
            fwhm_nm: 20.0,
            phosphor: Some(Phosphor {
                peak_nm: 560.0,
                fwhm_nm: 110.0,
                ratio: 1.6,
            }),
        }
    }
}

/// The value u = ((λ−λ₀)/Δλ)² at which Ohno's S = (g + 2g⁵)/3 equals 1/2, found by bisection
/// on g ∈ (0, 1): (g + 2g⁵)/3 = 1/2.
fn ohno_half_width_factor() -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..100 {
        let g = 0.5 * (lo + hi);
        if (g + 2.0 * g.powi(5)) / 3.0 < 0.5 {
            lo = g;
        } else {
            hi = g;
        }
    }
    // g = exp(−u) at the half point.
    -(0.5 * (lo + hi)).ln()
}

/// Ohno (2005) LED band with the given peak and FWHM, peak value 1.
pub fn ohno_band(nm: f64, peak: f64, fwhm: f64) -> f64 {
    let u_half = ohno_half_width_factor();
    // (FWHM/2 / Δλ)² = u_half  ⇒  Δλ = FWHM / (2 √u_half).
    let dl = fwhm / (2.0 * u_half.sqrt());
    let g = (-((nm - peak) / dl).powi(2)).exp();
    (g + 2.0 * g.powi(5)) / 3.0
}

/// A Gaussian band of the given FWHM, peak value 1.
pub fn gaussian_band(nm: f64, peak: f64, fwhm: f64) -> f64 {
    let sigma = fwhm / (2.0 * (2.0 * std::f64::consts::LN_2).sqrt());
    (-0.5 * ((nm - peak) / sigma).powi(2)).exp()
}

impl LedIlluminant {
    fn spd(&self, grid: Grid) -> Vec<f64> {
        let raw = |nm: f64| {
            let mut s = ohno_band(nm, self.peak_nm, self.fwhm_nm);
            if let Some(p) = &self.phosphor {
                s += p.ratio * gaussian_band(nm, p.peak_nm, p.fwhm_nm);
            }
            s
        };
        let v: Vec<f64> = (0..grid.len()).map(|i| raw(grid.wavelength(i))).collect();
        let at560 = raw(560.0);
        let peak = v.iter().cloned().fold(0.0, f64::max);
        let norm = if at560 > 1e-6 * peak { at560 } else { peak };
        v.into_iter().map(|x| 100.0 * x / norm).collect()
    }
}

impl PluginNode for LedIlluminant {
    const TYPE: &'static str = "led_illuminant";
    const VERSION: u32 = 1;
    const DOC: &'static str = "An LED illuminant from its peak wavelength and FWHM (Ohno 2005 band model) plus an optional Gaussian phosphor; 100 at 560 nm.";

    fn inputs() -> Vec<Port> {
        Vec::new()
    }
    fn outputs() -> Vec<Port> {
        vec![Port::output(
            "out",
            PortType::Illuminant,
            "the LED's SPD on the run's grid",
        )]
    }
    fn check(&self) -> Result<(), String> {
        if !(300.0..=1000.0).contains(&self.peak_nm) {
            return Err(format!("peak_nm {} is outside 300–1000 nm", self.peak_nm));
        }
        if !(self.fwhm_nm > 0.0 && self.fwhm_nm < 500.0) {
            return Err(format!("fwhm_nm {} must be in (0, 500) nm", self.fwhm_nm));
        }
        if let Some(p) = &self.phosphor {
            if !(p.fwhm_nm > 0.0 && p.ratio >= 0.0 && (300.0..=1000.0).contains(&p.peak_nm)) {
                return Err("phosphor needs peak_nm in 300–1000, fwhm_nm > 0, ratio ≥ 0".into());
            }
        }
        Ok(())
    }
    fn evaluate(&self, cx: &Context, _inputs: &Inputs) -> Result<Outputs, String> {
        let name = format!("led:{}nm/{}nm", self.peak_nm, self.fwhm_nm);
        Ok(Outputs::new().illuminant("out", &name, cx.grid, self.spd(cx.grid)))
    }
}

declare_plugin!(name: "led", version: "0.1.0", nodes: [LedIlluminant]);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ohno_band_is_half_at_half_the_fwhm() {
        // Analytic: by construction S(λ₀ ± FWHM/2) = 1/2 and S(λ₀) = 1.
        assert!((ohno_band(450.0, 450.0, 20.0) - 1.0).abs() < 1e-12);
        assert!((ohno_band(460.0, 450.0, 20.0) - 0.5).abs() < 1e-9);
        assert!((ohno_band(440.0, 450.0, 20.0) - 0.5).abs() < 1e-9);
        assert!((gaussian_band(505.0, 560.0, 110.0) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn spd_is_normalised_to_100_at_560() {
        let grid = Grid {
            start: 380.0,
            end: 780.0,
            step: 5.0,
        };
        let out = evaluate_in_process::<LedIlluminant>("()", grid, Vec::new()).unwrap();
        let (_, _, v, shape) = &out[0];
        assert_eq!(shape, &[1, 81, 1]);
        assert!((v[36] - 100.0).abs() < 1e-9, "{}", v[36]); // 380 + 36·5 = 560 nm
    }
}
