//! # specgraph plugin SDK
//!
//! Write a specgraph node in safe Rust, build it as a `cdylib`, and load it with
//! `specgraph run --plugin PATH` (or put it in a folder listed in `SPECGRAPH_PLUGIN_PATH`).
//! The boundary is the versioned C ABI of [`abi`]; this crate hides all of its `unsafe`:
//!
//! ```ignore
//! use serde::{Deserialize, Serialize};
//! use specgraph_plugin_sdk::*;
//!
//! #[derive(Default, Serialize, Deserialize)]
//! #[serde(default, deny_unknown_fields)]
//! struct Gain { gain: f32 }
//!
//! impl PluginNode for Gain {
//!     const TYPE: &'static str = "gain";
//!     const VERSION: u32 = 1;
//!     const DOC: &'static str = "Multiplies every channel by `gain`.";
//!     fn inputs() -> Vec<Port> { vec![Port::input("image", PortType::Image, "any image")] }
//!     fn outputs() -> Vec<Port> { vec![Port::output("out", PortType::Image, "scaled")] }
//!     fn evaluate(&self, _cx: &Context, inputs: &Inputs) -> Result<Outputs, String> {
//!         let img = inputs.image("image")?;
//!         let data = img.data.iter().map(|v| v * self.gain).collect();
//!         Ok(Outputs::new().image("out", img.width, img.height, img.layout.clone(), data))
//!     }
//! }
//!
//! declare_plugin!(name: "gain", version: "0.1.0", nodes: [Gain]);
//! ```
//!
//! Every export is wrapped in `catch_unwind`: a panicking node becomes an error the host reports
//! with the plugin's file and the node's name, never undefined behaviour.

pub mod abi;

use std::collections::BTreeMap;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

pub use serde_json::Value as Json;

/// The types a plugin port can carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum PortType {
    Samples,
    Illuminant,
    Image,
    /// Either an `Image` or a `Samples` set, told apart by the [`InputValue`] the node gets;
    /// what a per-channel Step B stage takes (ABI 1.1).
    ImageOrSamples,
}

/// A port declaration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Port {
    pub name: String,
    pub ty: PortType,
    pub required: bool,
    pub doc: String,
}

impl Port {
    pub fn input(name: &str, ty: PortType, doc: &str) -> Port {
        Port {
            name: name.into(),
            ty,
            required: true,
            doc: doc.into(),
        }
    }
    pub fn optional(name: &str, ty: PortType, doc: &str) -> Port {
        Port {
            required: false,
            ..Port::input(name, ty, doc)
        }
    }
    pub fn output(name: &str, ty: PortType, doc: &str) -> Port {
        Port::input(name, ty, doc)
    }
}

/// The run's wavelength grid (uniform, inclusive), in nm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    pub start: f64,
    pub end: f64,
    pub step: f64,
}

impl Grid {
    pub fn len(&self) -> usize {
        ((self.end - self.start) / self.step).round() as usize + 1
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn wavelength(&self, i: usize) -> f64 {
        self.start + i as f64 * self.step
    }
    /// The host's `ChannelLayout::Spectral` of this grid, as JSON.
    pub fn spectral_layout(&self) -> Json {
        serde_json::json!({"Spectral": {"start": self.start, "end": self.end, "step": self.step}})
    }
}

/// The host's `ChannelLayout::Named` with these channel names, as JSON.
pub fn named_layout(names: &[&str]) -> Json {
    serde_json::json!({ "Named": names })
}

/// An input image (interleaved `height × width × channels` f32), borrowed for the call.
pub struct ImageIn<'a> {
    pub width: usize,
    pub height: usize,
    pub channels: usize,
    pub data: &'a [f32],
    pub layout: Json,
    pub attrs: BTreeMap<String, String>,
}

/// An input sample set (`n × channels` f64).
pub struct SamplesIn<'a> {
    pub names: Vec<String>,
    pub channels: usize,
    pub data: &'a [f64],
    pub layout: Json,
}

/// An input illuminant on the run's grid.
pub struct IlluminantIn<'a> {
    pub name: String,
    pub values: &'a [f64],
}

pub enum InputValue<'a> {
    Image(ImageIn<'a>),
    Samples(SamplesIn<'a>),
    Illuminant(IlluminantIn<'a>),
}

/// A node's inputs, by port.
pub struct Inputs<'a> {
    values: Vec<(String, InputValue<'a>)>,
}

impl<'a> Inputs<'a> {
    pub fn get(&self, port: &str) -> Option<&InputValue<'a>> {
        self.values.iter().find(|(p, _)| p == port).map(|(_, v)| v)
    }
    pub fn image(&self, port: &str) -> Result<&ImageIn<'a>, String> {
        match self.get(port) {
            Some(InputValue::Image(i)) => Ok(i),
            Some(_) => Err(format!("input `{port}` is not an image")),
            None => Err(format!("input `{port}` is missing")),
        }
    }
    pub fn samples(&self, port: &str) -> Result<&SamplesIn<'a>, String> {
        match self.get(port) {
            Some(InputValue::Samples(s)) => Ok(s),
            Some(_) => Err(format!("input `{port}` is not a sample set")),
            None => Err(format!("input `{port}` is missing")),
        }
    }
    pub fn illuminant(&self, port: &str) -> Result<&IlluminantIn<'a>, String> {
        match self.get(port) {
            Some(InputValue::Illuminant(s)) => Ok(s),
            Some(_) => Err(format!("input `{port}` is not an illuminant")),
            None => Err(format!("input `{port}` is missing")),
        }
    }
}

enum OutData {
    F32(Vec<f32>),
    F64(Vec<f64>),
}

struct OutValue {
    port: String,
    kind: u32,
    shape: [usize; 3],
    layout: Json,
    names: Vec<String>,
    attrs: BTreeMap<String, String>,
    data: OutData,
}

/// What a node returns, by port. The SDK hands each buffer to the host (which copies it) and
/// frees it through the ABI's release callback.
#[derive(Default)]
pub struct Outputs {
    values: Vec<OutValue>,
}

impl Outputs {
    pub fn new() -> Self {
        Outputs::default()
    }
    /// An image of `width × height` pixels whose channels `layout` describes.
    pub fn image(
        mut self,
        port: &str,
        width: usize,
        height: usize,
        layout: Json,
        data: Vec<f32>,
    ) -> Self {
        let channels = data.len().checked_div(width * height).unwrap_or(0);
        self.values.push(OutValue {
            port: port.into(),
            kind: abi::KIND_IMAGE,
            shape: [height, width, channels],
            layout,
            names: Vec::new(),
            attrs: BTreeMap::new(),
            data: OutData::F32(data),
        });
        self
    }
    /// A sample set: `names.len() × channels` values.
    pub fn samples(mut self, port: &str, names: Vec<String>, layout: Json, data: Vec<f64>) -> Self {
        let n = names.len();
        let channels = data.len().checked_div(n).unwrap_or(0);
        self.values.push(OutValue {
            port: port.into(),
            kind: abi::KIND_SAMPLES,
            shape: [n, channels, 1],
            layout,
            names,
            attrs: BTreeMap::new(),
            data: OutData::F64(data),
        });
        self
    }
    /// An illuminant SPD on the run's grid.
    pub fn illuminant(mut self, port: &str, name: &str, grid: Grid, values: Vec<f64>) -> Self {
        self.values.push(OutValue {
            port: port.into(),
            kind: abi::KIND_ILLUMINANT,
            shape: [1, values.len(), 1],
            layout: grid.spectral_layout(),
            names: vec![name.to_string()],
            attrs: BTreeMap::new(),
            data: OutData::F64(values),
        });
        self
    }
    /// Attach a string attribute to the most recently added output.
    pub fn attr(mut self, key: &str, value: &str) -> Self {
        if let Some(v) = self.values.last_mut() {
            v.attrs.insert(key.into(), value.into());
        }
        self
    }
}

/// The host's services during one call.
pub struct Context<'h> {
    pub grid: Grid,
    host: &'h abi::SgHost,
}

impl Context<'_> {
    /// Log into the host's report (levels: 0 debug, 1 info, 2 warning, 3 error).
    pub fn log(&self, level: u32, msg: &str) {
        (self.host.log)(self.host.ctx, level, abi::SgStr::new(msg));
    }
    pub fn warn(&self, msg: &str) {
        self.log(2, msg);
    }
    /// A zeroed output image buffer allocated by the host (no copy on hand-over), for nodes
    /// that write their result in place. The buffer belongs to output `port`; it lives until
    /// the call returns.
    #[allow(clippy::mut_from_ref)]
    pub fn alloc_image(
        &self,
        port: &str,
        width: usize,
        height: usize,
        channels: usize,
        layout: &Json,
    ) -> Result<&mut [f32], String> {
        let len = width
            .checked_mul(height)
            .and_then(|x| x.checked_mul(channels))
            .ok_or("image size overflows")?;
        let layout = layout.to_string();
        let spec = abi::SgOutputSpec {
            port: abi::SgStr::new(port),
            kind: abi::KIND_IMAGE,
            dtype: abi::DTYPE_F32,
            shape: [height, width, channels],
            layout_json: abi::SgStr::new(&layout),
            names_json: abi::SgStr::new("[]"),
            attrs_json: abi::SgStr::new("{}"),
        };
        let p = (self.host.alloc_output)(self.host.ctx, &spec);
        if p.is_null() {
            return Err(format!("the host refused output `{port}`"));
        }
        // SAFETY: the host returned a zeroed, exclusively ours buffer of `len` f32 that lives
        // until this call returns, which bounds `&self`.
        Ok(unsafe { std::slice::from_raw_parts_mut(p as *mut f32, len) })
    }

    /// True once the host is cancelling the run.
    pub fn cancelled(&self) -> bool {
        (self.host.cancelled)(self.host.ctx)
    }
    /// Run `f(i)` for every i in 0..n on the host's thread pool. `f` must give results that do
    /// not depend on which thread runs which i (specgraph's determinism rule).
    pub fn parallel_for<F: Fn(usize) + Sync>(&self, n: usize, f: F) {
        struct Shared<'f, F> {
            f: &'f F,
            panicked: std::sync::atomic::AtomicBool,
        }
        extern "C" fn body<F: Fn(usize) + Sync>(user: *mut core::ffi::c_void, i: usize) {
            // SAFETY: `user` is the `Shared` below, alive until parallel_for returns.
            let shared = unsafe { &*(user as *const Shared<F>) };
            let f = shared.f;
            if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(i))).is_err() {
                shared
                    .panicked
                    .store(true, std::sync::atomic::Ordering::Relaxed);
            }
        }
        let shared = Shared {
            f: &f,
            panicked: std::sync::atomic::AtomicBool::new(false),
        };
        (self.host.parallel_for)(
            self.host.ctx,
            n,
            body::<F>,
            &shared as *const Shared<F> as *mut core::ffi::c_void,
        );
        if shared.panicked.load(std::sync::atomic::Ordering::Relaxed) {
            panic!("a parallel_for iteration panicked");
        }
    }
}

/// A plugin node: the struct is its own params (`#[serde(default, deny_unknown_fields)]`).
pub trait PluginNode: Default + Serialize + DeserializeOwned + 'static {
    const TYPE: &'static str;
    const VERSION: u32;
    const DOC: &'static str;
    fn inputs() -> Vec<Port>;
    fn outputs() -> Vec<Port>;
    /// Param checks that need no inputs; run when the graph is loaded.
    fn check(&self) -> Result<(), String> {
        Ok(())
    }
    fn evaluate(&self, cx: &Context, inputs: &Inputs) -> Result<Outputs, String>;
}

/// One output of [`evaluate_in_process`]: port, layout, values (as f64), shape.
pub type TestOutput = (String, Json, Vec<f64>, [usize; 3]);

/// Test a node in-process, without the C ABI: parse `params` as the host would and evaluate
/// with no host services (parallel_for runs sequentially, logs go to stderr).
pub fn evaluate_in_process<N: PluginNode>(
    params: &str,
    grid: Grid,
    inputs: Vec<(&str, InputValue<'_>)>,
) -> Result<Vec<TestOutput>, String> {
    let node: N = ron::from_str(params).map_err(|e| e.to_string())?;
    node.check()?;
    let host = __private::standalone_host();
    let cx = Context { grid, host: &host };
    let inputs = Inputs {
        values: inputs
            .into_iter()
            .map(|(p, v)| (p.to_string(), v))
            .collect(),
    };
    let out = node.evaluate(&cx, &inputs)?;
    Ok(out
        .values
        .into_iter()
        .map(|v| {
            let data = match v.data {
                OutData::F32(d) => d.into_iter().map(f64::from).collect(),
                OutData::F64(d) => d,
            };
            (v.port, v.layout, data, v.shape)
        })
        .collect())
}

/// Declare the plugin's entry symbol and node table. The only macro a plugin author needs.
#[macro_export]
macro_rules! declare_plugin {
    (name: $name:expr, version: $version:expr, nodes: [$($node:ty),* $(,)?] $(,)?) => {
        #[no_mangle]
        pub extern "C" fn specgraph_plugin_entry() -> *const $crate::abi::SgPluginDescriptor {
            $crate::__private::entry($name, $version, || {
                vec![$($crate::__private::NodeEntry::of::<$node>()),*]
            })
        }
    };
}

#[doc(hidden)]
pub mod __private {
    //! The machinery behind `declare_plugin!`. All the SDK's `unsafe` is here.

    use std::panic::{catch_unwind, AssertUnwindSafe};
    use std::sync::OnceLock;

    use super::abi::*;
    use super::*;

    type ConfigureImpl = fn(&str) -> Result<String, (String, u32, u32)>;
    type EvaluateImpl = fn(&str, &Context, &Inputs) -> Result<Outputs, String>;

    pub struct NodeEntry {
        type_name: String,
        version: u32,
        doc: String,
        ports_json: String,
        default_params: String,
        configure: ConfigureImpl,
        evaluate: EvaluateImpl,
    }

    fn parse<N: PluginNode>(params: &str) -> Result<N, (String, u32, u32)> {
        if params.trim().is_empty() {
            return Ok(N::default());
        }
        ron::from_str::<N>(params).map_err(|e| {
            (
                e.code.to_string(),
                e.position.line as u32,
                e.position.col as u32,
            )
        })
    }

    impl NodeEntry {
        pub fn of<N: PluginNode>() -> NodeEntry {
            let ports = serde_json::json!({ "inputs": N::inputs(), "outputs": N::outputs() });
            NodeEntry {
                type_name: N::TYPE.into(),
                version: N::VERSION,
                doc: N::DOC.into(),
                ports_json: ports.to_string(),
                default_params: ron::to_string(&N::default()).unwrap_or_default(),
                configure: |params| {
                    let n: N = parse(params)?;
                    n.check().map_err(|e| (e, 0, 0))?;
                    ron::to_string(&n).map_err(|e| (e.to_string(), 0, 0))
                },
                evaluate: |params, cx, inputs| {
                    let n: N = parse(params).map_err(|(m, _, _)| m)?;
                    n.evaluate(cx, inputs)
                },
            }
        }
    }

    struct Plugin {
        _strings: Vec<String>,
        entries: Vec<NodeEntry>,
        _nodes: Vec<SgNodeDescriptor>,
        descriptor: SgPluginDescriptor,
    }

    // SAFETY: the raw pointers inside point into `_strings`/`_nodes`/`entries`, which the plugin
    // never mutates after construction and which live for the life of the process.
    unsafe impl Send for Plugin {}
    unsafe impl Sync for Plugin {}

    static PLUGIN: OnceLock<Plugin> = OnceLock::new();

    /// Build (once) and return the descriptor. Never unwinds into the host.
    pub fn entry(
        name: &'static str,
        version: &'static str,
        nodes: fn() -> Vec<NodeEntry>,
    ) -> *const SgPluginDescriptor {
        let built = catch_unwind(|| {
            PLUGIN.get_or_init(|| {
                let entries = nodes();
                let n_nodes = entries.len();
                let node_descs: Vec<SgNodeDescriptor> = entries
                    .iter()
                    .map(|e| SgNodeDescriptor {
                        type_name: SgStr::new(&e.type_name),
                        version: e.version,
                        doc: SgStr::new(&e.doc),
                        ports_json: SgStr::new(&e.ports_json),
                        default_params: SgStr::new(&e.default_params),
                    })
                    .collect();
                let descriptor = SgPluginDescriptor {
                    magic: MAGIC,
                    abi_major: ABI_MAJOR,
                    abi_minor: ABI_MINOR,
                    size: core::mem::size_of::<SgPluginDescriptor>(),
                    layout_fingerprint: LAYOUT_FINGERPRINT,
                    panic_strategy: PANIC_STRATEGY,
                    name: SgStr::new(name),
                    version: SgStr::new(version),
                    nodes: node_descs.as_ptr(),
                    n_nodes,
                    configure,
                    evaluate,
                };
                Plugin {
                    _strings: Vec::new(),
                    entries,
                    _nodes: node_descs,
                    descriptor,
                }
            })
        });
        match built {
            Ok(p) => &p.descriptor,
            Err(_) => core::ptr::null(),
        }
    }

    fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
        if let Some(s) = p.downcast_ref::<&str>() {
            s.to_string()
        } else if let Some(s) = p.downcast_ref::<String>() {
            s.clone()
        } else {
            "panic with a non-string payload".into()
        }
    }

    fn node(index: usize) -> Option<&'static NodeEntry> {
        PLUGIN.get()?.entries.get(index)
    }

    extern "C" fn configure(index: usize, params: SgStr, host: *const SgHost) -> u32 {
        if host.is_null() {
            return STATUS_ERROR;
        }
        // SAFETY: the host passes a valid SgHost and params string for the call's duration.
        let host = unsafe { &*host };
        let result = catch_unwind(AssertUnwindSafe(|| {
            let Some(entry) = node(index) else {
                return Err((format!("no node at index {index}"), 0, 0));
            };
            let text = unsafe { params.as_str() }
                .map_err(|_| ("params are not UTF-8".to_string(), 0, 0))?;
            (entry.configure)(text)
        }));
        match result {
            Ok(Ok(canonical)) => {
                (host.set_text)(host.ctx, SgStr::new(&canonical));
                STATUS_OK
            }
            Ok(Err((msg, line, col))) => {
                (host.set_error)(host.ctx, SgStr::new(&msg), line, col);
                STATUS_ERROR
            }
            Err(p) => {
                let msg = format!("panicked while configuring: {}", panic_text(&*p));
                (host.set_error)(host.ctx, SgStr::new(&msg), 0, 0);
                STATUS_PANIC
            }
        }
    }

    /// Borrow the host's inputs as safe views.
    ///
    /// # Safety
    /// `call` must be the host's valid SgCall; its buffers live for the call.
    unsafe fn read_inputs<'a>(call: &'a SgCall) -> Result<Inputs<'a>, String> {
        let mut values = Vec::new();
        if call.n_inputs > 0 && call.inputs.is_null() {
            return Err("host passed no input table".into());
        }
        let raw: &[SgInput] = if call.n_inputs == 0 {
            &[]
        } else {
            std::slice::from_raw_parts(call.inputs, call.n_inputs)
        };
        for input in raw {
            let port = input.port.as_str().map_err(|e| e.to_string())?.to_string();
            let v = &input.value;
            let len = v.shape[0]
                .checked_mul(v.shape[1])
                .and_then(|x| x.checked_mul(v.shape[2]))
                .ok_or("input shape overflows")?;
            let layout: Json = serde_json::from_str(v.layout_json.as_str().unwrap_or("null"))
                .unwrap_or(Json::Null);
            let names: Vec<String> =
                serde_json::from_str(v.names_json.as_str().unwrap_or("[]")).unwrap_or_default();
            let attrs: BTreeMap<String, String> =
                serde_json::from_str(v.attrs_json.as_str().unwrap_or("{}")).unwrap_or_default();
            if len > 0 && v.data.is_null() {
                return Err(format!("input `{port}` has no data"));
            }
            let value = match (v.kind, v.dtype) {
                (KIND_IMAGE, DTYPE_F32) => InputValue::Image(ImageIn {
                    height: v.shape[0],
                    width: v.shape[1],
                    channels: v.shape[2],
                    data: if len == 0 {
                        &[]
                    } else {
                        std::slice::from_raw_parts(v.data as *const f32, len)
                    },
                    layout,
                    attrs,
                }),
                (KIND_SAMPLES, DTYPE_F64) => InputValue::Samples(SamplesIn {
                    names,
                    channels: v.shape[1],
                    data: if len == 0 {
                        &[]
                    } else {
                        std::slice::from_raw_parts(v.data as *const f64, len)
                    },
                    layout,
                }),
                (KIND_ILLUMINANT, DTYPE_F64) => InputValue::Illuminant(IlluminantIn {
                    name: names.into_iter().next().unwrap_or_default(),
                    values: if len == 0 {
                        &[]
                    } else {
                        std::slice::from_raw_parts(v.data as *const f64, len)
                    },
                }),
                (k, d) => return Err(format!("input `{port}`: unsupported kind {k} / dtype {d}")),
            };
            values.push((port, value));
        }
        Ok(Inputs { values })
    }

    extern "C" fn release_f32(ctx: *mut core::ffi::c_void) {
        // SAFETY: ctx is the Box<Vec<f32>> leaked in `hand_over` and released exactly once.
        drop(unsafe { Box::from_raw(ctx as *mut Vec<f32>) });
    }
    extern "C" fn release_f64(ctx: *mut core::ffi::c_void) {
        // SAFETY: as above, for f64 buffers.
        drop(unsafe { Box::from_raw(ctx as *mut Vec<f64>) });
    }

    /// Hand every output to the host as a plugin-owned buffer with a release callback.
    fn hand_over(host: &SgHost, outputs: Outputs) -> bool {
        for v in outputs.values {
            let layout = v.layout.to_string();
            let names = serde_json::to_string(&v.names).unwrap_or_else(|_| "[]".into());
            let attrs = serde_json::to_string(&v.attrs).unwrap_or_else(|_| "{}".into());
            let (dtype, data, release, ctx): (
                u32,
                *const core::ffi::c_void,
                ReleaseFn,
                *mut core::ffi::c_void,
            ) = match v.data {
                OutData::F32(d) => {
                    let b = Box::new(d);
                    let p = b.as_ptr() as *const core::ffi::c_void;
                    (DTYPE_F32, p, release_f32, Box::into_raw(b) as *mut _)
                }
                OutData::F64(d) => {
                    let b = Box::new(d);
                    let p = b.as_ptr() as *const core::ffi::c_void;
                    (DTYPE_F64, p, release_f64, Box::into_raw(b) as *mut _)
                }
            };
            let spec = SgOutputSpec {
                port: SgStr::new(&v.port),
                kind: v.kind,
                dtype,
                shape: v.shape,
                layout_json: SgStr::new(&layout),
                names_json: SgStr::new(&names),
                attrs_json: SgStr::new(&attrs),
            };
            if !(host.put_output)(host.ctx, &spec, data, release, ctx) {
                return false;
            }
        }
        true
    }

    extern "C" fn evaluate(index: usize, call: *const SgCall, host: *const SgHost) -> u32 {
        if host.is_null() || call.is_null() {
            return STATUS_ERROR;
        }
        // SAFETY: the host passes valid pointers for the call's duration.
        let (host, call) = unsafe { (&*host, &*call) };
        let result = catch_unwind(AssertUnwindSafe(|| -> Result<bool, String> {
            let entry = node(index).ok_or_else(|| format!("no node at index {index}"))?;
            let params = unsafe { call.params.as_str() }.map_err(|e| e.to_string())?;
            let inputs = unsafe { read_inputs(call) }?;
            let cx = Context {
                grid: Grid {
                    start: call.grid[0],
                    end: call.grid[1],
                    step: call.grid[2],
                },
                host,
            };
            let out = (entry.evaluate)(params, &cx, &inputs)?;
            if cx.cancelled() {
                return Ok(false);
            }
            Ok(hand_over(host, out))
        }));
        match result {
            Ok(Ok(true)) => STATUS_OK,
            Ok(Ok(false)) => {
                if (host.cancelled)(host.ctx) {
                    STATUS_CANCELLED
                } else {
                    STATUS_ERROR // the host refused an output and recorded why
                }
            }
            Ok(Err(msg)) => {
                (host.set_error)(host.ctx, SgStr::new(&msg), 0, 0);
                STATUS_ERROR
            }
            Err(p) => {
                let msg = format!("panicked: {}", panic_text(&*p));
                (host.set_error)(host.ctx, SgStr::new(&msg), 0, 0);
                STATUS_PANIC
            }
        }
    }

    // A host for `evaluate_in_process`: sequential parallel_for, logs to stderr.
    extern "C" fn sa_log(_: *mut core::ffi::c_void, level: u32, msg: SgStr) {
        eprintln!(
            "[plugin log {level}] {}",
            unsafe { msg.as_str() }.unwrap_or("?")
        );
    }
    extern "C" fn sa_cancelled(_: *mut core::ffi::c_void) -> bool {
        false
    }
    extern "C" fn sa_for(
        _: *mut core::ffi::c_void,
        n: usize,
        body: ForBodyFn,
        user: *mut core::ffi::c_void,
    ) {
        for i in 0..n {
            body(user, i);
        }
    }
    extern "C" fn sa_error(_: *mut core::ffi::c_void, _: SgStr, _: u32, _: u32) {}
    extern "C" fn sa_text(_: *mut core::ffi::c_void, _: SgStr) {}
    extern "C" fn sa_alloc(
        _: *mut core::ffi::c_void,
        _: *const SgOutputSpec,
    ) -> *mut core::ffi::c_void {
        core::ptr::null_mut()
    }
    extern "C" fn sa_put(
        _: *mut core::ffi::c_void,
        _: *const SgOutputSpec,
        _: *const core::ffi::c_void,
        release: ReleaseFn,
        ctx: *mut core::ffi::c_void,
    ) -> bool {
        release(ctx);
        true
    }

    pub(crate) fn standalone_host() -> SgHost {
        SgHost {
            ctx: core::ptr::null_mut(),
            log: sa_log,
            cancelled: sa_cancelled,
            parallel_for: sa_for,
            set_error: sa_error,
            set_text: sa_text,
            alloc_output: sa_alloc,
            put_output: sa_put,
        }
    }
}
