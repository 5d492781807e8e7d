//! A bracket's relative exposure from its EXIF, as photographers compute it: the signal a
//! pixel records is ∝ L · t · S / N² — scene luminance L, exposure time t, ISO speed S, f-number
//! N (the photometric exposure H = q · L · t / N², ISO 12232:2019 §3.12 and annex; the
//! exposure value EV = log₂(N² / t) of ISO 2720:1974 at fixed S). An auto-ISO phone series or a
//! bracket shot by aperture is therefore merged on t · S / N², not on t alone.
//!
//! Frames are referred to a reference frame's S and N (the first frame that states each), so a
//! series whose ISO and aperture do not change has factors of exactly 1 and merges bit for bit
//! as it did on time alone. A frame that does not state S or N is assumed to share the
//! reference's, and that is reported.

use std::io::BufReader;
use std::path::Path;

use specgraph_types::files::open_limited;

use crate::raster::MAX_FILE_BYTES;

/// What a file's EXIF says about its exposure; `None` where it says nothing usable.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExifExposure {
    /// `ExposureTime`, seconds.
    pub time: Option<f64>,
    /// `PhotographicSensitivity` (the former `ISOSpeedRatings`).
    pub iso: Option<f64>,
    /// `FNumber`.
    pub f_number: Option<f64>,
}

fn positive(v: f64) -> Option<f64> {
    (v > 0.0 && v.is_finite()).then_some(v)
}

fn rational(field: &exif::Field) -> Option<f64> {
    match &field.value {
        exif::Value::Rational(v) if !v.is_empty() && v[0].denom != 0 => positive(v[0].to_f64()),
        _ => None,
    }
}

impl ExifExposure {
    /// The exposure fields of `path`'s primary image (nothing if the file has no EXIF or
    /// cannot be opened: the loader reports unreadable files itself).
    pub fn read(path: &Path) -> ExifExposure {
        let Ok(file) = open_limited(path, MAX_FILE_BYTES) else {
            return ExifExposure::default();
        };
        let Ok(exif) = exif::Reader::new().read_from_container(&mut BufReader::new(file)) else {
            return ExifExposure::default();
        };
        let get = |tag| exif.get_field(tag, exif::In::PRIMARY);
        ExifExposure {
            time: get(exif::Tag::ExposureTime).and_then(rational),
            iso: get(exif::Tag::PhotographicSensitivity)
                .and_then(|f| f.value.get_uint(0))
                .and_then(|v| positive(f64::from(v))),
            f_number: get(exif::Tag::FNumber).and_then(rational),
        }
    }
}

/// The factor each frame's time is multiplied by to be an exposure at the reference's ISO and
/// f-number, and what was assumed.
#[derive(Clone, Debug, PartialEq)]
pub struct ExposureFactors {
    /// Per frame, t · S / N² ÷ (t · S_ref / N_ref²): exactly 1 where S and N are the
    /// reference's.
    pub factors: Vec<f64>,
    /// The reference ISO and the frame that gave it (`None`: no frame states an ISO).
    pub iso: Option<(f64, usize)>,
    /// The reference f-number and the frame that gave it.
    pub f_number: Option<(f64, usize)>,
    /// Frames without an ISO / an f-number while another frame has one.
    pub missing_iso: Vec<usize>,
    pub missing_f_number: Vec<usize>,
}

impl ExposureFactors {
    pub fn of(frames: &[ExifExposure]) -> ExposureFactors {
        let first = |f: fn(&ExifExposure) -> Option<f64>| {
            frames
                .iter()
                .enumerate()
                .find_map(|(i, e)| f(e).map(|v| (v, i)))
        };
        let iso = first(|e| e.iso);
        let f_number = first(|e| e.f_number);
        let missing = |f: fn(&ExifExposure) -> Option<f64>, reference: Option<(f64, usize)>| {
            if reference.is_none() {
                return Vec::new();
            }
            (0..frames.len())
                .filter(|&i| f(&frames[i]).is_none())
                .collect()
        };
        let factors = frames
            .iter()
            .map(|e| {
                let s = match (e.iso, iso) {
                    (Some(s), Some((r, _))) if s != r => s / r,
                    _ => 1.0,
                };
                let n = match (e.f_number, f_number) {
                    (Some(n), Some((r, _))) if n != r => (r / n) * (r / n),
                    _ => 1.0,
                };
                s * n
            })
            .collect();
        ExposureFactors {
            factors,
            missing_iso: missing(|e| e.iso, iso),
            missing_f_number: missing(|e| e.f_number, f_number),
            iso,
            f_number,
        }
    }

    /// Whether any frame's ISO or f-number differs from the reference's.
    pub fn mixed(&self) -> bool {
        self.factors.iter().any(|&k| k != 1.0)
    }
}

/// What the run report says about a series' exposure settings.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SettingsReport {
    pub notes: Vec<String>,
    pub warnings: Vec<String>,
}

impl ExposureFactors {
    /// The report for frames `read` named `names` (file names, in the same order).
    pub fn report(&self, read: &[ExifExposure], names: &[String]) -> SettingsReport {
        let mut r = SettingsReport::default();
        let name = |i: usize| names.get(i).cloned().unwrap_or_default();
        if self.mixed() {
            let range = |v: Vec<f64>| {
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                (lo, v.iter().copied().fold(0.0, f64::max))
            };
            let (s_lo, s_hi) = range(read.iter().filter_map(|e| e.iso).collect());
            let (n_lo, n_hi) = range(read.iter().filter_map(|e| e.f_number).collect());
            let reference = match (self.iso, self.f_number) {
                (Some((s, i)), Some((n, j))) => {
                    format!("ISO {s} ({}) and f/{n} ({})", name(i), name(j))
                }
                (Some((s, i)), None) => format!("ISO {s} ({})", name(i)),
                (None, Some((n, j))) => format!("f/{n} ({})", name(j)),
                (None, None) => String::new(),
            };
            r.notes.push(format!(
                "mixed exposure settings (ISO {s_lo}–{s_hi}, f/{n_lo}–f/{n_hi}): merged on the \
                 relative exposure t·ISO/N² from the EXIF, referred to {reference}"
            ));
        }
        let listed = |v: &[usize]| v.iter().map(|&i| name(i)).collect::<Vec<_>>().join(", ");
        if let (false, Some((s, _))) = (self.missing_iso.is_empty(), self.iso) {
            r.warnings.push(format!(
                "no EXIF ISO in {}: assumed ISO {s}, as the other frames'",
                listed(&self.missing_iso)
            ));
        }
        if let (false, Some((n, _))) = (self.missing_f_number.is_empty(), self.f_number) {
            r.warnings.push(format!(
                "no EXIF f-number in {}: assumed f/{n}, as the other frames'",
                listed(&self.missing_f_number)
            ));
        }
        // Times from the EXIF but no frame states ISO or aperture: the merge assumes they are
        // equal, which an auto-ISO camera breaks.
        if read.iter().any(|e| e.time.is_some()) && (self.iso.is_none() || self.f_number.is_none())
        {
            let lacking = match (self.iso.is_none(), self.f_number.is_none()) {
                (true, true) => "ISO or f-number",
                (true, false) => "ISO",
                _ => "f-number",
            };
            r.notes.push(format!(
                "no frame's EXIF states its {lacking}: assumed equal across the series (merged \
                 on exposure time alone)"
            ));
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(t: f64, iso: Option<f64>, n: Option<f64>) -> ExifExposure {
        ExifExposure {
            time: Some(t),
            iso,
            f_number: n,
        }
    }

    #[test]
    fn one_stop_of_iso_or_of_aperture_is_a_factor_of_two() {
        // By the definition: ISO 200 doubles the signal, f/5.657 (one stop down from f/4)
        // halves it, f/2.828 doubles it.
        let f = ExposureFactors::of(&[
            frame(0.01, Some(100.0), Some(4.0)),
            frame(0.01, Some(200.0), Some(4.0)),
            frame(0.01, Some(100.0), Some(4.0 * 2f64.sqrt())),
            frame(0.01, Some(100.0), Some(4.0 / 2f64.sqrt())),
        ]);
        assert_eq!(f.factors[0], 1.0);
        assert_eq!(f.factors[1], 2.0);
        assert!((f.factors[2] - 0.5).abs() < 1e-15 && (f.factors[3] - 2.0).abs() < 1e-15);
        assert!(f.mixed());
        assert_eq!((f.iso, f.f_number), (Some((100.0, 0)), Some((4.0, 0))));
    }

    #[test]
    fn an_unchanging_series_has_factors_of_exactly_one_and_gaps_are_named() {
        let same = ExposureFactors::of(&[
            frame(0.01, Some(400.0), Some(2.8)),
            frame(0.1, Some(400.0), Some(2.8)),
        ]);
        assert_eq!(same.factors, [1.0, 1.0]);
        assert!(!same.mixed() && same.missing_iso.is_empty());
        let gaps = ExposureFactors::of(&[
            frame(0.01, None, None),
            frame(0.1, Some(800.0), None),
            frame(1.0, Some(1600.0), None),
        ]);
        assert_eq!(gaps.iso, Some((800.0, 1)));
        assert_eq!(gaps.missing_iso, [0]);
        assert!(gaps.f_number.is_none() && gaps.missing_f_number.is_empty());
        assert_eq!(gaps.factors, [1.0, 1.0, 2.0]);
    }

    #[test]
    fn the_report_names_the_range_the_reference_and_the_assumptions() {
        let read = [
            frame(0.01, Some(100.0), Some(4.0)),
            frame(0.01, Some(400.0), None),
        ];
        let names = ["a.jpg".to_string(), "b.jpg".to_string()];
        let r = ExposureFactors::of(&read).report(&read, &names);
        assert_eq!(
            r.notes,
            [
                "mixed exposure settings (ISO 100–400, f/4–f/4): merged on the relative exposure \
              t·ISO/N² from the EXIF, referred to ISO 100 (a.jpg) and f/4 (a.jpg)"
            ]
        );
        assert_eq!(
            r.warnings,
            ["no EXIF f-number in b.jpg: assumed f/4, as the other frames'"]
        );
        let bare = [frame(0.01, None, None), frame(0.1, None, None)];
        let r = ExposureFactors::of(&bare).report(&bare, &names);
        assert!(
            r.notes[0].contains("ISO or f-number: assumed equal"),
            "{r:?}"
        );
    }
}
