//! `specgraph._specgraph`: the engine as a CPython extension module (PyO3, abi3 ≥ 3.9). The
//! Python package `specgraph` (python/specgraph/) wraps it with the public API and its types;
//! see python/README.md.
//!
//! - [`graph::PyGraph`]: a graph file loaded with its `--set`-style overrides and fed values, and an
//!   engine whose in-memory cache outlives one run (a second run after `set` recomputes only
//!   what the change reaches).
//! - [`result::PyRunResult`]: the run's report and its values, handed out as zero-copy numpy views
//!   (`convert`).
//! - Python nodes (`pynode`), `relight`, `read_exr`/`write_exr`, the node catalogue.
//!
//! One concept per file: [`graph`] (`Graph`), [`result`] (`RunResult`), [`progress`] (a run's
//! progress and report as Python values), [`errors`] (the package's exceptions),
//! [`registry`] (built-in and Python node types, and declaring one), [`catalogue`] (`nodes()`), [`relight`],
//! [`exr`], [`bench`] (the benchmark's hand-over probe).

mod bench;
mod catalogue;
mod convert;
mod errors;
mod exr;
mod graph;
mod params;
mod progress;
mod pynode;
mod registry;
mod relight;
mod result;

use pyo3::prelude::*;

#[pymodule]
fn _specgraph(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<graph::PyGraph>()?;
    m.add_class::<result::PyRunResult>()?;
    m.add_class::<convert::Owner>()?;
    m.add_function(wrap_pyfunction!(catalogue::nodes, m)?)?;
    m.add_function(wrap_pyfunction!(registry::_register_node, m)?)?;
    m.add_function(wrap_pyfunction!(relight::_relight, m)?)?;
    m.add_function(wrap_pyfunction!(exr::read_exr, m)?)?;
    m.add_function(wrap_pyfunction!(exr::write_exr, m)?)?;
    m.add_function(wrap_pyfunction!(bench::_bench_handover, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
