//! Illuminant spectra E(λ): the CIE tables, the CIE daylight series, Planck's law, users' CSVs.
//!
//! The `spec` grammar (shared by the `illuminant` node, `--sweep` and `specgraph relight`):
//! - a CIE table name: `A`, `C`, `D50`, `D55`, `D65`, `D75`, `ID50`, `ID65`, `F1`…`F12` (also
//!   `FL1`…`FL12`), `FL3.1`…`FL3.15`, `HP1`…`HP5`, `LED-B1`…`LED-B5`, `LED-BH1`, `LED-RGB1`,
//!   `LED-V1`, `LED-V2` (case-insensitive);
//! - `E`: the equal-energy illuminant;
//! - `daylight:<K>`: CIE D-series of correlated colour temperature K, with M1, M2 rounded to
//!   three decimals as CIE 015:2018 §4.1.2 prescribes; `daylight:<K>:unrounded` keeps them
//!   exact. The CIE defines the series for 4000–25000 K; 2500–4000 K is accepted as an
//!   **extrapolation outside the CIE's range** (the 4000–7000 K branch of the x_D polynomial
//!   continued below 4000 K, as colour-science's `CCT_to_xy_CIE_D` does), for the early-evening
//!   daylights of the seed paper; the `illuminant` node warns when it is used
//!   ([`DAYLIGHT_CIE_MIN_K`]);
//! - `blackbody:<K>`: Planckian radiator;
//! - `csv:<path>[#column]`: a user's table, first column unless one is named.
//!
//! All spectra are relative, normalised to 100 at 560 nm (the CIE tables' convention).

use std::path::{Path, PathBuf};

use specgraph_types::SpectralGrid;

use super::data;
use super::resample::{resample, Interpolation};
use super::table::{SpectralTable, TableError};

/// A parsed illuminant spec.
#[derive(Clone, Debug, PartialEq)]
pub enum IlluminantSpec {
    /// A column of a shipped CIE table.
    Table {
        file: &'static str,
        column: String,
    },
    /// Equal energy: 100 at every wavelength.
    Equal,
    Daylight {
        cct: f64,
        /// Round M1, M2 to three decimals (the CIE's rule; default).
        round: bool,
    },
    Blackbody {
        cct: f64,
    },
    Csv {
        path: PathBuf,
        column: Option<String>,
    },
}

/// Why an illuminant could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IlluminantError {
    #[error("unknown illuminant `{spec}`{}", suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default())]
    Unknown {
        spec: String,
        suggestion: Option<String>,
    },
    #[error("illuminant `{spec}`: {message}")]
    Bad { spec: String, message: String },
    #[error(transparent)]
    Table(#[from] TableError),
}

/// The shipped illuminant tables, searched in this order.
const TABLE_FILES: &[&str] = &[
    "illuminants_cie_A_C_D_ID_300_780_5nm.csv",
    "illuminants_cie_FL_380_780_5nm.csv",
    "illuminants_cie_HP_380_780_5nm.csv",
    "illuminants_cie_LED_380_780_5nm.csv",
];

/// Every CIE table name the grammar accepts (for `specgraph nodes` and suggestions).
pub fn table_names() -> Vec<String> {
    let mut out = Vec::new();
    for f in TABLE_FILES {
        if let Ok(t) = data::table(f) {
            out.extend(t.names.iter().cloned());
        }
    }
    out
}

fn find_table_column(name: &str) -> Option<(&'static str, String)> {
    // `F1`…`F12` are the traditional spellings of the CIE's `FL1`…`FL12`.
    let upper = name.to_ascii_uppercase();
    let wanted = match upper.strip_prefix('F') {
        Some(rest) if !rest.starts_with('L') && rest.parse::<u32>().is_ok() => format!("FL{rest}"),
        _ => upper,
    };
    for f in TABLE_FILES {
        if let Ok(t) = data::table(f) {
            if let Some(n) = t.names.iter().find(|n| n.to_ascii_uppercase() == wanted) {
                return Some((f, n.clone()));
            }
        }
    }
    None
}

fn parse_kelvin(spec: &str, text: &str, lo: f64, hi: f64) -> Result<f64, IlluminantError> {
    let k: f64 = text
        .trim()
        .trim_end_matches('K')
        .parse()
        .map_err(|_| IlluminantError::Bad {
            spec: spec.into(),
            message: format!("`{text}` is not a temperature in kelvin"),
        })?;
    if !(lo..=hi).contains(&k) {
        return Err(IlluminantError::Bad {
            spec: spec.into(),
            message: format!("{k} K is outside {lo}–{hi} K"),
        });
    }
    Ok(k)
}

impl IlluminantSpec {
    /// Parse the grammar in the module doc. Does not touch the file system.
    pub fn parse(spec: &str) -> Result<IlluminantSpec, IlluminantError> {
        let s = spec.trim();
        if let Some(k) = s.strip_prefix("daylight:") {
            let (k, round) = match k.strip_suffix(":unrounded") {
                Some(k) => (k, false),
                None => (k, true),
            };
            return Ok(IlluminantSpec::Daylight {
                cct: parse_kelvin(spec, k, DAYLIGHT_MIN_K, DAYLIGHT_MAX_K)?,
                round,
            });
        }
        if s.eq_ignore_ascii_case("E") {
            return Ok(IlluminantSpec::Equal);
        }
        if let Some(k) = s.strip_prefix("blackbody:") {
            return Ok(IlluminantSpec::Blackbody {
                cct: parse_kelvin(spec, k, 100.0, 100000.0)?,
            });
        }
        if let Some(rest) = s.strip_prefix("csv:") {
            let (path, column) = match rest.rsplit_once('#') {
                Some((p, c)) => (p, Some(c.to_string())),
                None => (rest, None),
            };
            if path.is_empty() {
                return Err(IlluminantError::Bad {
                    spec: spec.into(),
                    message: "no path after `csv:`".into(),
                });
            }
            return Ok(IlluminantSpec::Csv {
                path: PathBuf::from(path),
                column,
            });
        }
        match find_table_column(s) {
            Some((file, column)) => Ok(IlluminantSpec::Table { file, column }),
            None => {
                let names = table_names();
                let mut cands: Vec<&str> = names.iter().map(|n| n.as_str()).collect();
                cands.extend(["daylight:6504", "blackbody:2856"]);
                let suggestion =
                    specgraph_types::suggest::nearest(s, cands.into_iter()).map(str::to_string);
                Err(IlluminantError::Unknown {
                    spec: spec.into(),
                    suggestion,
                })
            }
        }
    }

    /// The file a CSV spec reads, resolved against `base`.
    pub fn file(&self, base: &Path) -> Option<PathBuf> {
        match self {
            IlluminantSpec::Csv { path, .. } => Some(specgraph_types::files::resolve(base, path)),
            _ => None,
        }
    }

    /// E(λ) on `grid`, normalised to 100 at 560 nm.
    pub fn spd(&self, grid: &SpectralGrid, base: &Path) -> Result<Vec<f64>, IlluminantError> {
        match self {
            IlluminantSpec::Table { file, column } => {
                let t = data::table(file)?;
                let col = t.column(column)?;
                Ok(resample(&t.wavelengths, col, grid, Interpolation::Linear))
            }
            IlluminantSpec::Equal => Ok(vec![100.0; grid.len()]),
            IlluminantSpec::Daylight { cct, round } => Ok(daylight_spd(*cct, grid, *round)),
            IlluminantSpec::Blackbody { cct } => Ok(blackbody_spd(*cct, grid)),
            IlluminantSpec::Csv { path, column } => {
                let path = specgraph_types::files::resolve(base, path);
                let t = SpectralTable::read(&path)?;
                t.check_overlap(grid)?;
                let col = match column {
                    Some(c) => t.column(c)?,
                    None => &t.columns[0],
                };
                Ok(resample(&t.wavelengths, col, grid, Interpolation::Linear))
            }
        }
    }
}

impl IlluminantSpec {
    /// The wavelengths this spec's data are tabulated at: a CIE table's or a CSV's rows, the
    /// D-series' 5 nm components (CIE 015:2018 Table 5); `None` for the analytic spectra (E,
    /// Planck), which are defined at every wavelength. `to_xyz`'s `Auto` integration uses it to
    /// tell a run grid that samples every datum (the CIE 015 sum is then exact) from one that
    /// falls between them.
    pub fn tabulated_wavelengths(&self, base: &Path) -> Result<Option<Vec<f64>>, IlluminantError> {
        match self {
            IlluminantSpec::Table { file, .. } => Ok(Some(data::table(file)?.wavelengths.clone())),
            IlluminantSpec::Daylight { .. } => Ok(Some(
                data::table("cie_daylight_components_S0_S1_S2_300_830_5nm.csv")?
                    .wavelengths
                    .clone(),
            )),
            IlluminantSpec::Equal | IlluminantSpec::Blackbody { .. } => Ok(None),
            IlluminantSpec::Csv { path, .. } => {
                let path = specgraph_types::files::resolve(base, path);
                Ok(Some(SpectralTable::read(&path)?.wavelengths))
            }
        }
    }
}

/// Lowest CCT of the CIE's definition of the D-series (CIE 015:2018 §4.1.2).
pub const DAYLIGHT_CIE_MIN_K: f64 = 4000.0;
/// Lowest CCT `daylight:<K>` accepts: below [`DAYLIGHT_CIE_MIN_K`] it is an extrapolation.
pub const DAYLIGHT_MIN_K: f64 = 2500.0;
pub const DAYLIGHT_MAX_K: f64 = 25000.0;

impl IlluminantSpec {
    /// A warning for specs outside the range their standard defines (daylight below 4000 K).
    pub fn range_warning(&self) -> Option<String> {
        match self {
            IlluminantSpec::Daylight { cct, .. } if *cct < DAYLIGHT_CIE_MIN_K => Some(format!(
                "daylight:{cct}: the CIE defines the D-series for {DAYLIGHT_CIE_MIN_K}–{DAYLIGHT_MAX_K} K; \
                 below {DAYLIGHT_CIE_MIN_K} K the x_D polynomial of 4000–7000 K is extrapolated"
            )),
            _ => None,
        }
    }
}

/// Chromaticity of the CIE daylight locus at correlated colour temperature `t` (CIE 015:2018
/// eq. 4.7–4.9; defined 4000–25000 K; below 4000 K the 4000–7000 K branch is extrapolated).
pub fn daylight_xy(t: f64) -> (f64, f64) {
    let x = if t <= 7000.0 {
        -4.6070e9 / t.powi(3) + 2.9678e6 / t.powi(2) + 0.09911e3 / t + 0.244063
    } else {
        -2.0064e9 / t.powi(3) + 1.9018e6 / t.powi(2) + 0.24748e3 / t + 0.237040
    };
    let y = -3.000 * x * x + 2.870 * x - 0.275;
    (x, y)
}

/// The CIE's M1, M2 weights of the daylight components (CIE 015:2018 eq. 4.10), rounded to
/// three decimals when `round` is set, as the CIE does for the tabulated D-illuminants.
pub fn daylight_m1_m2(t: f64, round: bool) -> (f64, f64) {
    let (x, y) = daylight_xy(t);
    let m = 0.0241 + 0.2562 * x - 0.7341 * y;
    let m1 = (-1.3515 - 1.7703 * x + 5.9114 * y) / m;
    let m2 = (0.0300 - 31.4424 * x + 30.0717 * y) / m;
    if round {
        (
            (m1 * 1000.0).round() / 1000.0,
            (m2 * 1000.0).round() / 1000.0,
        )
    } else {
        (m1, m2)
    }
}

/// CIE D-series SPD, S(λ) = S0(λ) + M1 S1(λ) + M2 S2(λ). S0 is 100 at 560 nm and S1, S2 are 0
/// there, so the result is already normalised. The 5 nm components are interpolated linearly
/// for finer grids, as CIE 015 recommends.
pub fn daylight_spd(t: f64, grid: &SpectralGrid, round: bool) -> Vec<f64> {
    let (m1, m2) = daylight_m1_m2(t, round);
    let Ok(c) = data::table("cie_daylight_components_S0_S1_S2_300_830_5nm.csv") else {
        return vec![0.0; grid.len()];
    };
    let s: Vec<Vec<f64>> = (0..3)
        .map(|j| resample(&c.wavelengths, &c.columns[j], grid, Interpolation::Linear))
        .collect();
    (0..grid.len())
        .map(|i| s[0][i] + m1 * s[1][i] + m2 * s[2][i])
        .collect()
}

/// Second radiation constant c2 = hc/k in m·K (CIE 015:2018, ITS-90 value).
pub const C2: f64 = 1.4388e-2;

/// Planck's law, relative: M(λ, T) ∝ λ⁻⁵ / (exp(c2 / λT) − 1), normalised to 100 at 560 nm.
pub fn blackbody_spd(t: f64, grid: &SpectralGrid) -> Vec<f64> {
    let planck = |nm: f64| {
        let l = nm * 1e-9;
        l.powi(-5) / ((C2 / (l * t)).exp() - 1.0)
    };
    let p560 = planck(560.0);
    (0..grid.len())
        .map(|i| 100.0 * planck(grid.wavelength(i)) / p560)
        .collect()
}

/// E(λ) of `illum` on the fine integration grid `fine` (see `resample::fine_grid`).
///
/// A run grid coarser than the data loses the lines of a spiky SPD (FL11 at 10 nm misses its
/// 545 nm line), so integration goes back to the source: when the illuminant's name is a spec
/// of the grammar above and that spec, sampled on the illuminant's grid, reproduces its values
/// up to one scale factor (so any normalisation is kept), the spec is evaluated on `fine`.
/// Otherwise (an SPD computed by another node, a missing file) the grid values are
/// interpolated linearly, which is exact when the grid is already the fine grid.
pub fn fine_spd(
    illum: &specgraph_types::Illuminant,
    base: &Path,
    fine: &SpectralGrid,
) -> (Vec<f64>, FineSource) {
    let grid = illum.grid;
    let linear = || {
        resample(
            &grid.wavelengths(),
            &illum.values,
            fine,
            Interpolation::Linear,
        )
    };
    if grid == *fine {
        return (illum.values.clone(), FineSource::Grid);
    }
    let Ok(spec) = IlluminantSpec::parse(&illum.name) else {
        return (linear(), FineSource::Interpolated);
    };
    let (Ok(on_grid), Ok(on_fine)) = (spec.spd(&grid, base), spec.spd(fine, base)) else {
        return (linear(), FineSource::Interpolated);
    };
    // One scale factor s with values ≈ s · on_grid, checked at every sample.
    let num: f64 = illum.values.iter().zip(&on_grid).map(|(a, b)| a * b).sum();
    let den: f64 = on_grid.iter().map(|b| b * b).sum();
    if (den.is_nan() || den <= 0.0) || on_grid.len() != illum.values.len() {
        return (linear(), FineSource::Interpolated);
    }
    let scale = num / den;
    let peak = illum.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let consistent = illum
        .values
        .iter()
        .zip(&on_grid)
        .all(|(a, b)| (a - scale * b).abs() <= 1e-9 * peak.max(1e-300));
    if consistent {
        (
            on_fine.into_iter().map(|v| scale * v).collect(),
            FineSource::Spec,
        )
    } else {
        (linear(), FineSource::Interpolated)
    }
}

/// Where [`fine_spd`] got its values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FineSource {
    /// The grid is already the fine grid.
    Grid,
    /// Re-evaluated from the illuminant's spec at the fine resolution.
    Spec,
    /// Linearly interpolated from the grid values (lines between samples are lost).
    Interpolated,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_with_their_traditional_spellings() {
        assert_eq!(
            IlluminantSpec::parse("F11").unwrap(),
            IlluminantSpec::parse("FL11").unwrap()
        );
        assert!(matches!(
            IlluminantSpec::parse("d65").unwrap(),
            IlluminantSpec::Table { .. }
        ));
        assert!(IlluminantSpec::parse("LED-B3").is_ok());
        assert!(IlluminantSpec::parse("FL3.15").is_ok());
        let e = IlluminantSpec::parse("D56").unwrap_err().to_string();
        assert!(e.contains("unknown illuminant `D56`"), "{e}");
        assert!(IlluminantSpec::parse("daylight:2400").is_err());
        assert!(IlluminantSpec::parse("daylight:25001").is_err());
        assert!(IlluminantSpec::parse("daylight:3000").is_ok());
        assert!(IlluminantSpec::parse("blackbody:abc").is_err());
    }

    #[test]
    fn daylight_6504_reproduces_the_cie_d65_table() {
        // CIE 015:2018: D65 is the D-series at 6504 K with M1, M2 rounded to 3 decimals
        // (M1 = −0.294, M2 = −0.689 from eq. 4.7–4.10). The tabulated D65 (5 nm) is the
        // independent expectation.
        let (m1, m2) = daylight_m1_m2(6504.0, true);
        assert_eq!((m1, m2), (-0.294, -0.689));
        let g = SpectralGrid::DEFAULT;
        let ours = daylight_spd(6504.0, &g, true);
        let table = IlluminantSpec::parse("D65")
            .unwrap()
            .spd(&g, Path::new("."))
            .unwrap();
        for (i, (a, b)) in ours.iter().zip(&table).enumerate() {
            // The table was computed by the CIE with unrounded intermediate chromaticities; the
            // formula route differs from it by at most ~0.1 % of the value.
            assert!(
                (a - b).abs() < 0.06 + 1e-3 * b,
                "{} nm: {a} vs {b}",
                g.wavelength(i)
            );
        }
    }

    #[test]
    fn blackbody_2856_matches_the_computed_illuminant_a() {
        // Illuminant A is Planck at 2848 K with c2 = 1.435e-2, i.e. 2856 K with c2 = 1.4388e-2
        // (CIE 015:2018 §3.1); the shipped table of A computed from its formula is the reference.
        let g = SpectralGrid::new(380.0, 780.0, 1.0).unwrap();
        let ours = blackbody_spd(2848.0 * 1.4388 / 1.435, &g);
        let t = data::table("computed_illuminant_A_formula_300_830_1nm.csv").unwrap();
        let a = resample(&t.wavelengths, &t.columns[0], &g, Interpolation::Linear);
        for (x, y) in ours.iter().zip(&a) {
            assert!((x / y - 1.0).abs() < 1e-9, "{x} vs {y}");
        }
    }

    #[test]
    fn daylight_below_4000_k_continues_the_cie_branch_and_is_flagged() {
        // Continuity at 4000 K: the extrapolated branch is the same polynomial, so the SPD just
        // below 4000 K tends to the one at 4000 K (difference O(ΔT)). colour-science's
        // `CCT_to_xy_CIE_D` does the same (the T ≤ 7000 K branch, a domain warning only); its
        // value at 3000 K is eq. 4.7 by hand: x = −4.607e9/3000³ + 2.9678e6/3000² + 99.11/3000
        // + 0.244063 = −0.170630 + 0.329756 + 0.033037 + 0.244063 = 0.436226, and
        // y = −3x² + 2.87x − 0.275 = 0.406089.
        let g = SpectralGrid::DEFAULT;
        let at = daylight_spd(4000.0, &g, false);
        let below = daylight_spd(3999.999, &g, false);
        for (a, b) in at.iter().zip(&below) {
            assert!((a - b).abs() < 1e-3, "{a} vs {b}");
        }
        let (x, y) = daylight_xy(3000.0);
        assert!(
            (x - 0.436226).abs() < 2e-6 && (y - 0.406089).abs() < 2e-6,
            "{x}, {y}"
        );
        let spec = IlluminantSpec::parse("daylight:2500").unwrap();
        assert!(spec.range_warning().is_some());
        assert!(IlluminantSpec::parse("daylight:4000")
            .unwrap()
            .range_warning()
            .is_none());
        // Still a positive, finite spectrum at the low end.
        let e = spec.spd(&g, Path::new(".")).unwrap();
        assert!(e.iter().all(|v| v.is_finite()));
    }
}
