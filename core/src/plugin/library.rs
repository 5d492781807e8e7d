//! A loaded plugin library: never unloaded, so its code outlives every node that uses it.

use std::path::PathBuf;

use specgraph_plugin_sdk::abi::*;

/// A loaded plugin library.
pub(super) struct PluginLib {
    pub(super) path: PathBuf,
    pub(super) name: String,
    pub(super) version: String,
    pub(super) descriptor: &'static SgPluginDescriptor,
}

// SAFETY: the descriptor is immutable static data in a library that is never unloaded, and the
// plugin's functions are required by the ABI to be callable from any thread.
unsafe impl Send for PluginLib {}

unsafe impl Sync for PluginLib {}
