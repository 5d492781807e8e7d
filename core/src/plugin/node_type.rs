//! A plugin's nodes as [`NodeType`]s, and their instances evaluating across the ABI.

use std::collections::BTreeMap;
use std::ffi::c_void;
use std::sync::{Arc, Mutex};

use specgraph_plugin_sdk::abi::*;

use crate::grid::SpectralGrid;
use crate::node::{
    EvalContext, Inputs, NodeDescriptor, NodeError, NodeInstance, NodeType, Outputs, ParamError,
    PortSpec,
};

use super::host::host_table;
use super::library::PluginLib;
use super::marshal::{input_buf, CallState, InputBuf};

pub(super) struct PluginNodeType {
    pub(super) lib: Arc<PluginLib>,
    pub(super) index: usize,
    pub(super) descriptor: NodeDescriptor,
}

impl PluginNodeType {
    pub(super) fn context(&self) -> String {
        format!(
            "plugin {} ({} {}), node `{}`",
            self.lib.path.display(),
            self.lib.name,
            self.lib.version,
            self.descriptor.type_name
        )
    }
}

impl NodeType for PluginNodeType {
    fn descriptor(&self) -> &NodeDescriptor {
        &self.descriptor
    }

    fn configure(&self, params: Option<&str>) -> Result<Arc<dyn NodeInstance>, ParamError> {
        let text = params.unwrap_or("");
        let st = CallState {
            ctx: None,
            grid: SpectralGrid::DEFAULT,
            declared: &self.descriptor.outputs,
            error: Mutex::new(None),
            text: Mutex::new(None),
            outputs: Mutex::new(BTreeMap::new()),
            allocated: Mutex::new(Vec::new()),
        };
        let host = host_table(&st);
        let status = (self.lib.descriptor.configure)(self.index, SgStr::new(text), &host);
        let err = st.error.lock().ok().and_then(|mut e| e.take());
        if status != STATUS_OK {
            let (msg, line, col) = err.unwrap_or(("configure failed".into(), 0, 0));
            return Err(ParamError {
                message: format!("{}: {msg}", self.context()),
                line: line as usize,
                col: col as usize,
                help: None,
            });
        }
        let canonical = st
            .text
            .lock()
            .ok()
            .and_then(|mut t| t.take())
            .unwrap_or_else(|| text.to_string());
        Ok(Arc::new(PluginInstance {
            lib: self.lib.clone(),
            index: self.index,
            context: self.context(),
            outputs: self.descriptor.outputs.clone(),
            params: canonical,
        }))
    }
}

pub(super) struct PluginInstance {
    pub(super) lib: Arc<PluginLib>,
    pub(super) index: usize,
    pub(super) context: String,
    pub(super) outputs: Vec<PortSpec>,
    pub(super) params: String,
}

impl NodeInstance for PluginInstance {
    fn canonical_params(&self) -> String {
        self.params.clone()
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let fail = |m: String| NodeError::Invalid(format!("{}: {m}", self.context));
        let bufs: Vec<InputBuf> = inputs
            .iter()
            .map(|(p, v)| input_buf(p, v))
            .collect::<Result<_, _>>()
            .map_err(fail)?;
        let sg_inputs: Vec<SgInput> = bufs
            .iter()
            .map(|b| SgInput {
                port: SgStr::new(&b.port),
                value: SgValue {
                    kind: b.kind,
                    dtype: b.dtype,
                    shape: b.shape,
                    data: match (&b.f32s, &b.f64s) {
                        (Some(v), _) => v.as_ptr() as *const c_void,
                        (_, Some(v)) => v.as_ptr() as *const c_void,
                        _ => std::ptr::null(),
                    },
                    layout_json: SgStr::new(&b.layout),
                    names_json: SgStr::new(&b.names),
                    attrs_json: SgStr::new(&b.attrs),
                },
            })
            .collect();
        let call = SgCall {
            params: SgStr::new(&self.params),
            grid: [ctx.grid.start, ctx.grid.end, ctx.grid.step],
            inputs: sg_inputs.as_ptr(),
            n_inputs: sg_inputs.len(),
        };
        let st = CallState {
            ctx: Some(ctx),
            grid: ctx.grid,
            declared: &self.outputs,
            error: Mutex::new(None),
            text: Mutex::new(None),
            outputs: Mutex::new(BTreeMap::new()),
            allocated: Mutex::new(Vec::new()),
        };
        let host = host_table(&st);
        let status = (self.lib.descriptor.evaluate)(self.index, &call, &host);
        let err = st.error.lock().ok().and_then(|mut e| e.take());
        match status {
            STATUS_OK if err.is_none() => {}
            STATUS_CANCELLED => return Err(NodeError::Cancelled),
            STATUS_PANIC => {
                let (m, _, _) = err.unwrap_or(("panicked".into(), 0, 0));
                return Err(fail(m));
            }
            _ => {
                let (m, _, _) = err.unwrap_or(("failed without a message".into(), 0, 0));
                return Err(fail(m));
            }
        }
        let allocated =
            std::mem::take(&mut *st.allocated.lock().map_err(|_| fail("poisoned".into()))?);
        for (spec, buf) in allocated {
            let v = st
                .to_value(&spec, Some(buf.into_vec()), None)
                .map_err(fail)?;
            st.put(&spec.port, v).map_err(fail)?;
        }
        let mut produced =
            std::mem::take(&mut *st.outputs.lock().map_err(|_| fail("poisoned".into()))?);
        let mut out = Outputs::default();
        for p in &self.outputs {
            match produced.remove(&p.name) {
                Some(v) => out.map.insert(p.name.clone(), v),
                None => return Err(fail(format!("did not return its output `{}`", p.name))),
            };
        }
        Ok(out)
    }
}
