//! Resampling tabulated spectra onto the run's [`SpectralGrid`].
//!
//! CIE 015:2018 §7.2 and the data README: interpolate linearly for illuminant tables (their
//! lines must not ring), use Sprague (CIE 167:2005) for smooth data such as reflectances and
//! CMFs when the source step is uniform; outside a table's range repeat the end values.

use specgraph_core::SpectralGrid;

use super::table::{SpectralTable, TableError};

/// How to interpolate between tabulated wavelengths.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Interpolation {
    /// Piecewise linear.
    #[default]
    Linear,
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

/// One column resampled onto `grid`.
pub fn resample(wl: &[f64], v: &[f64], grid: &SpectralGrid, _how: Interpolation) -> Vec<f64> {
    (0..grid.len())
        .map(|i| interp_linear(wl, v, grid.wavelength(i)))
        .collect()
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
}
