//! Engine values ↔ Python objects.
//!
//! **Out (engine → Python), zero copy.** An image's pixels, a sample set's rows, a spectrum, a
//! sensitivity or a matrix become a numpy array *viewing the engine's buffer*: the array's base
//! is an [`Owner`] holding the engine's `Arc<Value>`, so the buffer lives as long as any array
//! (or slice of one) does, and the array is read-only because the same buffer sits in the
//! engine's cache (writing to it would change what later runs read as cached). Two cases need
//! new pixels and say so in the docs: an image with a *pending* linear map is materialised
//! once (design.md §3.3), and a deferred display image is encoded to its display codes
//! (uint8 for `U8`, as the PNG writer does).
//!
//! The array is then handed to `specgraph._types._from_engine` with a `meta` dict (layout as
//! JSON, channel names, wavelengths, names, attrs), which wraps it as the Python subclass
//! (`Image`, `Samples`, `Spectrum`, …) with a view, not a copy.
//!
//! **In (Python → engine).** The engine owns its buffers (`Arc<Vec<f32>>` shared between
//! nodes and kept in the content-addressed cache), and a numpy array is mutable by its owner,
//! so a value going in is copied once into an engine buffer: a C-contiguous array of the
//! engine's dtype with one `memcpy`, anything else after `numpy.ascontiguousarray`.

use std::collections::BTreeMap;
use std::sync::Arc;

use numpy::ndarray::{ArrayViewD, IxDyn};
use numpy::{Element, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use specgraph_core::{
    Cell, ChannelLayout, Illuminant, Image, LinearMap, PortType, SampleSet, Sensitivity,
    SpectralGrid, Table, Value,
};
use specgraph_spectra::display::deferred::Encoding;
use specgraph_spectra::display::deferred::{self, DisplayEncoding};

/// Keeps an engine value alive for the numpy arrays that view it.
#[pyclass(frozen, module = "specgraph._specgraph")]
pub struct Owner {
    /// Held, never read: the arrays' memory is inside it.
    #[allow(dead_code)]
    value: Arc<Value>,
}

/// Where the numbers of a value live in memory (the first element), for the zero-copy test.
pub fn buffer_address(value: &Value) -> Option<usize> {
    Some(match value {
        Value::Image(i) => i.data.as_ptr() as usize,
        Value::Samples(s) => s.data.as_ptr() as usize,
        Value::Illuminant(i) => i.values.as_ptr() as usize,
        Value::Sensitivity(s) => s.data.as_ptr() as usize,
        Value::LinearMap(m) => m.data.as_ptr() as usize,
        _ => return None,
    })
}

/// A read-only numpy view of `data` (which must live inside `owner`'s value).
fn view<'py, T: Element>(
    owner: &Bound<'py, Owner>,
    data: &[T],
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    let v = ArrayViewD::from_shape(IxDyn(shape), data)
        .map_err(|e| PyValueError::new_err(format!("buffer does not fit its shape: {e}")))?;
    // SAFETY: `data` is inside the `Arc<Value>` that `owner` holds and never mutates; the
    // array's base is `owner`, so the buffer outlives the array.
    let arr = unsafe { PyArrayDyn::<T>::borrow_from_array(&v, owner.clone().into_any()) };
    arr.readwrite().make_nonwriteable();
    Ok(arr.into_any())
}

fn layout_json(l: &ChannelLayout) -> PyResult<String> {
    serde_json::to_string(l).map_err(|e| PyValueError::new_err(e.to_string()))
}

fn wavelengths(l: &ChannelLayout) -> Option<Vec<f64>> {
    match l {
        ChannelLayout::Spectral(g) => Some(g.wavelengths()),
        ChannelLayout::Bands(b) => Some(b.centres_nm.clone()),
        _ => None,
    }
}

/// `meta` entries describing a layout: `layout` (JSON), `channels`, `wavelengths`.
fn put_layout(meta: &Bound<'_, PyDict>, key: &str, l: &ChannelLayout) -> PyResult<()> {
    meta.set_item(key, layout_json(l)?)?;
    let prefix = key.strip_suffix("layout").unwrap_or("");
    meta.set_item(format!("{prefix}channels"), l.channel_names())?;
    meta.set_item(format!("{prefix}wavelengths"), wavelengths(l))?;
    Ok(())
}

fn wrap<'py>(
    py: Python<'py>,
    kind: &str,
    data: Bound<'py, PyAny>,
    meta: Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyAny>> {
    py.import("specgraph._types")?
        .getattr("_from_engine")?
        .call1((kind, data, meta))
}

/// An engine value as a Python object (see the module doc).
pub fn value_to_py<'py>(py: Python<'py>, value: &Arc<Value>) -> PyResult<Bound<'py, PyAny>> {
    let meta = PyDict::new(py);
    match value.as_ref() {
        Value::Image(img) if img.attrs.contains_key(deferred::ATTR) => display_codes(py, img),
        Value::Image(img) if img.pending.is_some() => {
            let owned = Arc::new(Value::Image(img.materialize()));
            value_to_py(py, &owned)
        }
        Value::Image(img) => {
            let owner = Bound::new(
                py,
                Owner {
                    value: value.clone(),
                },
            )?;
            let arr = view(
                &owner,
                img.data.as_slice(),
                &[img.height, img.width, img.stored_channels()],
            )?;
            put_layout(&meta, "layout", &img.layout)?;
            meta.set_item("attrs", img.attrs.clone())?;
            wrap(py, "image", arr, meta)
        }
        Value::Samples(s) => {
            let owner = Bound::new(
                py,
                Owner {
                    value: value.clone(),
                },
            )?;
            let arr = view(&owner, s.data.as_slice(), &[s.len(), s.channels()])?;
            put_layout(&meta, "layout", &s.layout)?;
            meta.set_item("names", s.names.clone())?;
            meta.set_item("attrs", s.attrs.clone())?;
            wrap(py, "samples", arr, meta)
        }
        Value::Illuminant(i) => {
            let owner = Bound::new(
                py,
                Owner {
                    value: value.clone(),
                },
            )?;
            let arr = view(&owner, i.values.as_slice(), &[i.values.len()])?;
            put_layout(&meta, "layout", &ChannelLayout::Spectral(i.grid))?;
            meta.set_item("name", i.name.clone())?;
            wrap(py, "spectrum", arr, meta)
        }
        Value::Sensitivity(s) => {
            let owner = Bound::new(
                py,
                Owner {
                    value: value.clone(),
                },
            )?;
            let arr = view(&owner, s.data.as_slice(), &[s.channels(), s.grid.len()])?;
            put_layout(&meta, "layout", &s.output)?;
            meta.set_item("grid_wavelengths", s.grid.wavelengths())?;
            wrap(py, "sensitivity", arr, meta)
        }
        Value::LinearMap(m) => {
            let owner = Bound::new(
                py,
                Owner {
                    value: value.clone(),
                },
            )?;
            let arr = view(&owner, m.data.as_slice(), &[m.rows(), m.cols()])?;
            put_layout(&meta, "input_layout", &m.input)?;
            put_layout(&meta, "output_layout", &m.output)?;
            wrap(py, "matrix", arr, meta)
        }
        Value::Table(t) => table_to_py(py, t),
        Value::Exposures(stack) => {
            let owner = Bound::new(
                py,
                Owner {
                    value: value.clone(),
                },
            )?;
            let list = PyList::empty(py);
            for e in &stack.exposures {
                let d = PyDict::new(py);
                d.set_item("path", e.path.clone())?;
                d.set_item("time", e.time)?;
                d.set_item("bit_depth", e.bit_depth)?;
                d.set_item(
                    "codes",
                    view(&owner, e.data.as_slice(), &[e.height, e.width, e.channels])?,
                )?;
                list.append(d)?;
            }
            meta.set_item("camera", stack.camera.clone())?;
            wrap(py, "exposures", list.into_any(), meta)
        }
        Value::Files(files) => {
            let list = PyList::empty(py);
            for f in files {
                let d = PyDict::new(py);
                d.set_item("path", f.path.clone())?;
                d.set_item("bytes", f.bytes)?;
                d.set_item("blake3", specgraph_core::cache::Hash(f.hash).hex())?;
                list.append(d)?;
            }
            Ok(list.into_any())
        }
    }
}

/// A deferred display image as its display values: what the PNG writer would store.
fn display_codes<'py>(py: Python<'py>, img: &Image) -> PyResult<Bound<'py, PyAny>> {
    let err = |e: deferred::DeferredError| PyValueError::new_err(e.to_string());
    let enc = DisplayEncoding::of(img)
        .map_err(err)?
        .ok_or_else(|| PyValueError::new_err("no display encoding"))?;
    let shape = [img.height, img.width, 3];
    let arr = match enc.encoding {
        Encoding::U8 => owned(py, deferred::encode_u8(img, &enc).map_err(err)?.0, &shape)?,
        Encoding::U16 => owned(py, deferred::encode_u16(img, &enc).map_err(err)?.0, &shape)?,
        Encoding::F32 | Encoding::Linear => {
            owned(py, deferred::encode_f32(img, &enc).map_err(err)?, &shape)?
        }
    };
    let meta = PyDict::new(py);
    let layout = ChannelLayout::DisplayRgb {
        space: enc.profile.clone(),
        encoded: enc.encoding != Encoding::Linear,
    };
    put_layout(&meta, "layout", &layout)?;
    let mut attrs = img.attrs.clone();
    attrs.remove(deferred::ATTR);
    meta.set_item("attrs", attrs)?;
    wrap(py, "image", arr, meta)
}

/// A Vec handed to numpy without a copy (numpy owns it from then on), reshaped.
pub fn owned<'py, T: Element>(
    py: Python<'py>,
    v: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    let flat = numpy::PyArray1::from_vec(py, v);
    Ok(flat.reshape(shape.to_vec())?.into_any())
}

fn table_to_py<'py>(py: Python<'py>, t: &Table) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import("numpy")?;
    let out = PyDict::new(py);
    for (c, name) in t.columns.iter().enumerate() {
        let cells: Vec<Option<&Cell>> = t.rows.iter().map(|r| r.get(c)).collect();
        if cells.iter().all(|x| matches!(x, Some(Cell::Num(_)))) {
            let v: Vec<f64> = cells
                .iter()
                .map(|x| match x {
                    Some(Cell::Num(n)) => *n,
                    _ => f64::NAN,
                })
                .collect();
            out.set_item(name, numpy::PyArray1::from_vec(py, v))?;
        } else if cells.iter().all(|x| matches!(x, Some(Cell::Bool(_)))) {
            let v: Vec<bool> = cells
                .iter()
                .map(|x| matches!(x, Some(Cell::Bool(true))))
                .collect();
            out.set_item(name, np.call_method1("array", (v,))?)?;
        } else {
            let list = PyList::empty(py);
            for x in cells {
                match x {
                    Some(Cell::Num(n)) => list.append(*n)?,
                    Some(Cell::Text(s)) => list.append(s)?,
                    Some(Cell::Bool(b)) => list.append(*b)?,
                    None => list.append(py.None())?,
                }
            }
            out.set_item(name, list)?;
        }
    }
    Ok(out.into_any())
}

// ---- Python → engine ----

/// The numbers of a numpy-compatible object as a contiguous Vec of `T` (one copy), and its
/// shape.
fn numbers<T: Element + Copy>(
    obj: &Bound<'_, PyAny>,
    dtype: &str,
) -> PyResult<(Vec<T>, Vec<usize>)> {
    let np = obj.py().import("numpy")?;
    let arr = np.call_method1("ascontiguousarray", (obj, dtype))?;
    let arr = arr
        .cast::<PyArrayDyn<T>>()
        .map_err(|_| PyTypeError::new_err(format!("expected an array convertible to {dtype}")))?;
    let ro = arr.readonly();
    let shape = ro.shape().to_vec();
    let v = ro
        .as_slice()
        .map_err(|e| PyValueError::new_err(e.to_string()))?
        .to_vec();
    Ok((v, shape))
}

fn meta_of<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Option<(String, Bound<'py, PyDict>)>> {
    if !obj.hasattr("_sg_kind")? {
        return Ok(None);
    }
    let kind = obj.getattr("_sg_kind")?;
    if kind.is_none() {
        return Ok(None);
    }
    let kind: String = kind.extract()?;
    let meta = obj
        .getattr("_sg_meta")?
        .cast_into::<PyDict>()
        .map_err(|_| PyTypeError::new_err("_sg_meta is not a dict"))?;
    Ok(Some((kind, meta)))
}

/// `meta[key]` unless missing or None.
fn item<'py>(meta: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
    Ok(meta.get_item(key)?.filter(|v| !v.is_none()))
}

fn get_string(meta: &Bound<'_, PyDict>, key: &str) -> PyResult<Option<String>> {
    Ok(match item(meta, key)? {
        Some(v) => Some(v.extract::<String>()?),
        None => None,
    })
}

fn get_strings(meta: &Bound<'_, PyDict>, key: &str) -> PyResult<Vec<String>> {
    Ok(match item(meta, key)? {
        Some(v) => v.extract::<Vec<String>>()?,
        None => Vec::new(),
    })
}

fn get_attrs(meta: &Bound<'_, PyDict>) -> PyResult<BTreeMap<String, String>> {
    Ok(match item(meta, "attrs")? {
        Some(v) => v.extract::<BTreeMap<String, String>>()?,
        None => BTreeMap::new(),
    })
}

fn layout_from(meta: &Bound<'_, PyDict>, key: &str) -> PyResult<Option<ChannelLayout>> {
    match get_string(meta, key)? {
        Some(j) => serde_json::from_str(&j)
            .map(Some)
            .map_err(|e| PyValueError::new_err(format!("bad channel layout {j}: {e}"))),
        None => Ok(None),
    }
}

fn default_layout(channels: usize) -> ChannelLayout {
    if channels == 1 {
        ChannelLayout::Mask
    } else {
        ChannelLayout::Named((0..channels).map(|i| format!("c{i}")).collect())
    }
}

fn check_channels(what: &str, layout: &ChannelLayout, found: usize) -> PyResult<()> {
    if layout.channels() != found {
        return Err(PyValueError::new_err(format!(
            "{what} has {found} channels but its layout ({}) has {}; build it with \
             specgraph.Image(array, channels=[...]) or wavelengths=[...]",
            layout.describe(),
            layout.channels()
        )));
    }
    Ok(())
}

/// A Python object as an engine value. `hint` is the port type it is for (a plain 3-D array
/// is an image, a dict a table); specgraph's own array types carry their kind.
pub fn py_to_value(obj: &Bound<'_, PyAny>, hint: Option<PortType>) -> PyResult<Value> {
    let meta = meta_of(obj)?;
    let kind = match &meta {
        Some((k, _)) => k.clone(),
        None if obj.is_instance_of::<PyDict>() => "table".into(),
        None => match hint {
            Some(PortType::Image | PortType::ImageOrSamples | PortType::Any) | None => {
                "image".into()
            }
            Some(other) => {
                return Err(PyTypeError::new_err(format!(
                    "a plain array cannot be a {other}: wrap it, e.g. specgraph.Samples(array, \
                     names, wavelengths=...) or specgraph.Spectrum(values, wavelengths)"
                )))
            }
        },
    };
    let empty = PyDict::new(obj.py());
    let meta = meta.map(|(_, m)| m).unwrap_or(empty);
    match kind.as_str() {
        "image" => {
            let (data, shape) = numbers::<f32>(obj, "float32")?;
            let (h, w, c) = match shape.as_slice() {
                [h, w, c] => (*h, *w, *c),
                [h, w] => (*h, *w, 1),
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "an image is an H×W×C array, got shape {shape:?}"
                    )))
                }
            };
            let layout = layout_from(&meta, "layout")?.unwrap_or_else(|| default_layout(c));
            check_channels("the image", &layout, c)?;
            let mut img = Image::new(w, h, layout, data);
            img.attrs = get_attrs(&meta)?;
            Ok(Value::Image(img))
        }
        "samples" => {
            let (data, shape) = numbers::<f64>(obj, "float64")?;
            let [n, c] = shape.as_slice() else {
                return Err(PyValueError::new_err(format!(
                    "a sample set is an N×C array, got shape {shape:?}"
                )));
            };
            let names = get_strings(&meta, "names")?;
            if names.len() != *n {
                return Err(PyValueError::new_err(format!(
                    "a sample set of {n} rows needs {n} names, got {}",
                    names.len()
                )));
            }
            let layout = layout_from(&meta, "layout")?.unwrap_or_else(|| default_layout(*c));
            check_channels("the sample set", &layout, *c)?;
            let mut s = SampleSet::new(layout, names, data);
            s.attrs = get_attrs(&meta)?;
            Ok(Value::Samples(s))
        }
        "spectrum" => {
            let (values, shape) = numbers::<f64>(obj, "float64")?;
            let grid = match layout_from(&meta, "layout")? {
                Some(ChannelLayout::Spectral(g)) => g,
                _ => return Err(PyValueError::new_err("a spectrum needs its wavelengths")),
            };
            if shape.len() != 1 || values.len() != grid.len() {
                return Err(PyValueError::new_err(format!(
                    "a spectrum on {grid} has {} values, got shape {shape:?}",
                    grid.len()
                )));
            }
            Ok(Value::Illuminant(Illuminant {
                name: get_string(&meta, "name")?.unwrap_or_default(),
                grid,
                values,
            }))
        }
        "sensitivity" => {
            let (data, shape) = numbers::<f64>(obj, "float64")?;
            let output = layout_from(&meta, "layout")?
                .ok_or_else(|| PyValueError::new_err("a sensitivity needs its layout"))?;
            let wl: Vec<f64> = match item(&meta, "grid_wavelengths")? {
                Some(v) => v.extract()?,
                None => Vec::new(),
            };
            let grid = grid_of(&wl)?;
            if shape != [output.channels(), grid.len()] {
                return Err(PyValueError::new_err(format!(
                    "a sensitivity of {} channels on {grid} is {}×{}, got shape {shape:?}",
                    output.channels(),
                    output.channels(),
                    grid.len()
                )));
            }
            Ok(Value::Sensitivity(Sensitivity { output, grid, data }))
        }
        "matrix" => {
            let (data, shape) = numbers::<f64>(obj, "float64")?;
            let input = layout_from(&meta, "input_layout")?;
            let output = layout_from(&meta, "output_layout")?;
            let [r, c] = shape.as_slice() else {
                return Err(PyValueError::new_err(format!(
                    "a matrix is 2-D, got shape {shape:?}"
                )));
            };
            let input = input.unwrap_or_else(|| default_layout(*c));
            let output = output.unwrap_or_else(|| default_layout(*r));
            check_channels("the matrix input", &input, *c)?;
            check_channels("the matrix output", &output, *r)?;
            Ok(Value::LinearMap(LinearMap {
                input,
                output,
                data,
            }))
        }
        "table" => table_from_py(obj),
        other => Err(PyTypeError::new_err(format!(
            "a {other} cannot be fed to the engine"
        ))),
    }
}

/// The grid of a list of uniformly spaced wavelengths.
pub fn grid_of(wl: &[f64]) -> PyResult<SpectralGrid> {
    let bad = || {
        PyValueError::new_err(
            "wavelengths must be at least two, increasing and uniformly spaced (a specgraph grid)",
        )
    };
    let (&first, &last) = (wl.first().ok_or_else(bad)?, wl.last().ok_or_else(bad)?);
    if wl.len() < 2 {
        return Err(bad());
    }
    let step = (last - first) / (wl.len() - 1) as f64;
    if wl
        .iter()
        .enumerate()
        .any(|(i, w)| (w - (first + step * i as f64)).abs() > 1e-6 * step.abs().max(1.0))
    {
        return Err(bad());
    }
    SpectralGrid::new(first, last, step).map_err(|e| PyValueError::new_err(e.to_string()))
}

fn table_from_py(obj: &Bound<'_, PyAny>) -> PyResult<Value> {
    let d = obj.cast::<PyDict>()?;
    let mut columns = Vec::new();
    let mut cols: Vec<Vec<Cell>> = Vec::new();
    for (k, v) in d.iter() {
        columns.push(k.extract::<String>()?);
        let mut cells = Vec::new();
        for x in v.try_iter()? {
            let x = x?;
            cells.push(if let Ok(b) = x.extract::<bool>() {
                Cell::Bool(b)
            } else if let Ok(n) = x.extract::<f64>() {
                Cell::Num(n)
            } else {
                Cell::Text(x.str()?.to_string())
            });
        }
        cols.push(cells);
    }
    let n = cols.first().map_or(0, Vec::len);
    if cols.iter().any(|c| c.len() != n) {
        return Err(PyValueError::new_err(
            "a table's columns must all have the same length",
        ));
    }
    let rows = (0..n)
        .map(|i| cols.iter().map(|c| c[i].clone()).collect())
        .collect();
    Ok(Value::Table(Table { columns, rows }))
}
