//! CIE standard colorimetric observers: colour-matching functions x̄, ȳ, z̄ on a grid.

use serde::{Deserialize, Serialize};
use specgraph_types::SpectralGrid;

use crate::spectral::data;
use crate::spectral::resample::{resample, Interpolation};
use crate::spectral::table::TableError;

/// A standard observer. In RON a bare identifier: `observer: CIE1964_10`.
#[allow(non_camel_case_types)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Observer {
    /// CIE 1931 2° standard observer.
    #[default]
    CIE1931_2,
    /// CIE 1964 10° supplementary standard observer.
    CIE1964_10,
    /// CIE 2015 (CIE 170-2) cone-fundamental-based 2° observer.
    CIE2015_2,
    /// CIE 2015 (CIE 170-2) cone-fundamental-based 10° observer.
    CIE2015_10,
}

impl Observer {
    pub fn name(self) -> &'static str {
        match self {
            Observer::CIE1931_2 => "CIE 1931 2°",
            Observer::CIE1964_10 => "CIE 1964 10°",
            Observer::CIE2015_2 => "CIE 2015 2°",
            Observer::CIE2015_10 => "CIE 2015 10°",
        }
    }
    fn file(self) -> &'static str {
        match self {
            Observer::CIE1931_2 => "cmfs_cie1931_2deg_360_830_1nm.csv",
            Observer::CIE1964_10 => "cmfs_cie1964_10deg_360_830_1nm.csv",
            Observer::CIE2015_2 => "cmfs_cie2015_2deg_390_830_1nm.csv",
            Observer::CIE2015_10 => "cmfs_cie2015_10deg_390_830_1nm.csv",
        }
    }

    /// x̄, ȳ, z̄ on `grid`. The tables are at 1 nm, so on a 1 or 5 nm grid this is exact
    /// sub-sampling (CIE 015's 5 nm tables are the 1 nm ones sub-sampled). Outside the table's
    /// range the CMFs are taken as zero, not end-value-extended: they are physically zero there.
    pub fn cmfs(self, grid: &SpectralGrid) -> Result<Cmfs, TableError> {
        let t = data::table(self.file())?;
        let lo = t.wavelengths[0];
        let hi = t.wavelengths[t.wavelengths.len() - 1];
        let col = |j: usize| -> Vec<f64> {
            let v = resample(&t.wavelengths, &t.columns[j], grid, Interpolation::Linear);
            v.into_iter()
                .enumerate()
                .map(|(i, x)| {
                    let w = grid.wavelength(i);
                    if w < lo || w > hi {
                        0.0
                    } else {
                        x
                    }
                })
                .collect()
        };
        Ok(Cmfs {
            observer: self,
            grid: *grid,
            x: col(0),
            y: col(1),
            z: col(2),
        })
    }
}

/// Colour-matching functions sampled on a grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Cmfs {
    pub observer: Observer,
    pub grid: SpectralGrid,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
}
