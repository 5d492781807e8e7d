//! `delta_e` — colour differences between two XYZ sample sets or two XYZ images.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `formula` | `Ciede2000` | `Cie76`, `Cie94`, `Ciede2000` |
//! | `path` | `""` | optional CSV of the statistics (and, for samples, one row per sample) |
//! | `heatmap` | `""` | optional PNG of the per-pixel ΔE (images only), black → red → yellow → white |
//! | `heatmap_max` | `10.0` | ΔE shown at the top of the heat-map scale |
//!
//! Inputs `a`, `b`: both Samples (same names, in order) or both Images (same size), with XYZ
//! layouts; each is converted to CIELAB relative to its own white (the perfect diffuser under
//! its own illuminant). Outputs: `out` — the written files (possibly none); `stats` — a Table
//! `formula,count,mean,median,p95,max` (percentiles by linear interpolation between order
//! statistics, numpy's default); `map` — the per-sample or per-pixel ΔE.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use specgraph_core::{
    Cell, ChannelLayout, EvalContext, Image, Inputs, Node, NodeError, Outputs, PortSpec, PortType,
    SampleSet, Table, Value,
};

use specgraph_spectra::colour::difference::DeltaE;
use specgraph_spectra::colour::lab::xyz_to_lab;
use specgraph_spectra::evaluation::statistics::stats;

pub const DOC: &str = "Colour differences (CIE76, CIE94, CIEDE2000) between two XYZ sample sets \
or two XYZ images → statistics table (mean, median, p95, max), per-sample/pixel ΔE, optional CSV \
and heat-map PNG. Params: formula, path, heatmap, heatmap_max.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DeltaENode {
    pub formula: DeltaE,
    pub path: PathBuf,
    pub heatmap: PathBuf,
    pub heatmap_max: f64,
}

impl Default for DeltaENode {
    fn default() -> Self {
        DeltaENode {
            formula: DeltaE::Ciede2000,
            path: PathBuf::new(),
            heatmap: PathBuf::new(),
            heatmap_max: 10.0,
        }
    }
}

fn white_of(layout: &ChannelLayout, port: &str) -> Result<[f64; 3], NodeError> {
    match layout {
        ChannelLayout::Xyz { white, .. } => Ok(*white),
        other => Err(NodeError::invalid(format!(
            "input `{port}` must be XYZ, got {}",
            other.describe()
        ))),
    }
}

/// Heat-map colour of t ∈ [0, 1]: black → red → yellow → white (a "hot" ramp, monotone in
/// luminance so that it reads in greyscale too).
pub(crate) fn hot(t: f64) -> [u8; 3] {
    let t = if t.is_nan() { 1.0 } else { t.clamp(0.0, 1.0) };
    let ch = |x: f64| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
    [ch(3.0 * t), ch(3.0 * t - 1.0), ch(3.0 * t - 2.0)]
}

impl Node for DeltaENode {
    const TYPE: &'static str = "delta_e";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;
    const SINK: bool = true;

    fn inputs() -> Vec<PortSpec> {
        vec![
            PortSpec::input(
                "a",
                PortType::ImageOrSamples,
                "XYZ Samples or Image (reference)",
            ),
            PortSpec::input("b", PortType::ImageOrSamples, "XYZ Samples or Image (test)"),
        ]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![
            PortSpec::output(
                "out",
                PortType::Files,
                "the CSV and heat map written, if any",
            ),
            PortSpec::output(
                "stats",
                PortType::Table,
                "formula, count, mean, median, p95, max",
            ),
            // `a` and `b` must be of one kind, so `map` is the kind of either.
            PortSpec::output(
                "map",
                PortType::ImageOrSamples,
                "ΔE per sample (Samples) or per pixel (Image)",
            )
            .follows("a"),
        ]
    }
    fn check(&self) -> Result<(), String> {
        if !(self.heatmap_max > 0.0 && self.heatmap_max.is_finite()) {
            return Err(format!(
                "`heatmap_max` must be positive, got {}",
                self.heatmap_max
            ));
        }
        Ok(())
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let f = self.formula;
        let mut files = Vec::new();
        let (values, map, names): (Vec<f64>, Value, Option<Vec<String>>) =
            match (inputs.get("a"), inputs.get("b")) {
                (Some(Value::Samples(a)), Some(Value::Samples(b))) => {
                    let (wa, wb) = (white_of(&a.layout, "a")?, white_of(&b.layout, "b")?);
                    if a.names != b.names {
                        return Err(NodeError::invalid(format!(
                            "`a` and `b` hold different samples ({} vs {})",
                            a.len(),
                            b.len()
                        )));
                    }
                    let d: Vec<f64> = (0..a.len())
                        .map(|i| {
                            let (x, y) = (a.row(i), b.row(i));
                            f.eval(
                                xyz_to_lab([x[0], x[1], x[2]], wa),
                                xyz_to_lab([y[0], y[1], y[2]], wb),
                            )
                        })
                        .collect();
                    let set = SampleSet::new(
                        ChannelLayout::Named(vec!["dE".into()]),
                        a.names.clone(),
                        d.clone(),
                    );
                    (d, Value::Samples(set), Some(a.names.clone()))
                }
                (Some(Value::Image(a)), Some(Value::Image(b))) => {
                    let (a, b) = (a.materialize(), b.materialize());
                    let (wa, wb) = (white_of(&a.layout, "a")?, white_of(&b.layout, "b")?);
                    if (a.width, a.height) != (b.width, b.height) {
                        return Err(NodeError::invalid(format!(
                            "`a` is {}×{}, `b` is {}×{}",
                            a.width, a.height, b.width, b.height
                        )));
                    }
                    use rayon::prelude::*;
                    let d: Vec<f64> = a
                        .data
                        .par_chunks_exact(3)
                        .zip(b.data.par_chunks_exact(3))
                        .map(|(x, y)| {
                            let x = [x[0] as f64, x[1] as f64, x[2] as f64];
                            let y = [y[0] as f64, y[1] as f64, y[2] as f64];
                            f.eval(xyz_to_lab(x, wa), xyz_to_lab(y, wb))
                        })
                        .collect();
                    if !self.heatmap.as_os_str().is_empty() {
                        let rgb: Vec<u8> =
                            d.iter().flat_map(|&v| hot(v / self.heatmap_max)).collect();
                        let png = specgraph_formats::png::rgb8_png(a.width, a.height, &rgb)
                            .map_err(|e| NodeError::file(ctx.resolve(&self.heatmap), e))?;
                        files.push(crate::io::write_atomic(&ctx.resolve(&self.heatmap), &png)?);
                    }
                    let img = Image::new(
                        a.width,
                        a.height,
                        ChannelLayout::Named(vec!["dE".into()]),
                        d.iter().map(|&v| v as f32).collect(),
                    );
                    (d, Value::Image(img), None)
                }
                (Some(_), Some(_)) => {
                    return Err(NodeError::invalid(
                        "`a` and `b` must both be XYZ Samples or both XYZ Images",
                    ))
                }
                (None, _) => return Err(NodeError::MissingInput { port: "a".into() }),
                (_, None) => return Err(NodeError::MissingInput { port: "b".into() }),
            };
        let s = stats(&values);
        let table = Table {
            columns: ["formula", "count", "mean", "median", "p95", "max"]
                .map(String::from)
                .to_vec(),
            rows: vec![vec![
                Cell::Text(f.name().into()),
                Cell::Num(s.count as f64),
                Cell::Num(s.mean),
                Cell::Num(s.median),
                Cell::Num(s.p95),
                Cell::Num(s.max),
            ]],
        };
        if !self.path.as_os_str().is_empty() {
            let mut csv = String::from("formula,count,mean,median,p95,max\n");
            let _ = writeln!(
                csv,
                "{},{},{:.6},{:.6},{:.6},{:.6}",
                f.name(),
                s.count,
                s.mean,
                s.median,
                s.p95,
                s.max
            );
            if let Some(names) = names {
                csv.push_str("\nname,dE\n");
                for (n, v) in names.iter().zip(&values) {
                    let _ = writeln!(csv, "{},{v:.6}", crate::io::write_table::field(n));
                }
            }
            files.push(crate::io::write_atomic(
                &ctx.resolve(&self.path),
                csv.as_bytes(),
            )?);
        }
        Ok(Outputs::one("out", Value::Files(files))
            .with("stats", Value::Table(table))
            .with("map", map))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_match_hand_computed_values() {
        // Hand-computed: for 1..=20, mean 10.5, median 10.5, p95 at position 18.05 → 19.05.
        let v: Vec<f64> = (1..=20).rev().map(|i| i as f64).collect();
        let s = stats(&v);
        assert_eq!(s.count, 20);
        assert!((s.mean - 10.5).abs() < 1e-12 && (s.median - 10.5).abs() < 1e-12);
        assert!((s.p95 - 19.05).abs() < 1e-12 && s.max == 20.0);
    }

    #[test]
    fn images_give_a_heat_map_and_identical_images_give_zero() {
        let dir = tempfile::tempdir().unwrap();
        let ctx = EvalContext::standalone(specgraph_core::SpectralGrid::DEFAULT, dir.path());
        let white = [95.047, 100.0, 108.883];
        let layout = ChannelLayout::Xyz {
            observer: "CIE 1931 2°".into(),
            white,
        };
        let a = Image::new(
            4,
            2,
            layout.clone(),
            (0..24).map(|i| 10.0 + i as f32).collect(),
        );
        let mut bdata: Vec<f32> = (0..24).map(|i| 10.0 + i as f32).collect();
        bdata[0] += 5.0;
        let b = Image::new(4, 2, layout, bdata);
        let node = DeltaENode {
            heatmap: "dE.png".into(),
            ..Default::default()
        };
        let mut out = node
            .evaluate(
                &ctx,
                &Inputs::new()
                    .with("a", Value::Image(a.clone()))
                    .with("b", Value::Image(b)),
            )
            .unwrap();
        let Some(Value::Table(t)) = out.take("stats") else {
            panic!()
        };
        // Only pixel 0 differs: the median is 0 and the max is that pixel's ΔE00.
        assert_eq!(t.rows[0][3], Cell::Num(0.0));
        assert!(matches!(t.rows[0][5], Cell::Num(m) if m > 0.5));
        let png = image::open(dir.path().join("dE.png")).unwrap().to_rgb8();
        assert_eq!(png.dimensions(), (4, 2));
        assert_eq!(png.get_pixel(1, 0).0, [0, 0, 0]);
        assert_ne!(png.get_pixel(0, 0).0, [0, 0, 0]);
        let mut same = node
            .evaluate(
                &ctx,
                &Inputs::new()
                    .with("a", Value::Image(a.clone()))
                    .with("b", Value::Image(a)),
            )
            .unwrap();
        let Some(Value::Table(t)) = same.take("stats") else {
            panic!()
        };
        assert_eq!(t.rows[0][5], Cell::Num(0.0));
    }
}
