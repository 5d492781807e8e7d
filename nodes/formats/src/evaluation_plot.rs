//! The plot of the ΔE study (`evaluation_report`): mean and p95 ΔE00 against the number of
//! virtual bands N, one line per illuminant, extra series dashed with squares, baselines as
//! horizontal dashed lines.

use plotters::element::DashedPathElement;
use plotters::prelude::*;
use specgraph_spectra::evaluation::report::{illuminants, EvaluationRow};

use crate::font::register_font;

/// What the plot shows and how big it is (the node's params).
#[derive(Clone, Copy, Debug)]
pub struct EvaluationPlot<'a> {
    pub title: &'a str,
    pub width: u32,
    pub height: u32,
    /// The case drawn as lines against N.
    pub series: &'a str,
    /// Cases drawn dashed, with squares.
    pub extra_series: &'a [String],
    /// Cases drawn as horizontal lines (one N each).
    pub baselines: &'a [String],
}

/// Line colours per illuminant, in first-seen order (Okabe–Ito, distinguishable in colour
/// blindness).
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

/// Dash (length, gap) of the baselines' horizontal lines, in order.
const DASHES: [(u32, u32); 3] = [(10, 6), (3, 4), (16, 4)];

impl EvaluationPlot<'_> {
    /// Draw the two-panel plot into an RGB8 buffer.
    pub fn render(&self, rows: &[EvaluationRow]) -> Result<Vec<u8>, String> {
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
                .titled(self.title, ("sans-serif", 20))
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
                    for case in self.extra_series {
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
                for case in self.extra_series {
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
