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
//! Outputs: `stats` — a one-row Table `case,N,illuminant,pixels,mean,median,p95,p99,max` (N = the
//! test image's channel count; percentiles interpolated between order statistics); `map` — the
//! ΔE00 per pixel (0 outside the object); `files` — the heat map, if any.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use specgraph_core::{
    Cell, ChannelLayout, EvalContext, Image, Inputs, Node, NodeError, Outputs, PortSpec, PortType,
    Table, Value,
};

use specgraph_spectra::colour::observer::Observer;
use specgraph_spectra::colour::xyz::{Integration, TristimulusWeights};
use specgraph_spectra::evaluation::relight::{delta_e_image, xyz_matrix};
use specgraph_spectra::evaluation::statistics::{percentile, stats};

use super::heatmap::{heatmap_png, HeatmapCaption};

pub const DOC: &str = "CIEDE2000 per object pixel between a test render and a reference render \
relit under one illuminant, in float: XYZ = T_E·W·b (W = each image's reconstruction matrix to \
spectra, or a camera→XYZ matrix built for E; none = the channels are the spectrum), CIELAB \
relative to E's white. Outputs a one-row Table case,N,illuminant,pixels,mean,median,p95,p99,max, the \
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
pub const STATS_COLUMNS: [&str; 9] = [
    "case",
    "N",
    "illuminant",
    "pixels",
    "mean",
    "median",
    "p95",
    "p99",
    "max",
];

impl Node for RelightDeltaE {
    const TYPE: &'static str = "relight_delta_e";
    const VERSION: u32 = 2;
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
                "case,N,illuminant,pixels,mean,median,p95,p99,max",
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
        )
        .map_err(|e| NodeError::invalid(e.to_string()))?;
        let test_xyz = xyz_matrix(test, inputs.linear_map_opt("test_matrix")?, &tw, "test")
            .map_err(|e| NodeError::invalid(e.to_string()))?;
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
        // p99 beside the max (issue 16): the max of a render comparison is one pixel's path.
        let mut sorted = values.clone();
        sorted.sort_by(f64::total_cmp);
        let p99 = percentile(&sorted, 0.99);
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
                Cell::Num(p99),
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

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::LinearMap;
    use specgraph_core::{Illuminant, SpectralGrid};
    use specgraph_spectra::colour::difference::delta_e_ciede2000 as ciede2000;
    use specgraph_spectra::colour::lab::xyz_to_lab;
    use specgraph_spectra::estimation::camera::CameraSpec;
    use specgraph_spectra::estimation::training::builtin_set;
    use specgraph_spectra::estimation::wiener::{solve, Noise, Prior};
    use std::path::Path;

    const GRID: SpectralGrid = SpectralGrid::DEFAULT;

    fn illuminant(spec: &str) -> Illuminant {
        let values = specgraph_spectra::spectral::illuminants::IlluminantSpec::parse(spec)
            .unwrap()
            .spd(&GRID, Path::new("."))
            .unwrap();
        Illuminant {
            name: spec.into(),
            grid: GRID,
            values,
        }
    }

    /// The 24 ColorChecker spectra as a 6×4 spectral image, scaled per pixel by `gain` (a render
    /// is reflectance × light, not a reflectance).
    fn chart_image(gain: impl Fn(usize) -> f64) -> Image {
        let cc = builtin_set("colorchecker_n_ohta", GRID).unwrap();
        let data = (0..24)
            .flat_map(|i| {
                cc.row(i)
                    .iter()
                    .map(|v| (v * gain(i)) as f32)
                    .collect::<Vec<_>>()
            })
            .collect();
        Image::new(6, 4, ChannelLayout::Spectral(GRID), data)
    }

    fn run(node: &RelightDeltaE, inputs: Inputs) -> Result<(Table, Image), NodeError> {
        let dir = tempfile::tempdir().unwrap();
        let ctx = EvalContext::standalone(GRID, dir.path());
        let mut out = node.evaluate(&ctx, &inputs)?;
        let (Some(Value::Table(t)), Some(Value::Image(m))) = (out.take("stats"), out.take("map"))
        else {
            panic!("missing outputs")
        };
        Ok((t, m))
    }

    fn inputs(reference: Image, test: Image, matrix: Option<LinearMap>, ill: &str) -> Inputs {
        let mask = Image::new(6, 4, ChannelLayout::Mask, vec![1.0; 24]);
        let mut i = Inputs::new()
            .with("reference", Value::Image(reference))
            .with("test", Value::Image(test))
            .with("mask", Value::Image(mask))
            .with("illuminant", Value::Illuminant(illuminant(ill)));
        if let Some(m) = matrix {
            i = i.with("test_matrix", Value::LinearMap(m));
        }
        i
    }

    #[test]
    fn a_render_against_itself_is_exactly_zero() {
        // Identical inputs through identical f64 arithmetic give identical CIELAB, and
        // CIEDE2000 of a colour with itself is 0 (every term of Sharma et al. eq. 21 vanishes).
        let img = chart_image(|i| 0.5 + i as f64 * 0.1);
        for ill in ["D65", "A", "FL11"] {
            let (t, map) = run(
                &RelightDeltaE::default(),
                inputs(img.clone(), img.clone(), None, ill),
            )
            .unwrap();
            assert_eq!(t.rows[0][3], Cell::Num(24.0));
            for col in 4..8 {
                assert_eq!(t.rows[0][col], Cell::Num(0.0), "{ill} column {col}");
            }
            assert!(map.data.iter().all(|&v| v == 0.0));
        }
    }

    #[test]
    fn band_renders_match_an_independent_reconstruction_and_ciede2000() {
        // A 6-band "render" of the chart (b = S_v r, scaled), reconstructed by the node through
        // W_v, against the spectral chart. Expected ΔE per patch, computed here the long way:
        // r̂ = W_v b as a spectrum, XYZ by `TristimulusWeights::xyz`, CIELAB, and the
        // estimation module's own CIEDE2000 (a second implementation, tested against Sharma's
        // published pairs).
        let spec = "gaussian:6:420-670:50";
        let s = CameraSpec::parse(spec)
            .unwrap()
            .sensitivity(spec, &GRID, Path::new("."))
            .unwrap();
        let training = builtin_set("ces99", GRID).unwrap();
        let w = solve(
            &s,
            None,
            &Prior::Training { centred: false },
            Some(&training),
            Noise::Snr(50.0),
        )
        .unwrap()
        .to_linear_map();
        let gain = |i: usize| 0.3 + 0.05 * i as f64;
        let reference = chart_image(gain);
        let l = GRID.len();
        let bands: Vec<f32> = reference
            .data
            .chunks_exact(l)
            .flat_map(|r| {
                (0..6)
                    .map(|b| {
                        s.row(b)
                            .iter()
                            .zip(r)
                            .map(|(x, y)| x * f64::from(*y))
                            .sum::<f64>() as f32
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        let test = Image::new(6, 4, s.output.clone(), bands.clone());
        let (t, map) = run(
            &RelightDeltaE {
                case: "nband".into(),
                ..Default::default()
            },
            inputs(reference.clone(), test, Some(w.clone()), "A"),
        )
        .unwrap();
        let ill = illuminant("A");
        let tw = TristimulusWeights::for_illuminant(
            Observer::CIE1931_2,
            &ill,
            Path::new("."),
            Integration::Fine,
        )
        .unwrap();
        let mut expect = Vec::new();
        for p in 0..24 {
            let r: Vec<f64> = reference.data[p * l..(p + 1) * l]
                .iter()
                .map(|&v| f64::from(v))
                .collect();
            let b: Vec<f64> = bands[p * 6..(p + 1) * 6]
                .iter()
                .map(|&v| f64::from(v))
                .collect();
            let mut rhat = vec![0.0; l];
            w.apply(&b, &mut rhat);
            let de = ciede2000(
                xyz_to_lab(tw.xyz(&r), tw.white),
                xyz_to_lab(tw.xyz(&rhat), tw.white),
            );
            expect.push(de);
            assert!(
                (f64::from(map.data[p]) - de).abs() < 1e-4,
                "patch {p}: {} vs {de}",
                map.data[p]
            );
        }
        let mean = expect.iter().sum::<f64>() / 24.0;
        let Cell::Num(got) = t.rows[0][4] else {
            panic!()
        };
        assert!((got - mean).abs() < 1e-9, "{got} vs {mean}");
        assert_eq!(t.rows[0][0], Cell::Text("nband".into()));
        assert_eq!(t.rows[0][1], Cell::Num(6.0));
        assert_eq!(t.rows[0][2], Cell::Text("A".into()));
        // Six bands do reconstruct the chart, but not perfectly: a non-trivial error.
        assert!(mean > 0.05 && mean < 10.0, "{mean}");
    }

    #[test]
    fn the_mask_selects_pixels_and_miswiring_is_an_error() {
        let img = chart_image(|_| 1.0);
        let mut half = inputs(img.clone(), img.clone(), None, "D65");
        let cover: Vec<f32> = (0..24).map(|p| if p < 12 { 1.0 } else { 0.5 }).collect();
        half = half.with(
            "mask",
            Value::Image(Image::new(6, 4, ChannelLayout::Mask, cover)),
        );
        let (t, _) = run(&RelightDeltaE::default(), half.clone()).unwrap();
        assert_eq!(t.rows[0][3], Cell::Num(12.0), "only full coverage counts");
        let (t, _) = run(
            &RelightDeltaE {
                mask_threshold: 0.5,
                ..Default::default()
            },
            half,
        )
        .unwrap();
        assert_eq!(t.rows[0][3], Cell::Num(24.0));

        // A camera → XYZ map built for A used under D65.
        let xyz_for_a = LinearMap {
            input: ChannelLayout::Named(vec!["r".into(), "g".into(), "b".into()]),
            output: ChannelLayout::Xyz {
                observer: "CIE 1931 2°".into(),
                white: [109.85, 100.0, 35.58],
            },
            data: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        };
        let rgb = Image::new(
            6,
            4,
            ChannelLayout::Named(vec!["r".into(), "g".into(), "b".into()]),
            vec![0.5; 72],
        );
        let e = run(
            &RelightDeltaE::default(),
            inputs(img.clone(), rgb.clone(), Some(xyz_for_a), "D65"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("built for another illuminant"), "{e}");
        // Bands that are not the spectrum, with no matrix to reconstruct them.
        let e = run(
            &RelightDeltaE::default(),
            inputs(img.clone(), rgb, None, "D65"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("connect `test_matrix`"), "{e}");
        // Sizes must agree.
        let small = Image::new(3, 2, ChannelLayout::Spectral(GRID), vec![0.5; 6 * 81]);
        let e = run(
            &RelightDeltaE::default(),
            inputs(img.clone(), small, None, "D65"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("render them at one size"), "{e}");
        // No object in view.
        let none = inputs(img.clone(), img, None, "D65").with(
            "mask",
            Value::Image(Image::new(6, 4, ChannelLayout::Mask, vec![0.0; 24])),
        );
        let e = run(&RelightDeltaE::default(), none)
            .unwrap_err()
            .to_string();
        assert!(e.contains("not in view"), "{e}");
        assert!(RelightDeltaE {
            case: "a,b".into(),
            ..Default::default()
        }
        .check()
        .is_err());
    }
}
