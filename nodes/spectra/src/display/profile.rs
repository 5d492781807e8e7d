//! Display profiles: how display RGB relates to CIE XYZ, and the display's response curve.
//!
//! A profile is built either from the chromaticities of its three primaries and its white
//! (SMPTE RP 177-1993 §3.3: the columns of the RGB → XYZ matrix are the primaries' XYZ scaled
//! so that R = G = B = 1 gives the white with Y = 1), or — as in the seed paper — from the
//! **measured spectra of the three primaries** at full drive, whose tristimulus values are
//! those columns directly (the white is then their sum).
//!
//! Built in (values of `display_colourspaces.csv`, as in the named standards):
//! `srgb` (IEC 61966-2-1's primaries and D65 white, the matrix derived from them by RP 177 at
//! full precision), `srgb_iec` (the same display with IEC 61966-2-1's own published 4-digit
//! matrices — the convention colour-science uses; the two differ by up to 1.7e-4 in linear RGB,
//! at most one 8-bit code), `adobe_rgb` (Adobe RGB (1998)), `display_p3` (SMPTE EG 432-1
//! primaries, D65, sRGB curve), `rec2020` (ITU-R BT.2020 primaries, D65, displayed through the
//! BT.1886 EOTF with a zero black level, i.e. a 2.4 power).
//!
//! Profile spec grammar (the `profile` param of `display`, `write_table`, `chromaticity_plot`):
//! `srgb` | `srgb_iec` | `adobe_rgb` | `display_p3` | `rec2020` | `primaries:<csv>` (a spectral CSV with
//! three columns R, G, B: the primaries' SPDs at full drive; zero outside its range).
//! Transfer grammar (`transfer` param, empty = the profile's own): `linear` | `srgb` |
//! `gamma:<γ>` | `bt1886[:<γ>:<Lw>:<Lb>]` | `lut:<csv>` (columns `input,R,G,B`: drive 0..1 →
//! measured relative luminance per channel, strictly increasing; each channel is normalised
//! to 1 at full drive).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use specgraph_types::SpectralGrid;

use crate::colour::adaptation::{mat3_inverse, mat3_mul, mat3_vec, Mat3};
use crate::colour::observer::Observer;
use crate::colour::xyz::{chromaticity, xy_to_xyz};
use crate::spectral::data;
use crate::spectral::resample::interp_linear;
use crate::spectral::table::{SpectralTable, TableError};

/// Why a profile or transfer curve could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProfileError {
    #[error("unknown display profile `{0}` (built in: srgb, srgb_iec, adobe_rgb, display_p3, rec2020; or primaries:<csv>)")]
    Unknown(String),
    #[error(
        "unknown transfer curve `{0}` (linear, srgb, gamma:<γ>, bt1886[:<γ>:<Lw>:<Lb>], lut:<csv>)"
    )]
    UnknownTransfer(String),
    #[error("{0}")]
    Bad(String),
    /// A value in a CSV that parses but makes no sense; located like a parse error.
    #[error("{file}:{line}:{column}: {message}")]
    Value {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error(transparent)]
    Table(#[from] TableError),
}

/// A measured response curve: drive d ∈ [0, 1] → relative luminance L ∈ [0, 1] per channel.
#[derive(Clone, Debug, PartialEq)]
pub struct ResponseLut {
    pub source: String,
    pub drive: Vec<f64>,
    /// Per channel, normalised to 1 at the last drive value.
    pub luminance: [Vec<f64>; 3],
}

impl ResponseLut {
    pub fn read(path: &Path) -> Result<ResponseLut, ProfileError> {
        let t = SpectralTable::read_keyed(path, "input")?;
        ResponseLut::from_table(&t)
    }

    pub fn from_table(t: &SpectralTable) -> Result<ResponseLut, ProfileError> {
        let at = |row: usize, column: usize, message: String| ProfileError::Value {
            file: t.source.clone(),
            line: t.lines.get(row).copied().unwrap_or(0),
            column,
            message,
        };
        if t.columns.len() != 3 {
            return Err(ProfileError::Value {
                file: t.source.clone(),
                line: 1,
                column: 2,
                message: format!(
                    "a response LUT needs columns input,R,G,B; found {} value columns",
                    t.columns.len()
                ),
            });
        }
        if t.wavelengths.len() < 2 {
            return Err(at(0, 1, "a response LUT needs at least two rows".into()));
        }
        for (row, &d) in t.wavelengths.iter().enumerate() {
            if !(0.0..=1.0).contains(&d) {
                return Err(at(row, 1, format!("drive {d} is outside 0..1")));
            }
        }
        let mut luminance: [Vec<f64>; 3] = Default::default();
        for (c, lum) in luminance.iter_mut().enumerate() {
            let col = &t.columns[c];
            for row in 1..col.len() {
                if col[row].is_nan() || col[row] <= col[row - 1] {
                    return Err(at(
                        row,
                        c + 2,
                        format!(
                            "luminance {} does not increase (previous row: {})",
                            col[row],
                            col[row - 1]
                        ),
                    ));
                }
            }
            let top = col[col.len() - 1];
            if top.is_nan() || top <= 0.0 {
                return Err(at(
                    col.len() - 1,
                    c + 2,
                    "full-drive luminance must be positive".into(),
                ));
            }
            *lum = col.iter().map(|v| v / top).collect();
        }
        Ok(ResponseLut {
            source: t.source.clone(),
            drive: t.wavelengths.clone(),
            luminance,
        })
    }
}

/// A display's response: encoded drive value e ∈ [0, 1] ↔ relative linear light v ∈ [0, 1].
#[derive(Clone, Debug, PartialEq)]
pub enum Transfer {
    Linear,
    /// IEC 61966-2-1 piecewise sRGB curve.
    Srgb,
    /// Pure power: v = e^γ.
    Gamma(f64),
    /// ITU-R BT.1886 EOTF: L = a·max(e + b, 0)^γ with white Lw and black Lb (relative to Lw).
    Bt1886 {
        gamma: f64,
        lw: f64,
        lb: f64,
    },
    /// A measured per-channel response.
    Lut(Arc<ResponseLut>),
}

impl Transfer {
    pub fn parse(spec: &str, base: &Path) -> Result<Transfer, ProfileError> {
        let s = spec.trim();
        let num = |t: &str| -> Result<f64, ProfileError> {
            t.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v > 0.0)
                .ok_or_else(|| {
                    ProfileError::Bad(format!("transfer `{spec}`: `{t}` is not a positive number"))
                })
        };
        if s.eq_ignore_ascii_case("linear") {
            Ok(Transfer::Linear)
        } else if s.eq_ignore_ascii_case("srgb") {
            Ok(Transfer::Srgb)
        } else if let Some(g) = s.strip_prefix("gamma:") {
            Ok(Transfer::Gamma(num(g)?))
        } else if s == "bt1886" {
            Ok(Transfer::Bt1886 {
                gamma: 2.4,
                lw: 1.0,
                lb: 0.0,
            })
        } else if let Some(rest) = s.strip_prefix("bt1886:") {
            let p: Vec<&str> = rest.split(':').collect();
            if p.len() != 3 {
                return Err(ProfileError::Bad(format!(
                    "transfer `{spec}`: expected bt1886:<γ>:<Lw>:<Lb>"
                )));
            }
            let (gamma, lw) = (num(p[0])?, num(p[1])?);
            let lb: f64 = p[2]
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite() && *v >= 0.0 && *v < lw)
                .ok_or_else(|| {
                    ProfileError::Bad(format!("transfer `{spec}`: black level must be in [0, Lw)"))
                })?;
            Ok(Transfer::Bt1886 { gamma, lw, lb })
        } else if let Some(p) = s.strip_prefix("lut:") {
            let path = specgraph_types::files::resolve(base, Path::new(p));
            Ok(Transfer::Lut(Arc::new(ResponseLut::read(&path)?)))
        } else {
            Err(ProfileError::UnknownTransfer(spec.to_string()))
        }
    }

    /// Syntax check without reading files (for `check()` at load time).
    pub fn check_spec(spec: &str) -> Result<(), ProfileError> {
        if spec.trim().starts_with("lut:") {
            return Ok(());
        }
        Transfer::parse(spec, Path::new(".")).map(|_| ())
    }

    /// The file a `lut:` spec reads.
    pub fn file(spec: &str) -> Option<PathBuf> {
        spec.trim().strip_prefix("lut:").map(PathBuf::from)
    }

    /// Encoded value → relative linear light (the display's EOTF) for channel `c`.
    pub fn decode(&self, c: usize, e: f64) -> f64 {
        let e = e.clamp(0.0, 1.0);
        match self {
            Transfer::Linear => e,
            Transfer::Srgb => {
                if e <= 0.04045 {
                    e / 12.92
                } else {
                    ((e + 0.055) / 1.055).powf(2.4)
                }
            }
            Transfer::Gamma(g) => e.powf(*g),
            Transfer::Bt1886 { gamma, lw, lb } => {
                let (wg, bg) = (lw.powf(1.0 / gamma), lb.powf(1.0 / gamma));
                let a = (wg - bg).powf(*gamma);
                let b = bg / (wg - bg);
                a * (e + b).max(0.0).powf(*gamma) / lw
            }
            Transfer::Lut(l) => interp_linear(&l.drive, &l.luminance[c.min(2)], e),
        }
    }

    /// Relative linear light → encoded value (inverse EOTF), clamped to [0, 1].
    pub fn encode(&self, c: usize, v: f64) -> f64 {
        if v.is_nan() || v <= 0.0 {
            return match self {
                Transfer::Lut(l) => l.drive[0],
                _ => 0.0,
            };
        }
        let v = v.min(1.0);
        match self {
            Transfer::Linear => v,
            Transfer::Srgb => {
                if v <= 0.0031308 {
                    12.92 * v
                } else {
                    1.055 * v.powf(1.0 / 2.4) - 0.055
                }
            }
            Transfer::Gamma(g) => v.powf(1.0 / g),
            Transfer::Bt1886 { gamma, lw, lb } => {
                let (wg, bg) = (lw.powf(1.0 / gamma), lb.powf(1.0 / gamma));
                let a = (wg - bg).powf(*gamma);
                let b = bg / (wg - bg);
                ((v * lw / a).powf(1.0 / gamma) - b).clamp(0.0, 1.0)
            }
            // The inverse of a strictly increasing piecewise-linear curve is piecewise linear.
            Transfer::Lut(l) => interp_linear(&l.luminance[c.min(2)], &l.drive, v),
        }
    }

    pub fn describe(&self) -> String {
        match self {
            Transfer::Linear => "linear".into(),
            Transfer::Srgb => "sRGB".into(),
            Transfer::Gamma(g) => format!("gamma {g}"),
            Transfer::Bt1886 { gamma, lw, lb } => format!("BT.1886 γ={gamma} Lw={lw} Lb={lb}"),
            Transfer::Lut(l) => format!("LUT {}", l.source),
        }
    }
}

/// A display: primaries, white, matrices and response.
#[derive(Clone, Debug, PartialEq)]
pub struct DisplayProfile {
    /// Short id (`srgb`, `adobe_rgb`, …, or the spec) for column names and layouts.
    pub id: String,
    pub name: String,
    /// x, y of R, G, B.
    pub primaries: [(f64, f64); 3],
    pub white: (f64, f64),
    /// Linear RGB → XYZ, white (1, 1, 1) → Y = 1.
    pub rgb_to_xyz: Mat3,
    pub xyz_to_rgb: Mat3,
    pub transfer: Transfer,
}

/// Built-in ids and the `display_colourspaces.csv` rows they name.
const BUILTIN: &[(&str, &str)] = &[
    ("srgb", "sRGB"),
    ("adobe_rgb", "Adobe RGB (1998)"),
    ("display_p3", "Display P3"),
    ("rec2020", "ITU-R BT.2020"),
];

impl DisplayProfile {
    /// SMPTE RP 177-1993 eq. 3.3: M = P · diag(P⁻¹ W), P the primaries' XYZ at Y = 1.
    pub fn from_chromaticities(
        id: &str,
        name: &str,
        primaries: [(f64, f64); 3],
        white: (f64, f64),
        transfer: Transfer,
    ) -> Result<DisplayProfile, ProfileError> {
        let cols = primaries.map(|(x, y)| xy_to_xyz(x, y, 1.0));
        let p: Mat3 = [0, 1, 2].map(|r| [cols[0][r], cols[1][r], cols[2][r]]);
        let pi = mat3_inverse(&p).ok_or_else(|| {
            ProfileError::Bad(format!("profile `{id}`: the primaries are collinear"))
        })?;
        let s = mat3_vec(&pi, xy_to_xyz(white.0, white.1, 1.0));
        let m: Mat3 = [0, 1, 2].map(|r| [0, 1, 2].map(|c| p[r][c] * s[c]));
        DisplayProfile::from_matrix(id, name, m, transfer)
    }

    fn from_matrix(
        id: &str,
        name: &str,
        m: Mat3,
        transfer: Transfer,
    ) -> Result<DisplayProfile, ProfileError> {
        let inv = mat3_inverse(&m).ok_or_else(|| {
            ProfileError::Bad(format!("profile `{id}`: singular RGB → XYZ matrix"))
        })?;
        let col = |c: usize| chromaticity([m[0][c], m[1][c], m[2][c]]);
        let w = mat3_vec(&m, [1.0, 1.0, 1.0]);
        Ok(DisplayProfile {
            id: id.into(),
            name: name.into(),
            primaries: [col(0), col(1), col(2)],
            white: chromaticity(w),
            rgb_to_xyz: m,
            xyz_to_rgb: inv,
            transfer,
        })
    }

    /// From the measured SPDs of the three primaries at full drive (columns 1–3 of `t`):
    /// XYZ_c = Σ SPD_c(λ) · cmf(λ) at the CMFs' 1 nm, the SPDs interpolated linearly and zero
    /// outside their range (an emission spectrum has no energy where it was not measured).
    pub fn from_primary_spectra(
        id: &str,
        t: &SpectralTable,
        observer: Observer,
        transfer: Transfer,
    ) -> Result<DisplayProfile, ProfileError> {
        if t.columns.len() != 3 {
            return Err(ProfileError::Value {
                file: t.source.clone(),
                line: 1,
                column: 2,
                message: format!(
                    "primary spectra need three columns R, G, B; found {}",
                    t.columns.len()
                ),
            });
        }
        let lo = t.wavelengths[0];
        let hi = t.wavelengths[t.wavelengths.len() - 1];
        let grid = SpectralGrid {
            start: 360.0,
            end: 830.0,
            step: 1.0,
        };
        let cmfs = observer.cmfs(&grid)?;
        let mut xyz = [[0.0; 3]; 3];
        for (c, col) in t.columns.iter().enumerate() {
            for i in 0..grid.len() {
                let w = grid.wavelength(i);
                if w < lo || w > hi {
                    continue;
                }
                let e = interp_linear(&t.wavelengths, col, w);
                xyz[c][0] += e * cmfs.x[i];
                xyz[c][1] += e * cmfs.y[i];
                xyz[c][2] += e * cmfs.z[i];
            }
        }
        let yw = xyz[0][1] + xyz[1][1] + xyz[2][1];
        if yw.is_nan() || yw <= 0.0 {
            return Err(ProfileError::Bad(format!(
                "{}: the primaries have no luminance",
                t.source
            )));
        }
        let m: Mat3 = [0, 1, 2].map(|r| [0, 1, 2].map(|c| xyz[c][r] / yw));
        DisplayProfile::from_matrix(id, &t.source, m, transfer)
    }

    /// sRGB with the matrices IEC 61966-2-1:1999 publishes (§5.2 eq. 5, rounded to 4 digits),
    /// each used as printed: XYZ → RGB for encoding, RGB → XYZ for decoding, although they are
    /// not exact inverses of one another (the standard prints both; colour-science does the same).
    pub fn srgb_iec() -> Result<DisplayProfile, ProfileError> {
        const RGB_TO_XYZ: Mat3 = [
            [0.4124, 0.3576, 0.1805],
            [0.2126, 0.7152, 0.0722],
            [0.0193, 0.1192, 0.9505],
        ];
        const XYZ_TO_RGB: Mat3 = [
            [3.2406, -1.5372, -0.4986],
            [-0.9689, 1.8758, 0.0415],
            [0.0557, -0.2040, 1.0570],
        ];
        let mut p = DisplayProfile::from_matrix(
            "srgb_iec",
            "sRGB (IEC 61966-2-1 matrices)",
            RGB_TO_XYZ,
            Transfer::Srgb,
        )?;
        p.xyz_to_rgb = XYZ_TO_RGB;
        Ok(p)
    }

    /// A built-in profile by id (`srgb`, …) or by its standard's name (`Adobe RGB (1998)`).
    pub fn builtin(id: &str) -> Result<DisplayProfile, ProfileError> {
        if id.eq_ignore_ascii_case("srgb_iec") {
            return DisplayProfile::srgb_iec();
        }
        let (key, row_name) = BUILTIN
            .iter()
            .find(|(k, n)| k.eq_ignore_ascii_case(id) || n.eq_ignore_ascii_case(id))
            .ok_or_else(|| ProfileError::Unknown(id.into()))?;
        let text = data::text("display_colourspaces.csv")
            .ok_or_else(|| ProfileError::Bad("display_colourspaces.csv is not embedded".into()))?;
        let mut rdr = csv::ReaderBuilder::new().from_reader(text.as_bytes());
        for rec in rdr.records() {
            let rec =
                rec.map_err(|e| ProfileError::Bad(format!("display_colourspaces.csv: {e}")))?;
            if rec.get(0) != Some(*row_name) {
                continue;
            }
            let f = |i: usize| -> Result<f64, ProfileError> {
                rec.get(i).and_then(|s| s.parse().ok()).ok_or_else(|| {
                    ProfileError::Bad(format!(
                        "display_colourspaces.csv: bad field {i} for {row_name}"
                    ))
                })
            };
            let primaries = [(f(1)?, f(2)?), (f(3)?, f(4)?), (f(5)?, f(6)?)];
            let white = (f(8)?, f(9)?);
            let transfer = match *key {
                "adobe_rgb" => Transfer::Gamma(563.0 / 256.0),
                "rec2020" => Transfer::Bt1886 {
                    gamma: 2.4,
                    lw: 1.0,
                    lb: 0.0,
                },
                _ => Transfer::Srgb,
            };
            return DisplayProfile::from_chromaticities(key, row_name, primaries, white, transfer);
        }
        Err(ProfileError::Unknown(id.into()))
    }

    /// Parse a profile spec (module doc) with an optional transfer override ("" = default).
    pub fn parse(spec: &str, transfer: &str, base: &Path) -> Result<DisplayProfile, ProfileError> {
        let mut p = if let Some(path) = spec.trim().strip_prefix("primaries:") {
            let path = specgraph_types::files::resolve(base, Path::new(path));
            let t = SpectralTable::read(&path)?;
            let tr = if transfer.trim().is_empty() {
                Transfer::Srgb
            } else {
                Transfer::parse(transfer, base)?
            };
            return DisplayProfile::from_primary_spectra(spec.trim(), &t, Observer::CIE1931_2, tr);
        } else {
            DisplayProfile::builtin(spec.trim())?
        };
        if !transfer.trim().is_empty() {
            p.transfer = Transfer::parse(transfer, base)?;
        }
        Ok(p)
    }

    /// Syntax check without reading files.
    pub fn check_spec(spec: &str, transfer: &str) -> Result<(), ProfileError> {
        if !spec.trim().starts_with("primaries:") {
            DisplayProfile::builtin(spec.trim())?;
        }
        if !transfer.trim().is_empty() {
            Transfer::check_spec(transfer)?;
        }
        Ok(())
    }

    /// Files a spec pair reads (for the cache key), resolved against `base`.
    pub fn files(spec: &str, transfer: &str, base: &Path) -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = spec
            .trim()
            .strip_prefix("primaries:")
            .map(PathBuf::from)
            .into_iter()
            .collect();
        v.extend(Transfer::file(transfer));
        v.into_iter()
            .map(|p| specgraph_types::files::resolve(base, &p))
            .collect()
    }

    /// XYZ of the display white, Y = 1.
    pub fn white_xyz(&self) -> [f64; 3] {
        mat3_vec(&self.rgb_to_xyz, [1.0, 1.0, 1.0])
    }

    /// Luminance weights (row Y of RGB → XYZ).
    pub fn luminance(&self) -> [f64; 3] {
        self.rgb_to_xyz[1]
    }

    /// XYZ (on a scale where `y_white` is display white) → linear RGB after adapting from
    /// `src_white` with `cat`: the 3×3 of the whole linear part.
    pub fn xyz_to_linear_rgb_matrix(
        &self,
        cat: crate::colour::adaptation::Cat,
        src_white: [f64; 3],
        y_white: f64,
    ) -> Mat3 {
        let a = crate::colour::adaptation::adaptation_matrix(cat, src_white, self.white_xyz());
        let m = mat3_mul(&self.xyz_to_rgb, &a);
        m.map(|r| r.map(|v| v / y_white))
    }
}
