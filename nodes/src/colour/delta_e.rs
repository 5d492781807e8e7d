//! `delta_e` — colour differences between two XYZ sample sets or two XYZ images.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `formula` | `Ciede2000` | `Cie76`, `Cie94`, `Ciede2000` |
//! | `path` | `""` | optional CSV of the statistics (and, for samples, one row per sample) |
//! | `heatmap` | `""` | optional PNG of the per-pixel ΔE (images only), black → red → yellow → white |
//! | `heatmap_max` | `10.0` | ΔE shown at the top of the heat-map scale |
//! | `pairing` | `Name` | Samples only: `Name` pairs each sample of `a` with `b`'s of the same name (any order; the output follows `a`); `Position` pairs row i with row i whatever the names |
//!
//! Inputs `a`, `b`: both Samples (paired by `pairing`) or both Images (same size), with XYZ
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
use specgraph_spectra::evaluation::pairing::{pair_rows, Pairing};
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
    pub pairing: Pairing,
}

impl Default for DeltaENode {
    fn default() -> Self {
        DeltaENode {
            formula: DeltaE::Ciede2000,
            path: PathBuf::new(),
            heatmap: PathBuf::new(),
            heatmap_max: 10.0,
            pairing: Pairing::Name,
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
        // `b`'s name of each row, when it is not `a`'s (pairing by position).
        let mut paired_names: Option<Vec<String>> = None;
        let (values, map, names): (Vec<f64>, Value, Option<Vec<String>>) =
            match (inputs.get("a"), inputs.get("b")) {
                (Some(Value::Samples(a)), Some(Value::Samples(b))) => {
                    let (wa, wb) = (white_of(&a.layout, "a")?, white_of(&b.layout, "b")?);
                    let rows = pair_rows(a, b, self.pairing)
                        .map_err(|e| NodeError::invalid(e.to_string()))?;
                    let d: Vec<f64> = rows
                        .iter()
                        .enumerate()
                        .map(|(i, &j)| {
                            let (x, y) = (a.row(i), b.row(j));
                            f.eval(
                                xyz_to_lab([x[0], x[1], x[2]], wa),
                                xyz_to_lab([y[0], y[1], y[2]], wb),
                            )
                        })
                        .collect();
                    if rows
                        .iter()
                        .enumerate()
                        .any(|(i, &j)| a.names[i] != b.names[j])
                    {
                        paired_names = Some(rows.iter().map(|&j| b.names[j].clone()).collect());
                    }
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
            use crate::io::write_table::field;
            match (names, paired_names) {
                (Some(names), None) => {
                    csv.push_str("\nname,dE\n");
                    for (n, v) in names.iter().zip(&values) {
                        let _ = writeln!(csv, "{},{v:.6}", field(n));
                    }
                }
                (Some(names), Some(other)) => {
                    csv.push_str("\na,b,dE\n");
                    for ((n, m), v) in names.iter().zip(&other).zip(&values) {
                        let _ = writeln!(csv, "{},{},{v:.6}", field(n), field(m));
                    }
                }
                _ => {}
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

    fn xyz_set(names: &[&str], rows: &[[f64; 3]]) -> SampleSet {
        SampleSet::new(
            ChannelLayout::Xyz {
                observer: "CIE 1931 2°".into(),
                white: [95.047, 100.0, 108.883],
            },
            names.iter().map(|n| n.to_string()).collect(),
            rows.iter().flatten().copied().collect(),
        )
    }

    fn per_sample(node: &DeltaENode, a: SampleSet, b: SampleSet) -> Result<Vec<f64>, NodeError> {
        let dir = tempfile::tempdir().unwrap();
        let ctx = EvalContext::standalone(specgraph_core::SpectralGrid::DEFAULT, dir.path());
        let inputs = Inputs::new()
            .with("a", Value::Samples(a))
            .with("b", Value::Samples(b));
        let mut out = node.evaluate(&ctx, &inputs)?;
        let Some(Value::Samples(map)) = out.take("map") else {
            panic!("no per-sample map")
        };
        Ok(map.data)
    }

    #[test]
    fn samples_pair_by_name_in_any_order_and_by_position_on_request() {
        let (p, q, r) = ([20.0, 21.0, 22.0], [40.0, 35.0, 10.0], [5.0, 6.0, 9.0]);
        let (p2, q2, r2) = ([21.0, 21.0, 22.0], [40.0, 36.0, 12.0], [5.0, 6.0, 9.5]);
        let white = [95.047, 100.0, 108.883];
        // The expectation, computed pair by pair outside the node.
        let want: Vec<f64> = [(p, p2), (q, q2), (r, r2)]
            .iter()
            .map(|(x, y)| DeltaE::Ciede2000.eval(xyz_to_lab(*x, white), xyz_to_lab(*y, white)))
            .collect();
        let a = xyz_set(&["p", "q", "r"], &[p, q, r]);
        let shuffled = xyz_set(&["r", "p", "q"], &[r2, p2, q2]);
        let node = DeltaENode::default();
        assert_eq!(per_sample(&node, a.clone(), shuffled).unwrap(), want);

        let renamed = xyz_set(&["P", "Q", "R"], &[p2, q2, r2]);
        let err = per_sample(&node, a.clone(), renamed.clone())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("name their samples differently")
                && err.contains("`p`")
                && err.contains("`P`")
                && err.contains("pairing: Position"),
            "{err}"
        );
        let by_position = DeltaENode {
            pairing: Pairing::Position,
            ..Default::default()
        };
        assert_eq!(per_sample(&by_position, a.clone(), renamed).unwrap(), want);
        let short = xyz_set(&["P", "Q"], &[p2, q2]);
        let err = per_sample(&by_position, a.clone(), short)
            .unwrap_err()
            .to_string();
        assert!(err.contains("3 samples and `b` 2"), "{err}");
        let twice = xyz_set(&["p", "p", "r"], &[p2, q2, r2]);
        let err = per_sample(&node, a, twice).unwrap_err().to_string();
        assert!(err.contains("`p` appears more than once in `b`"), "{err}");
    }

    #[test]
    fn the_csv_holds_every_sample_with_both_names_when_they_differ() {
        let dir = tempfile::tempdir().unwrap();
        let ctx = EvalContext::standalone(specgraph_core::SpectralGrid::DEFAULT, dir.path());
        let node = DeltaENode {
            pairing: Pairing::Position,
            path: "dE.csv".into(),
            ..Default::default()
        };
        let a = xyz_set(&["p", "q"], &[[20.0, 21.0, 22.0], [40.0, 35.0, 10.0]]);
        let b = xyz_set(&["p", "x"], &[[20.0, 21.0, 22.0], [40.0, 35.0, 10.0]]);
        node.evaluate(
            &ctx,
            &Inputs::new()
                .with("a", Value::Samples(a))
                .with("b", Value::Samples(b)),
        )
        .unwrap();
        let csv = std::fs::read_to_string(dir.path().join("dE.csv")).unwrap();
        assert!(
            csv.ends_with("\na,b,dE\np,p,0.000000\nq,x,0.000000\n"),
            "{csv}"
        );
    }
}
