//! `Graph`: a graph file loaded with its overrides and fed values, and an engine whose memory
//! cache outlives one run.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use specgraph_app::{CacheConfig, CachePolicy};
use specgraph_core::exec::{Engine, RunOptions};
use specgraph_core::graph::{self, Graph, Override};
use specgraph_core::Value;

use crate::convert::py_to_value;
use crate::errors::{graph_error, policy_error};
use crate::progress::Progress;
use crate::registry::registry;
use crate::result::PyRunResult;

/// A loaded graph (see the module doc).
#[pyclass(module = "specgraph._specgraph", name = "Graph")]
pub(super) struct PyGraph {
    pub(super) path: PathBuf,
    pub(super) plugins: Vec<PathBuf>,
    pub(super) overrides: Vec<Override>,
    pub(super) feeds: Vec<(String, Value)>,
    pub(super) graph: Arc<Graph>,
    pub(super) engine: Arc<Engine>,
    /// The cache policy the engine's stores were opened with (None: none yet). A run with
    /// another policy opens another engine; one with the same policy keeps the in-memory
    /// cache of the runs before it.
    pub(super) policy: Option<CachePolicy>,
}

/// Python value → `--set` RON text. A `str` is RON text already, exactly as after
/// `--set id.param=` (a bare word such as `A` is taken as a string, as on the command line).
pub(super) fn to_ron(v: &Bound<'_, PyAny>, top: bool) -> PyResult<String> {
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

/// Load `path` with the overrides, then feed the values.
pub(super) fn build_graph(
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
    pub(super) fn build(&self, py: Python<'_>) -> PyResult<Graph> {
        build_graph(py, &self.path, &self.plugins, &self.overrides, &self.feeds)
    }
}

#[pymethods]
impl PyGraph {
    #[new]
    #[pyo3(signature = (path, plugins = Vec::new()))]
    pub(super) fn new(py: Python<'_>, path: PathBuf, plugins: Vec<PathBuf>) -> PyResult<Self> {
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
    pub(super) fn set(
        &mut self,
        py: Python<'_>,
        key: &str,
        value: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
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
    pub(super) fn reset(&mut self, py: Python<'_>) -> PyResult<()> {
        self.overrides.clear();
        self.feeds.clear();
        self.graph = Arc::new(self.build(py)?);
        Ok(())
    }

    #[getter]
    pub(super) fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// Node ids in file order.
    #[getter]
    pub(super) fn node_ids(&self) -> Vec<String> {
        self.graph.nodes.iter().map(|n| n.id.clone()).collect()
    }

    /// (id, type) of every node, file order.
    #[getter]
    pub(super) fn node_types(&self) -> Vec<(String, String)> {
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
    pub(super) fn run(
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

    pub(super) fn __repr__(&self) -> String {
        format!(
            "<specgraph.Graph {} ({} nodes)>",
            self.path.display(),
            self.graph.nodes.len()
        )
    }
}
