//! A run's progress, reported to a Python callback, and its report as a dict.

use std::sync::Mutex;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use specgraph_core::exec::{NodeReport, RunObserver};

pub(super) struct Progress {
    pub(super) callback: Option<Py<PyAny>>,
    pub(super) total: Mutex<usize>,
    pub(super) done: Mutex<usize>,
    pub(super) error: Mutex<Option<PyErr>>,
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

pub(super) fn report_dict<'py>(py: Python<'py>, n: &NodeReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("id", &n.id)?;
    d.set_item("type", &n.type_name)?;
    d.set_item("status", n.status.word())?;
    d.set_item("ms", n.ms)?;
    d.set_item("bytes", n.bytes)?;
    Ok(d)
}
