//! `RunResult`: a run's report and its values, handed out as zero-copy numpy views.

use std::sync::Arc;

use pyo3::exceptions::PyKeyError;
use pyo3::prelude::*;
use pyo3::types::PyList;
use specgraph_core::exec::{NodeStatus, RunReport};
use specgraph_core::graph::Graph;
use specgraph_core::Value;

use crate::convert::{buffer_address, value_to_py};
use crate::progress::report_dict;

/// A run's report and values.
#[pyclass(frozen, module = "specgraph._specgraph", name = "RunResult")]
pub(super) struct PyRunResult {
    pub(super) report: Arc<RunReport>,
    pub(super) graph: Arc<Graph>,
}

impl PyRunResult {
    pub(super) fn lookup(&self, key: &str) -> PyResult<&Arc<Value>> {
        let (id, port) = match key.split_once('.') {
            Some((n, p)) => (n, Some(p)),
            None => (key, None),
        };
        let Some(node) = self.graph.nodes.iter().find(|n| n.id == id) else {
            return Err(PyKeyError::new_err(format!("no node `{id}` in the graph")));
        };
        if let Some(rep) = self.report.node(id) {
            match &rep.status {
                NodeStatus::Failed(m) => {
                    return Err(PyKeyError::new_err(format!("node `{id}` failed: {m}")))
                }
                NodeStatus::Skipped(m) => {
                    return Err(PyKeyError::new_err(format!("node `{id}` was skipped: {m}")))
                }
                _ => {}
            }
        } else {
            return Err(PyKeyError::new_err(format!(
                "node `{id}` was not part of this run (not a target nor needed by one)"
            )));
        }
        // The first *declared* output is the default port (`"node"` = `"node.<first>"`).
        let d = node.node_type.descriptor();
        let port = match port {
            Some(p) => p.to_string(),
            None => d
                .outputs
                .first()
                .map(|o| o.name.clone())
                .ok_or_else(|| PyKeyError::new_err(format!("node `{id}` has no outputs")))?,
        };
        self.report.output(id, Some(&port)).ok_or_else(|| {
            let ports: Vec<&str> = d.outputs.iter().map(|o| o.name.as_str()).collect();
            PyKeyError::new_err(format!(
                "node `{id}` ({}) has no output `{port}`; its outputs: {}",
                d.type_name,
                ports.join(", ")
            ))
        })
    }
}

#[pymethods]
impl PyRunResult {
    /// `"id"` (first output) or `"id.port"` as a Python value (zero-copy where it can be).
    pub(super) fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let v = self.lookup(key)?;
        value_to_py(py, v)
    }

    /// The address of the engine's buffer behind `key` (images, samples, spectra, matrices).
    pub(super) fn buffer_address(&self, key: &str) -> PyResult<Option<usize>> {
        Ok(buffer_address(self.lookup(key)?))
    }

    /// The `--stats-json` records.
    pub(super) fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for n in &self.report.nodes {
            l.append(report_dict(py, n)?)?;
        }
        Ok(l)
    }

    /// Exactly the CLI's `--stats-json` text.
    pub(super) fn stats_json(&self) -> String {
        self.report.stats_json()
    }

    #[getter]
    pub(super) fn total_ms(&self) -> f64 {
        self.report.total_ms
    }

    /// Failed and skipped nodes: {id: (type, status, message)}.
    pub(super) fn failures(&self) -> Vec<(String, String, String, String)> {
        self.report
            .nodes
            .iter()
            .filter_map(|n| match &n.status {
                NodeStatus::Failed(m) | NodeStatus::Skipped(m) => Some((
                    n.id.clone(),
                    n.type_name.clone(),
                    n.status.word().to_string(),
                    m.clone(),
                )),
                _ => None,
            })
            .collect()
    }

    /// Warnings and notes: (id, "warning" | "note", text).
    pub(super) fn messages(&self) -> Vec<(String, String, String)> {
        let mut out = Vec::new();
        for n in &self.report.nodes {
            for w in &n.warnings {
                out.push((n.id.clone(), "warning".to_string(), w.clone()));
            }
            for w in &n.notes {
                out.push((n.id.clone(), "note".to_string(), w.clone()));
            }
        }
        out
    }

    /// Ids of the nodes that have values in this result.
    pub(super) fn keys(&self) -> Vec<String> {
        self.report.results.keys().cloned().collect()
    }
}
