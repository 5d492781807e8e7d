//! `load_exposures` — read a bracketed exposure stack: 8- or 16-bit PNG, JPEG or TIFF files.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `paths` | `[]` | files or glob patterns (`"bracket/*.png"`), relative to the graph's folder; a pattern's matches are taken in name order, its file-name extension matched in any case (`*.jpg` finds `.JPG`; `file_pattern.rs`) |
//! | `times` | `[]` | exposure times in seconds, one per file in the order listed (after glob expansion); used for files without EXIF `ExposureTime` |
//! | `camera` | `"camera"` | the camera's name, carried into the HDR image's `CameraRgb` layout |
//! | `orientation` | `Apply` | `Apply` turns each file's pixels as its EXIF/TIFF `Orientation` tag says (all 8 values, as OpenCV's `imread` and every viewer do; the tags applied are noted in the run report); `Ignore` keeps the stored pixel order |
//!
//! Exposure times come from each file's EXIF `ExposureTime` when it has one, else from `times`
//! (a `times` entry that disagrees with the EXIF by more than 1 % is reported as a warning and the
//! EXIF wins). Where the frames' EXIF ISO or f-number differ (an auto-ISO phone, a bracket by
//! aperture) each time becomes the relative exposure t · ISO / N² referred to the first frame's
//! ISO and f-number (`specgraph_capture::exif_exposure`), named in the run report with the
//! range; frames that do not state them are assumed to share the others' (a warning), and a
//! series whose EXIF states neither says it merged on time alone. Checks, each an error naming the file: at least 2 images; all of the same size,
//! channel count (RGBA → RGB, grey+alpha → grey) and bit depth; every time positive and distinct;
//! unreadable, truncated or garbage files. The stack is sorted by exposure time.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use specgraph_core::{
    EvalContext, Exposure, ExposureStack, Inputs, Node, NodeError, Outputs, PortSpec, PortType,
    Value,
};

use specgraph_capture::exif_exposure::{ExifExposure, ExposureFactors};
use specgraph_capture::raster::{read_codes_oriented, Orientation};

use super::adapt::raster_error;

pub const DOC: &str = "Reads bracketed exposures (8/16-bit PNG, JPEG, TIFF; paths or globs) with their \
times (EXIF ExposureTime, else `times`). At least 2 images of one size, channel count and bit depth, \
distinct times; sorted by time.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LoadExposures {
    pub paths: Vec<String>,
    pub times: Vec<f64>,
    pub camera: String,
    pub orientation: Orientation,
}

impl Default for LoadExposures {
    fn default() -> Self {
        LoadExposures {
            paths: Vec::new(),
            times: Vec::new(),
            camera: "camera".into(),
            orientation: Orientation::Apply,
        }
    }
}

/// Largest total size of a decoded stack (u16 codes).
pub const MAX_STACK_BYTES: u64 = 8 << 30;

fn is_pattern(s: &str) -> bool {
    s.contains(['*', '?', '['])
}

impl LoadExposures {
    /// The files in order: plain paths as given, patterns expanded in name order.
    pub fn expand(&self, ctx: &EvalContext) -> Result<Vec<PathBuf>, NodeError> {
        self.expand_in(&ctx.base_dir)
    }

    /// [`Self::expand`] relative to the graph folder `base`.
    pub fn expand_in(&self, base: &std::path::Path) -> Result<Vec<PathBuf>, NodeError> {
        let mut out = Vec::new();
        for p in &self.paths {
            let full = specgraph_core::files::resolve(base, std::path::Path::new(p));
            if is_pattern(p) {
                let matches = super::file_pattern::expand(&full)
                    .map_err(|e| NodeError::file(&full, e.to_string()))?;
                out.extend(matches);
            } else {
                out.push(full);
            }
        }
        Ok(out)
    }
}

impl Node for LoadExposures {
    const TYPE: &'static str = "load_exposures";
    const VERSION: u32 = 2;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        Vec::new()
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output(
            "out",
            PortType::Exposures,
            "the exposures, sorted by time",
        )]
    }
    fn check(&self) -> Result<(), String> {
        if self.paths.is_empty() {
            return Err("`paths` is empty: list the bracketed files or a glob".into());
        }
        if let Some(t) = self.times.iter().find(|t| !(**t > 0.0 && t.is_finite())) {
            return Err(format!(
                "exposure time {t} is not a positive number of seconds"
            ));
        }
        Ok(())
    }
    fn files(&self, base_dir: &std::path::Path) -> Vec<PathBuf> {
        // Every matched file enters the cache key, so editing, adding or removing a file a
        // pattern matches re-runs the node. A pattern that matches nothing (or is malformed) is
        // declared as itself: the key then records it missing and `evaluate` reports the error.
        let mut out = Vec::new();
        for p in &self.paths {
            if !is_pattern(p) {
                out.push(specgraph_core::files::resolve(
                    base_dir,
                    std::path::Path::new(p),
                ));
                continue;
            }
            let one = LoadExposures {
                paths: vec![p.clone()],
                ..Default::default()
            };
            match one.expand_in(base_dir) {
                // Matches are resolved already (expand_in joins the pattern to the folder).
                Ok(files) => out.extend(files),
                Err(_) => out.push(specgraph_core::files::resolve(
                    base_dir,
                    std::path::Path::new(p),
                )),
            }
        }
        out
    }

    fn evaluate(&self, ctx: &EvalContext, _inputs: &Inputs) -> Result<Outputs, NodeError> {
        self.check().map_err(NodeError::Invalid)?;
        let files = self.expand(ctx)?;
        if files.len() < 2 {
            let f = files.first().cloned().unwrap_or_default();
            return Err(NodeError::file(
                f,
                format!(
                    "an HDR merge needs at least 2 exposures, got {}",
                    files.len()
                ),
            ));
        }
        if !self.times.is_empty() && self.times.len() != files.len() {
            return Err(NodeError::invalid(format!(
                "`times` has {} entries for {} files ({})",
                self.times.len(),
                files.len(),
                files
                    .iter()
                    .map(|f| f.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        let mut exposures: Vec<Exposure> = Vec::with_capacity(files.len());
        let mut read_settings = Vec::with_capacity(files.len());
        let mut turned = Vec::new();
        for (i, path) in files.iter().enumerate() {
            ctx.check_cancel()?;
            let (codes, tag) = read_codes_oriented(path, self.orientation).map_err(raster_error)?;
            if tag != 1 {
                turned.push(format!("{} ({tag})", path.display()));
            }
            if let Some(first) = exposures.first() {
                if (codes.width, codes.height) != (first.width, first.height) {
                    return Err(NodeError::file(
                        path,
                        format!(
                            "is {}×{}, but {} is {}×{}: bracketed exposures must have one size",
                            codes.width,
                            codes.height,
                            first.path.display(),
                            first.width,
                            first.height
                        ),
                    ));
                }
                if codes.channels != first.channels {
                    return Err(NodeError::file(
                        path,
                        format!(
                            "has {} channel(s), but {} has {}",
                            codes.channels,
                            first.path.display(),
                            first.channels
                        ),
                    ));
                }
                if codes.bit_depth != first.bit_depth {
                    return Err(NodeError::file(
                        path,
                        format!(
                            "is {}-bit, but {} is {}-bit: do not mix bit depths in one stack",
                            codes.bit_depth,
                            first.path.display(),
                            first.bit_depth
                        ),
                    ));
                }
            } else {
                let total = files.len() as u64 * codes.data.len() as u64 * 2;
                if total > MAX_STACK_BYTES {
                    return Err(NodeError::file(
                        path,
                        format!("{} exposures of this size need {total} bytes; the limit is {MAX_STACK_BYTES}", files.len()),
                    ));
                }
            }
            let settings = ExifExposure::read(path);
            let time = match (settings.time, self.times.get(i)) {
                (Some(e), Some(&t)) => {
                    if (e - t).abs() > 0.01 * e {
                        ctx.warn(format!(
                            "{}: EXIF ExposureTime {e} s differs from `times` {t} s; using the EXIF",
                            path.display()
                        ));
                    }
                    e
                }
                (Some(e), None) => e,
                (None, Some(&t)) => t,
                (None, None) => {
                    return Err(NodeError::file(
                        path,
                        "has no EXIF ExposureTime; give the exposure times in `times`",
                    ))
                }
            };
            read_settings.push(settings);
            exposures.push(Exposure {
                path: path.clone(),
                time,
                width: codes.width,
                height: codes.height,
                channels: codes.channels,
                bit_depth: codes.bit_depth,
                data: codes.data,
            });
        }
        if !turned.is_empty() {
            ctx.note(format!("EXIF Orientation applied: {}", turned.join(", ")));
        }
        refer_to_one_iso_and_aperture(ctx, &mut exposures, &read_settings);
        exposures.sort_by(|a, b| a.time.total_cmp(&b.time));
        for pair in exposures.windows(2) {
            if (pair[1].time - pair[0].time).abs() <= 1e-9 * pair[1].time {
                return Err(NodeError::file(
                    &pair[1].path,
                    format!(
                        "has the same exposure time ({} s) as {}: times must be distinct",
                        pair[1].time,
                        pair[0].path.display()
                    ),
                ));
            }
        }
        Ok(Outputs::one(
            "out",
            Value::Exposures(ExposureStack {
                exposures,
                camera: self.camera.clone(),
            }),
        ))
    }
}

/// Exposure from the EXIF as photographers compute it (`exif_exposure.rs`): each frame's time
/// becomes t · S / N² referred to one frame's ISO S and f-number N, and the run report says
/// so — or what it assumed where frames do not state them.
fn refer_to_one_iso_and_aperture(
    ctx: &EvalContext,
    exposures: &mut [Exposure],
    read: &[ExifExposure],
) {
    let f = ExposureFactors::of(read);
    for (e, k) in exposures.iter_mut().zip(&f.factors) {
        e.time *= k;
    }
    let names: Vec<String> = exposures
        .iter()
        .map(|e| e.path.file_name().map(|n| n.to_string_lossy().to_string()))
        .map(Option::unwrap_or_default)
        .collect();
    let report = f.report(read, &names);
    report.notes.into_iter().for_each(|n| ctx.note(n));
    report.warnings.into_iter().for_each(|w| ctx.warn(w));
}

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::SpectralGrid;

    fn png(path: &std::path::Path, w: u32, h: u32, sixteen: bool, v: u8) {
        if sixteen {
            let img = image::ImageBuffer::<image::Rgb<u16>, _>::from_pixel(
                w,
                h,
                image::Rgb([u16::from(v) * 257; 3]),
            );
            img.save(path).unwrap();
        } else {
            let img = image::RgbImage::from_pixel(w, h, image::Rgb([v; 3]));
            img.save(path).unwrap();
        }
    }

    fn run(dir: &std::path::Path, paths: &[&str], times: &[f64]) -> Result<ExposureStack, String> {
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir);
        let node = LoadExposures {
            paths: paths.iter().map(|s| s.to_string()).collect(),
            times: times.to_vec(),
            ..Default::default()
        };
        match node.evaluate(&ctx, &Inputs::new()) {
            Ok(mut o) => match o.take("out") {
                Some(Value::Exposures(e)) => Ok(e),
                _ => Err("no stack".into()),
            },
            Err(e) => Err(e.to_string()),
        }
    }

    #[test]
    fn a_glob_loads_sorted_by_time() {
        let dir = tempfile::tempdir().unwrap();
        for (i, v) in [(1, 200u8), (2, 50), (3, 120)] {
            png(&dir.path().join(format!("b{i}.png")), 4, 3, false, v);
        }
        // Listed order b1, b2, b3 with times 1/4, 1/64, 1/16 → sorted b2, b3, b1.
        let s = run(dir.path(), &["b*.png"], &[0.25, 1.0 / 64.0, 1.0 / 16.0]).unwrap();
        let names: Vec<_> = s
            .exposures
            .iter()
            .map(|e| e.path.file_name().unwrap().to_str().unwrap().to_string())
            .collect();
        assert_eq!(names, ["b2.png", "b3.png", "b1.png"]);
        assert_eq!(s.exposures[0].data[0], 50);
        assert_eq!(s.exposures[0].bit_depth, 8);
    }

    #[test]
    fn glob_matches_are_declared_files_so_editing_one_changes_the_key() {
        // The cache key hashes the content of every declared file (core::exec), so each file a
        // pattern matches must be listed, in the order `evaluate` reads them. The end-to-end
        // check (editing one file re-runs the node) is tests/capture.rs.
        let dir = tempfile::tempdir().unwrap();
        for i in 1..=3 {
            png(
                &dir.path().join(format!("b{i}.png")),
                2,
                2,
                false,
                10 * i as u8,
            );
        }
        let node = LoadExposures {
            paths: vec!["b*.png".into(), "extra.png".into()],
            ..Default::default()
        };
        let files = node.files(dir.path());
        let names: Vec<_> = files
            .iter()
            .map(|f| f.file_name().unwrap().to_str().unwrap().to_string())
            .collect();
        assert_eq!(names, ["b1.png", "b2.png", "b3.png", "extra.png"]);
        // Resolved against the graph folder, once (core::files): the engine uses them as they
        // are, never joining the folder again.
        assert_eq!(files[0], dir.path().join("b1.png"));
        assert_eq!(files[3], dir.path().join("extra.png"));
        let none = LoadExposures {
            paths: vec!["zz*.png".into()],
            ..Default::default()
        };
        assert_eq!(none.files(dir.path()), vec![dir.path().join("zz*.png")]);
    }

    #[test]
    fn bad_brackets_are_clear_errors_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        png(&d.join("a.png"), 4, 3, false, 10);
        png(&d.join("b.png"), 4, 3, false, 20);
        png(&d.join("small.png"), 3, 3, false, 20);
        png(&d.join("deep.png"), 4, 3, true, 20);
        let full = std::fs::read(d.join("b.png")).unwrap();
        std::fs::write(d.join("cut.png"), &full[..full.len() / 2]).unwrap();
        let cases: &[(&[&str], &[f64], &str, &str)] = &[
            (
                &["a.png", "small.png"],
                &[1.0, 2.0],
                "small.png",
                "one size",
            ),
            (&["a.png"], &[1.0], "a.png", "at least 2"),
            (
                &["a.png", "b.png"],
                &[0.5, 0.5],
                "b.png",
                "same exposure time",
            ),
            (
                &["a.png", "cut.png"],
                &[1.0, 2.0],
                "cut.png",
                "cannot decode",
            ),
            (&["a.png", "deep.png"], &[1.0, 2.0], "deep.png", "16-bit"),
            (&["a.png", "b.png"], &[], "a.png", "no EXIF"),
            (
                &["a.png", "missing.png"],
                &[1.0, 2.0],
                "missing.png",
                "cannot open",
            ),
            (&["none*.png"], &[], "none*.png", "matches no file"),
        ];
        for (paths, times, file, why) in cases {
            let e = run(d, paths, times).unwrap_err();
            assert!(e.contains(file) && e.contains(why), "{paths:?}: {e}");
        }
    }
}
