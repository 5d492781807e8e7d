//! The package's exceptions: a graph that does not load, a cache policy that cannot be used.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use specgraph_app::CachePolicyError;
use specgraph_core::graph::LoadError;

pub(super) fn err_type<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("specgraph")?.getattr(name)
}

/// `GraphError(message, problems)` from a loader error: the CLI's greppable header lines.
pub(super) fn graph_error(py: Python<'_>, e: &LoadError) -> PyErr {
    match graph_error_value(py, e) {
        Ok(v) => PyErr::from_value(v),
        Err(err) => err,
    }
}

pub(super) fn graph_error_value<'py>(
    py: Python<'py>,
    e: &LoadError,
) -> PyResult<Bound<'py, PyAny>> {
    let path = e.path.display().to_string();
    let problems = PyList::empty(py);
    let mut lines = Vec::new();
    for d in &e.diagnostics {
        lines.push(d.header(&path));
        if let Some(h) = d.help_text() {
            lines.push(format!("  help: {h}"));
        }
        let p = PyDict::new(py);
        p.set_item("code", d.code)?;
        p.set_item("message", &d.message)?;
        p.set_item("node", d.node.clone())?;
        p.set_item("path", &path)?;
        p.set_item("line", d.line)?;
        p.set_item("column", d.col)?;
        p.set_item("help", d.help.clone())?;
        problems.append(p)?;
    }
    lines.push(e.summary());
    err_type(py, "GraphError")?.call1((lines.join("\n"), problems))
}

/// A bad cap or a malformed cache URL is the caller's value (ValueError); a store that cannot be opened is the
/// machine's state (RuntimeError), as a disk cache that could not be opened was before. The
/// text is the CLI's.
pub(super) fn policy_error(e: CachePolicyError) -> PyErr {
    match e {
        CachePolicyError::Size(_) | CachePolicyError::Url(_) => {
            PyValueError::new_err(e.to_string())
        }
        _ => PyRuntimeError::new_err(e.to_string()),
    }
}
