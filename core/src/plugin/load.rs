//! Opening a plugin library and checking its descriptor: the entry symbol, magic, ABI
//! version, size, layout fingerprint, and its node descriptors.

use std::path::Path;
use std::sync::Arc;

use libloading::Library;
use specgraph_plugin_sdk::abi::*;

use crate::node::{NodeDescriptor, NodeOrigin, NodeType, PortSpec};
use crate::value::PortType;

use super::error::PluginError;
use super::library::PluginLib;
use super::node_type::PluginNodeType;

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
pub(super) struct PortsJson {
    pub(super) inputs: Vec<PortJson>,
    pub(super) outputs: Vec<PortJson>,
}

#[derive(serde::Deserialize)]
pub(super) struct PortJson {
    pub(super) name: String,
    pub(super) ty: String,
    pub(super) required: bool,
    #[serde(default)]
    pub(super) doc: String,
}
