//! `relight`: Step B on an EXR under a new illuminant.

use std::path::PathBuf;

use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use specgraph_core::Value;
use specgraph_nodes::display::relight::{relight_image, RelightOptions};

use crate::convert::{owned, py_to_value};

/// Step B on a relightable image (see `specgraph.relight`).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (source, illuminant, display, transfer, observer, gamut, adaptation, y_white, encoding, reconstruction, base_dir))]
pub(super) fn _relight<'py>(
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

pub(super) fn parse_ident<T: serde::de::DeserializeOwned>(
    what: &str,
    v: &str,
    allowed: &str,
) -> PyResult<T> {
    ron::from_str::<T>(v.trim())
        .map_err(|_| PyValueError::new_err(format!("unknown {what} `{v}` (one of {allowed})")))
}
