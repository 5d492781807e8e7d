//! `nodes()`: every node type with its ports and params.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use specgraph_core::PortSpec;

use crate::registry::registry;

/// The node catalogue: every registered type with its ports and default params.
#[pyfunction]
#[pyo3(signature = (plugins = Vec::new()))]
pub(super) fn nodes<'py>(py: Python<'py>, plugins: Vec<PathBuf>) -> PyResult<Bound<'py, PyList>> {
    let reg = registry(&plugins)?;
    let out = PyList::empty(py);
    let ports = |list: &[PortSpec]| -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for p in list {
            let d = PyDict::new(py);
            d.set_item("name", &p.name)?;
            d.set_item("type", p.ty.name())?;
            d.set_item("required", p.required)?;
            d.set_item("doc", &p.doc)?;
            l.append(d)?;
        }
        Ok(l)
    };
    for t in reg.iter() {
        let d = t.descriptor();
        let e = PyDict::new(py);
        e.set_item("type", &d.type_name)?;
        e.set_item("version", d.version)?;
        e.set_item("doc", &d.doc)?;
        e.set_item("inputs", ports(&d.inputs)?)?;
        e.set_item("outputs", ports(&d.outputs)?)?;
        e.set_item("params", &d.default_params)?;
        e.set_item("sink", d.sink)?;
        e.set_item(
            "origin",
            match &d.origin {
                specgraph_core::node::NodeOrigin::Builtin => "builtin".to_string(),
                specgraph_core::node::NodeOrigin::Plugin { plugin, .. } => plugin.clone(),
            },
        )?;
        out.append(e)?;
    }
    Ok(out)
}
