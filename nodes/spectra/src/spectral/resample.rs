//! Resampling tabulated spectra onto the run's [`SpectralGrid`].
//!
//! CIE 015:2018 §7.2 and the data README: interpolate linearly for illuminant tables (their
//! lines must not ring), use Sprague (CIE 167:2005) for smooth data such as reflectances and
//! CMFs when the source step is uniform; outside a table's range repeat the end values.

use specgraph_types::SpectralGrid;

use super::table::{SpectralTable, TableError};

/// How to interpolate between tabulated wavelengths. In RON a bare identifier: `Sprague`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Interpolation {
    /// Piecewise linear: for SPDs with lines (CIE 015 §7.2.2).
    #[default]
    Linear,
    /// Sprague's fifth-order interpolation (CIE 167:2005) for smooth data. Needs a uniform
    /// source step and at least 6 points; otherwise linear interpolation is used.
    Sprague,
}

/// Linear interpolation of `(wl, v)` at `x`, repeating the end values outside the range.
pub fn interp_linear(wl: &[f64], v: &[f64], x: f64) -> f64 {
    debug_assert_eq!(wl.len(), v.len());
    match wl.len() {
        0 => 0.0,
        1 => v[0],
        n => {
            if x <= wl[0] {
                return v[0];
            }
            if x >= wl[n - 1] {
                return v[n - 1];
            }
            // Index of the first wavelength above x.
            let hi = wl.partition_point(|&w| w <= x).min(n - 1);
            let lo = hi - 1;
            let t = (x - wl[lo]) / (wl[hi] - wl[lo]);
            v[lo] + t * (v[hi] - v[lo])
        }
    }
}

/// Uniform step of `wl`, if it has one (relative tolerance 1e-6 of the step).
pub fn uniform_step(wl: &[f64]) -> Option<f64> {
    if wl.len() < 2 {
        return None;
    }
    let step = wl[1] - wl[0];
    wl.windows(2)
        .all(|w| ((w[1] - w[0]) - step).abs() <= 1e-6 * step.abs().max(1e-9))
        .then_some(step)
}

/// Sprague (1880) interpolation of uniformly spaced data, as specified by CIE 167:2005
/// (§4.2, Table 1–2): the table is first extended by two points at each end with the CIE's
/// extrapolation coefficients (each row sums to 209, so constants are reproduced), then each
/// interval is a quintic through six neighbouring points that passes through the data.
#[derive(Clone, Debug)]
pub struct Sprague {
    x0: f64,
    step: f64,
    /// The data with two extrapolated points on each side: `r[k + 2]` is sample k.
    r: Vec<f64>,
}

/// CIE 167:2005 Table 2: coefficients giving r₋₂, r₋₁ (from the first six samples) and
/// rₙ₊₁, rₙ₊₂ (from the last six), all over 209.
const SPRAGUE_EXTRAPOLATION: [[f64; 6]; 4] = [
    [884.0, -1960.0, 3033.0, -2648.0, 1080.0, -180.0],
    [508.0, -540.0, 488.0, -367.0, 144.0, -24.0],
    [-24.0, 144.0, -367.0, 488.0, -540.0, 508.0],
    [-180.0, 1080.0, -2648.0, 3033.0, -1960.0, 884.0],
];

impl Sprague {
    /// `None` when the data is not uniformly spaced or has fewer than six points.
    pub fn new(wl: &[f64], v: &[f64]) -> Option<Sprague> {
        let n = wl.len();
        if n < 6 || v.len() != n {
            return None;
        }
        let step = uniform_step(wl)?;
        let dot =
            |c: &[f64; 6], y: &[f64]| c.iter().zip(y).map(|(a, b)| a * b).sum::<f64>() / 209.0;
        let mut r = Vec::with_capacity(n + 4);
        r.push(dot(&SPRAGUE_EXTRAPOLATION[0], &v[..6]));
        r.push(dot(&SPRAGUE_EXTRAPOLATION[1], &v[..6]));
        r.extend_from_slice(v);
        r.push(dot(&SPRAGUE_EXTRAPOLATION[2], &v[n - 6..]));
        r.push(dot(&SPRAGUE_EXTRAPOLATION[3], &v[n - 6..]));
        Some(Sprague { x0: wl[0], step, r })
    }

    /// The interpolant at `x`; the end values are repeated outside the data's range.
    pub fn eval(&self, x: f64) -> f64 {
        let n = self.r.len() - 4;
        let t = (x - self.x0) / self.step;
        if t.is_nan() || t <= 0.0 {
            return self.r[2];
        }
        if t >= (n - 1) as f64 {
            return self.r[n + 1];
        }
        // Interval j (samples j, j+1), local coordinate X in [0, 1).
        let j = (t.floor() as usize).min(n - 2);
        let xx = t - j as f64;
        let i = j + 2;
        let r = &self.r;
        // CIE 167:2005 eq. 3: the quintic's coefficients from r[i-2..=i+3].
        let a0 = r[i];
        let a1 = (2.0 * r[i - 2] - 16.0 * r[i - 1] + 16.0 * r[i + 1] - 2.0 * r[i + 2]) / 24.0;
        let a2 = (-r[i - 2] + 16.0 * r[i - 1] - 30.0 * r[i] + 16.0 * r[i + 1] - r[i + 2]) / 24.0;
        let a3 = (-9.0 * r[i - 2] + 39.0 * r[i - 1] - 70.0 * r[i] + 66.0 * r[i + 1]
            - 33.0 * r[i + 2]
            + 7.0 * r[i + 3])
            / 24.0;
        let a4 = (13.0 * r[i - 2] - 64.0 * r[i - 1] + 126.0 * r[i] - 124.0 * r[i + 1]
            + 61.0 * r[i + 2]
            - 12.0 * r[i + 3])
            / 24.0;
        let a5 = (-5.0 * r[i - 2] + 25.0 * r[i - 1] - 50.0 * r[i] + 50.0 * r[i + 1]
            - 25.0 * r[i + 2]
            + 5.0 * r[i + 3])
            / 24.0;
        a0 + xx * (a1 + xx * (a2 + xx * (a3 + xx * (a4 + xx * a5))))
    }
}

/// `(wl, v)` evaluated at the wavelengths `at`.
pub fn resample_at(wl: &[f64], v: &[f64], at: &[f64], how: Interpolation) -> Vec<f64> {
    if how == Interpolation::Sprague {
        if let Some(s) = Sprague::new(wl, v) {
            return at.iter().map(|&x| s.eval(x)).collect();
        }
    }
    at.iter().map(|&x| interp_linear(wl, v, x)).collect()
}

/// One column resampled onto `grid`.
pub fn resample(wl: &[f64], v: &[f64], grid: &SpectralGrid, how: Interpolation) -> Vec<f64> {
    resample_at(wl, v, &grid.wavelengths(), how)
}

/// The interpolation from `from` to `to` as a row-major `to.len() × from.len()` matrix `P`
/// (`values_on_to = P · values_on_from`). Both interpolations are linear in the data, so `P`
/// is built by interpolating the unit vectors; it is what turns fine-resolution tristimulus
/// weights into weights on the run's grid (ASTM E308-style, see `colour::xyz`).
pub fn interpolation_matrix(
    from: &SpectralGrid,
    to: &SpectralGrid,
    how: Interpolation,
) -> Vec<f64> {
    let (l, f) = (from.len(), to.len());
    let wl = from.wavelengths();
    let at = to.wavelengths();
    let mut p = vec![0.0; f * l];
    let mut e = vec![0.0; l];
    for i in 0..l {
        e[i] = 1.0;
        for (fi, v) in resample_at(&wl, &e, &at, how).into_iter().enumerate() {
            p[fi * l + i] = v;
        }
        e[i] = 0.0;
    }
    p
}

/// The integration grid for a run grid: the same range at ≤ 1 nm steps, containing every
/// sample of `grid` (5 nm → 1 nm, 10 nm → 1 nm, 2.5 nm → 0.8333 nm, 1 nm → itself).
pub fn fine_grid(grid: &SpectralGrid) -> SpectralGrid {
    let k = (grid.step / 1.0 - 1e-9).ceil().max(1.0);
    SpectralGrid {
        start: grid.start,
        end: grid.end,
        step: grid.step / k,
    }
}

impl SpectralTable {
    /// Refuse a table that does not overlap the grid at all: repeating end values across the
    /// whole grid would silently make up data.
    pub fn check_overlap(&self, grid: &SpectralGrid) -> Result<(), TableError> {
        let lo = self.wavelengths.first().copied().unwrap_or(f64::NAN);
        let hi = self.wavelengths.last().copied().unwrap_or(f64::NAN);
        if !(hi >= grid.start && lo <= grid.end) {
            return Err(TableError::OutOfRange {
                file: self.source.clone(),
                line: self.lines.first().copied().unwrap_or(1),
                lo,
                hi,
                grid: grid.to_string(),
            });
        }
        Ok(())
    }

    /// Column `j` on `grid`.
    pub fn resampled(&self, j: usize, grid: &SpectralGrid, how: Interpolation) -> Vec<f64> {
        resample(&self.wavelengths, &self.columns[j], grid, how)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_interpolation_is_exact_on_a_line_and_holds_the_ends() {
        // Analytic: a linear function is reproduced exactly; CIE 015 end-value extension.
        let wl = [400.0, 410.0, 430.0];
        let v = [1.0, 2.0, 4.0];
        assert_eq!(interp_linear(&wl, &v, 405.0), 1.5);
        assert_eq!(interp_linear(&wl, &v, 420.0), 3.0);
        assert_eq!(interp_linear(&wl, &v, 300.0), 1.0);
        assert_eq!(interp_linear(&wl, &v, 900.0), 4.0);
        assert_eq!(interp_linear(&wl, &v, 410.0), 2.0);
    }

    #[test]
    fn sprague_passes_through_the_data_and_reproduces_low_order_polynomials() {
        // Analytic: Sprague interpolation is exact at the nodes, and the interior quintic
        // reproduces polynomials up to degree 3 exactly (CIE 167:2005 §4.2); the extrapolation
        // coefficients reproduce constants (rows sum to 209).
        let wl: Vec<f64> = (0..20).map(|i| 400.0 + 10.0 * i as f64).collect();
        let cubic = |x: f64| {
            let t = (x - 400.0) / 100.0;
            1.0 + 0.5 * t - 0.25 * t * t + 0.125 * t * t * t
        };
        let v: Vec<f64> = wl.iter().map(|&x| cubic(x)).collect();
        let s = Sprague::new(&wl, &v).unwrap();
        for (x, y) in wl.iter().zip(&v) {
            assert!((s.eval(*x) - y).abs() < 1e-12);
        }
        for k in 0..180 {
            let x = 420.0 + k as f64 * 0.77;
            assert!((s.eval(x) - cubic(x)).abs() < 1e-12, "{x}");
        }
        let c = Sprague::new(&wl, &[3.5; 20]).unwrap();
        assert!((c.eval(401.3) - 3.5).abs() < 1e-12 && (c.eval(585.5) - 3.5).abs() < 1e-12);
    }

    #[test]
    fn interpolation_matrix_matches_direct_interpolation() {
        // Round trip: P · v equals interpolating v directly, for both methods.
        let from = SpectralGrid::new(380.0, 780.0, 10.0).unwrap();
        let to = fine_grid(&from);
        assert_eq!(to.step, 1.0);
        let v: Vec<f64> = (0..from.len())
            .map(|i| ((i * 7919) % 13) as f64 / 13.0)
            .collect();
        for how in [Interpolation::Linear, Interpolation::Sprague] {
            let p = interpolation_matrix(&from, &to, how);
            let direct = resample(&from.wavelengths(), &v, &to, how);
            for (f, d) in direct.iter().enumerate() {
                let pv: f64 = (0..from.len()).map(|i| p[f * from.len() + i] * v[i]).sum();
                assert!((pv - d).abs() < 1e-12);
            }
        }
    }
}
