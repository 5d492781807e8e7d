//! Finding plugins (SPECGRAPH_PLUGIN_PATH) and registering their nodes.

use std::path::{Path, PathBuf};

use crate::node::NodeOrigin;
use crate::registry::Registry;

use super::error::PluginError;
use super::load::load_plugin;

/// Platform file names of plugin libraries.
pub(super) fn is_library(p: &Path) -> bool {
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
