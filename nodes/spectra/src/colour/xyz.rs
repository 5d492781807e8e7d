//! Tristimulus integration (CIE 015:2018 §7.1, eq. 7.1–7.3):
//!
//! X = k Σ_λ S(λ) R(λ) x̄(λ) Δλ,  Y, Z likewise,  k = 100 / Σ_λ S(λ) ȳ(λ) Δλ,
//!
//! so that the perfect reflecting diffuser (R = 1) has Y = 100. Δλ cancels in the ratio.
//!
//! Three settings (`Integration`):
//! - `Auto` (default): `Grid` — the CIE 015 sum, what colour-science's `sd_to_XYZ` and the
//!   CIE's own tables compute — whenever the run grid samples every datum of the illuminant
//!   (its table or CSV rows within the run's range all lie on the grid: FL11's 5 nm table on a
//!   5 or 1 nm grid; an analytic E or Planck SPD on a grid of ≤ 5 nm, the CIE 015 §7.1 step; an
//!   SPD computed by another node, known only on the grid); `Fine` otherwise, i.e. on grids
//!   coarser than the data (FL11 on 10 nm), where the plain sum would miss lines that fall
//!   between samples. [`Integration::resolve`] makes the choice.
//! - `Fine`: the sum runs at ≤ 1 nm (CIE 015 §7.1 recommends 1 nm) whatever the run
//!   grid. The SPD is taken at its source resolution (re-evaluated from its spec, linearly
//!   interpolated, see `spectral::illuminants::fine_spd`), the CMFs at their native 1 nm, and
//!   the reflectance — known only on the run grid — is Sprague-interpolated (CIE 167). Because
//!   that interpolation is linear in the reflectance samples, the result is a 3×L weight matrix
//!   on the run grid, W = k · (S x̄)ᵀ_fine · P (P: grid → fine interpolation), exactly like the
//!   ASTM E308 weighting tables but computed for any grid and illuminant. A spiky SPD (FL11)
//!   on a 10 nm grid therefore keeps its lines.
//! - `Grid`: the plain sum on the run grid with the SPD and CMFs sampled there (CIE 015 §7.1
//!   at Δλ = the grid step). At 10 nm it misses the lines of FL11 by several ΔE00.

use std::path::Path;

use serde::{Deserialize, Serialize};
use specgraph_types::{ChannelLayout, Illuminant, LinearMap, SpectralGrid};

use super::observer::{Cmfs, Observer};
use crate::spectral::illuminants::{fine_spd, IlluminantSpec};
use crate::spectral::resample::{fine_grid, interpolation_matrix, Interpolation};
use crate::spectral::table::TableError;

/// How tristimulus sums are taken; see the module doc. In RON: `integration: Fine`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Integration {
    /// `Grid` when the run grid samples all the illuminant's data, else `Fine`.
    #[default]
    Auto,
    Fine,
    Grid,
}

/// Largest grid step at which an analytic SPD (E, Planck) is summed on the grid by `Auto`:
/// CIE 015:2018 §7.1 gives 5 nm as the interval for summation of smooth spectra.
pub const AUTO_ANALYTIC_MAX_STEP_NM: f64 = 5.0;

impl Integration {
    /// `Grid` or `Fine`: what `self` means for `illum` (module doc). `Auto` picks `Grid` when
    /// every wavelength at which the illuminant's spec is tabulated, inside the run's range,
    /// is a sample of the run grid — the plain sum then sees every datum, and it is the CIE 015
    /// sum colour-science computes — and `Fine` when the grid is coarser than the data or
    /// falls between them. An illuminant whose name is no spec (computed by another node) is
    /// known only on the grid: `Grid`.
    pub fn resolve(self, illum: &Illuminant, base: &Path) -> Integration {
        if self != Integration::Auto {
            return self;
        }
        let grid = illum.grid;
        let Ok(spec) = IlluminantSpec::parse(&illum.name) else {
            return Integration::Grid;
        };
        match spec.tabulated_wavelengths(base) {
            Ok(None) => {
                if grid.step <= AUTO_ANALYTIC_MAX_STEP_NM + 1e-9 {
                    Integration::Grid
                } else {
                    Integration::Fine
                }
            }
            Ok(Some(wl)) => {
                let eps = 1e-6;
                let on_grid = wl
                    .iter()
                    .filter(|&&w| w >= grid.start - eps && w <= grid.end + eps)
                    .all(|&w| {
                        let k = (w - grid.start) / grid.step;
                        (k - k.round()).abs() * grid.step < eps
                    });
                if on_grid {
                    Integration::Grid
                } else {
                    Integration::Fine
                }
            }
            // Unreadable data: the fine route falls back to the grid values itself.
            Err(_) => Integration::Fine,
        }
    }
}

/// Per-wavelength weights `k S(λ) x̄(λ)` (and ȳ, z̄) on the run grid: tristimulus values are
/// then one dot product per channel, and the 3×L weight matrix is the linear map Step B
/// composes with.
#[derive(Clone, Debug, PartialEq)]
pub struct TristimulusWeights {
    pub grid: SpectralGrid,
    /// Row-major 3×L.
    pub w: Vec<f64>,
    /// XYZ of the perfect reflecting diffuser under this illuminant (Y = 100).
    pub white: [f64; 3],
}

impl TristimulusWeights {
    /// Plain summation on the CMFs' grid (`Integration::Grid`).
    pub fn new(cmfs: &Cmfs, illuminant: &[f64]) -> TristimulusWeights {
        let l = cmfs.grid.len();
        let norm: f64 = (0..l).map(|i| illuminant[i] * cmfs.y[i]).sum();
        let k = if norm > 0.0 { 100.0 / norm } else { 0.0 };
        let mut w = Vec::with_capacity(3 * l);
        for bar in [&cmfs.x, &cmfs.y, &cmfs.z] {
            w.extend((0..l).map(|i| k * illuminant[i] * bar[i]));
        }
        let white = [0, 1, 2].map(|c| w[c * l..(c + 1) * l].iter().sum());
        TristimulusWeights {
            grid: cmfs.grid,
            w,
            white,
        }
    }

    /// Weights on `grid` from a summation on the finer grid of `fine_cmfs` with the SPD
    /// `fine_spd` there, the reflectance interpolated from `grid` by Sprague (module doc).
    pub fn from_fine(
        grid: &SpectralGrid,
        fine_cmfs: &Cmfs,
        fine_spd: &[f64],
    ) -> TristimulusWeights {
        let fine = fine_cmfs.grid;
        if fine == *grid {
            return TristimulusWeights::new(fine_cmfs, fine_spd);
        }
        let (l, f) = (grid.len(), fine.len());
        let p = interpolation_matrix(grid, &fine, Interpolation::Sprague);
        let norm: f64 = (0..f).map(|j| fine_spd[j] * fine_cmfs.y[j]).sum();
        let k = if norm > 0.0 { 100.0 / norm } else { 0.0 };
        let mut w = vec![0.0; 3 * l];
        for (c, bar) in [&fine_cmfs.x, &fine_cmfs.y, &fine_cmfs.z]
            .iter()
            .enumerate()
        {
            // Sequential sums in a fixed order: the weights are bit-identical on every run.
            for j in 0..f {
                let sj = k * fine_spd[j] * bar[j];
                if sj == 0.0 {
                    continue;
                }
                let row = &p[j * l..(j + 1) * l];
                for (wi, pi) in w[c * l..(c + 1) * l].iter_mut().zip(row) {
                    *wi += sj * pi;
                }
            }
        }
        // The white is the fine sum itself: Sprague reproduces a constant reflectance exactly.
        let white = [&fine_cmfs.x, &fine_cmfs.y, &fine_cmfs.z]
            .map(|bar| (0..f).map(|j| k * fine_spd[j] * bar[j]).sum());
        TristimulusWeights {
            grid: *grid,
            w,
            white,
        }
    }

    /// Weights for reflectances on `illum.grid` under `illum` for `observer`. `base` resolves a
    /// `csv:` illuminant spec (the graph's folder).
    pub fn for_illuminant(
        observer: Observer,
        illum: &Illuminant,
        base: &Path,
        how: Integration,
    ) -> Result<TristimulusWeights, TableError> {
        let grid = illum.grid;
        match how.resolve(illum, base) {
            Integration::Grid | Integration::Auto => Ok(TristimulusWeights::new(
                &observer.cmfs(&grid)?,
                &illum.values,
            )),
            Integration::Fine => {
                let fine = fine_grid(&grid);
                let cmfs = observer.cmfs(&fine)?;
                let (spd, _) = fine_spd(illum, base, &fine);
                Ok(TristimulusWeights::from_fine(&grid, &cmfs, &spd))
            }
        }
    }

    /// Weights for **radiances** I(λ) = E(λ) r(λ) already multiplied by the illuminant (the
    /// output of `illuminant_multiply`): X = k Σ I(λ) x̄(λ), k = 100 / Σ E(λ) ȳ(λ), so the
    /// perfect diffuser under `illum` still has Y = 100 and the white is the same as for
    /// [`for_illuminant`](Self::for_illuminant). With `Grid` the two routes agree exactly
    /// (k E x̄ · r = k x̄ · E r); with `Fine` the radiance is Sprague-interpolated as a whole,
    /// which is as good as the grid's sampling of E (a 5 nm grid keeps the CIE tables' 5 nm lines;
    /// the reflectance route, which re-evaluates E at 1 nm, is preferable on coarse grids).
    pub fn for_radiance(
        observer: Observer,
        illum: &Illuminant,
        base: &Path,
        how: Integration,
    ) -> Result<TristimulusWeights, TableError> {
        let grid = illum.grid;
        let (fine, cmfs, spd) = match how.resolve(illum, base) {
            Integration::Grid | Integration::Auto => {
                (grid, observer.cmfs(&grid)?, illum.values.clone())
            }
            Integration::Fine => {
                let fine = fine_grid(&grid);
                let cmfs = observer.cmfs(&fine)?;
                let (spd, _) = fine_spd(illum, base, &fine);
                (fine, cmfs, spd)
            }
        };
        let f = fine.len();
        let norm: f64 = (0..f).map(|j| spd[j] * cmfs.y[j]).sum();
        let k = if norm > 0.0 { 100.0 / norm } else { 0.0 };
        let white =
            [&cmfs.x, &cmfs.y, &cmfs.z].map(|bar| (0..f).map(|j| k * spd[j] * bar[j]).sum());
        let l = grid.len();
        let mut w = vec![0.0; 3 * l];
        if fine == grid {
            for (c, bar) in [&cmfs.x, &cmfs.y, &cmfs.z].iter().enumerate() {
                for i in 0..l {
                    w[c * l + i] = k * bar[i];
                }
            }
        } else {
            let p = interpolation_matrix(&grid, &fine, Interpolation::Sprague);
            for (c, bar) in [&cmfs.x, &cmfs.y, &cmfs.z].iter().enumerate() {
                for j in 0..f {
                    let sj = k * bar[j];
                    if sj == 0.0 {
                        continue;
                    }
                    let row = &p[j * l..(j + 1) * l];
                    for (wi, pi) in w[c * l..(c + 1) * l].iter_mut().zip(row) {
                        *wi += sj * pi;
                    }
                }
            }
        }
        Ok(TristimulusWeights { grid, w, white })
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

    /// The weights as the per-pixel linear map spectral(grid) → XYZ, for Step B's composition
    /// `CMFᵀ · diag(E) · W_v` (design.md §1).
    pub fn linear_map(&self, observer: Observer) -> LinearMap {
        LinearMap {
            input: ChannelLayout::Spectral(self.grid),
            output: ChannelLayout::Xyz {
                observer: observer.name().into(),
                white: self.white,
            },
            data: self.w.clone(),
        }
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

/// CIE 1976 UCS u′, v′ of XYZ (CIE 015:2018 eq. 8.12); (0, 0) for black.
pub fn uv_prime(xyz: [f64; 3]) -> (f64, f64) {
    let d = xyz[0] + 15.0 * xyz[1] + 3.0 * xyz[2];
    if d <= 0.0 {
        (0.0, 0.0)
    } else {
        (4.0 * xyz[0] / d, 9.0 * xyz[1] / d)
    }
}

/// u′v′ of a chromaticity x, y.
pub fn xy_to_uv_prime(x: f64, y: f64) -> (f64, f64) {
    let d = -2.0 * x + 12.0 * y + 3.0;
    (4.0 * x / d, 9.0 * y / d)
}

/// XYZ with luminance `y_lum` from a chromaticity x, y.
pub fn xy_to_xyz(x: f64, y: f64, y_lum: f64) -> [f64; 3] {
    if y <= 0.0 {
        return [0.0; 3];
    }
    [x * y_lum / y, y_lum, (1.0 - x - y) * y_lum / y]
}
