//! `specgraph._specgraph`: the engine as a CPython extension module (PyO3, abi3 ≥ 3.9). The
//! Python package `specgraph` (python/specgraph/) wraps it with the public API and its types;
//! see python/README.md.
//!
//! - [`PyGraph`]: a graph file loaded with its `--set`-style overrides and fed values, and an
//!   engine whose in-memory cache outlives one run (a second run after `set` recomputes only
//!   what the change reaches).
//! - [`PyRunResult`]: the run's report and its values, handed out as zero-copy numpy views
//!   (`convert`).
//! - Python nodes (`pynode`), `relight`, `read_exr`/`write_exr`, the node catalogue.

mod convert;
mod params;
mod pynode;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use pyo3::exceptions::{PyKeyError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use specgraph_app::{CacheConfig, CachePolicy, CachePolicyError};
use specgraph_core::exec::{Engine, NodeReport, NodeStatus, RunObserver, RunOptions, RunReport};
use specgraph_core::graph::{self, Graph, LoadError, Override};
use specgraph_core::{NodeType, PortSpec, Registry, Value};
use specgraph_nodes::display::relight::{relight_image, RelightOptions};

use crate::convert::{buffer_address, owned, py_to_value, value_to_py};
use crate::params::{Kind, PValue, Schema};
use crate::pynode::{port_type, PyNodeType};

/// Python node types registered in this process, by type name (a later registration of the
/// same name replaces the earlier one: re-running a notebook cell redefines its node).
static PY_NODES: Mutex<BTreeMap<String, Arc<dyn NodeType>>> = Mutex::new(BTreeMap::new());

fn err_type<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("specgraph")?.getattr(name)
}

/// The registry a graph is loaded with: built-ins, plugins, then the Python nodes.
fn registry(plugins: &[PathBuf]) -> PyResult<Registry> {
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

/// `GraphError(message, problems)` from a loader error: the CLI's greppable header lines.
fn graph_error(py: Python<'_>, e: &LoadError) -> PyErr {
    match graph_error_value(py, e) {
        Ok(v) => PyErr::from_value(v),
        Err(err) => err,
    }
}

fn graph_error_value<'py>(py: Python<'py>, e: &LoadError) -> PyResult<Bound<'py, PyAny>> {
    let path = e.path.display().to_string();
    let problems = PyList::empty(py);
    let mut lines = Vec::new();
    for d in &e.diagnostics {
        lines.push(d.header(&path));
        if let Some(h) = &d.help {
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

/// Python value → `--set` RON text. A `str` is RON text already, exactly as after
/// `--set id.param=` (a bare word such as `A` is taken as a string, as on the command line).
fn to_ron(v: &Bound<'_, PyAny>, top: bool) -> PyResult<String> {
    if let Ok(s) = v.extract::<String>() {
        return Ok(if top {
            s
        } else {
            ron::ser::to_string(&s).map_err(|e| PyValueError::new_err(e.to_string()))?
        });
    }
    if let Ok(b) = v.extract::<bool>() {
        return Ok(b.to_string());
    }
    if v.is_instance_of::<pyo3::types::PyInt>() {
        return Ok(v.extract::<i64>()?.to_string());
    }
    if let Ok(f) = v.extract::<f64>() {
        return ron::ser::to_string(&f).map_err(|e| PyValueError::new_err(e.to_string()));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut parts = Vec::new();
        for (k, x) in d.iter() {
            parts.push(format!("{}: {}", to_ron(&k, false)?, to_ron(&x, false)?));
        }
        return Ok(format!("{{{}}}", parts.join(", ")));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<pyo3::types::PyTuple>() {
        let mut parts = Vec::new();
        for x in v.try_iter()? {
            parts.push(to_ron(&x?, false)?);
        }
        return Ok(format!("[{}]", parts.join(", ")));
    }
    Err(PyTypeError::new_err(format!(
        "cannot write a {} as a RON param value: pass RON text as a str",
        v.get_type().name()?
    )))
}

/// A bad cap is the caller's value (ValueError); a store that cannot be opened is the
/// machine's state (RuntimeError), as a disk cache that could not be opened was before. The
/// text is the CLI's.
fn policy_error(e: CachePolicyError) -> PyErr {
    match e {
        CachePolicyError::Size(_) => PyValueError::new_err(e.to_string()),
        _ => PyRuntimeError::new_err(e.to_string()),
    }
}

/// A loaded graph (see the module doc).
#[pyclass(module = "specgraph._specgraph", name = "Graph")]
struct PyGraph {
    path: PathBuf,
    plugins: Vec<PathBuf>,
    overrides: Vec<Override>,
    feeds: Vec<(String, Value)>,
    graph: Arc<Graph>,
    engine: Arc<Engine>,
    /// The cache policy the engine's stores were opened with (None: none yet). A run with
    /// another policy opens another engine; one with the same policy keeps the in-memory
    /// cache of the runs before it.
    policy: Option<CachePolicy>,
}

/// Load `path` with the overrides, then feed the values.
fn build_graph(
    py: Python<'_>,
    path: &Path,
    plugins: &[PathBuf],
    overrides: &[Override],
    feeds: &[(String, Value)],
) -> PyResult<Graph> {
    let reg = registry(plugins)?;
    let mut g = graph::load_file(path, &reg, overrides).map_err(|e| graph_error(py, &e))?;
    for (id, v) in feeds {
        g.feed(id, v.clone())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
    }
    Ok(g)
}

impl PyGraph {
    fn build(&self, py: Python<'_>) -> PyResult<Graph> {
        build_graph(py, &self.path, &self.plugins, &self.overrides, &self.feeds)
    }
}

struct Progress {
    callback: Option<Py<PyAny>>,
    total: Mutex<usize>,
    done: Mutex<usize>,
    error: Mutex<Option<PyErr>>,
}

impl RunObserver for Progress {
    fn started(&self, total: usize) {
        if let Ok(mut t) = self.total.lock() {
            *t = total;
        }
    }
    fn node_finished(&self, r: &NodeReport) {
        let Some(cb) = &self.callback else { return };
        let done = match self.done.lock() {
            Ok(mut d) => {
                *d += 1;
                *d
            }
            Err(_) => return,
        };
        let total = self.total.lock().map(|t| *t).unwrap_or(0);
        Python::attach(|py| {
            let call = || -> PyResult<()> {
                cb.bind(py).call1((report_dict(py, r)?, done, total))?;
                Ok(())
            };
            if let Err(e) = call() {
                if let Ok(mut slot) = self.error.lock() {
                    slot.get_or_insert(e);
                }
            }
        });
    }
}

fn report_dict<'py>(py: Python<'py>, n: &NodeReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("id", &n.id)?;
    d.set_item("type", &n.type_name)?;
    d.set_item("status", n.status.word())?;
    d.set_item("ms", n.ms)?;
    d.set_item("bytes", n.bytes)?;
    Ok(d)
}

#[pymethods]
impl PyGraph {
    #[new]
    #[pyo3(signature = (path, plugins = Vec::new()))]
    fn new(py: Python<'_>, path: PathBuf, plugins: Vec<PathBuf>) -> PyResult<Self> {
        let graph = Arc::new(build_graph(py, &path, &plugins, &[], &[])?);
        Ok(PyGraph {
            path,
            plugins,
            overrides: Vec::new(),
            feeds: Vec::new(),
            graph,
            engine: Arc::new(Engine::new(None)),
            policy: None,
        })
    }

    /// `set("id.param[.field]", value)`: a `--set` override; `set("id", value)`: feed a value.
    fn set(&mut self, py: Python<'_>, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let (saved_o, saved_f) = (self.overrides.clone(), self.feeds.clone());
        if key.contains('.') {
            let text = to_ron(value, true)?;
            let ov = Override::parse(&format!("{key}={text}")).map_err(PyValueError::new_err)?;
            self.overrides
                .retain(|o| !(o.node == ov.node && o.path == ov.path));
            self.overrides.push(ov);
        } else {
            let hint = self
                .graph
                .nodes
                .iter()
                .find(|n| n.id == key)
                .and_then(|n| n.node_type.descriptor().outputs.first().map(|o| o.ty));
            let v = py_to_value(value, hint)?;
            self.feeds.retain(|(id, _)| id != key);
            self.feeds.push((key.to_string(), v));
        }
        match self.build(py) {
            Ok(g) => {
                self.graph = Arc::new(g);
                Ok(())
            }
            Err(e) => {
                self.overrides = saved_o;
                self.feeds = saved_f;
                Err(e)
            }
        }
    }

    /// Drop every override and fed value.
    fn reset(&mut self, py: Python<'_>) -> PyResult<()> {
        self.overrides.clear();
        self.feeds.clear();
        self.graph = Arc::new(self.build(py)?);
        Ok(())
    }

    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// Node ids in file order.
    #[getter]
    fn node_ids(&self) -> Vec<String> {
        self.graph.nodes.iter().map(|n| n.id.clone()).collect()
    }

    /// (id, type) of every node, file order.
    #[getter]
    fn node_types(&self) -> Vec<(String, String)> {
        self.graph
            .nodes
            .iter()
            .map(|n| (n.id.clone(), n.type_name().to_string()))
            .collect()
    }

    #[pyo3(signature = (
        cache = None, threads = None, targets = Vec::new(), progress = None, checked = false,
        local_cache = None, cache_size = None, no_cache = false
    ))]
    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        py: Python<'_>,
        cache: Option<&Bound<'_, PyAny>>,
        threads: Option<usize>,
        targets: Vec<String>,
        progress: Option<Py<PyAny>>,
        checked: bool,
        local_cache: Option<PathBuf>,
        cache_size: Option<&Bound<'_, PyAny>>,
        no_cache: bool,
    ) -> PyResult<PyRunResult> {
        if threads == Some(0) {
            return Err(PyValueError::new_err("threads must be at least 1"));
        }
        // The CLI's options and defaults (specgraph_app::cache), plus two Python spellings
        // kept from before: cache=True is the default folder, cache=False no cache at all,
        // not even this graph's in-memory cache of earlier runs.
        let mut config = CacheConfig {
            no_cache,
            local_cache,
            cache_size: match cache_size {
                None => None,
                Some(s) if s.is_instance_of::<pyo3::types::PyInt>() => {
                    Some(s.extract::<u64>()?.to_string())
                }
                Some(s) => Some(s.extract::<String>().map_err(|_| {
                    PyTypeError::new_err("cache_size: a size as text (\"200M\") or bytes (an int)")
                })?),
            },
            cache: None,
        };
        let mut fresh = false;
        match cache {
            None => {}
            Some(c) if c.is_instance_of::<pyo3::types::PyBool>() => {
                fresh = !c.extract::<bool>()?;
            }
            Some(c) => {
                if no_cache {
                    // As clap refuses `--cache` with `--no-cache`.
                    return Err(PyValueError::new_err(
                        "cache= and no_cache=True conflict: give one of them",
                    ));
                }
                config.cache = Some(c.extract::<PathBuf>()?);
            }
        }
        let engine = if fresh {
            Arc::new(Engine::new(None))
        } else {
            let policy = config.policy(&self.path).map_err(policy_error)?;
            if self.policy.as_ref() != Some(&policy) {
                let layers = policy.open().map_err(policy_error)?;
                self.engine = Arc::new(Engine::with_layers(layers));
                self.policy = Some(policy);
            }
            self.engine.clone()
        };
        let opts = RunOptions {
            targets,
            threads,
            checked,
            ..RunOptions::default()
        };
        let observer = Progress {
            callback: progress,
            total: Mutex::new(0),
            done: Mutex::new(0),
            error: Mutex::new(None),
        };
        let graph = self.graph.clone();
        let report = py
            .detach(|| engine.run(&graph, &opts, &observer))
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        if let Some(e) = observer.error.lock().ok().and_then(|mut e| e.take()) {
            return Err(e);
        }
        Ok(PyRunResult {
            report: Arc::new(report),
            graph,
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "<specgraph.Graph {} ({} nodes)>",
            self.path.display(),
            self.graph.nodes.len()
        )
    }
}

/// A run's report and values.
#[pyclass(frozen, module = "specgraph._specgraph", name = "RunResult")]
struct PyRunResult {
    report: Arc<RunReport>,
    graph: Arc<Graph>,
}

impl PyRunResult {
    fn lookup(&self, key: &str) -> PyResult<&Arc<Value>> {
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
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let v = self.lookup(key)?;
        value_to_py(py, v)
    }

    /// The address of the engine's buffer behind `key` (images, samples, spectra, matrices).
    fn buffer_address(&self, key: &str) -> PyResult<Option<usize>> {
        Ok(buffer_address(self.lookup(key)?))
    }

    /// The `--stats-json` records.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for n in &self.report.nodes {
            l.append(report_dict(py, n)?)?;
        }
        Ok(l)
    }

    /// Exactly the CLI's `--stats-json` text.
    fn stats_json(&self) -> String {
        self.report.stats_json()
    }

    #[getter]
    fn total_ms(&self) -> f64 {
        self.report.total_ms
    }

    /// Failed and skipped nodes: {id: (type, status, message)}.
    fn failures(&self) -> Vec<(String, String, String, String)> {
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
    fn messages(&self) -> Vec<(String, String, String)> {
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
    fn keys(&self) -> Vec<String> {
        self.report.results.keys().cloned().collect()
    }
}

/// The node catalogue: every registered type with its ports and default params.
#[pyfunction]
#[pyo3(signature = (plugins = Vec::new()))]
fn nodes<'py>(py: Python<'py>, plugins: Vec<PathBuf>) -> PyResult<Bound<'py, PyList>> {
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

fn kind_of(v: &Bound<'_, PyAny>) -> PyResult<(Kind, PValue)> {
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

fn port_specs(d: &Bound<'_, PyDict>, input: bool) -> PyResult<Vec<PortSpec>> {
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

/// Register a Python node type (the work behind `@specgraph.node`).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn _register_node(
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

fn parse_ident<T: serde::de::DeserializeOwned>(what: &str, v: &str, allowed: &str) -> PyResult<T> {
    ron::from_str::<T>(v.trim())
        .map_err(|_| PyValueError::new_err(format!("unknown {what} `{v}` (one of {allowed})")))
}

/// Step B on a relightable image (see `specgraph.relight`).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (source, illuminant, display, transfer, observer, gamut, adaptation, y_white, encoding, reconstruction, base_dir))]
fn _relight<'py>(
    py: Python<'py>,
    source: &Bound<'py, PyAny>,
    illuminant: String,
    display: String,
    transfer: String,
    observer: String,
    gamut: String,
    adaptation: String,
    y_white: f64,
    encoding: String,
    reconstruction: Option<&Bound<'py, PyAny>>,
    base_dir: PathBuf,
) -> PyResult<(Bound<'py, PyAny>, Vec<String>, usize)> {
    let image = match source.extract::<PathBuf>() {
        Ok(path) => match specgraph_formats::exr::read(&path) {
            Ok(i) => i,
            Err(e) => return Err(PyValueError::new_err(e.to_string())),
        },
        Err(_) => match py_to_value(source, Some(specgraph_core::PortType::Image))? {
            Value::Image(i) => i,
            _ => {
                return Err(PyTypeError::new_err(
                    "relight takes an EXR path or an image",
                ))
            }
        },
    };
    let mut image = image;
    if let Some(r) = reconstruction {
        let Value::LinearMap(m) = py_to_value(r, Some(specgraph_core::PortType::LinearMap))? else {
            return Err(PyTypeError::new_err("reconstruction must be a matrix"));
        };
        image.attrs.insert(
            specgraph_nodes::io::write_image::RECONSTRUCTION_ATTR.to_string(),
            serde_json::to_string(&m).map_err(|e| PyValueError::new_err(e.to_string()))?,
        );
    }
    let opts = RelightOptions {
        illuminant,
        display,
        transfer,
        observer: parse_ident(
            "observer",
            &observer,
            "CIE1931_2, CIE1964_10, CIE2015_2, CIE2015_10",
        )?,
        gamut: parse_ident("gamut mode", &gamut, "Clip, PreserveHue")?,
        adaptation: parse_ident(
            "adaptation",
            &adaptation,
            "None, VonKries, Bradford, Cat02, Cat16",
        )?,
        y_white,
        ..Default::default()
    };
    use specgraph_spectra::display::deferred::{self, DisplayEncoding};
    let (deferred_img, warnings) = py
        .detach(|| relight_image(&image, &opts, &base_dir))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let enc = DisplayEncoding::of(&deferred_img)
        .map_err(|e| PyValueError::new_err(e.to_string()))?
        .ok_or_else(|| PyRuntimeError::new_err("display did not defer its encoding"))?;
    let shape = [deferred_img.height, deferred_img.width, 3];
    let err = |e: deferred::DeferredError| PyValueError::new_err(e.to_string());
    let (arr, oog) = match encoding.as_str() {
        "uint8" => {
            let (c, n) = py
                .detach(|| deferred::encode_u8(&deferred_img, &enc))
                .map_err(err)?;
            (owned(py, c, &shape)?, n)
        }
        "uint16" => {
            let (c, n) = py
                .detach(|| deferred::encode_u16(&deferred_img, &enc))
                .map_err(err)?;
            (owned(py, c, &shape)?, n)
        }
        "float32" => {
            let f = py
                .detach(|| deferred::encode_f32(&deferred_img, &enc))
                .map_err(err)?;
            // The float encoding does not count: report what the 8-bit encoding would.
            let (_, n) = py
                .detach(|| deferred::encode_u8(&deferred_img, &enc))
                .map_err(err)?;
            (owned(py, f, &shape)?, n)
        }
        other => {
            return Err(PyValueError::new_err(format!(
                "encoding `{other}`: one of uint8, uint16, float32"
            )))
        }
    };
    Ok((arr, warnings, oog))
}

/// Read an OpenEXR file (specgraph N-band or Fichet 2021 spectral, or any float EXR).
#[pyfunction]
fn read_exr<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let img = py
        .detach(|| specgraph_formats::exr::read(&path))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    value_to_py(py, &Arc::new(Value::Image(img)))
}

/// Write an image as OpenEXR (atomically). Returns the bytes written.
#[pyfunction]
#[pyo3(signature = (path, image, compression = "zip", kind = None))]
fn write_exr(
    py: Python<'_>,
    path: PathBuf,
    image: &Bound<'_, PyAny>,
    compression: &str,
    kind: Option<&str>,
) -> PyResult<u64> {
    use specgraph_formats::exr::{ExrCompression, SpectralKind};
    use specgraph_nodes::io::exr::write;
    let Value::Image(mut img) = py_to_value(image, Some(specgraph_core::PortType::Image))? else {
        return Err(PyTypeError::new_err("write_exr takes an image"));
    };
    let compression = match compression.to_ascii_lowercase().as_str() {
        "none" => ExrCompression::None,
        "zip" => ExrCompression::Zip,
        "piz" => ExrCompression::Piz,
        other => {
            return Err(PyValueError::new_err(format!(
                "compression `{other}`: one of none, zip, piz"
            )))
        }
    };
    match kind {
        None => {}
        Some("reflective") => {
            img.attrs
                .insert(SpectralKind::ATTR.into(), "reflective".into());
        }
        Some("emissive") => {
            img.attrs
                .insert(SpectralKind::ATTR.into(), "emissive".into());
        }
        Some(other) => {
            return Err(PyValueError::new_err(format!(
                "kind `{other}`: reflective or emissive"
            )))
        }
    }
    let rec = py
        .detach(|| write(&path, &img, compression))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(rec.bytes)
}

/// Measure handing a `w×h×c` engine image to numpy against a memcpy of it, in the same
/// process: returns (seconds per hand-over, seconds per memcpy), each the best of `reps`.
#[pyfunction]
fn _bench_handover(
    py: Python<'_>,
    w: usize,
    h: usize,
    c: usize,
    reps: usize,
) -> PyResult<(f64, f64)> {
    use std::time::Instant;
    let n = w * h * c;
    let data: Vec<f32> = (0..n).map(|i| (i % 977) as f32).collect();
    let value = Arc::new(Value::Image(specgraph_core::Image::new(
        w,
        h,
        specgraph_core::ChannelLayout::Named((0..c).map(|i| format!("c{i}")).collect()),
        data,
    )));
    let mut best_view = f64::INFINITY;
    for _ in 0..reps.max(1) {
        let t = Instant::now();
        let arr = value_to_py(py, &value)?;
        best_view = best_view.min(t.elapsed().as_secs_f64());
        drop(arr);
    }
    let Value::Image(img) = value.as_ref() else {
        return Err(PyRuntimeError::new_err("not an image"));
    };
    let mut dst = vec![0f32; n];
    let mut best_copy = f64::INFINITY;
    for _ in 0..reps.max(1) {
        let t = Instant::now();
        dst.copy_from_slice(&img.data);
        std::hint::black_box(&mut dst);
        best_copy = best_copy.min(t.elapsed().as_secs_f64());
    }
    Ok((best_view, best_copy))
}

#[pymodule]
fn _specgraph(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyGraph>()?;
    m.add_class::<PyRunResult>()?;
    m.add_class::<convert::Owner>()?;
    m.add_function(wrap_pyfunction!(nodes, m)?)?;
    m.add_function(wrap_pyfunction!(_register_node, m)?)?;
    m.add_function(wrap_pyfunction!(_relight, m)?)?;
    m.add_function(wrap_pyfunction!(read_exr, m)?)?;
    m.add_function(wrap_pyfunction!(write_exr, m)?)?;
    m.add_function(wrap_pyfunction!(_bench_handover, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
