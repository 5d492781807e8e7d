//! The benchmark's probe of the array hand-over between the engine and Python.

use std::sync::Arc;

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use specgraph_core::Value;

use crate::convert::value_to_py;

/// Measure handing a `w×h×c` engine image to numpy against a memcpy of it, in the same
/// process: returns (seconds per hand-over, seconds per memcpy), each the best of `reps`.
#[pyfunction]
pub(super) fn _bench_handover(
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
