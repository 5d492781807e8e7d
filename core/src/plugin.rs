//! The plugin host: load node plugins (dynamic libraries) through the versioned C ABI of
//! `specgraph-plugin-sdk` and make their nodes ordinary [`NodeType`]s.
//!
//! **Architecture Invariant:** this is the only module that touches libloading or calls across
//! the C boundary. Plugins are never unloaded (their code may still be referenced by node
//! instances and cached descriptors), so a loaded [`Library`] is leaked on purpose.
//!
//! Checks on load, each a [`PluginError`] naming the file: the file opens as a library; it
//! exports the entry symbol; the descriptor's magic, ABI major (equal), minor (not newer than
//! ours), size and layout fingerprint match; its node descriptors parse; no node type collides
//! with one already registered. Checks on every call: the plugin's status, the outputs it hands
//! over (declared port, kind, shape against layout and grid), panics caught inside the plugin.

use std::collections::BTreeMap;
use std::ffi::c_void;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use libloading::Library;
use specgraph_plugin_sdk::abi::*;

use crate::grid::SpectralGrid;
use crate::node::{
    EvalContext, Inputs, NodeDescriptor, NodeError, NodeInstance, NodeOrigin, NodeType, Outputs,
    ParamError, PortSpec,
};
use crate::registry::Registry;
use crate::value::{ChannelLayout, Illuminant, Image, PortType, SampleSet, Value};

/// Why a plugin could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum PluginError {
    #[error("plugin {}: cannot be loaded as a library: {message}", path.display())]
    Open { path: PathBuf, message: String },
    #[error("plugin {}: no `specgraph_plugin_entry` symbol: not a specgraph plugin ({message})", path.display())]
    NoEntry { path: PathBuf, message: String },
    #[error("plugin {}: {message}", path.display())]
    Incompatible { path: PathBuf, message: String },
    #[error("plugin {}: {message}", path.display())]
    BadDescriptor { path: PathBuf, message: String },
    #[error("plugin {}: {source}", path.display())]
    Duplicate {
        path: PathBuf,
        #[source]
        source: crate::registry::DuplicateNodeType,
    },
}

/// A loaded plugin library.
struct PluginLib {
    path: PathBuf,
    name: String,
    version: String,
    descriptor: &'static SgPluginDescriptor,
}

// SAFETY: the descriptor is immutable static data in a library that is never unloaded, and the
// plugin's functions are required by the ABI to be callable from any thread.
unsafe impl Send for PluginLib {}
unsafe impl Sync for PluginLib {}

/// Platform file names of plugin libraries.
fn is_library(p: &Path) -> bool {
    matches!(
        p.extension().and_then(|e| e.to_str()),
        Some("so") | Some("dylib") | Some("dll")
    )
}

/// Plugin files in the folders of a `SPECGRAPH_PLUGIN_PATH`-style list, sorted.
pub fn plugins_in_path_list(list: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for dir in std::env::split_paths(list) {
        if let Ok(rd) = std::fs::read_dir(&dir) {
            let mut files: Vec<PathBuf> = rd
                .flatten()
                .map(|e| e.path())
                .filter(|p| is_library(p))
                .collect();
            files.sort();
            out.extend(files);
        }
    }
    out
}

/// Load a plugin and register its nodes. Returns a warning to print, if any (e.g. a plugin
/// built with `panic = "abort"`).
pub fn register_plugin(reg: &mut Registry, path: &Path) -> Result<Option<String>, PluginError> {
    let (types, warning) = load_plugin(path)?;
    // Check every name first, so a plugin is registered whole or not at all.
    for t in &types {
        let name = &t.descriptor().type_name;
        if let Some(prev) = reg.get(name) {
            let first = match &prev.descriptor().origin {
                NodeOrigin::Builtin => "the built-in nodes".to_string(),
                NodeOrigin::Plugin { plugin, path, .. } => {
                    format!("plugin `{plugin}` ({})", path.display())
                }
            };
            return Err(PluginError::Duplicate {
                path: path.to_path_buf(),
                source: crate::registry::DuplicateNodeType {
                    type_name: name.clone(),
                    first,
                    second: format!("plugin {}", path.display()),
                },
            });
        }
    }
    for t in types {
        reg.register_dyn(t)
            .map_err(|source| PluginError::Duplicate {
                path: path.to_path_buf(),
                source,
            })?;
    }
    Ok(warning)
}

/// A plugin's node types, and a warning to print about it, if any.
pub type LoadedNodes = (Vec<Arc<dyn NodeType>>, Option<String>);

/// Load a plugin library and describe its nodes.
pub fn load_plugin(path: &Path) -> Result<LoadedNodes, PluginError> {
    let path = path.to_path_buf();
    let meta = std::fs::metadata(&path).map_err(|e| PluginError::Open {
        path: path.clone(),
        message: e.to_string(),
    })?;
    if !meta.is_file() {
        return Err(PluginError::Open {
            path,
            message: "not a file".into(),
        });
    }
    // SAFETY: loading a library runs its initialisers; that is the contract of a plugin. The
    // library is leaked below: it is never unloaded.
    let lib = unsafe { Library::new(&path) }.map_err(|e| PluginError::Open {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let lib: &'static Library = Box::leak(Box::new(lib));
    // SAFETY: the symbol's type is the ABI's EntryFn; a library exporting the name with another
    // type is outside the contract, and the magic check below catches most such mistakes.
    let entry: libloading::Symbol<EntryFn> =
        unsafe { lib.get(ENTRY_SYMBOL) }.map_err(|e| PluginError::NoEntry {
            path: path.clone(),
            message: e.to_string(),
        })?;
    // SAFETY: calling the plugin's entry; the SDK guarantees it does not unwind.
    let desc_ptr = unsafe { entry() };
    if desc_ptr.is_null() {
        return Err(PluginError::BadDescriptor {
            path,
            message: "the entry symbol returned no descriptor".into(),
        });
    }
    // The first four fields (magic, major, minor, size) are frozen across all ABI versions, so
    // they can be read before anything else is known about the plugin.
    // SAFETY: desc_ptr is non-null and points at the plugin's static descriptor.
    let magic = unsafe { std::ptr::addr_of!((*desc_ptr).magic).read_unaligned() };
    if magic != MAGIC {
        return Err(PluginError::Incompatible {
            path,
            message: "bad magic number: not a specgraph plugin descriptor".into(),
        });
    }
    let (major, minor, size) = unsafe {
        (
            std::ptr::addr_of!((*desc_ptr).abi_major).read_unaligned(),
            std::ptr::addr_of!((*desc_ptr).abi_minor).read_unaligned(),
            std::ptr::addr_of!((*desc_ptr).size).read_unaligned(),
        )
    };
    if major != ABI_MAJOR {
        return Err(PluginError::Incompatible {
            path,
            message: format!(
                "built against plugin ABI {major}.{minor}, this specgraph speaks {ABI_MAJOR}.{ABI_MINOR}: rebuild the plugin against specgraph-plugin-sdk {ABI_MAJOR}.x"
            ),
        });
    }
    if minor > ABI_MINOR {
        return Err(PluginError::Incompatible {
            path,
            message: format!(
                "built against plugin ABI {major}.{minor}, newer than this specgraph's {ABI_MAJOR}.{ABI_MINOR}: upgrade specgraph"
            ),
        });
    }
    if size < std::mem::size_of::<SgPluginDescriptor>() {
        return Err(PluginError::Incompatible {
            path,
            message: format!(
                "descriptor is {size} bytes, expected at least {}",
                std::mem::size_of::<SgPluginDescriptor>()
            ),
        });
    }
    // SAFETY: version and size checked; the descriptor has our layout from here on.
    let desc: &'static SgPluginDescriptor = unsafe { &*desc_ptr };
    if desc.layout_fingerprint != LAYOUT_FINGERPRINT {
        return Err(PluginError::Incompatible {
            path,
            message: format!(
                "layout fingerprint {:016x} differs from this specgraph's {:016x}: a boundary struct changed without an ABI version bump; rebuild the plugin against the matching SDK",
                desc.layout_fingerprint, LAYOUT_FINGERPRINT
            ),
        });
    }
    let bad = |message: String| PluginError::BadDescriptor {
        path: path.clone(),
        message,
    };
    // SAFETY: strings in the descriptor are static in the plugin.
    let name = unsafe { desc.name.as_str() }
        .map_err(|_| bad("plugin name is not UTF-8".into()))?
        .to_string();
    let version = unsafe { desc.version.as_str() }
        .map_err(|_| bad("plugin version is not UTF-8".into()))?
        .to_string();
    if name.is_empty() {
        return Err(bad("the plugin has no name".into()));
    }
    if desc.n_nodes > 10_000 || (desc.n_nodes > 0 && desc.nodes.is_null()) {
        return Err(bad(format!(
            "implausible node table ({} nodes)",
            desc.n_nodes
        )));
    }
    let warning = (desc.panic_strategy == PANIC_ABORT).then(|| {
        format!(
            "plugin {} was built with panic = \"abort\": a panic inside it ends the process",
            path.display()
        )
    });
    let lib_info = Arc::new(PluginLib {
        path: path.clone(),
        name: name.clone(),
        version: version.clone(),
        descriptor: desc,
    });
    let nodes: &[SgNodeDescriptor] = if desc.n_nodes == 0 {
        &[]
    } else {
        // SAFETY: checked non-null; the table is static in the plugin.
        unsafe { std::slice::from_raw_parts(desc.nodes, desc.n_nodes) }
    };
    let mut types: Vec<Arc<dyn NodeType>> = Vec::new();
    for (index, n) in nodes.iter().enumerate() {
        let text = |s: &SgStr, what: &str| -> Result<String, PluginError> {
            // SAFETY: static strings of the plugin.
            unsafe { s.as_str() }
                .map(str::to_string)
                .map_err(|_| bad(format!("node {index}: {what} is not UTF-8")))
        };
        let type_name = text(&n.type_name, "type name")?;
        if type_name.is_empty() || type_name.contains(['.', ' ']) {
            return Err(bad(format!(
                "node {index}: invalid type name `{type_name}`"
            )));
        }
        let ports: PortsJson = serde_json::from_str(&text(&n.ports_json, "port table")?)
            .map_err(|e| bad(format!("node `{type_name}`: bad port table: {e}")))?;
        let convert = |ports: Vec<PortJson>| -> Result<Vec<PortSpec>, PluginError> {
            ports
                .into_iter()
                .map(|p| {
                    let ty = match p.ty.as_str() {
                        "Samples" => PortType::Samples,
                        "Illuminant" => PortType::Illuminant,
                        "Image" => PortType::Image,
                        // ABI 1.1: a new name in the JSON table, not a renumbering, so the
                        // 1.0 names keep their meaning and 1.0 plugins load unchanged.
                        "ImageOrSamples" => PortType::ImageOrSamples,
                        other => {
                            return Err(bad(format!(
                                "node `{type_name}`: port `{}` has unsupported type `{other}`",
                                p.name
                            )))
                        }
                    };
                    Ok(PortSpec {
                        name: p.name,
                        ty,
                        required: p.required,
                        // The plugin ABI has no list ports: a plugin node takes one value per
                        // port (a list input is a built-in-only feature for now).
                        many: false,
                        doc: p.doc,
                        // Not in the plugin ABI: a plugin's union output is checked when its
                        // value arrives.
                        follows: None,
                    })
                })
                .collect()
        };
        let descriptor = NodeDescriptor {
            type_name: type_name.clone(),
            version: n.version,
            doc: text(&n.doc, "doc")?,
            inputs: convert(ports.inputs)?,
            outputs: convert(ports.outputs)?,
            default_params: text(&n.default_params, "default params")?,
            sink: false,
            origin: NodeOrigin::Plugin {
                plugin: name.clone(),
                version: version.clone(),
                path: path.clone(),
            },
        };
        if descriptor.outputs.is_empty() {
            return Err(bad(format!("node `{type_name}` declares no output")));
        }
        types.push(Arc::new(PluginNodeType {
            lib: lib_info.clone(),
            index,
            descriptor,
        }));
    }
    Ok((types, warning))
}

#[derive(serde::Deserialize)]
struct PortsJson {
    inputs: Vec<PortJson>,
    outputs: Vec<PortJson>,
}

#[derive(serde::Deserialize)]
struct PortJson {
    name: String,
    ty: String,
    required: bool,
    #[serde(default)]
    doc: String,
}

struct PluginNodeType {
    lib: Arc<PluginLib>,
    index: usize,
    descriptor: NodeDescriptor,
}

impl PluginNodeType {
    fn context(&self) -> String {
        format!(
            "plugin {} ({} {}), node `{}`",
            self.lib.path.display(),
            self.lib.name,
            self.lib.version,
            self.descriptor.type_name
        )
    }
}

/// What the host records during one call into a plugin.
struct CallState<'a> {
    ctx: Option<&'a EvalContext>,
    grid: SpectralGrid,
    declared: &'a [PortSpec],
    error: Mutex<Option<(String, u32, u32)>>,
    text: Mutex<Option<String>>,
    outputs: Mutex<BTreeMap<String, Value>>,
    /// Host-allocated buffers handed out by `alloc_output`, turned into values after the call.
    allocated: Mutex<Vec<(OwnedSpec, Box<[f32]>)>>,
}

#[derive(Clone)]
struct OwnedSpec {
    port: String,
    kind: u32,
    dtype: u32,
    shape: [usize; 3],
    layout: String,
    names: String,
    attrs: String,
}

/// Largest tensor a plugin may hand over, in elements (4 GiB of f32).
const MAX_ELEMENTS: usize = 1 << 30;

impl CallState<'_> {
    fn fail(&self, msg: String) {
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
    unsafe fn read_spec(&self, spec: *const SgOutputSpec) -> Result<(OwnedSpec, usize), String> {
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
    fn to_value(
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

    fn put(&self, port: &str, v: Value) -> Result<(), String> {
        let mut outs = self.outputs.lock().map_err(|_| "poisoned".to_string())?;
        if outs.contains_key(port) {
            return Err(format!("returned output `{port}` twice"));
        }
        outs.insert(port.to_string(), v);
        Ok(())
    }
}

fn state<'a>(ctx: *mut c_void) -> &'a CallState<'a> {
    // SAFETY: `ctx` is always the &CallState the host passed in SgHost for this call.
    unsafe { &*(ctx as *const CallState) }
}

extern "C" fn host_log(ctx: *mut c_void, level: u32, msg: SgStr) {
    let st = state(ctx);
    // SAFETY: the plugin passes a valid string for the callback's duration.
    let text = unsafe { msg.as_str() }.unwrap_or("<non-UTF-8 message>");
    if let Some(c) = st.ctx {
        match level {
            0 | 1 => c.note(text),
            _ => c.warn(text),
        }
    }
}

extern "C" fn host_cancelled(ctx: *mut c_void) -> bool {
    state(ctx).ctx.is_some_and(|c| c.cancelled())
}

struct SendPtr(*mut c_void);
// SAFETY: the SDK guarantees the pointee (its closure) is Sync.
unsafe impl Send for SendPtr {}
unsafe impl Sync for SendPtr {}

impl SendPtr {
    fn get(&self) -> *mut c_void {
        self.0
    }
}

extern "C" fn host_parallel_for(_ctx: *mut c_void, n: usize, body: ForBodyFn, user: *mut c_void) {
    use rayon::prelude::*;
    let user = SendPtr(user);
    let user = &user;
    (0..n).into_par_iter().for_each(|i| body(user.get(), i));
}

extern "C" fn host_set_error(ctx: *mut c_void, msg: SgStr, line: u32, col: u32) {
    let st = state(ctx);
    // SAFETY: valid for the callback's duration.
    let text = unsafe { msg.as_str() }
        .unwrap_or("<non-UTF-8 message>")
        .to_string();
    if let Ok(mut e) = st.error.lock() {
        *e = Some((text, line, col));
    }
}

extern "C" fn host_set_text(ctx: *mut c_void, text: SgStr) {
    let st = state(ctx);
    // SAFETY: valid for the callback's duration.
    if let Ok(t) = unsafe { text.as_str() } {
        if let Ok(mut slot) = st.text.lock() {
            *slot = Some(t.to_string());
        }
    }
}

extern "C" fn host_alloc_output(ctx: *mut c_void, spec: *const SgOutputSpec) -> *mut c_void {
    let st = state(ctx);
    // SAFETY: the plugin passes a valid spec.
    match unsafe { st.read_spec(spec) } {
        Ok((o, len)) if o.dtype == DTYPE_F32 => {
            let mut buf = vec![0.0f32; len].into_boxed_slice();
            let p = buf.as_mut_ptr() as *mut c_void;
            if let Ok(mut a) = st.allocated.lock() {
                a.push((o, buf));
                return p;
            }
            std::ptr::null_mut()
        }
        Ok((o, _)) => {
            st.fail(format!(
                "output `{}`: host buffers are for images only",
                o.port
            ));
            std::ptr::null_mut()
        }
        Err(e) => {
            st.fail(e);
            std::ptr::null_mut()
        }
    }
}

extern "C" fn host_put_output(
    ctx: *mut c_void,
    spec: *const SgOutputSpec,
    data: *const c_void,
    release: ReleaseFn,
    release_ctx: *mut c_void,
) -> bool {
    let st = state(ctx);
    let result = (|| -> Result<(), String> {
        // SAFETY: the plugin passes a valid spec and a buffer of the spec's shape and dtype.
        let (o, len) = unsafe { st.read_spec(spec) }?;
        if len > 0 && data.is_null() {
            return Err(format!("output `{}` has no data", o.port));
        }
        let value = if o.dtype == DTYPE_F32 {
            let v = if len == 0 {
                Vec::new()
            } else {
                unsafe { std::slice::from_raw_parts(data as *const f32, len) }.to_vec()
            };
            st.to_value(&o, Some(v), None)?
        } else {
            let v = if len == 0 {
                Vec::new()
            } else {
                unsafe { std::slice::from_raw_parts(data as *const f64, len) }.to_vec()
            };
            st.to_value(&o, None, Some(v))?
        };
        st.put(&o.port, value)
    })();
    release(release_ctx);
    match result {
        Ok(()) => true,
        Err(e) => {
            st.fail(e);
            false
        }
    }
}

fn host_table(st: &CallState) -> SgHost {
    SgHost {
        ctx: st as *const CallState as *mut c_void,
        log: host_log,
        cancelled: host_cancelled,
        parallel_for: host_parallel_for,
        set_error: host_set_error,
        set_text: host_set_text,
        alloc_output: host_alloc_output,
        put_output: host_put_output,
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

struct PluginInstance {
    lib: Arc<PluginLib>,
    index: usize,
    context: String,
    outputs: Vec<PortSpec>,
    params: String,
}

/// Host-side views of one input, kept alive for the call.
struct InputBuf {
    port: String,
    kind: u32,
    dtype: u32,
    shape: [usize; 3],
    f32s: Option<Arc<Vec<f32>>>,
    f64s: Option<Vec<f64>>,
    layout: String,
    names: String,
    attrs: String,
}

fn input_buf(port: &str, v: &Value) -> Result<InputBuf, String> {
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
