//! Camera specs: measured cameras and virtual cameras (Uchiyama et al. 2004), as C×L
//! sensitivity matrices on the run's grid.
//!
//! Grammar (the `sensitivity` node's `camera` param):
//! - `builtin:nikon_d5100`, `builtin:canon_5d_mark_ii`, `builtin:sigma_sd_merrill`: measured
//!   RGB sensitivities shipped in `nodes/spectra/data` (provenance there). Resampled linearly onto the
//!   grid and taken as **zero outside the measured range** (a sensor's response is not
//!   extrapolated: the Sigma data stops at 400 and 680 nm). Scaled by one factor for all
//!   channels so that the brightest channel's weights sum to 1: a perfect white under a flat
//!   illuminant reads 1 in its brightest channel. Channel ratios are kept.
//! - `builtin:srgb`, `builtin:display_p3`: **display-referred capture models**, for JPEG/PNG
//!   brackets from phones and cameras' in-camera processing. Such files are white-balanced and
//!   rendered to the display's primaries in the camera, so after the merge undoes the tone curve
//!   their "camera RGB" is linear display RGB, not a sensor's raw response. The rows are the
//!   display's XYZ → linear RGB matrix times the CIE 1931 2° CMFs on the grid,
//!   S = M_XYZ→RGB · [x̄ ȳ z̄]ᵀ / k (IEC 61966-2-1 for sRGB, SMPTE EG 432-1 for Display P3; the
//!   matrices of `display::profile`). **Negative lobes are kept**: linear RGB = M · XYZ holds
//!   for every spectrum only with them (the red row is negative around 440–540 nm), the Wiener
//!   estimate is linear and assumes no positivity, and a clamped "camera" would disagree with
//!   the display encoding even for in-gamut colours; out-of-gamut colours were clipped to 0 by
//!   the camera's JPEG anyway. **White:** k = Σ_λ ȳ(λ) D65(λ) (the CIE D65 table on the grid, 100
//!   at 560 nm), so the perfect white under that D65 — the white both displays are defined
//!   with — reads RGB = M · XYZ_D65 / Y_D65 = (1, 1, 1) to 3e-4 (the tabulated D65's
//!   chromaticity on the grid against the standards' rounded 0.3127, 0.3290), i.e. a
//!   white-balanced JPEG's white. Pair it with
//!   the capture illuminant D65 in `wiener_matrix`: the camera's white balance has already
//!   mapped the scene's white to the display white, whatever the light was.
//! - `csv:<path>`: a sensitivity table (first column `wavelength_nm`, one column per channel,
//!   the `spectra` CSV format); 3 columns give camera RGB, any other count gives bands named after
//!   the columns. Same normalisation as the measured cameras.
//! - `gaussian:<N>:<start>-<end>:<fwhm>`: N Gaussian bands, centres equally spaced from `start`
//!   to `end` nm inclusive (one band: the midpoint), full width at half maximum `fwhm` nm.
//! - `box:<N>:<start>-<end>`: N adjacent boxes of equal width tiling `start`–`end` nm; each grid
//!   sample is weighted by the fraction of its cell [λ − Δλ/2, λ + Δλ/2] inside the box, so the
//!   boxes partition the spectrum exactly.
//! - `identity`: L bands, one per grid sample (S_v = I, band b = the reflectance at λ_b). With
//!   it `band_project` is the identity and `nband_trace` is a full-spectral renderer (design.md
//!   §1: the ground truth the N-band approximation is measured against). Its exact
//!   reconstruction is the identity, so Step B needs no Wiener matrix for it.
//!
//! **Virtual band normalisation:** each band's weights sum to 1 over the grid, so a flat
//! reflectance 1 gives 1 in every band, and a band value is a weighted mean reflectance.
//! Bands are named `B01_420nm`, `B02_472nm`, … (index zero-padded to at least two digits, so
//! alphabetical order — EXR's channel order — is band order; centre rounded to whole nm; the
//! exact centres are in the `BandSet`).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use specgraph_types::{BandSet, ChannelLayout, Sensitivity, SpectralGrid};

use crate::colour::observer::Observer;
use crate::display::profile::DisplayProfile;
use crate::spectral::builtin;
use crate::spectral::data;
use crate::spectral::illuminants::IlluminantSpec;
use crate::spectral::resample::{resample, Interpolation};
use crate::spectral::table::SpectralTable;

/// A parsed camera spec.
#[derive(Clone, Debug, PartialEq)]
pub enum CameraSpec {
    Builtin {
        name: String,
        file: &'static str,
    },
    /// A display-referred model: linear display RGB (`DISPLAY_REFERRED`).
    DisplayReferred {
        /// `srgb` or `display_p3`: the `display::profile` built-in.
        name: &'static str,
    },
    Csv {
        path: PathBuf,
    },
    Gaussian {
        n: usize,
        start: f64,
        end: f64,
        fwhm: f64,
    },
    Box {
        n: usize,
        start: f64,
        end: f64,
    },
    /// One band per grid sample: S_v = I (L×L).
    Identity,
}

/// The display-referred capture models `builtin:<name>` (module doc): linear display RGB.
pub const DISPLAY_REFERRED: &[&str] = &["srgb", "display_p3"];

/// Whether a camera name (a `CameraRgb` layout's `camera`) is a measured raw sensor shipped
/// in `nodes/spectra/data` — the wrong model for display-referred JPEG/PNG brackets.
pub fn is_raw_sensor(name: &str) -> bool {
    builtin::CAMERAS.iter().any(|(n, _, _)| *n == name)
}

/// Image attr set by `hdr_merge` when every bracket was a JPEG or PNG file: `JPEG`, `PNG` or
/// `JPEG+PNG` (display-referred formats: in-camera white balance, primaries and tone curve).
pub const CAPTURE_FORMAT_ATTR: &str = "capture_format";

/// The [`CAPTURE_FORMAT_ATTR`] value for brackets read from `paths`, by file extension: `None`
/// unless all are JPEG/PNG (TIFF and EXR may hold linear raw developments).
pub fn display_referred_format<'a>(
    paths: impl IntoIterator<Item = &'a Path>,
) -> Option<&'static str> {
    let (mut jpeg, mut png) = (false, false);
    for p in paths {
        let ext = p.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "jpg" | "jpeg" => jpeg = true,
            "png" => png = true,
            _ => return None,
        }
    }
    match (jpeg, png) {
        (true, true) => Some("JPEG+PNG"),
        (true, false) => Some("JPEG"),
        (false, true) => Some("PNG"),
        _ => None,
    }
}

/// The warning for display-referred brackets (`image_attrs` from `hdr_merge`, layout
/// `image_layout`) estimated through a map made for `map_input`: when the map's camera is a
/// measured raw sensor that the brackets were not declared to come from (`load_exposures`'
/// `camera` naming that sensor, as `synthetic_capture`'s renderings of it do).
pub fn raw_sensor_warning(
    image_attrs: &std::collections::BTreeMap<String, String>,
    image_layout: &ChannelLayout,
    map_input: &ChannelLayout,
) -> Option<String> {
    let format = image_attrs.get(CAPTURE_FORMAT_ATTR)?;
    let ChannelLayout::CameraRgb { camera } = map_input else {
        return None;
    };
    if !is_raw_sensor(camera) || *image_layout == *map_input {
        return None;
    }
    Some(format!(
        "the image was merged from {format} brackets, which are display-referred (white-balanced \
         and rendered to the display's primaries and tone curve inside the camera), but the Wiener \
         matrix models the raw sensor `{camera}`: the estimated spectra will carry a colour cast \
         (magenta, typically). Use `sensitivity` with `camera: \"builtin:srgb\"` (or \
         `builtin:display_p3` for a wide-gamut phone) and the capture illuminant D65; keep raw \
         sensor models for linear raw developments (TIFF/EXR)"
    ))
}

/// Largest number of virtual bands accepted.
pub const MAX_BANDS: usize = 1024;

fn bad(spec: &str, msg: impl std::fmt::Display) -> String {
    format!("camera `{spec}`: {msg}")
}

fn parse_range(spec: &str, s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once('-')
        .ok_or_else(|| bad(spec, format!("`{s}` is not a range `<start>-<end>` in nm")))?;
    let a: f64 = a
        .trim()
        .parse()
        .map_err(|_| bad(spec, format!("`{a}` is not a wavelength")))?;
    let b: f64 = b
        .trim()
        .parse()
        .map_err(|_| bad(spec, format!("`{b}` is not a wavelength")))?;
    if !(a.is_finite() && b.is_finite() && a < b) {
        return Err(bad(spec, format!("range {a}–{b} nm is empty or reversed")));
    }
    Ok((a, b))
}

fn parse_n(spec: &str, s: &str) -> Result<usize, String> {
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| bad(spec, format!("`{s}` is not a band count")))?;
    if n == 0 || n > MAX_BANDS {
        return Err(bad(
            spec,
            format!("band count must be 1–{MAX_BANDS}, got {n}"),
        ));
    }
    Ok(n)
}

impl CameraSpec {
    /// Parse the grammar in the module doc (no file access).
    pub fn parse(spec: &str) -> Result<CameraSpec, String> {
        let s = spec.trim();
        if let Some(name) = s.strip_prefix("builtin:") {
            if let Some(name) = DISPLAY_REFERRED.iter().find(|n| **n == name) {
                return Ok(CameraSpec::DisplayReferred { name });
            }
            let file = builtin::camera_file(name).ok_or_else(|| {
                let names = builtin::CAMERAS
                    .iter()
                    .map(|(n, _, _)| *n)
                    .chain(DISPLAY_REFERRED.iter().copied());
                let hint = specgraph_types::suggest::nearest(name, names)
                    .map(|n| format!(" (did you mean `builtin:{n}`?)"))
                    .unwrap_or_default();
                bad(spec, format!("unknown builtin camera{hint}"))
            })?;
            return Ok(CameraSpec::Builtin {
                name: name.into(),
                file,
            });
        }
        if let Some(p) = s.strip_prefix("csv:") {
            if p.is_empty() {
                return Err(bad(spec, "no path after `csv:`"));
            }
            return Ok(CameraSpec::Csv { path: p.into() });
        }
        if let Some(rest) = s.strip_prefix("gaussian:") {
            let parts: Vec<&str> = rest.split(':').collect();
            let [n, range, fwhm] = parts[..] else {
                return Err(bad(spec, "expected `gaussian:<N>:<start>-<end>:<fwhm>`"));
            };
            let n = parse_n(spec, n)?;
            let (start, end) = parse_range(spec, range)?;
            let fwhm: f64 = fwhm
                .trim()
                .parse()
                .map_err(|_| bad(spec, format!("`{fwhm}` is not a width in nm")))?;
            if !(fwhm > 0.0 && fwhm.is_finite()) {
                return Err(bad(spec, "fwhm must be positive"));
            }
            return Ok(CameraSpec::Gaussian {
                n,
                start,
                end,
                fwhm,
            });
        }
        if s == "identity" {
            return Ok(CameraSpec::Identity);
        }
        if let Some(rest) = s.strip_prefix("box:") {
            let parts: Vec<&str> = rest.split(':').collect();
            let [n, range] = parts[..] else {
                return Err(bad(spec, "expected `box:<N>:<start>-<end>`"));
            };
            let n = parse_n(spec, n)?;
            let (start, end) = parse_range(spec, range)?;
            return Ok(CameraSpec::Box { n, start, end });
        }
        Err(bad(
            spec,
            "expected `builtin:<camera>`, `csv:<path>`, `gaussian:<N>:<start>-<end>:<fwhm>`, `box:<N>:<start>-<end>` or `identity`",
        ))
    }

    /// The file a `csv:` spec reads (relative to the graph's folder).
    pub fn file(&self) -> Option<&Path> {
        match self {
            CameraSpec::Csv { path } => Some(path),
            _ => None,
        }
    }

    /// The sensitivity on `grid`; `base` resolves `csv:` paths.
    pub fn sensitivity(
        &self,
        spec: &str,
        grid: &SpectralGrid,
        base: &Path,
    ) -> Result<Sensitivity, String> {
        match self {
            CameraSpec::Builtin { name, file } => {
                let t = data::table(file).map_err(|e| e.to_string())?;
                measured(t, name, grid)
            }
            CameraSpec::DisplayReferred { name } => display_referred(name, grid),
            CameraSpec::Csv { path } => {
                let p = specgraph_types::files::resolve(base, path);
                let t = SpectralTable::read(&p).map_err(|e| e.to_string())?;
                t.check_overlap(grid).map_err(|e| e.to_string())?;
                let stem = p
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .unwrap_or("csv")
                    .to_string();
                measured(&t, &stem, grid)
            }
            CameraSpec::Gaussian {
                n,
                start,
                end,
                fwhm,
            } => {
                let centres = centres(*n, *start, *end);
                let fwhms = vec![*fwhm; centres.len()];
                gaussian_bands(spec, grid, &centres, &fwhms)
            }
            CameraSpec::Box { n, start, end } => {
                let width = (end - start) / *n as f64;
                let centres: Vec<f64> = (0..*n).map(|i| start + width * (i as f64 + 0.5)).collect();
                let h = grid.step / 2.0;
                let rows: Vec<Vec<f64>> = (0..*n)
                    .map(|i| {
                        let (lo, hi) = (start + width * i as f64, start + width * (i + 1) as f64);
                        grid.wavelengths()
                            .iter()
                            .map(|&w| ((w + h).min(hi) - (w - h).max(lo)).max(0.0) / grid.step)
                            .collect()
                    })
                    .collect();
                virtual_bands(spec, grid, centres, rows)
            }
            CameraSpec::Identity => {
                let l = grid.len();
                let rows: Vec<Vec<f64>> = (0..l)
                    .map(|i| (0..l).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
                    .collect();
                virtual_bands(spec, grid, grid.wavelengths(), rows)
            }
        }
    }
}

/// Whether a sensitivity is the identity on its grid (the `identity` virtual camera): its band
/// values are then the spectrum itself.
pub fn is_identity(s: &Sensitivity) -> bool {
    let l = s.grid.len();
    s.channels() == l
        && s.data.len() == l * l
        && s.data
            .iter()
            .enumerate()
            .all(|(k, &v)| v == if k / l == k % l { 1.0 } else { 0.0 })
}

fn centres(n: usize, start: f64, end: f64) -> Vec<f64> {
    if n == 1 {
        return vec![(start + end) / 2.0];
    }
    (0..n)
        .map(|i| start + (end - start) * i as f64 / (n - 1) as f64)
        .collect()
}

/// Gaussian virtual bands of the given centres and full widths at half maximum (nm), each
/// normalised to sum 1 on `grid`; `name` is the BandSet's name. Shared by `gaussian:` cameras
/// and `optimise_bands`.
pub fn gaussian_bands(
    name: &str,
    grid: &SpectralGrid,
    centres: &[f64],
    fwhms: &[f64],
) -> Result<Sensitivity, String> {
    let rows: Vec<Vec<f64>> = centres
        .iter()
        .zip(fwhms)
        .map(|(&c, &fwhm)| gaussian_row(grid, c, fwhm))
        .collect();
    virtual_bands(name, grid, centres.to_vec(), rows)
}

/// One Gaussian band on `grid`, peak 1 (not normalised): FWHM = 2 √(2 ln 2) σ.
pub fn gaussian_row(grid: &SpectralGrid, centre: f64, fwhm: f64) -> Vec<f64> {
    let sigma = fwhm / (2.0 * (2.0 * std::f64::consts::LN_2).sqrt());
    grid.wavelengths()
        .iter()
        .map(|&w| (-0.5 * ((w - centre) / sigma).powi(2)).exp())
        .collect()
}

/// Band names `B01_420nm`…, zero-padded so alphabetical order is band order.
pub fn band_names(centres: &[f64]) -> Vec<String> {
    let width = centres.len().to_string().len().max(2);
    centres
        .iter()
        .enumerate()
        .map(|(i, c)| format!("B{:0width$}_{}nm", i + 1, c.round() as i64))
        .collect()
}

fn virtual_bands(
    spec: &str,
    grid: &SpectralGrid,
    centres: Vec<f64>,
    rows: Vec<Vec<f64>>,
) -> Result<Sensitivity, String> {
    let mut data = Vec::with_capacity(rows.len() * grid.len());
    for (row, c) in rows.iter().zip(&centres) {
        let s: f64 = row.iter().sum();
        if !(s.is_finite() && s > 1e-12) {
            return Err(bad(
                spec,
                format!("the band centred at {c} nm has no weight on the grid {grid}"),
            ));
        }
        data.extend(row.iter().map(|v| v / s));
    }
    let bands = BandSet {
        name: spec.trim().to_string(),
        names: band_names(&centres),
        centres_nm: centres,
        grid: *grid,
        sensitivity: data.clone(),
    };
    Ok(Sensitivity {
        output: ChannelLayout::Bands(Arc::new(bands)),
        grid: *grid,
        data,
    })
}

/// S = M_XYZ→RGB · CMFs / k with the D65 white reading (1, 1, 1) (module doc).
fn display_referred(name: &str, grid: &SpectralGrid) -> Result<Sensitivity, String> {
    let profile = DisplayProfile::builtin(name).map_err(|e| e.to_string())?;
    let cmfs = Observer::CIE1931_2.cmfs(grid).map_err(|e| e.to_string())?;
    let d65 = IlluminantSpec::parse("D65")
        .and_then(|s| s.spd(grid, Path::new(".")))
        .map_err(|e| e.to_string())?;
    let k: f64 = cmfs.y.iter().zip(&d65).map(|(y, e)| y * e).sum::<f64>();
    if !(k.is_finite() && k > 0.0) {
        return Err(format!(
            "camera `builtin:{name}`: the CIE 1931 ȳ is zero on the grid {grid}"
        ));
    }
    let m = profile.xyz_to_rgb;
    let l = grid.len();
    let mut data = Vec::with_capacity(3 * l);
    for row in &m {
        data.extend(
            (0..l).map(|i| (row[0] * cmfs.x[i] + row[1] * cmfs.y[i] + row[2] * cmfs.z[i]) / k),
        );
    }
    Ok(Sensitivity {
        output: ChannelLayout::CameraRgb {
            camera: name.to_string(),
        },
        grid: *grid,
        data,
    })
}

fn measured(t: &SpectralTable, name: &str, grid: &SpectralGrid) -> Result<Sensitivity, String> {
    let lo = t.wavelengths.first().copied().unwrap_or(f64::NAN);
    let hi = t.wavelengths.last().copied().unwrap_or(f64::NAN);
    let l = grid.len();
    let mut data = Vec::with_capacity(t.columns.len() * l);
    for j in 0..t.columns.len() {
        let v = resample(&t.wavelengths, &t.columns[j], grid, Interpolation::Linear);
        data.extend(v.into_iter().enumerate().map(|(i, x)| {
            let w = grid.wavelength(i);
            if w < lo || w > hi {
                0.0
            } else {
                x
            }
        }));
    }
    let c = t.columns.len();
    let max_row: f64 = (0..c)
        .map(|j| data[j * l..(j + 1) * l].iter().sum::<f64>())
        .fold(0.0, f64::max);
    if !(max_row.is_finite() && max_row > 0.0) {
        return Err(format!(
            "{}: the sensitivity is zero on the grid {grid}",
            t.source
        ));
    }
    for v in &mut data {
        *v /= max_row;
    }
    let output = if c == 3 {
        ChannelLayout::CameraRgb {
            camera: name.to_string(),
        }
    } else {
        let centres: Vec<f64> = (0..c)
            .map(|j| {
                let row = &data[j * l..(j + 1) * l];
                let s: f64 = row.iter().sum();
                if s > 0.0 {
                    row.iter()
                        .enumerate()
                        .map(|(i, v)| v * grid.wavelength(i))
                        .sum::<f64>()
                        / s
                } else {
                    f64::NAN
                }
            })
            .collect();
        ChannelLayout::Bands(Arc::new(BandSet {
            name: name.to_string(),
            names: t.names.clone(),
            centres_nm: centres,
            grid: *grid,
            sensitivity: data.clone(),
        }))
    };
    Ok(Sensitivity {
        output,
        grid: *grid,
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sens(spec: &str, grid: &SpectralGrid) -> Sensitivity {
        CameraSpec::parse(spec)
            .unwrap()
            .sensitivity(spec, grid, Path::new("."))
            .unwrap()
    }

    #[test]
    fn virtual_bands_give_one_for_a_flat_reflectance_and_have_the_requested_fwhm() {
        // Normalisation (module doc): Σ_λ S_v(b, λ) = 1 ⇒ a flat reflectance 1 reads 1 per band.
        for grid in [
            SpectralGrid::DEFAULT,
            SpectralGrid::new(380.0, 780.0, 1.0).unwrap(),
        ] {
            for spec in [
                "gaussian:6:420-680:60",
                "box:8:400-720",
                "gaussian:1:400-700:100",
            ] {
                let s = sens(spec, &grid);
                for b in 0..s.channels() {
                    let sum: f64 = s.row(b).iter().sum();
                    assert!((sum - 1.0).abs() < 1e-12, "{spec} band {b}: {sum}");
                }
            }
        }
        // Analytic FWHM: at 1 nm the weight 30 nm from the centre is half the peak.
        let g1 = SpectralGrid::new(380.0, 780.0, 1.0).unwrap();
        let s = sens("gaussian:6:420-680:60", &g1);
        let row = s.row(0); // centre 420 nm = index 40
        assert!((row[40 + 30] / row[40] - 0.5).abs() < 1e-12);
        let ChannelLayout::Bands(b) = &s.output else {
            panic!()
        };
        assert_eq!(b.names[0], "B01_420nm");
        assert_eq!(b.names[5], "B06_680nm");
        assert_eq!(b.centres_nm[1], 472.0);
        // Boxes tile the range: their sum is flat inside it (each sample fully covered).
        let s = sens("box:4:400-700", &SpectralGrid::DEFAULT);
        for i in 5..=63 {
            let total: f64 = (0..4).map(|b| s.row(b)[i] * 75.0 / 5.0).sum();
            assert!((total - 1.0).abs() < 1e-12, "sample {i}: {total}");
        }
    }

    #[test]
    fn measured_cameras_are_zero_outside_their_data_and_normalised_to_the_brightest_channel() {
        let s = sens("builtin:sigma_sd_merrill", &SpectralGrid::DEFAULT);
        assert_eq!(
            s.output,
            ChannelLayout::CameraRgb {
                camera: "sigma_sd_merrill".into()
            }
        );
        // The NPL data covers 400–680 nm: 380 nm (index 0) and 700 nm (index 64) are zero.
        for c in 0..3 {
            assert_eq!(s.row(c)[0], 0.0);
            assert_eq!(s.row(c)[64], 0.0);
        }
        let max = (0..3)
            .map(|c| s.row(c).iter().sum::<f64>())
            .fold(0.0, f64::max);
        assert!((max - 1.0).abs() < 1e-12);
        let nikon = sens("builtin:nikon_d5100", &SpectralGrid::DEFAULT);
        // Green peaks near 530 nm in the NPL measurement (Darrodi et al. 2015, fig. 4).
        let g = nikon.row(1);
        let peak = (0..81).max_by(|&a, &b| g[a].total_cmp(&g[b])).unwrap();
        assert!((515.0..=545.0).contains(&SpectralGrid::DEFAULT.wavelength(peak)));
    }

    #[test]
    fn display_referred_cameras_read_linear_display_rgb() {
        // Round trip through an independent route: for any spectrum, the sRGB / Display P3
        // "camera" gives the display profile's XYZ → RGB of the spectrum's XYZ (CMF sum on the
        // same grid), Y-normalised by D65; the D65 white reads (1, 1, 1) to 3e-4 (the tabulated
        // D65's chromaticity against the standards' 0.3127, 0.3290); the red row has the
        // negative lobe of the matrix (kept, module doc).
        let grid = SpectralGrid::DEFAULT;
        let d65 = IlluminantSpec::parse("D65")
            .unwrap()
            .spd(&grid, Path::new("."))
            .unwrap();
        let cmfs = Observer::CIE1931_2.cmfs(&grid).unwrap();
        for name in ["srgb", "display_p3"] {
            let s = sens(&format!("builtin:{name}"), &grid);
            assert_eq!(
                s.output,
                ChannelLayout::CameraRgb {
                    camera: name.into()
                }
            );
            let white: Vec<f64> = (0..3)
                .map(|c| s.row(c).iter().zip(&d65).map(|(a, e)| a * e).sum())
                .collect();
            assert!(
                white.iter().all(|w| (w - 1.0).abs() < 3e-4),
                "{name}: {white:?}"
            );
            let p = DisplayProfile::builtin(name).unwrap();
            let wl = grid.wavelengths();
            let r: Vec<f64> = wl
                .iter()
                .map(|l| 40.0 + 30.0 * ((l - 450.0) / 40.0).sin())
                .collect();
            let xyz = [&cmfs.x, &cmfs.y, &cmfs.z]
                .map(|b| b.iter().zip(&r).map(|(a, v)| a * v).sum::<f64>());
            let y_d65: f64 = cmfs.y.iter().zip(&d65).map(|(a, e)| a * e).sum::<f64>();
            let want = crate::colour::adaptation::mat3_vec(&p.xyz_to_rgb, xyz);
            for (c, w) in want.iter().enumerate() {
                let got: f64 = s.row(c).iter().zip(&r).map(|(a, v)| a * v).sum();
                assert!((got - w / y_d65).abs() < 1e-9 * w.abs().max(1.0));
            }
            assert!(s.row(0).iter().any(|&v| v < 0.0), "{name}: red lobe");
        }
        assert!(is_raw_sensor("canon_5d_mark_ii") && !is_raw_sensor("srgb"));
        assert!(CameraSpec::parse("builtin:srbg")
            .unwrap_err()
            .contains("did you mean `builtin:srgb`"));
    }

    #[test]
    fn identity_camera_is_one_band_per_grid_sample() {
        // S_v = I by definition: L bands, band b = the sample at λ_b, so a projection through
        // it returns the spectrum bit for bit (each output is 1·r_b plus exact zeros).
        for grid in [
            SpectralGrid::DEFAULT,
            SpectralGrid::new(400.0, 700.0, 10.0).unwrap(),
        ] {
            let s = sens("identity", &grid);
            assert_eq!(s.channels(), grid.len());
            assert!(is_identity(&s));
            let ChannelLayout::Bands(b) = &s.output else {
                panic!("identity must give virtual bands")
            };
            assert_eq!(b.centres_nm, grid.wavelengths());
            assert_eq!(b.names[0], format!("B01_{}nm", grid.start));
            let r: Vec<f64> = (0..grid.len()).map(|i| 0.1 + 0.013 * i as f64).collect();
            for (band, want) in r.iter().enumerate() {
                let got: f64 = s.row(band).iter().zip(&r).map(|(a, b)| a * b).sum();
                assert_eq!(got, *want);
            }
        }
        assert!(!is_identity(&sens(
            "gaussian:6:420-680:60",
            &SpectralGrid::DEFAULT
        )));
    }

    #[test]
    fn bad_specs_are_explained() {
        for (spec, needle) in [
            ("builtin:nikon_d510", "did you mean `builtin:nikon_d5100`"),
            ("gaussian:0:400-700:30", "band count"),
            ("gaussian:6:700-400:30", "reversed"),
            ("gaussian:6:400-700", "expected `gaussian"),
            ("box:3:400", "range"),
            ("rgb", "expected"),
        ] {
            let e = CameraSpec::parse(spec).unwrap_err();
            assert!(e.contains(needle), "{spec}: {e}");
        }
        // A band with no weight on the grid.
        let e = CameraSpec::parse("box:2:300-310")
            .unwrap()
            .sensitivity("box:2:300-310", &SpectralGrid::DEFAULT, Path::new("."))
            .unwrap_err();
        assert!(e.contains("no weight"), "{e}");
    }
}
