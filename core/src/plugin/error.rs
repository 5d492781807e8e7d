//! Why a plugin could not be loaded.

use std::path::PathBuf;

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
