//! Values across the C ABI: inputs as the plugin reads them, and the outputs it hands back,
//! checked (declared port, kind, shape against layout and grid) before they become values.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

use specgraph_plugin_sdk::abi::*;

use crate::grid::SpectralGrid;
use crate::node::{EvalContext, PortSpec};
use crate::value::{ChannelLayout, Illuminant, Image, PortType, SampleSet, Value};

/// What the host records during one call into a plugin.
pub(super) struct CallState<'a> {
    pub(super) ctx: Option<&'a EvalContext>,
    pub(super) grid: SpectralGrid,
    pub(super) declared: &'a [PortSpec],
    pub(super) error: Mutex<Option<(String, u32, u32)>>,
    pub(super) text: Mutex<Option<String>>,
    pub(super) outputs: Mutex<BTreeMap<String, Value>>,
    /// Host-allocated buffers handed out by `alloc_output`, turned into values after the call.
    pub(super) allocated: Mutex<Vec<(OwnedSpec, Box<[f32]>)>>,
}

#[derive(Clone)]
pub(super) struct OwnedSpec {
    pub(super) port: String,
    pub(super) kind: u32,
    pub(super) dtype: u32,
    pub(super) shape: [usize; 3],
    pub(super) layout: String,
    pub(super) names: String,
    pub(super) attrs: String,
}

/// Largest tensor a plugin may hand over, in elements (4 GiB of f32).
pub(super) const MAX_ELEMENTS: usize = 1 << 30;

impl CallState<'_> {
    pub(super) fn fail(&self, msg: String) {
        if let Ok(mut e) = self.error.lock() {
            if e.is_none() {
                *e = Some((msg, 0, 0));
            }
        }
    }

    /// Copy a spec out of the plugin's memory, checking what can be checked without the data.
    ///
    /// # Safety
    /// `spec` must be the plugin's valid SgOutputSpec for the duration of the callback.
    pub(super) unsafe fn read_spec(
        &self,
        spec: *const SgOutputSpec,
    ) -> Result<(OwnedSpec, usize), String> {
        if spec.is_null() {
            return Err("null output spec".into());
        }
        let s = &*spec;
        let str_of = |x: &SgStr| {
            x.as_str()
                .map(str::to_string)
                .map_err(|_| "output spec strings are not UTF-8".to_string())
        };
        let o = OwnedSpec {
            port: str_of(&s.port)?,
            kind: s.kind,
            dtype: s.dtype,
            shape: s.shape,
            layout: str_of(&s.layout_json)?,
            names: str_of(&s.names_json)?,
            attrs: str_of(&s.attrs_json)?,
        };
        let declared = self
            .declared
            .iter()
            .find(|p| p.name == o.port)
            .ok_or_else(|| format!("returned output `{}`, which it does not declare", o.port))?;
        let kind_ok = matches!(
            (declared.ty, o.kind, o.dtype),
            (
                PortType::Image | PortType::ImageOrSamples,
                KIND_IMAGE,
                DTYPE_F32
            ) | (
                PortType::Samples | PortType::ImageOrSamples,
                KIND_SAMPLES,
                DTYPE_F64
            ) | (PortType::Illuminant, KIND_ILLUMINANT, DTYPE_F64)
        );
        if !kind_ok {
            return Err(format!(
                "output `{}` is declared {} but was returned as kind {} / dtype {}",
                o.port, declared.ty, o.kind, o.dtype
            ));
        }
        let len = o.shape[0]
            .checked_mul(o.shape[1])
            .and_then(|x| x.checked_mul(o.shape[2]))
            .filter(|&n| n <= MAX_ELEMENTS)
            .ok_or_else(|| format!("output `{}` has an absurd shape {:?}", o.port, o.shape))?;
        Ok((o, len))
    }

    /// Build and shape-check a value from an output spec and its data.
    pub(super) fn to_value(
        &self,
        o: &OwnedSpec,
        f32s: Option<Vec<f32>>,
        f64s: Option<Vec<f64>>,
    ) -> Result<Value, String> {
        let layout: ChannelLayout = serde_json::from_str(&o.layout)
            .map_err(|e| format!("output `{}`: bad channel layout: {e}", o.port))?;
        let names: Vec<String> =
            serde_json::from_str(if o.names.is_empty() { "[]" } else { &o.names })
                .map_err(|e| format!("output `{}`: bad names: {e}", o.port))?;
        let attrs: BTreeMap<String, String> =
            serde_json::from_str(if o.attrs.is_empty() { "{}" } else { &o.attrs })
                .map_err(|e| format!("output `{}`: bad attrs: {e}", o.port))?;
        let [a, b, c] = o.shape;
        let wrong = |what: String| format!("output `{}` has the wrong shape: {what}", o.port);
        match o.kind {
            KIND_IMAGE => {
                if c != layout.channels() {
                    return Err(wrong(format!(
                        "{c} channels per pixel, but its layout ({}) has {}",
                        layout.describe(),
                        layout.channels()
                    )));
                }
                let mut img = Image::new(b, a, layout, f32s.unwrap_or_default());
                img.attrs = attrs;
                Ok(Value::Image(img))
            }
            KIND_SAMPLES => {
                if b != layout.channels() || c != 1 || names.len() != a {
                    return Err(wrong(format!(
                        "{a}×{b}×{c} for {} names and a {}-channel layout",
                        names.len(),
                        layout.channels()
                    )));
                }
                let mut s = SampleSet::new(layout, names, f64s.unwrap_or_default());
                s.attrs = attrs;
                Ok(Value::Samples(s))
            }
            KIND_ILLUMINANT => {
                if a != 1 || c != 1 || b != self.grid.len() {
                    return Err(wrong(format!(
                        "{a}×{b}×{c}, expected 1×{}×1 on the run's grid",
                        self.grid.len()
                    )));
                }
                Ok(Value::Illuminant(Illuminant {
                    name: names.into_iter().next().unwrap_or_default(),
                    grid: self.grid,
                    values: f64s.unwrap_or_default(),
                }))
            }
            k => Err(format!("output `{}`: unknown kind {k}", o.port)),
        }
    }

    pub(super) fn put(&self, port: &str, v: Value) -> Result<(), String> {
        let mut outs = self.outputs.lock().map_err(|_| "poisoned".to_string())?;
        if outs.contains_key(port) {
            return Err(format!("returned output `{port}` twice"));
        }
        outs.insert(port.to_string(), v);
        Ok(())
    }
}

/// Host-side views of one input, kept alive for the call.
pub(super) struct InputBuf {
    pub(super) port: String,
    pub(super) kind: u32,
    pub(super) dtype: u32,
    pub(super) shape: [usize; 3],
    pub(super) f32s: Option<Arc<Vec<f32>>>,
    pub(super) f64s: Option<Vec<f64>>,
    pub(super) layout: String,
    pub(super) names: String,
    pub(super) attrs: String,
}

pub(super) fn input_buf(port: &str, v: &Value) -> Result<InputBuf, String> {
    let json = |l: &ChannelLayout| serde_json::to_string(l).unwrap_or_else(|_| "null".into());
    Ok(match v {
        Value::Image(img) => {
            let img = img.materialize();
            InputBuf {
                port: port.into(),
                kind: KIND_IMAGE,
                dtype: DTYPE_F32,
                shape: [img.height, img.width, img.stored_channels()],
                layout: json(&img.layout),
                names: "[]".into(),
                attrs: serde_json::to_string(&img.attrs).unwrap_or_else(|_| "{}".into()),
                f32s: Some(img.data.clone()),
                f64s: None,
            }
        }
        Value::Samples(s) => InputBuf {
            port: port.into(),
            kind: KIND_SAMPLES,
            dtype: DTYPE_F64,
            shape: [s.len(), s.channels(), 1],
            layout: json(&s.layout),
            names: serde_json::to_string(&s.names).unwrap_or_else(|_| "[]".into()),
            attrs: serde_json::to_string(&s.attrs).unwrap_or_else(|_| "{}".into()),
            f32s: None,
            f64s: Some(s.data.clone()),
        },
        Value::Illuminant(i) => InputBuf {
            port: port.into(),
            kind: KIND_ILLUMINANT,
            dtype: DTYPE_F64,
            shape: [1, i.values.len(), 1],
            layout: json(&ChannelLayout::Spectral(i.grid)),
            names: serde_json::to_string(&[&i.name]).unwrap_or_else(|_| "[]".into()),
            attrs: "{}".into(),
            f32s: None,
            f64s: Some(i.values.clone()),
        },
        other => {
            return Err(format!(
                "input `{port}`: {} values cannot be passed to plugins",
                other.port_type()
            ))
        }
    })
}
