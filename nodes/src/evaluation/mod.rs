//! The quantitative colour evaluation the seed paper left for future work (issue 6,
//! `graphs/evaluate.ron`, `docs/evaluation.md`): how far the N-band IBL of Step A + Step B, and
//! the conventional RGB IBL it improves on, are from a full-spectral render, in CIEDE2000 per
//! object pixel, under several illuminants.
//!
//! Nodes: `relight_delta_e` (one case: test vs reference under one illuminant → one table row
//! and a heat map), `camera_albedo` and `rgb_relight_matrix` (the RGB IBL baseline's materials
//! and colour pipeline), `evaluation_report` (all rows → CSV, Markdown table, ΔE-vs-N plot).
//!
//! The table format they share with `specgraph-bench evaluate` and the tests is
//! `specgraph_spectra::evaluation::report` (re-exported here for the old paths).

pub mod camera_albedo;
pub mod evaluation_report;
pub mod heatmap;
pub mod relight_delta_e;
pub mod rgb_relight_matrix;

pub use specgraph_spectra::evaluation::report::*;
