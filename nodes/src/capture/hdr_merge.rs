//! `hdr_merge` — merge bracketed exposures into a linear HDR camera-RGB image
//! (Debevec & Malik 1997, "Recovering High Dynamic Range Radiance Maps from Photographs").
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `white` | `None` | exposure normalisation: `None` keeps the response's relative units; `Patch(x: .., y: .., width: .., height: .., reflectance: ..)` scales the whole image (one factor, all channels, so the camera's white balance is kept) so that the mean of the brightest channel over that pixel rectangle (row 0 at the top) equals `reflectance` — photograph a white or grey card of known reflectance; then a perfect white reflector reads 1 in the brightest channel, as `wiener_matrix` expects; `Scale(k)`: one given factor; `Auto(percentile: 99.0, reflectance: 0.9)`: the factor that puts that percentile of the pixels' brightest channel at `reflectance` (no card: the scene's brightest 1 % taken as lit white). The run report notes the factor used and the saturated and black pixel counts |
//! | `response` | `Recover(lambda: 50.0, samples: 300)` | how code values map to exposure: `Recover(lambda, samples)` solves for the response (D&M §2.1); `Csv("path")` reads one (`code,R,G,B` of relative exposure, as `hdr_merge.response` and `synthetic_capture` write it); `Gamma(2.2)`: exposure = (Z/Zmax)^γ; `Linear` |
//! | `weights` | `Snr` | the merge's weight per code: `Snr`, w(z) = hat(z) / g′(z)² (below), or `Hat`, D&M's hat alone |
//! | `align` | `Mtb(max_bits: 6, exclude: 4, subpixel: false)` | Ward's median threshold bitmaps as OpenCV's AlignMTB (specgraph-capture `align.rs`), whole-pixel shifts up to ±63 px onto the middle exposure, noted in the run report per exposure and kept in the image's `alignment_shifts` attribute; a frame no shift can be trusted for (too dark or too bright: under 5 % of its pixels clearly on a side of its median that can hold any; or a best shift not clearly better than none, above 0.95 of its cost) is kept in place with a warning; a tripod series measures zero shift. `subpixel: true` refines each shift to a fraction of a pixel (least squares on the grey images, `align::subpixel_shifts`) and interpolates the merge bilinearly there (canon_550d: 11.99 → 11.29 codes of leave-one-out error; off by default because on the shipped tripod bracket's noisy short frames it measures spurious fractions). `None` uses the frames as they are |
//! | `ghosts` | `Off` | `Suppress(tolerance: 0.1)`: per pixel, an exposure whose ln radiance differs from the reference exposure's by more than `tolerance` (+ two codes of noise) is left out (moving people, leaves); the count of such pixels is noted |
//! | `refine` | `None` | `Robertson(iterations: .., pixels: ..)`: after `Recover`'s solve, alternate merging a grid of `pixels` pixels and re-estimating g per code (8-bit stacks) |
//! | `monotone` | `false` | force the recovered curve non-decreasing (pool adjacent violators) |
//!
//! Input `exposures` (from `load_exposures` or `synthetic_capture`). Outputs: `out`, the linear
//! camera-RGB radiance map (`CameraRgb { camera }`; grey stacks give one channel `Y`), in relative
//! units (with `Recover`, g(Zmid) = 0: the middle code at 1 s is 1); `response`, a Table
//! `code,R,G,B` of the relative exposure e^g(Z) per code (256 rows; a 16-bit stack's codes are
//! binned by 256 for `Recover`). The response table is not affected by `white`.
//!
//! The merge is D&M eq. 6 with `Snr` weights (the hat over the response's squared slope, in
//! the spirit of Robertson, Borman & Stevenson 2003 and Granados et al. 2010: on the issue's
//! synthetic brackets it halves the error, docs/capture_tables.md, and makes the true response
//! beat a recovered one); the response solve keeps D&M's hat (their eq. 3). A pixel whose codes
//! all have weight 0 is saturated (a lower bound, from the shortest exposure) or black (an
//! upper bound, from the longest); both are counted and reported as warnings, never NaN or 0.
//! The maths is specgraph-capture's (`weights.rs`, `merge.rs`, `recover.rs`, `align.rs`,
//! `white.rs`, `hdr.rs`); this file is the node: params, ports, checks, the run report.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use specgraph_capture::frame::check_stack;
use specgraph_capture::hdr::merge_shifted;
use specgraph_core::{
    ChannelLayout, EvalContext, ExposureStack, Image, Inputs, Node, NodeError, Outputs, PortSpec,
    PortType, Table, Value,
};

pub use specgraph_capture::align::Align;
pub use specgraph_capture::merge::{Ghosts, MergeStats};
pub use specgraph_capture::robertson::Refine;
pub use specgraph_capture::weights::Weights;
pub use specgraph_capture::white::White;

pub use super::response::Response;

use super::adapt::{frames, stack_error};
use super::response::response_table;
use crate::estimation::camera::{display_referred_format, CAPTURE_FORMAT_ATTR};

pub const DOC: &str = "Merges bracketed exposures into linear camera RGB (Debevec & Malik 1997): the \
response is recovered (`Recover(lambda, samples)`: least squares with a smoothness term, hat weights, \
deterministic well-spread samples), read (`Csv(path)`), or assumed (`Gamma(g)`, `Linear`); weighted \
log-domain merge (`weights: Snr`, the hat over the response's squared slope, or D&M's `Hat`); pixels saturated or black in every exposure are counted and reported.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct HdrMerge {
    pub response: Response,
    pub white: White,
    pub weights: Weights,
    pub align: Align,
    pub ghosts: Ghosts,
    pub refine: Refine,
    pub monotone: bool,
}

/// What [`HdrMerge::run`] produced besides the image and the response table.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MergeReport {
    pub stats: MergeStats,
    /// The shift (dx, dy) that moved each exposure (in stack order) onto the reference.
    pub shifts: Vec<(i64, i64)>,
    /// The shift of each exposure with its sub-pixel part (`subpixel: true`; else `shifts`).
    pub subpixel: Vec<(f64, f64)>,
    /// Exposures alignment left in place (specgraph-capture `align::mtb_shifts`).
    pub unaligned: Vec<usize>,
    /// The `white` factor applied.
    pub scale: f64,
}

impl HdrMerge {
    /// Align (per `align`), recover or read the response, merge (with `weights`, `ghosts`) and
    /// put on the `white` scale: the whole node without the graph (the tests and the
    /// benchmark call it).
    pub fn run(
        &self,
        stack: &ExposureStack,
        base: &std::path::Path,
    ) -> Result<(Image, Table, MergeReport), NodeError> {
        self.check().map_err(NodeError::invalid)?;
        let f = frames(stack);
        check_stack(&f).map_err(|e| stack_error(stack, e))?;
        let measured = specgraph_capture::align::measure(&f, self.align);
        let (img, table, mut report) = self.run_shifted(stack, &measured.totals, base)?;
        report.unaligned = measured.unaligned;
        Ok((img, table, report))
    }

    /// [`HdrMerge::run`] with the shifts given (dx, dy per exposure, in stack order) instead of
    /// measured (`align` is not used): the benchmark's leave-one-out merges a subset of a
    /// series aligned as a whole.
    pub fn run_shifted(
        &self,
        stack: &ExposureStack,
        totals: &[(f64, f64)],
        base: &std::path::Path,
    ) -> Result<(Image, Table, MergeReport), NodeError> {
        self.check().map_err(NodeError::invalid)?;
        let f = frames(stack);
        check_stack(&f).map_err(|e| stack_error(stack, e))?;
        let (ch, max) = (f[0].channels, f[0].max_code() as usize);
        let model = self
            .response
            .model(self.refine, self.monotone, ch, max, base)?;
        let merged = merge_shifted(&f, totals, model, self.weights, self.ghosts)
            .map_err(|e| stack_error(stack, e))?;
        let first = &stack.exposures[0];
        let layout = if ch == 3 {
            ChannelLayout::CameraRgb {
                camera: stack.camera.clone(),
            }
        } else {
            ChannelLayout::Named(vec!["Y".into()])
        };
        let mut img = Image::new(first.width, first.height, layout, merged.data);
        img.attrs.insert("source".into(), "hdr_merge".into());
        let paths = stack.exposures.iter().map(|e| e.path.as_path());
        if let Some(f) = display_referred_format(paths) {
            img.attrs.insert(CAPTURE_FORMAT_ATTR.into(), f.into());
        }
        let table = response_table(&merged.g, ch, max);
        let scale = self
            .white
            .factor(&img.data, img.width, img.height, img.stored_channels())
            .map_err(NodeError::invalid)?;
        if scale != 1.0 {
            let k = scale as f32;
            let data: Vec<f32> = img.data.iter().map(|v| v * k).collect();
            img.data = std::sync::Arc::new(data);
            let how = match self.white {
                White::Patch { .. } => "white patch",
                White::Auto { .. } => "white Auto percentile",
                _ => "white Scale",
            };
            img.attrs
                .insert("exposure_scale".into(), format!("{k:e} ({how})"));
        }
        if totals.iter().any(|s| *s != (0.0, 0.0)) {
            let list: Vec<String> = totals.iter().map(|(x, y)| format!("{x},{y}")).collect();
            img.attrs.insert("alignment_shifts".into(), list.join(" "));
        }
        let report = MergeReport {
            stats: merged.stats,
            shifts: merged.shifts,
            subpixel: totals.to_vec(),
            unaligned: Vec::new(),
            scale,
        };
        Ok((img, table, report))
    }
}

impl Node for HdrMerge {
    const TYPE: &'static str = "hdr_merge";
    const VERSION: u32 = 6;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::input(
            "exposures",
            PortType::Exposures,
            "the bracketed exposures",
        )]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![
            PortSpec::output(
                "out",
                PortType::Image,
                "linear camera RGB (relative radiance)",
            ),
            PortSpec::output(
                "response",
                PortType::Table,
                "code,R,G,B: relative exposure per code",
            ),
        ]
    }
    fn check(&self) -> Result<(), String> {
        match &self.response {
            Response::Recover { lambda, samples }
                if !lambda.is_finite() || *lambda < 0.0 || *samples < 2 =>
            {
                Err(format!(
                    "Recover needs lambda ≥ 0 and samples ≥ 2 (got {lambda}, {samples})"
                ))
            }
            Response::Gamma(g) if !(g.is_finite() && *g > 0.0) => {
                Err(format!("Gamma must be positive, got {g}"))
            }
            _ => Ok(()),
        }?;
        if let Align::Mtb { max_bits, .. } = self.align {
            if !(1..=10).contains(&max_bits) {
                return Err(format!(
                    "align: Mtb max_bits must be 1..=10 (shifts up to ±1023 px), got {max_bits}"
                ));
            }
        }
        if let Ghosts::Suppress { tolerance } = self.ghosts {
            if !(tolerance.is_finite() && tolerance >= 0.0) {
                return Err(format!(
                    "ghosts: Suppress tolerance must be ≥ 0 (ln radiance), got {tolerance}"
                ));
            }
        }
        self.white.check().map_err(|e| e.to_string())
    }
    fn files(&self, base_dir: &std::path::Path) -> Vec<PathBuf> {
        match &self.response {
            Response::Csv(p) => vec![specgraph_core::files::resolve(base_dir, p)],
            _ => Vec::new(),
        }
    }
    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let stack = inputs.exposures("exposures")?;
        let (img, table, report) = self.run(stack, &ctx.base_dir)?;
        let stats = report.stats;
        if let Align::Mtb { .. } = self.align {
            let name = |j: usize| {
                stack.exposures[j]
                    .path
                    .file_name()
                    .map(|f| f.to_string_lossy().to_string())
                    .unwrap_or_else(|| format!("#{j}"))
            };
            let shifts: Vec<String> = report
                .subpixel
                .iter()
                .enumerate()
                .map(|(j, &(x, y))| {
                    if x.fract() == 0.0 && y.fract() == 0.0 {
                        format!("{} ({x}, {y})", name(j))
                    } else {
                        format!("{} ({x:.2}, {y:.2})", name(j))
                    }
                })
                .collect();
            let pivot = name(stack.exposures.len() / 2);
            ctx.note(format!(
                "aligned (Ward's MTB) onto {pivot}: shift (dx, dy) per exposure: {}",
                shifts.join(", ")
            ));
            if !report.unaligned.is_empty() {
                let kept: Vec<String> = report.unaligned.iter().map(|&j| name(j)).collect();
                ctx.warn(format!(
                    "align: {} kept in place: too dark or too bright to align (fewer than 5 % \
                     of the pixels clearly on a side of the median), or no shift clearly better \
                     than none; a tripod frame is unaffected, a handheld one may ghost",
                    kept.join(", ")
                ));
            }
        }
        if let Ghosts::Suppress { .. } = self.ghosts {
            ctx.note(format!(
                "ghost suppression left an exposure out at {} pixel(s)",
                stats.ghosts
            ));
        }
        let white = match self.white {
            White::None => "white: None",
            White::Patch { .. } => "white: Patch",
            White::Scale(_) => "white: Scale",
            White::Auto { .. } => "white: Auto",
        };
        ctx.note(format!(
            "exposure scale {:e} ({white}); {} pixel(s) saturated and {} black in every exposure",
            report.scale, stats.saturated, stats.black
        ));
        if stats.saturated > 0 {
            ctx.warn(format!(
                "{} pixel(s) saturated in every exposure: their radiance is a lower bound (shortest exposure)",
                stats.saturated
            ));
        }
        if stats.black > 0 {
            ctx.warn(format!(
                "{} pixel(s) black in every exposure: their radiance is an upper bound (longest exposure)",
                stats.black
            ));
        }
        Ok(Outputs::one("out", Value::Image(img)).with("response", Value::Table(table)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capture::synthetic_capture::SyntheticCapture;
    use crate::capture::synthetic_files::table_csv;
    use specgraph_capture::metrics::{absolute_relative_errors, relative_errors};
    use specgraph_capture::recover::recover_response;
    use specgraph_core::{Cell, Exposure, SpectralGrid};

    /// The merge with `response` and `weights`, no alignment, no `white`.
    fn merge_stack_weighted(
        stack: &ExposureStack,
        response: &Response,
        weights: Weights,
        base: &std::path::Path,
    ) -> Result<(Image, Table, MergeStats), NodeError> {
        let node = HdrMerge {
            response: response.clone(),
            weights,
            align: Align::None,
            ..Default::default()
        };
        node.run(stack, base).map(|(img, t, r)| (img, t, r.stats))
    }

    fn merge_stack(
        stack: &ExposureStack,
        response: &Response,
        base: &std::path::Path,
    ) -> Result<(Image, Table, MergeStats), NodeError> {
        merge_stack_weighted(stack, response, Weights::default(), base)
    }

    fn capture(dir: &std::path::Path, w: usize, noise: bool) -> (ExposureStack, Image, Table) {
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir);
        let mut node = SyntheticCapture {
            width: w,
            height: w / 2,
            folder: "".into(),
            spectral_truth: false,
            ..Default::default()
        };
        if !noise {
            node.full_well = 1e15;
            node.read_noise = 0.0;
        }
        let mut o = node.evaluate(&ctx, &Inputs::new()).unwrap();
        let (Some(Value::Exposures(s)), Some(Value::Image(t)), Some(Value::Table(r))) = (
            o.take("exposures"),
            o.take("camera_rgb"),
            o.take("response"),
        ) else {
            panic!()
        };
        (s, t, r)
    }

    #[test]
    fn recover_meets_the_issue_bounds_on_synthetic_brackets() {
        // Issue 4 acceptance: 7 exposures, 2 stops apart, knee response, shot + read noise; after
        // one global scale, median relative error ≤ 1.5 % and p95 ≤ 5 % with Recover. Ground
        // truth: synthetic_capture's camera_rgb. The true response (Csv) meets them too.
        let dir = tempfile::tempdir().unwrap();
        let (stack, truth, resp) = capture(dir.path(), 256, true);
        assert_eq!(stack.exposures.len(), 7);
        let (rec, _, stats) = merge_stack(&stack, &Response::default(), dir.path()).unwrap();
        let (med, p95) = relative_errors(&rec.data, &truth.data);
        assert!(
            med <= 0.015 && p95 <= 0.05,
            "Recover: median {med}, p95 {p95}"
        );
        assert_eq!(stats, MergeStats::default());
        std::fs::write(dir.path().join("true.csv"), table_csv(&resp)).unwrap();
        let (csv, _, _) =
            merge_stack(&stack, &Response::Csv("true.csv".into()), dir.path()).unwrap();
        let (cmed, cp95) = relative_errors(&csv.data, &truth.data);
        assert!(
            cmed <= 0.015 && cp95 <= 0.05,
            "Csv: median {cmed}, p95 {cp95}"
        );
        // The true response beats the recovered one (noise and all): it is the exact inverse.
        assert!(
            cmed < med && cp95 < p95,
            "Csv {cmed} {cp95} vs Recover {med} {p95}"
        );
        // D&M's hat weights alone are worse than `Snr` on both (module doc).
        let (hat, _, _) =
            merge_stack_weighted(&stack, &Response::default(), Weights::Hat, dir.path()).unwrap();
        let (hmed, hp95) = relative_errors(&hat.data, &truth.data);
        assert!(
            hmed > med && hp95 > p95,
            "Hat {hmed} {hp95} vs Snr {med} {p95}"
        );
        // Assuming the wrong model (linear) is far worse: the check can fail.
        let (lin, _, _) = merge_stack(&stack, &Response::Linear, dir.path()).unwrap();
        let (lmed, lp95) = relative_errors(&lin.data, &truth.data);
        assert!(lmed > 3.0 * med && lp95 > 0.1, "Linear {lmed} {lp95}");
    }

    #[test]
    fn a_white_patch_puts_the_recovered_merge_on_the_absolute_scale() {
        // The scene's wall at 100 % light has the ColorChecker's `white 9.5` at azimuth
        // 0.8–9.2°, elevation −4.4–1.9° (synthetic_capture::scene_texel): pixels x 1..7,
        // y 63..67 of a 256×128 image. Its true camera RGB, brightest channel, is A·r of that
        // patch; telling `hdr_merge` that value must give the truth's absolute scale with no
        // fitted factor (median and p95 relative error within the issue's bounds + 0.5 %).
        let dir = tempfile::tempdir().unwrap();
        let (stack, truth, _) = capture(dir.path(), 256, true);
        let patch = |reflectance| White::Patch {
            x: 1,
            y: 63,
            width: 6,
            height: 4,
            reflectance,
        };
        let true_white = {
            let mut m: f64 = 0.0;
            for c in 0..3 {
                let mut s = 0.0;
                for y in 63..67 {
                    for x in 1..7 {
                        s += f64::from(truth.data[(y * 256 + x) * 3 + c]);
                    }
                }
                m = m.max(s / 24.0);
            }
            m
        };
        assert!((0.8..0.95).contains(&true_white), "{true_white}");
        let node = HdrMerge {
            white: patch(true_white),
            ..Default::default()
        };
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
        let mut o = node
            .evaluate(
                &ctx,
                &Inputs::new().with("exposures", Value::Exposures(stack.clone())),
            )
            .unwrap();
        let Some(Value::Image(img)) = o.take("out") else {
            panic!()
        };
        let (med, p95) = absolute_relative_errors(&img.data, &truth.data);
        assert!(med <= 0.02 && p95 <= 0.055, "median {med}, p95 {p95}");
        // Outside the image, or on a black region, is an error, not a silent scale.
        let bad = HdrMerge {
            white: White::Patch {
                x: 250,
                y: 0,
                width: 10,
                height: 1,
                reflectance: 0.9,
            },
            ..Default::default()
        };
        let e = bad
            .evaluate(
                &ctx,
                &Inputs::new().with("exposures", Value::Exposures(stack)),
            )
            .unwrap_err()
            .to_string();
        assert!(e.contains("outside the 256×128 image"), "{e}");
        assert!(HdrMerge {
            white: patch(0.0),
            ..Default::default()
        }
        .check()
        .is_err());
    }

    #[test]
    fn without_sensor_noise_the_true_response_beats_the_recovered_one() {
        // With only 8-bit quantisation left, f⁻¹ at the code centres is the exact inverse of the
        // camera, so merging through it (Csv) must beat any curve fitted from samples. (With
        // sensor noise the two are within noise of each other: Recover fits E[ln x | Z], which
        // absorbs the noise's bias at low codes.)
        let dir = tempfile::tempdir().unwrap();
        let (stack, truth, resp) = capture(dir.path(), 256, false);
        let (rec, _, _) = merge_stack(&stack, &Response::default(), dir.path()).unwrap();
        let (med, p95) = relative_errors(&rec.data, &truth.data);
        std::fs::write(dir.path().join("true.csv"), table_csv(&resp)).unwrap();
        let (csv, _, _) =
            merge_stack(&stack, &Response::Csv("true.csv".into()), dir.path()).unwrap();
        let (cmed, cp95) = relative_errors(&csv.data, &truth.data);
        assert!(
            cmed < med && cp95 < p95,
            "Csv median {cmed} p95 {cp95} vs Recover {med} {p95}"
        );
    }

    #[test]
    fn the_recovered_curve_matches_the_true_response_up_to_scale() {
        // D&M recover g up to an additive constant: compare g(z) − g(128) with the truth's.
        let dir = tempfile::tempdir().unwrap();
        let (stack, _, resp) = capture(dir.path(), 128, true);
        let g = recover_response(&frames(&stack), 1, 50.0, 300).unwrap();
        let truth: Vec<f64> = resp
            .rows
            .iter()
            .map(|r| {
                if let Cell::Num(v) = r[2] {
                    v.ln()
                } else {
                    f64::NAN
                }
            })
            .collect();
        for z in (40..=230).step_by(10) {
            let d = (g[z] - g[128]) - (truth[z] - truth[128]);
            assert!(d.abs() < 0.05, "code {z}: {d}");
        }
    }

    #[test]
    fn pixels_clipped_in_every_exposure_are_counted_not_nan() {
        // Two 2×1 grey exposures: pixel 0 is 255 in both, pixel 1 is 0 in both.
        let ex = |t: f64| Exposure {
            path: format!("{t}.png").into(),
            time: t,
            width: 2,
            height: 1,
            channels: 1,
            bit_depth: 8,
            data: vec![255, 0],
        };
        let stack = ExposureStack {
            exposures: vec![ex(0.5), ex(1.0)],
            camera: "c".into(),
        };
        let (img, _, stats) =
            merge_stack(&stack, &Response::Gamma(2.2), std::path::Path::new(".")).unwrap();
        assert_eq!(
            stats,
            MergeStats {
                saturated: 1,
                black: 1,
                ghosts: 0
            }
        );
        // Saturated: from the shortest exposure, (255/255)^2.2 / 0.5 = 2 (analytic).
        assert!((img.data[0] - 2.0).abs() < 1e-6, "{}", img.data[0]);
        // Black: half a code in the longest exposure, (0.5/255)^2.2 / 1.
        assert!((f64::from(img.data[1]) - (0.5f64 / 255.0).powf(2.2)).abs() < 1e-9);
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, std::path::Path::new("."));
        let node = HdrMerge {
            response: Response::Linear,
            // (A 2×1 frame has nothing to align; this test is about the clip counts.)
            align: Align::None,
            ..Default::default()
        };
        node.evaluate(
            &ctx,
            &Inputs::new().with("exposures", Value::Exposures(stack)),
        )
        .unwrap();
        assert_eq!(ctx.take_warnings().len(), 2);
    }

    #[test]
    fn capture_merge_and_exr_bytes_are_identical_for_any_thread_count() {
        // Rule: bit-identical output whatever the thread count (noise is counter-based, the
        // merge is per pixel, EXR chunks are written in increasing order).
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let dir = tempfile::tempdir().unwrap();
                let (stack, _, _) = capture(dir.path(), 128, true);
                let (img, _, _) = merge_stack(&stack, &Response::default(), dir.path()).unwrap();
                crate::io::exr::encode(&img, crate::io::exr::ExrCompression::Zip).unwrap()
            })
        };
        assert_eq!(run(1), run(3));
    }

    #[test]
    fn a_bad_response_csv_names_the_file_and_line() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("r.csv"), "code,R,G,B\n0,0,0,0\n1,x,1,1\n").unwrap();
        let ex = |t: f64| Exposure {
            path: "e.png".into(),
            time: t,
            width: 1,
            height: 1,
            channels: 3,
            bit_depth: 8,
            data: vec![10, 20, 30],
        };
        let stack = ExposureStack {
            exposures: vec![ex(1.0), ex(2.0)],
            camera: "c".into(),
        };
        let e = merge_stack(&stack, &Response::Csv("r.csv".into()), dir.path())
            .unwrap_err()
            .to_string();
        assert!(e.contains("r.csv") && e.contains("line 3"), "{e}");
    }

    /// Pixels where some channel of `a` is off from `b` by more than 5 %.
    fn pixels_off(a: &Image, b: &Image) -> usize {
        a.data
            .chunks_exact(3)
            .zip(b.data.chunks_exact(3))
            .filter(|(p, q)| {
                p.iter()
                    .zip(*q)
                    .any(|(x, y)| (x - y).abs() > 0.05 * y.abs())
            })
            .count()
    }

    #[test]
    fn handheld_shifts_are_measured_exactly_and_the_overlap_equals_the_tripod_merge() {
        // Issue 14: the synthetic bracket moved by known offsets up to ±20 px (ground truth by
        // construction; the middle exposure is the reference and stays put). The default
        // alignment must measure the opposite offsets exactly, and with the response fixed (the
        // true one, `Csv`) the merge must equal the unmoved merge bit for bit on the overlap of
        // all frames; with `Recover` (samples drawn from fewer pixels) within 0.5 %.
        let dir = tempfile::tempdir().unwrap();
        let (stack, _, resp) = capture(dir.path(), 256, true);
        std::fs::write(dir.path().join("true.csv"), table_csv(&resp)).unwrap();
        // The two shortest exposures (1/64 and 1/16 of the reference's, mostly black at these
        // codes) stay put: their median threshold bitmaps hold too little to align (moved by
        // (−20, 7) and (13, −20) they measured (21, −27) and (−15, −1)), a limit of MTB itself.
        let moves: [(i64, i64); 7] = [(0, 0), (0, 0), (5, 3), (0, 0), (20, 20), (-8, -15), (11, 0)];
        let moved = ExposureStack {
            exposures: stack
                .exposures
                .iter()
                .zip(moves)
                .map(|(e, m)| super::super::adapt::shift_exposure(e, m))
                .collect(),
            camera: stack.camera.clone(),
        };
        let (w, h) = (256i64, 128i64);
        let x0 = moves.iter().map(|m| -m.0).max().unwrap().max(0);
        let x1 = moves.iter().map(|m| w - m.0).min().unwrap().min(w);
        let y0 = moves.iter().map(|m| -m.1).max().unwrap().max(0);
        let y1 = moves.iter().map(|m| h - m.1).min().unwrap().min(h);
        let overlap = |img: &Image| -> Vec<f32> {
            (y0..y1)
                .flat_map(|y| (x0..x1).map(move |x| (y * w + x) as usize))
                .flat_map(|p| img.data[3 * p..3 * p + 3].to_vec())
                .collect()
        };
        for response in [Response::Csv("true.csv".into()), Response::default()] {
            let node = HdrMerge {
                response: response.clone(),
                align: Align::OPENCV_DEFAULTS,
                ..Default::default()
            };
            let (img, _, report) = node.run(&moved, dir.path()).unwrap();
            let expect: Vec<(i64, i64)> = moves.iter().map(|m| (-m.0, -m.1)).collect();
            assert_eq!(report.shifts, expect, "{response:?}");
            let tripod = HdrMerge {
                response: response.clone(),
                align: Align::None,
                ..Default::default()
            };
            let (still, _, still_report) = tripod.run(&stack, dir.path()).unwrap();
            let (a, b) = (overlap(&img), overlap(&still));
            if let Response::Csv(_) = response {
                assert!(a == b, "Csv: the overlap differs from the unmoved merge");
            } else {
                let (med, p95) = relative_errors(&a, &b);
                assert!(med < 0.005 && p95 < 0.005, "Recover: {med} {p95}");
            }
            // This tripod series measures zero shift and is unchanged by the alignment.
            let (again, _, r) = HdrMerge {
                response,
                align: Align::OPENCV_DEFAULTS,
                ..Default::default()
            }
            .run(&stack, dir.path())
            .unwrap();
            assert!(r.shifts.iter().all(|s| *s == (0, 0)), "{:?}", r.shifts);
            assert!(again.data == still.data && r.stats == still_report.stats);
        }
        // With sub-pixel refinement the whole-pixel parts of the shifts stay exact, and the
        // unmoved bracket keeps whole-pixel shift zero (what its fractions are, the run prints).
        let fine = HdrMerge {
            response: Response::Csv("true.csv".into()),
            align: Align::Mtb {
                max_bits: 6,
                exclude: 4,
                subpixel: true,
            },
            ..Default::default()
        };
        let (_, _, r) = fine.run(&moved, dir.path()).unwrap();
        let expect: Vec<(i64, i64)> = moves.iter().map(|m| (-m.0, -m.1)).collect();
        assert_eq!(r.shifts, expect, "sub-pixel: {:?}", r.subpixel);
        let (_, _, r) = fine.run(&stack, dir.path()).unwrap();
        eprintln!("sub-pixel shifts of the unmoved bracket: {:?}", r.subpixel);
        assert!(r.shifts.iter().all(|s| *s == (0, 0)), "{:?}", r.subpixel);
        // Without alignment the moved bracket is far off on the same overlap: the check can fail.
        let (blur, _, _) = HdrMerge {
            response: Response::Csv("true.csv".into()),
            align: Align::None,
            ..Default::default()
        }
        .run(&moved, dir.path())
        .unwrap();
        let (still, _, _) = HdrMerge {
            response: Response::Csv("true.csv".into()),
            align: Align::None,
            ..Default::default()
        }
        .run(&stack, dir.path())
        .unwrap();
        let (_, p95) = relative_errors(&overlap(&blur), &overlap(&still));
        assert!(p95 > 0.1, "{p95}");
    }

    #[test]
    fn a_moving_object_leaves_no_trace_with_ghost_suppression() {
        // Issue 14: a "moving object" — a 20×20 patch of the scene's own pixels (so its radiance
        // is physically consistent across exposures) pasted at a different place in every
        // exposure but the reference (the middle one). With ghost suppression the merge must
        // match the clean merge (no object) within 5 % at every pixel but a handful; without,
        // the object's trails are plain.
        let dir = tempfile::tempdir().unwrap();
        let (stack, _, _) = capture(dir.path(), 256, true);
        let (w, ch) = (256usize, 3usize);
        let mut ghosted = stack.clone();
        let pivot = stack.exposures.len() / 2;
        let (sx, sy) = (200usize, 10usize);
        for (j, e) in ghosted.exposures.iter_mut().enumerate() {
            if j == pivot {
                continue;
            }
            let (dx, dy) = (20 + 30 * j, 70 + 4 * j);
            for y in 0..20 {
                for x in 0..20 {
                    for c in 0..ch {
                        e.data[((dy + y) * w + dx + x) * ch + c] =
                            stack.exposures[j].data[((sy + y) * w + sx + x) * ch + c];
                    }
                }
            }
        }
        let node = |ghosts| HdrMerge {
            align: Align::None,
            ghosts,
            ..Default::default()
        };
        let (clean, _, _) = node(Ghosts::Off).run(&stack, dir.path()).unwrap();
        let (plain, _, _) = node(Ghosts::Off).run(&ghosted, dir.path()).unwrap();
        let suppress = Ghosts::Suppress { tolerance: 0.1 };
        let (fixed, _, report) = node(suppress).run(&ghosted, dir.path()).unwrap();
        let (before, after) = (pixels_off(&plain, &clean), pixels_off(&fixed, &clean));
        assert!(
            before > 1000,
            "the pasted object shows without suppression: {before}"
        );
        assert!(
            after <= 20,
            "{after} pixels off by > 5 % with suppression ({before} without)"
        );
        assert!(report.stats.ghosts >= 6 * 400, "{:?}", report.stats);
        // On the clean stack suppression changes next to nothing.
        let (same, _, _) = node(suppress).run(&stack, dir.path()).unwrap();
        assert!(pixels_off(&same, &clean) <= 20);
    }

    #[test]
    fn white_scale_and_auto_set_the_factor_and_the_report_says_so() {
        let dir = tempfile::tempdir().unwrap();
        let (stack, _, _) = capture(dir.path(), 128, true);
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
        let merged = |white| {
            let node = HdrMerge {
                white,
                ..Default::default()
            };
            let mut o = node
                .evaluate(
                    &ctx,
                    &Inputs::new().with("exposures", Value::Exposures(stack.clone())),
                )
                .unwrap();
            let Some(Value::Image(img)) = o.take("out") else {
                panic!()
            };
            img
        };
        let plain = merged(White::None);
        ctx.take_notes();
        // Scale(k): every value exactly k times the unscaled one.
        let scaled = merged(White::Scale(2.5));
        assert!(scaled
            .data
            .iter()
            .zip(plain.data.iter())
            .all(|(a, b)| *a == b * 2.5f32));
        let notes = ctx.take_notes().join("\n");
        assert!(
            notes.contains("exposure scale 2.5e0 (white: Scale)")
                && notes.contains("0 pixel(s) saturated and 0 black"),
            "{notes}"
        );
        // Auto: the 99th percentile of the brightest channel, found here by brute force on the
        // output, is the stated reflectance.
        let auto = merged(White::Auto {
            percentile: 99.0,
            reflectance: 0.9,
        });
        let mut peaks: Vec<f32> = auto
            .data
            .chunks_exact(3)
            .map(|p| p[0].max(p[1]).max(p[2]))
            .collect();
        peaks.sort_by(f32::total_cmp);
        let p99 = peaks[((peaks.len() - 1) as f64 * 0.99).round() as usize];
        assert!((p99 - 0.9).abs() < 1e-6, "{p99}");
        assert!(ctx.take_notes().join(" ").contains("white: Auto"));
        for bad in [
            White::Scale(0.0),
            White::Auto {
                percentile: 101.0,
                reflectance: 0.9,
            },
            White::Auto {
                percentile: 50.0,
                reflectance: -1.0,
            },
        ] {
            assert!(HdrMerge {
                white: bad,
                ..Default::default()
            }
            .check()
            .is_err());
        }
    }
}
