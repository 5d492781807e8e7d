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
//!
//! One concept per file: [`error`] ([`PluginError`]), [`discover`] (SPECGRAPH_PLUGIN_PATH and
//! registering), [`load`] (opening a library and checking its descriptor), [`library`] (a
//! loaded library, kept forever), [`node_type`] (a plugin's nodes as [`NodeType`]s and their
//! instances), [`marshal`] (values into the ABI and the outputs checked on the way back),
//! [`host`] (the host callbacks a plugin calls during an evaluation).
//!
//! [`NodeType`]: crate::node::NodeType

mod discover;
mod error;
mod host;
mod library;
mod load;
mod marshal;
mod node_type;

pub use discover::{plugins_in_path_list, register_plugin};
pub use error::PluginError;
pub use load::{load_plugin, LoadedNodes};
