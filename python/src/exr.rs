//! `read_exr` / `write_exr`.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use specgraph_core::Value;

use crate::convert::{py_to_value, value_to_py};

/// Read an OpenEXR file (specgraph N-band or Fichet 2021 spectral, or any float EXR).
#[pyfunction]
pub(super) fn read_exr<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let img = py
        .detach(|| specgraph_formats::exr::read(&path))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    value_to_py(py, &Arc::new(Value::Image(img)))
}

/// Write an image as OpenEXR (atomically). Returns the bytes written.
#[pyfunction]
#[pyo3(signature = (path, image, compression = "zip", kind = None))]
pub(super) fn write_exr(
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
