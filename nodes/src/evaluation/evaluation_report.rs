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

use serde::{Deserialize, Serialize};
use specgraph_core::{
    Cell, EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Table, Value,
};

use specgraph_formats::evaluation_plot::EvaluationPlot;
use specgraph_spectra::evaluation::report::{
    csv_text, markdown_table, parse_csv, rows_from_table, CSV_HEADER,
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

impl EvaluationReport {
    /// The plot's layout, from the node's params.
    fn plot_layout(&self) -> EvaluationPlot<'_> {
        EvaluationPlot {
            title: &self.title,
            width: self.width,
            height: self.height,
            series: &self.series,
            extra_series: &self.extra_series,
            baselines: &self.baselines,
        }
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
                .plot_layout()
                .render(&rows)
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
    use specgraph_formats::evaluation_plot::PALETTE;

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
