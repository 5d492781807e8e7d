//! `evaluation_report` — gathers the one-row tables of `relight_delta_e` cases into
//! `evaluation.csv`, a Markdown table for the docs, and the plot of ΔE00 against N.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `csv` | `"out/evaluation/evaluation.csv"` | `case,N,illuminant,pixels,mean,p95,p99,max`, one line per row, in the list's order; `""` = no CSV |
//! | `markdown` | `""` | optional Markdown table (one line per case and N, `mean / p95 / max` per illuminant), made from the CSV's rounded values so the two always agree |
//! | `plot` | `"out/evaluation/delta_e_vs_n.png"` | two panels, mean and p95 ΔE00 against N, one line per illuminant; `""` = no plot |
//! | `series` | `"nband"` | the case drawn as lines against N |
//! | `extra_series` | `[]` | further cases drawn against N as dashed lines with square markers (e.g. `optimised`) |
//! | `baselines` | `["rgb_ibl"]` | cases drawn as horizontal lines (each its own dash pattern), in the illuminant's colour |
//! | `title` | `"ΔE00 against a full-spectral render"` | the plot's caption |
//! | `width`, `height` | `1100`, `480` | plot size in pixels (256–8192) |
//!
//! Inputs: `rows`, a list input (`"rows": ["de_a.stats", "de_b.stats", …]`) of Tables with the
//! columns of `relight_delta_e.stats` (any number of rows each), reported in the list's order.
//! Outputs: `table` (all rows, the CSV's columns and rounding) and `files`.

use std::path::PathBuf;

use plotters::element::DashedPathElement;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use specgraph_core::{
    Cell, EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Table, Value,
};

use crate::display::chromaticity_plot::register_font;
use specgraph_spectra::evaluation::report::{
    csv_text, illuminants, markdown_table, parse_csv, rows_from_table, EvaluationRow, CSV_HEADER,
};

pub const DOC: &str =
    "Collects relight_delta_e rows (the list input rows: [\"a.stats\", …]) into a CSV \
(case,N,illuminant,pixels,mean,p95,p99,max), an optional Markdown table for the docs, and a plot of \
mean and p95 ΔE00 against N (one line per illuminant, baselines as horizontal lines). Params: \
csv, markdown, plot, series, extra_series, baselines, title, width, height.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvaluationReport {
    pub csv: PathBuf,
    pub markdown: PathBuf,
    pub plot: PathBuf,
    pub series: String,
    pub extra_series: Vec<String>,
    pub baselines: Vec<String>,
    pub title: String,
    pub width: u32,
    pub height: u32,
}

impl Default for EvaluationReport {
    fn default() -> Self {
        EvaluationReport {
            csv: "out/evaluation/evaluation.csv".into(),
            markdown: PathBuf::new(),
            plot: "out/evaluation/delta_e_vs_n.png".into(),
            series: "nband".into(),
            extra_series: Vec::new(),
            baselines: vec!["rgb_ibl".into()],
            title: "ΔE00 against a full-spectral render".into(),
            width: 1100,
            height: 480,
        }
    }
}

/// Line colours per illuminant, in first-seen order (Okabe–Ito, distinguishable in colour
/// blindness).
const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

/// Dash (length, gap) of the baselines' horizontal lines, in order.
const DASHES: [(u32, u32); 3] = [(10, 6), (3, 4), (16, 4)];

impl EvaluationReport {
    /// Draw the two-panel plot into an RGB8 buffer.
    pub fn render_plot(&self, rows: &[EvaluationRow]) -> Result<Vec<u8>, String> {
        register_font()?;
        let (w, h) = (self.width, self.height);
        let mut buf = vec![255u8; w as usize * h as usize * 3];
        let ills = illuminants(rows);
        let series: Vec<&EvaluationRow> = rows.iter().filter(|r| r.case == self.series).collect();
        let extra: Vec<&EvaluationRow> = rows
            .iter()
            .filter(|r| self.extra_series.contains(&r.case))
            .collect();
        let baselines: Vec<&EvaluationRow> = rows
            .iter()
            .filter(|r| self.baselines.contains(&r.case))
            .collect();
        let (n_lo, n_hi) = series
            .iter()
            .fold((usize::MAX, 0), |(a, b), r| (a.min(r.n), b.max(r.n)));
        let (n_lo, n_hi) = if n_lo > n_hi {
            (1.0, 2.0)
        } else {
            (n_lo as f64 - 0.5, n_hi as f64 + 0.5)
        };
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            let e = |x: &dyn std::fmt::Display| x.to_string();
            root.fill(&WHITE).map_err(|x| e(&x))?;
            let root = root
                .titled(&self.title, ("sans-serif", 20))
                .map_err(|x| e(&x))?;
            let panels = root.split_evenly((1, 2));
            for (panel, (label, pick)) in panels.iter().zip([
                (
                    "mean ΔE00",
                    (|r: &EvaluationRow| r.mean) as fn(&EvaluationRow) -> f64,
                ),
                ("95th percentile ΔE00", |r: &EvaluationRow| r.p95),
            ]) {
                let top = series
                    .iter()
                    .chain(&baselines)
                    .chain(&extra)
                    .map(|r| pick(r))
                    .filter(|v| v.is_finite())
                    .fold(0.0f64, f64::max);
                let top = if top > 0.0 { top * 1.12 } else { 1.0 };
                let mut chart = ChartBuilder::on(panel)
                    .margin(10)
                    .x_label_area_size(36)
                    .y_label_area_size(48)
                    .build_cartesian_2d(n_lo..n_hi, 0.0..top)
                    .map_err(|x| e(&x))?;
                let mut ns: Vec<usize> = series.iter().map(|r| r.n).collect();
                ns.sort_unstable();
                ns.dedup();
                chart
                    .configure_mesh()
                    .x_desc("virtual bands N")
                    .y_desc(label)
                    .x_labels(ns.len().max(2) * 4)
                    .x_label_formatter(&|x| {
                        if ns.iter().any(|&n| (n as f64 - x).abs() < 1e-6) {
                            format!("{x:.0}")
                        } else {
                            String::new()
                        }
                    })
                    .label_style(("sans-serif", 13))
                    .light_line_style(RGBColor(235, 235, 235))
                    .draw()
                    .map_err(|x| e(&x))?;
                for (k, ill) in ills.iter().enumerate() {
                    let col = PALETTE[k % PALETTE.len()];
                    let mut pts: Vec<(f64, f64)> = series
                        .iter()
                        .filter(|r| &r.illuminant == ill)
                        .map(|r| (r.n as f64, pick(r)))
                        .collect();
                    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                    if pts.is_empty() {
                        continue;
                    }
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            pts.clone(),
                            col.stroke_width(2),
                        )))
                        .map_err(|x| e(&x))?
                        .label(ill.clone())
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 22, y)], col.stroke_width(2))
                        });
                    chart
                        .draw_series(pts.iter().map(|&p| Circle::new(p, 4, col.filled())))
                        .map_err(|x| e(&x))?;
                    for case in &self.extra_series {
                        let mut pts: Vec<(f64, f64)> = extra
                            .iter()
                            .filter(|r| &r.case == case && &r.illuminant == ill)
                            .map(|r| (r.n as f64, pick(r)))
                            .collect();
                        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                        chart
                            .draw_series(std::iter::once(DashedPathElement::new(
                                pts.clone(),
                                6,
                                4,
                                col.stroke_width(2),
                            )))
                            .map_err(|x| e(&x))?;
                        chart
                            .draw_series(pts.iter().map(|&(x, y)| {
                                Rectangle::new(
                                    [(x - 0.12, y * 0.985), (x + 0.12, y * 1.015)],
                                    col.filled(),
                                )
                            }))
                            .map_err(|x| e(&x))?;
                    }
                    for (b, base) in self.baselines.iter().enumerate() {
                        let (dash, gap) = DASHES[b % DASHES.len()];
                        for r in baselines
                            .iter()
                            .filter(|r| &r.case == base && &r.illuminant == ill)
                        {
                            let y = pick(r);
                            chart
                                .draw_series(std::iter::once(DashedPathElement::new(
                                    vec![(n_lo, y), (n_hi, y)],
                                    dash,
                                    gap,
                                    col.stroke_width(2),
                                )))
                                .map_err(|x| e(&x))?;
                            chart
                                .draw_series(std::iter::once(TriangleMarker::new(
                                    (n_hi - 0.25, y),
                                    5,
                                    col.filled(),
                                )))
                                .map_err(|x| e(&x))?;
                        }
                    }
                }
                for case in &self.extra_series {
                    chart
                        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                        .map_err(|x| e(&x))?
                        .label(format!("{case} (dashed, squares)"))
                        .legend(move |(x, y)| {
                            DashedPathElement::new(
                                vec![(x, y), (x + 22, y)],
                                6,
                                4,
                                BLACK.stroke_width(2),
                            )
                        });
                }
                for (b, base) in self.baselines.iter().enumerate() {
                    let (dash, gap) = DASHES[b % DASHES.len()];
                    chart
                        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                        .map_err(|x| e(&x))?
                        .label(format!("{base} (horizontal)"))
                        .legend(move |(x, y)| {
                            DashedPathElement::new(
                                vec![(x, y), (x + 22, y)],
                                dash.min(8),
                                gap.min(4),
                                BLACK.stroke_width(2),
                            )
                        });
                }
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperRight)
                    .label_font(("sans-serif", 13))
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .draw()
                    .map_err(|x| e(&x))?;
            }
            root.present().map_err(|x| e(&x))?;
        }
        Ok(buf)
    }
}

impl Node for EvaluationReport {
    const TYPE: &'static str = "evaluation_report";
    const VERSION: u32 = 2;
    const DOC: &'static str = DOC;
    const SINK: bool = true;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::many(
            "rows",
            PortType::Table,
            "a list of relight_delta_e.stats tables, reported in this order",
        )]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![
            PortSpec::output(
                "table",
                PortType::Table,
                "case,N,illuminant,pixels,mean,p95,max",
            ),
            PortSpec::output("files", PortType::Files, "the CSV, Markdown and plot"),
        ]
    }
    fn check(&self) -> Result<(), String> {
        if [&self.csv, &self.markdown, &self.plot]
            .iter()
            .all(|p| p.as_os_str().is_empty())
        {
            return Err("`csv`, `markdown` and `plot` are all empty: nothing to write".into());
        }
        if !(256..=8192).contains(&self.width) || !(256..=8192).contains(&self.height) {
            return Err(format!(
                "plot size {}×{} must be within 256–8192",
                self.width, self.height
            ));
        }
        Ok(())
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        self.check().map_err(NodeError::Invalid)?;
        let mut rows = Vec::new();
        for (i, t) in inputs.tables("rows")?.into_iter().enumerate() {
            let r = rows_from_table(t)
                .map_err(|e| NodeError::invalid(format!("input `rows[{i}]`: {e}")))?;
            rows.extend(r);
        }
        if rows.is_empty() {
            return Err(NodeError::invalid(
                "the list input `rows` is empty or not connected: nothing to report",
            ));
        }
        for r in &rows {
            if r.case.contains([',', '|', '\n']) || r.illuminant.contains([',', '|', '\n']) {
                return Err(NodeError::invalid(format!(
                    "case `{}` / illuminant `{}`: names may not hold , | or newlines",
                    r.case, r.illuminant
                )));
            }
        }
        // Everything downstream is made from the CSV's rounded values, so the Markdown table,
        // the plot and the `table` output agree with the file to the digit.
        let csv = csv_text(&rows);
        let rows = parse_csv(&csv).map_err(NodeError::invalid)?;
        let mut files = Vec::new();
        if !self.csv.as_os_str().is_empty() {
            files.push(crate::io::write_atomic(
                &ctx.resolve(&self.csv),
                csv.as_bytes(),
            )?);
        }
        if !self.markdown.as_os_str().is_empty() {
            files.push(crate::io::write_atomic(
                &ctx.resolve(&self.markdown),
                markdown_table(&rows).as_bytes(),
            )?);
        }
        if !self.plot.as_os_str().is_empty() {
            let path = ctx.resolve(&self.plot);
            let rgb = self
                .render_plot(&rows)
                .map_err(|e| NodeError::file(&path, e))?;
            let png =
                specgraph_formats::png::rgb8_png(self.width as usize, self.height as usize, &rgb)
                    .map_err(|e| NodeError::file(&path, e))?;
            files.push(crate::io::write_atomic(&path, &png)?);
        }
        let table = Table {
            columns: CSV_HEADER.split(',').map(String::from).collect(),
            rows: rows
                .iter()
                .map(|r| {
                    vec![
                        Cell::Text(r.case.clone()),
                        Cell::Num(r.n as f64),
                        Cell::Text(r.illuminant.clone()),
                        Cell::Num(r.pixels as f64),
                        Cell::Num(r.mean),
                        Cell::Num(r.p95),
                        Cell::Num(r.p99),
                        Cell::Num(r.max),
                    ]
                })
                .collect(),
        };
        Ok(Outputs::one("table", Value::Table(table)).with("files", Value::Files(files)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats_row(case: &str, n: f64, ill: &str, mean: f64) -> Table {
        Table {
            columns: super::super::relight_delta_e::STATS_COLUMNS
                .map(String::from)
                .to_vec(),
            rows: vec![vec![
                Cell::Text(case.into()),
                Cell::Num(n),
                Cell::Text(ill.into()),
                Cell::Num(50.0),
                Cell::Num(mean),
                Cell::Num(mean),
                Cell::Num(mean * 2.0),
                Cell::Num(mean * 3.0),
                Cell::Num(mean * 4.0),
            ]],
        }
    }

    #[test]
    fn rows_are_written_in_list_order_and_the_markdown_matches_the_csv() {
        let dir = tempfile::tempdir().unwrap();
        let ctx = EvalContext::standalone(specgraph_core::SpectralGrid::DEFAULT, dir.path());
        let node = EvaluationReport {
            csv: "e.csv".into(),
            markdown: "e.md".into(),
            plot: "e.png".into(),
            ..Default::default()
        };
        let inputs = Inputs::new()
            .with_item("rows", Value::Table(stats_row("nband", 3.0, "A", 1.5)))
            .with_item("rows", Value::Table(stats_row("nband", 6.0, "A", 0.123456)))
            .with_item("rows", Value::Table(stats_row("rgb_ibl", 3.0, "A", 0.9)));
        node.evaluate(&ctx, &inputs).unwrap();
        let csv = std::fs::read_to_string(dir.path().join("e.csv")).unwrap();
        // List order, p95 = 2·mean, p99 = 3·mean, max = 4·mean, 4 decimals.
        assert_eq!(
            csv,
            "case,N,illuminant,pixels,mean,p95,p99,max\n\
             nband,3,A,50,1.5000,3.0000,4.5000,6.0000\n\
             nband,6,A,50,0.1235,0.2469,0.3704,0.4938\n\
             rgb_ibl,3,A,50,0.9000,1.8000,2.7000,3.6000\n"
        );
        let md = std::fs::read_to_string(dir.path().join("e.md")).unwrap();
        assert_eq!(md, markdown_table(&parse_csv(&csv).unwrap()));
        let png = image::open(dir.path().join("e.png")).unwrap().to_rgb8();
        assert_eq!(png.dimensions(), (1100, 480));
        // The plot is not blank: some pixels carry the first illuminant's line colour.
        let c = PALETTE[0].0;
        assert!(png.pixels().any(|p| p.0 == [c, PALETTE[0].1, PALETTE[0].2]));
        let e = node.evaluate(&ctx, &Inputs::new()).unwrap_err().to_string();
        assert!(e.contains("nothing to report"), "{e}");
    }
}
