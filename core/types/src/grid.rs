//! The wavelength grid Λ every spectral value of a run lives on.
//!
//! design.md §1: 380–780 nm at 5 nm (L = 81) by default; 1 nm and 10 nm (and 360–830 nm) must
//! also work. A grid is uniform and inclusive of both ends, so `L = (end − start)/step + 1`.

use serde::{Deserialize, Serialize};

/// A uniform, inclusive wavelength grid in nanometres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpectralGrid {
    pub start: f64,
    pub end: f64,
    pub step: f64,
}

/// Why a grid was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    #[error("wavelength grid step must be positive, got {0}")]
    Step(f64),
    #[error("wavelength grid {start}–{end} nm is empty or reversed")]
    Range { start: f64, end: f64 },
    #[error("wavelength grid {start}–{end} nm is not a whole number of {step} nm steps")]
    NotWhole { start: f64, end: f64, step: f64 },
    #[error("wavelength grid {start}–{end} nm lies outside 300–1000 nm, where no shipped table has data")]
    OutOfRange { start: f64, end: f64 },
    #[error("wavelength grid has {0} samples; at most 4001 are supported")]
    TooLarge(usize),
}

impl Default for SpectralGrid {
    fn default() -> Self {
        SpectralGrid::DEFAULT
    }
}

impl SpectralGrid {
    /// 380–780 nm at 5 nm: the design's default, L = 81.
    pub const DEFAULT: SpectralGrid = SpectralGrid {
        start: 380.0,
        end: 780.0,
        step: 5.0,
    };

    /// A checked grid: positive step, whole number of steps, within the data's range.
    pub fn new(start: f64, end: f64, step: f64) -> Result<Self, GridError> {
        let g = SpectralGrid { start, end, step };
        g.validate()?;
        Ok(g)
    }

    pub fn validate(&self) -> Result<(), GridError> {
        let SpectralGrid { start, end, step } = *self;
        if step.is_nan() || step <= 0.0 || !step.is_finite() {
            return Err(GridError::Step(step));
        }
        if !start.is_finite() || !end.is_finite() || end <= start {
            return Err(GridError::Range { start, end });
        }
        if start < 300.0 || end > 1000.0 {
            return Err(GridError::OutOfRange { start, end });
        }
        let n = (end - start) / step;
        if (n - n.round()).abs() > 1e-6 {
            return Err(GridError::NotWhole { start, end, step });
        }
        let len = n.round() as usize + 1;
        if len > 4001 {
            return Err(GridError::TooLarge(len));
        }
        Ok(())
    }

    /// Number of samples L.
    pub fn len(&self) -> usize {
        ((self.end - self.start) / self.step).round() as usize + 1
    }

    /// A grid always has at least two samples once validated; this exists for clippy's sake.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// λ_i = start + i·step.
    pub fn wavelength(&self, i: usize) -> f64 {
        self.start + i as f64 * self.step
    }

    pub fn wavelengths(&self) -> Vec<f64> {
        (0..self.len()).map(|i| self.wavelength(i)).collect()
    }

    /// Index of the sample at `nm`, if `nm` lies on the grid.
    pub fn index_of(&self, nm: f64) -> Option<usize> {
        let t = (nm - self.start) / self.step;
        let r = t.round();
        if (t - r).abs() < 1e-6 && r >= 0.0 && (r as usize) < self.len() {
            Some(r as usize)
        } else {
            None
        }
    }
}

impl std::fmt::Display for SpectralGrid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}–{} nm / {} nm", self.start, self.end, self.step)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_grid_has_81_samples() {
        // design.md §1: 380–780 nm at 5 nm is L = 81.
        assert_eq!(SpectralGrid::DEFAULT.len(), 81);
        assert_eq!(SpectralGrid::new(380.0, 780.0, 1.0).unwrap().len(), 401);
        assert_eq!(SpectralGrid::new(380.0, 780.0, 10.0).unwrap().len(), 41);
        assert_eq!(SpectralGrid::new(360.0, 830.0, 5.0).unwrap().len(), 95);
    }

    #[test]
    fn bad_grids_are_refused() {
        assert!(matches!(
            SpectralGrid::new(380.0, 780.0, 0.0),
            Err(GridError::Step(_))
        ));
        assert!(matches!(
            SpectralGrid::new(780.0, 380.0, 5.0),
            Err(GridError::Range { .. })
        ));
        assert!(matches!(
            SpectralGrid::new(380.0, 781.0, 5.0),
            Err(GridError::NotWhole { .. })
        ));
        assert!(matches!(
            SpectralGrid::new(200.0, 780.0, 5.0),
            Err(GridError::OutOfRange { .. })
        ));
    }

    #[test]
    fn index_of_round_trips() {
        let g = SpectralGrid::DEFAULT;
        for i in 0..g.len() {
            assert_eq!(g.index_of(g.wavelength(i)), Some(i));
        }
        assert_eq!(g.index_of(382.5), None);
    }
}
