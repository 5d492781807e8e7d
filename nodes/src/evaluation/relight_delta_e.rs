//! `relight_delta_e` — CIEDE2000 between a test render and a reference render of the same
//! scene, per pixel of the object, after both are relit under one illuminant in float (the
//! paper's future work, "quantitative color evaluation").
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `case` | `"test"` | the case's name in the output table (e.g. `nband`, `rgb_ibl`) |
//! | `mask_threshold` | `1.0` | a pixel is the object's when its coverage (the `mask`) is ≥ this (1 = fully covered: edge pixels, which mix in the background, are left out) |
//! | `heatmap` | `""` | optional PNG: the per-pixel ΔE00 (black → red → yellow → white up to `heatmap_max`), the rest of the frame as the reference's lightness in grey, a colour bar and the statistics |
//! | `heatmap_max` | `5.0` | the ΔE00 at the top of the heat map's scale |
//! | `observer` | `CIE1931_2` | colour-matching functions |
//! | `integration` | `Fine` | tristimulus sums, as `to_xyz` (`Fine`: at 1 nm) |
//!
//! Inputs: `reference` and `test` — rendered Images of the same size; `reference_matrix` and
//! `test_matrix` — how each image's channels become colour: a LinearMap to `Spectral(grid)` (a
//! Wiener reconstruction W_v of a virtual camera: Step B's r̂ = W_v b) or to `Xyz` (a complete
//! camera → XYZ conversion for this illuminant, e.g. `rgb_relight_matrix`); absent means the
//! image's channels already are the spectrum (a `Spectral` layout, or the bands of the
//! `identity` virtual camera); `mask` — the object's coverage (`nband_trace.mask`);
//! `illuminant` — E(λ).
//!
//! Maths, per object pixel, in f64: XYZ = T_E · W · b, with T_E the CIE 015 tristimulus weights
//! of E (Y = 100 for the perfect diffuser) and W the matrix (Step B's reconstruct → × E(λ) →
//! CMF chain is linear, so it is composed into one 3×N matrix before it is applied; no 8-bit
//! quantisation, no display clipping); CIELAB relative to the white of E (CIE 015:2018 §8.2.1);
//! ΔE00 by Sharma, Wu & Dalal (2005). An `Xyz` matrix must carry the same white as E (it was
//! built for this illuminant), else the case is mis-wired and that is an error.
//!
//! Outputs: `stats` — a one-row Table `case,N,illuminant,pixels,mean,median,p95,max` (N = the
//! test image's channel count; percentiles interpolated between order statistics); `map` — the
//! ΔE00 per pixel (0 outside the object); `files` — the heat map, if any.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use specgraph_core::{
    Cell, ChannelLayout, EvalContext, Image, Inputs, LinearMap, Node, NodeError, Outputs, PortSpec,
    PortType, Table, Value,
};

use crate::colour::delta_e::stats;
use crate::colour::difference::delta_e_ciede2000;
use crate::colour::lab::xyz_to_lab;
use crate::colour::observer::Observer;
use crate::colour::xyz::{Integration, TristimulusWeights};
use crate::estimation::camera::is_identity;
use crate::estimation::wiener::is_homogeneous;

use super::heatmap::{heatmap_png, HeatmapCaption};

pub const DOC: &str = "CIEDE2000 per object pixel between a test render and a reference render \
relit under one illuminant, in float: XYZ = T_E·W·b (W = each image's reconstruction matrix to \
spectra, or a camera→XYZ matrix built for E; none = the channels are the spectrum), CIELAB \
relative to E's white. Outputs a one-row Table case,N,illuminant,pixels,mean,median,p95,max, the \
ΔE image and an optional heat-map PNG. Params: case, mask_threshold, heatmap, heatmap_max, \
observer, integration.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RelightDeltaE {
    pub case: String,
    pub mask_threshold: f64,
    pub heatmap: PathBuf,
    pub heatmap_max: f64,
    pub observer: Observer,
    pub integration: Integration,
}

impl Default for RelightDeltaE {
    fn default() -> Self {
        RelightDeltaE {
            case: "test".into(),
            mask_threshold: 1.0,
            heatmap: PathBuf::new(),
            heatmap_max: 5.0,
            observer: Observer::CIE1931_2,
            integration: Integration::Fine,
        }
    }
}

/// The columns of the `stats` table.
pub const STATS_COLUMNS: [&str; 8] = [
    "case",
    "N",
    "illuminant",
    "pixels",
    "mean",
    "median",
    "p95",
    "max",
];

/// How the stored channels of `image` become XYZ under `tw`: a 3×C matrix on the *stored*
/// pixels (any pending map of the image is composed in, in f64, rather than materialised in f32).
fn xyz_matrix(
    image: &Image,
    matrix: Option<&LinearMap>,
    tw: &TristimulusWeights,
    port: &str,
) -> Result<LinearMap, NodeError> {
    let grid = tw.grid;
    let layout = image.logical_layout();
    let weights = LinearMap {
        input: ChannelLayout::Spectral(grid),
        output: ChannelLayout::Xyz {
            observer: String::new(),
            white: tw.white,
        },
        data: tw.w.clone(),
    };
    let to_xyz = match matrix {
        None => match layout {
            ChannelLayout::Spectral(g) if *g == grid => weights,
            ChannelLayout::Bands(b)
                if b.grid == grid
                    && is_identity(&specgraph_core::Sensitivity {
                        output: layout.clone(),
                        grid,
                        data: b.sensitivity.clone(),
                    }) =>
            {
                LinearMap {
                    input: layout.clone(),
                    ..weights
                }
            }
            other => {
                return Err(NodeError::invalid(format!(
                    "input `{port}` is {} — not spectra on {grid} nor the `identity` virtual \
                     camera's bands: connect `{port}_matrix` (its Wiener reconstruction)",
                    other.describe()
                )))
            }
        },
        Some(m) => {
            if is_homogeneous(m) {
                return Err(NodeError::invalid(format!(
                    "`{port}_matrix` is an affine (mean-centred) Wiener estimate; a render's \
                     values scale with the light, so only a linear estimate (prior \
                     `Training(centred: false)` or `Markov`) reconstructs them"
                )));
            }
            if m.cols() != layout.channels() {
                return Err(NodeError::invalid(format!(
                    "`{port}_matrix` reads {} channels, `{port}` has {} ({})",
                    m.cols(),
                    layout.channels(),
                    layout.describe()
                )));
            }
            match &m.output {
                ChannelLayout::Spectral(g) if *g == grid => weights.compose(m),
                ChannelLayout::Xyz { white, .. } => {
                    let same = white
                        .iter()
                        .zip(tw.white)
                        .all(|(a, b)| (a - b).abs() <= 1e-6 * b.abs().max(1.0));
                    if !same {
                        return Err(NodeError::invalid(format!(
                            "`{port}_matrix` gives XYZ relative to the white {white:?}, but the \
                             illuminant's white is {:?}: it was built for another illuminant",
                            tw.white
                        )));
                    }
                    m.clone()
                }
                other => {
                    return Err(NodeError::invalid(format!(
                        "`{port}_matrix` must give spectra on {grid} or XYZ, it gives {}",
                        other.describe()
                    )))
                }
            }
        }
    };
    Ok(match &image.pending {
        Some(p) => to_xyz.compose(p),
        None => to_xyz,
    })
}

#[inline]
fn apply3(m: &[f64], x: &[f32]) -> [f64; 3] {
    let c = x.len();
    [0, 1, 2].map(|r| {
        m[r * c..(r + 1) * c]
            .iter()
            .zip(x)
            .map(|(a, b)| a * f64::from(*b))
            .sum()
    })
}

/// Per-pixel ΔE00 of `test` against `reference` (None outside the object), and the reference's
/// CIELAB lightness everywhere (for the heat map's context).
pub fn delta_e_image(
    reference: &Image,
    ref_xyz: &LinearMap,
    test: &Image,
    test_xyz: &LinearMap,
    mask: &[f32],
    threshold: f64,
    white: [f64; 3],
) -> (Vec<Option<f64>>, Vec<f64>) {
    use rayon::prelude::*;
    let (cr, ct) = (reference.stored_channels(), test.stored_channels());
    // One independent value per pixel, collected in pixel order: no float reduction crosses a
    // parallel split, so the result is the same for any thread count.
    let per_pixel: Vec<(Option<f64>, f64)> = (0..reference.pixels())
        .into_par_iter()
        .map(|p| {
            let lab_r = xyz_to_lab(
                apply3(&ref_xyz.data, &reference.data[p * cr..(p + 1) * cr]),
                white,
            );
            let de = (f64::from(mask[p]) >= threshold).then(|| {
                let lab_t = xyz_to_lab(
                    apply3(&test_xyz.data, &test.data[p * ct..(p + 1) * ct]),
                    white,
                );
                delta_e_ciede2000(lab_r, lab_t)
            });
            (de, lab_r[0])
        })
        .collect();
    per_pixel.into_iter().unzip()
}

impl Node for RelightDeltaE {
    const TYPE: &'static str = "relight_delta_e";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;
    const SINK: bool = true;

    fn inputs() -> Vec<PortSpec> {
        vec![
            PortSpec::input(
                "reference",
                PortType::Image,
                "the reference render (e.g. full-spectral)",
            ),
            PortSpec::optional(
                "reference_matrix",
                PortType::LinearMap,
                "reference channels → spectra or XYZ (absent: they are the spectrum)",
            ),
            PortSpec::input("test", PortType::Image, "the render under test"),
            PortSpec::optional(
                "test_matrix",
                PortType::LinearMap,
                "test channels → spectra (Wiener W_v) or XYZ (built for this illuminant)",
            ),
            PortSpec::input(
                "mask",
                PortType::Image,
                "object coverage (nband_trace.mask)",
            ),
            PortSpec::input("illuminant", PortType::Illuminant, "E(λ)"),
        ]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![
            PortSpec::output(
                "stats",
                PortType::Table,
                "case,N,illuminant,pixels,mean,median,p95,max",
            ),
            PortSpec::output("map", PortType::Image, "ΔE00 per pixel (0 off the object)"),
            PortSpec::output("files", PortType::Files, "the heat map written, if any"),
        ]
    }
    fn check(&self) -> Result<(), String> {
        if !(self.heatmap_max > 0.0 && self.heatmap_max.is_finite()) {
            return Err(format!(
                "`heatmap_max` must be positive, got {}",
                self.heatmap_max
            ));
        }
        if !(self.mask_threshold > 0.0 && self.mask_threshold <= 1.0) {
            return Err(format!(
                "`mask_threshold` must be in (0, 1], got {}",
                self.mask_threshold
            ));
        }
        if self.case.trim().is_empty() || self.case.contains([',', '|', '\n', '"']) {
            return Err(format!(
                "`case` must be a non-empty name without , | \" or newlines, got {:?}",
                self.case
            ));
        }
        Ok(())
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        self.check().map_err(NodeError::Invalid)?;
        let reference = inputs.image("reference")?;
        let test = inputs.image("test")?;
        let mask = inputs.image("mask")?.materialize();
        let illum = inputs.illuminant("illuminant")?;
        let size = |i: &Image| (i.width, i.height);
        if size(reference) != size(test) || size(reference) != size(&mask) {
            return Err(NodeError::invalid(format!(
                "`reference` is {}×{}, `test` {}×{}, `mask` {}×{}: render them at one size",
                reference.width, reference.height, test.width, test.height, mask.width, mask.height
            )));
        }
        if mask.channels() != 1 {
            return Err(NodeError::invalid(format!(
                "`mask` has {} channels, expected the tracer's 1-channel coverage",
                mask.channels()
            )));
        }
        if illum.grid != ctx.grid {
            return Err(NodeError::invalid(format!(
                "illuminant `{}` is on {}, the run's grid is {}",
                illum.name, illum.grid, ctx.grid
            )));
        }
        let tw = TristimulusWeights::for_illuminant(
            self.observer,
            illum,
            &ctx.base_dir,
            self.integration,
        )
        .map_err(NodeError::invalid)?;
        let ref_xyz = xyz_matrix(
            reference,
            inputs.linear_map_opt("reference_matrix")?,
            &tw,
            "reference",
        )?;
        let test_xyz = xyz_matrix(test, inputs.linear_map_opt("test_matrix")?, &tw, "test")?;
        for (img, port) in [(reference, "reference"), (test, "test")] {
            if let Some(i) = img.data.iter().position(|v| !v.is_finite()) {
                return Err(NodeError::invalid(format!(
                    "`{port}` has a non-finite value at pixel {} channel {}",
                    i / img.stored_channels(),
                    i % img.stored_channels()
                )));
            }
        }
        ctx.check_cancel()?;
        let (de, lightness) = delta_e_image(
            reference,
            &ref_xyz,
            test,
            &test_xyz,
            &mask.data,
            self.mask_threshold,
            tw.white,
        );
        let values: Vec<f64> = de.iter().flatten().copied().collect();
        if values.is_empty() {
            return Err(NodeError::invalid(format!(
                "no pixel has coverage ≥ {}: the object is not in view",
                self.mask_threshold
            )));
        }
        let s = stats(&values);
        let n = test.logical_layout().channels();
        let mut files = Vec::new();
        if !self.heatmap.as_os_str().is_empty() {
            let path = ctx.resolve(&self.heatmap);
            let caption = HeatmapCaption {
                title: format!("{} (N = {n}) under {}", self.case, illum.name),
                stats: format!(
                    "ΔE00 mean {:.2}, p95 {:.2}, max {:.2} ({} px)",
                    s.mean, s.p95, s.max, s.count
                ),
            };
            let png = heatmap_png(
                reference.width,
                reference.height,
                &de,
                &lightness,
                self.heatmap_max,
                &caption,
            )
            .map_err(|e| NodeError::file(&path, e))?;
            files.push(crate::io::write_atomic(&path, &png)?);
        }
        let table = Table {
            columns: STATS_COLUMNS.map(String::from).to_vec(),
            rows: vec![vec![
                Cell::Text(self.case.clone()),
                Cell::Num(n as f64),
                Cell::Text(illum.name.clone()),
                Cell::Num(s.count as f64),
                Cell::Num(s.mean),
                Cell::Num(s.median),
                Cell::Num(s.p95),
                Cell::Num(s.max),
            ]],
        };
        let map = Image::new(
            reference.width,
            reference.height,
            ChannelLayout::Named(vec!["dE00".into()]),
            de.iter().map(|v| v.unwrap_or(0.0) as f32).collect(),
        );
        Ok(Outputs::one("stats", Value::Table(table))
            .with("map", Value::Image(map))
            .with("files", Value::Files(files)))
    }
}
