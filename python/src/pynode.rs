//! Node types written in Python (`@specgraph.node(...)`), wrapped as engine [`NodeType`]s the
//! way `core::plugin` wraps C-ABI plugin nodes.
//!
//! - **Params** are validated like a built-in's: the decorator's `params={name: default}` is a
//!   [`Schema`], and the graph's params text goes through `ron`'s deserializer, so unknown or
//!   mistyped params are located `bad-param` diagnostics.
//! - **Cache key**: the engine's key already holds the type name, the version and the
//!   canonical params (every field, declaration order); the origin is
//!   `Plugin { plugin: "python", version: <this package's version> }`, so a new release of the
//!   value conversions invalidates Python nodes' entries too.
//! - **Threads**: `evaluate` runs on a scheduler worker and attaches to the interpreter (takes
//!   the GIL) only for the call and the conversions; `Graph.run` detaches while the engine
//!   runs, so built-in nodes run in parallel with Python code.
//! - **Errors**: an exception becomes that node's `NodeError` with the formatted Python
//!   traceback; the scheduler fails only the node's dependents.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use specgraph_core::{
    node::NodeOrigin, EvalContext, Inputs, NodeDescriptor, NodeError, NodeInstance, NodeType,
    Outputs, ParamError, PortSpec, PortType,
};

use crate::convert::{py_to_value, value_to_py};
use crate::params::{PValue, Schema};

/// A registered Python node type.
pub struct PyNodeType {
    descriptor: NodeDescriptor,
    schema: Schema,
    /// The decorated function, or the class (instantiated with the params at configure time).
    target: Py<PyAny>,
    is_class: bool,
}

impl PyNodeType {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        type_name: String,
        version: u32,
        doc: String,
        inputs: Vec<PortSpec>,
        outputs: Vec<PortSpec>,
        schema: Schema,
        target: Py<PyAny>,
        is_class: bool,
        source: PathBuf,
    ) -> PyNodeType {
        PyNodeType {
            descriptor: NodeDescriptor {
                type_name,
                version,
                doc,
                inputs,
                outputs,
                default_params: schema.default_ron(),
                sink: false,
                origin: NodeOrigin::Plugin {
                    plugin: "python".into(),
                    version: env!("CARGO_PKG_VERSION").into(),
                    path: source,
                },
            },
            schema,
            target,
            is_class,
        }
    }
}

/// A port type from its name in the decorator (`"Image"`, `"Samples"`, …).
pub fn port_type(name: &str) -> Option<PortType> {
    Some(match name {
        "Samples" => PortType::Samples,
        "Illuminant" | "Spectrum" => PortType::Illuminant,
        "Sensitivity" => PortType::Sensitivity,
        "LinearMap" | "Matrix" => PortType::LinearMap,
        "Image" => PortType::Image,
        "Exposures" => PortType::Exposures,
        "Table" => PortType::Table,
        "ImageOrSamples" => PortType::ImageOrSamples,
        "SamplesOrTable" => PortType::SamplesOrTable,
        "Any" => PortType::Any,
        _ => return None,
    })
}

fn pvalue_to_py<'py>(py: Python<'py>, v: &PValue) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        PValue::Bool(b) => (*b).into_pyobject(py)?.to_owned().into_any(),
        PValue::Int(i) => (*i).into_pyobject(py)?.into_any(),
        PValue::Float(f) => (*f).into_pyobject(py)?.into_any(),
        PValue::Str(s) => s.as_str().into_pyobject(py)?.into_any(),
        PValue::List(items) => {
            let l = PyList::empty(py);
            for i in items {
                l.append(pvalue_to_py(py, i)?)?;
            }
            l.into_any()
        }
    })
}

fn params_dict<'py>(
    py: Python<'py>,
    schema: &Schema,
    values: &[PValue],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (n, v) in schema.names.iter().zip(values) {
        d.set_item(*n, pvalue_to_py(py, v)?)?;
    }
    Ok(d)
}

/// `Type: message` and the traceback, as Python prints them.
pub fn format_exception(py: Python<'_>, e: &PyErr) -> String {
    traceback_text(py, e).unwrap_or_else(|_| e.to_string())
}

fn traceback_text(py: Python<'_>, e: &PyErr) -> PyResult<String> {
    let tb = py.import("traceback")?;
    let lines = tb.call_method1(
        "format_exception",
        (e.get_type(py), e.value(py), e.traceback(py)),
    )?;
    let parts: Vec<String> = lines.extract()?;
    Ok(parts.concat())
}

impl NodeType for PyNodeType {
    fn descriptor(&self) -> &NodeDescriptor {
        &self.descriptor
    }

    fn configure(&self, params: Option<&str>) -> Result<Arc<dyn NodeInstance>, ParamError> {
        let values = self.schema.parse(params)?;
        let canonical = self.schema.canonical(&values);
        let callable = Python::attach(|py| -> Result<Py<PyAny>, ParamError> {
            if !self.is_class {
                return Ok(self.target.clone_ref(py));
            }
            // A class node checks its params in its constructor, as a built-in's `check`.
            let kwargs = params_dict(py, &self.schema, &values)
                .map_err(|e| ParamError::unlocated(e.to_string()))?;
            self.target
                .bind(py)
                .call((), Some(&kwargs))
                .map(Bound::unbind)
                .map_err(|e| {
                    let v = e.value(py);
                    ParamError::unlocated(format!(
                        "{}: {}",
                        e.get_type(py)
                            .name()
                            .map(|n| n.to_string())
                            .unwrap_or_default(),
                        v
                    ))
                })
        })?;
        Ok(Arc::new(PyInstance {
            type_name: self.descriptor.type_name.clone(),
            inputs: self.descriptor.inputs.clone(),
            outputs: self.descriptor.outputs.clone(),
            kwargs: if self.is_class { Vec::new() } else { values },
            schema: self.schema.clone(),
            canonical,
            callable,
        }))
    }
}

struct PyInstance {
    type_name: String,
    inputs: Vec<PortSpec>,
    outputs: Vec<PortSpec>,
    schema: Schema,
    /// The params passed on every call (function nodes; a class got them at construction).
    kwargs: Vec<PValue>,
    canonical: String,
    callable: Py<PyAny>,
}

impl NodeInstance for PyInstance {
    fn canonical_params(&self) -> String {
        self.canonical.clone()
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        Python::attach(|py| {
            let fail = |e: PyErr| {
                NodeError::Invalid(format!(
                    "Python node `{}` raised an exception:\n{}",
                    self.type_name,
                    format_exception(py, &e).trim_end()
                ))
            };
            let kwargs = if self.kwargs.is_empty() {
                PyDict::new(py)
            } else {
                params_dict(py, &self.schema, &self.kwargs).map_err(fail)?
            };
            for spec in &self.inputs {
                let v = match inputs.iter().find(|(p, _)| **p == spec.name) {
                    Some((_, v)) => value_to_py(py, v).map_err(fail)?,
                    None => py.None().into_bound(py),
                };
                kwargs.set_item(&spec.name, v).map_err(fail)?;
            }
            ctx.check_cancel()?;
            let ret = self
                .callable
                .bind(py)
                .call((), Some(&kwargs))
                .map_err(fail)?;
            let mut out = Outputs::default();
            let convert = |port: &PortSpec, v: &Bound<'_, PyAny>| {
                let value = py_to_value(v, Some(port.ty)).map_err(|e| {
                    NodeError::Invalid(format!(
                        "Python node `{}`: output `{}`: {}",
                        self.type_name,
                        port.name,
                        e.value(py)
                    ))
                })?;
                if !port.ty.accepts(value.port_type()) {
                    return Err(NodeError::Invalid(format!(
                        "Python node `{}`: output `{}` is declared {}, the function returned {}",
                        self.type_name,
                        port.name,
                        port.ty,
                        value.port_type()
                    )));
                }
                Ok(value)
            };
            match self.outputs.as_slice() {
                [] => {}
                [only] => {
                    out.map.insert(only.name.clone(), convert(only, &ret)?);
                }
                many => {
                    let d = ret.cast::<PyDict>().map_err(|_| {
                        NodeError::Invalid(format!(
                            "Python node `{}` has {} outputs: return a dict {{port: value}}",
                            self.type_name,
                            many.len()
                        ))
                    })?;
                    for port in many {
                        let v = d.get_item(&port.name).map_err(fail)?.ok_or_else(|| {
                            NodeError::Invalid(format!(
                                "Python node `{}` did not return its output `{}`",
                                self.type_name, port.name
                            ))
                        })?;
                        out.map.insert(port.name.clone(), convert(port, &v)?);
                    }
                }
            }
            Ok(out)
        })
    }
}
