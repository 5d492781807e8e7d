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
mod tests;
