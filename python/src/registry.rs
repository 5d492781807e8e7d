//! The node types a graph can use: the built-ins and the Python nodes registered in this
//! process.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use specgraph_core::{NodeType, PortSpec, Registry};

use crate::params::{Kind, PValue, Schema};
use crate::pynode::{port_type, PyNodeType};

/// Python node types registered in this process, by type name (a later registration of the
/// same name replaces the earlier one: re-running a notebook cell redefines its node).
pub(super) static PY_NODES: Mutex<BTreeMap<String, Arc<dyn NodeType>>> =
    Mutex::new(BTreeMap::new());

/// The registry a graph is loaded with: built-ins, plugins, then the Python nodes.
pub(super) fn registry(plugins: &[PathBuf]) -> PyResult<Registry> {
    let mut reg = specgraph_nodes::builtin_registry();
    for p in plugins {
        if let Some(w) = specgraph_core::plugin::register_plugin(&mut reg, p)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
        {
            eprintln!("warning: {w}");
        }
    }
    let nodes = PY_NODES
        .lock()
        .map_err(|_| PyRuntimeError::new_err("node registry poisoned"))?;
    for t in nodes.values() {
        reg.register_dyn(t.clone())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
    }
    Ok(reg)
}

/// Register a Python node type (the work behind `@specgraph.node`).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub(super) fn _register_node(
    type_name: String,
    version: u32,
    inputs: &Bound<'_, PyDict>,
    outputs: &Bound<'_, PyDict>,
    params: &Bound<'_, PyDict>,
    target: Py<PyAny>,
    is_class: bool,
    doc: String,
    source: PathBuf,
) -> PyResult<()> {
    if type_name.is_empty() || type_name.contains(['.', ' ', '"']) {
        return Err(PyValueError::new_err(format!(
            "node type `{type_name}` must be a non-empty name without `.`, spaces or quotes"
        )));
    }
    if specgraph_nodes::builtin_registry()
        .get(&type_name)
        .is_some()
    {
        return Err(PyValueError::new_err(format!(
            "node type `{type_name}` is a built-in node; choose another name"
        )));
    }
    let ins = port_specs(inputs, true)?;
    let outs = port_specs(outputs, false)?;
    let mut fields = Vec::new();
    for (k, v) in params.iter() {
        let name: String = k.extract()?;
        if ins.iter().any(|p| p.name == name) {
            return Err(PyValueError::new_err(format!(
                "`{name}` is both an input port and a param"
            )));
        }
        let (kind, default) = kind_of(&v)?;
        fields.push((name, kind, default));
    }
    let t = PyNodeType::new(
        type_name.clone(),
        version,
        doc,
        ins,
        outs,
        Schema::new(fields),
        target,
        is_class,
        source,
    );
    PY_NODES
        .lock()
        .map_err(|_| PyRuntimeError::new_err("node registry poisoned"))?
        .insert(type_name, Arc::new(t));
    Ok(())
}

pub(super) fn kind_of(v: &Bound<'_, PyAny>) -> PyResult<(Kind, PValue)> {
    use pyo3::types::{PyBool, PyFloat, PyInt, PyString};
    if v.is_instance_of::<PyBool>() {
        return Ok((Kind::Bool, PValue::Bool(v.extract()?)));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok((Kind::Int, PValue::Int(v.extract()?)));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok((Kind::Float, PValue::Float(v.extract()?)));
    }
    if v.is_instance_of::<PyString>() {
        return Ok((Kind::Str, PValue::Str(v.extract()?)));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<pyo3::types::PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = v.try_iter()?.collect::<PyResult<_>>()?;
        let Some(first) = items.first() else {
            return Err(PyTypeError::new_err(
                "a list param needs a non-empty default (its element type comes from it)",
            ));
        };
        let (k, _) = kind_of(first)?;
        let mut vals = Vec::new();
        for i in &items {
            let (ki, vi) = kind_of(i)?;
            let vi = match (&k, ki, vi) {
                (Kind::Float, Kind::Int, PValue::Int(n)) => PValue::Float(n as f64),
                (k, ki, vi) if *k == ki => vi,
                _ => return Err(PyTypeError::new_err("a list param's default mixes types")),
            };
            vals.push(vi);
        }
        return Ok((Kind::List(Box::new(k)), PValue::List(vals)));
    }
    Err(PyTypeError::new_err(format!(
        "param defaults are bool, int, float, str or a list of those, not {}",
        v.get_type().name()?
    )))
}

pub(super) fn port_specs(d: &Bound<'_, PyDict>, input: bool) -> PyResult<Vec<PortSpec>> {
    let mut out = Vec::new();
    for (k, v) in d.iter() {
        let name: String = k.extract()?;
        let ty: String = v.extract()?;
        let (ty, optional) = match ty.strip_suffix('?') {
            Some(t) => (t.to_string(), true),
            None => (ty, false),
        };
        let pt = port_type(&ty).ok_or_else(|| {
            PyValueError::new_err(format!(
                "port `{name}`: unknown type `{ty}` (Image, Samples, Illuminant, Sensitivity, \
                 LinearMap, Exposures, Table, ImageOrSamples, SamplesOrTable, Any)"
            ))
        })?;
        if !input && optional {
            return Err(PyValueError::new_err(format!(
                "output `{name}`: outputs cannot be optional"
            )));
        }
        out.push(if !input {
            PortSpec::output(&name, pt, "")
        } else if optional {
            PortSpec::optional(&name, pt, "")
        } else {
            PortSpec::input(&name, pt, "")
        });
    }
    Ok(out)
}
