//! A node's cache key: what a pool job needs of its graph node, the key of its inputs'
//! contents, params, version and files, and the keys derived for its shards.

use std::path::PathBuf;
use std::sync::Arc;

use crate::cache::{Hash, Key, NodeResult, Output};
use crate::files::{digest, FileDigest};
use crate::graph::Graph;
use crate::node::{NodeOrigin, Shard};
use crate::value::{PortType, Value};

/// The cache key of one shard of the node with key `key`.
pub(super) fn shard_key(key: &Key, shard: Shard) -> Key {
    key.derive("shard", &[shard.index as u64, shard.count as u64])
}

/// The cache key of the shard count a shard run recorded for the node with key `key`.
pub(super) fn plan_key(key: &Key) -> Key {
    key.derive("shard-plan", &[])
}

/// One input edge of a job: port, place in a list port (`None` for a one-value port), value,
/// the node it comes from.
pub(super) type JobInput = (String, Option<usize>, Option<Output>, usize);

/// What a pool job needs of its graph node, owned.
pub(super) struct NodeRef {
    pub(super) id: String,
    pub(super) type_name: String,
    pub(super) version: u32,
    pub(super) origin: NodeOrigin,
    pub(super) sink: bool,
    /// The output ports that may hold a sink's file records (`Files`, or a type that includes it).
    pub(super) file_ports: Vec<String>,
    pub(super) instance: Arc<dyn crate::node::NodeInstance>,
    pub(super) grid: crate::grid::SpectralGrid,
    pub(super) base_dir: PathBuf,
}

impl NodeRef {
    pub(super) fn new(graph: &Graph, i: usize) -> NodeRef {
        let node = &graph.nodes[i];
        let d = node.node_type.descriptor();
        NodeRef {
            id: node.id.clone(),
            type_name: d.type_name.clone(),
            version: d.version,
            origin: d.origin.clone(),
            sink: d.sink,
            file_ports: d
                .outputs
                .iter()
                .filter(|p| p.ty.kinds().contains(&PortType::Files))
                .map(|p| p.name.clone())
                .collect(),
            instance: node.instance.clone(),
            grid: graph.grid,
            base_dir: graph.base_dir.clone(),
        }
    }

    /// The cache key: blake3 of type, version, origin, canonical params, grid, input content
    /// hashes and declared file contents (see [`crate::cache`] and [`crate::files`]), with the
    /// digests of the declared files, so the evaluation can tell whether one changed under it.
    pub(super) fn key(&self, inputs: &[JobInput]) -> (Key, Vec<(PathBuf, FileDigest)>) {
        let mut h = blake3::Hasher::new();
        let mut field = |tag: &str, bytes: &[u8]| {
            h.update(tag.as_bytes());
            h.update(&(bytes.len() as u64).to_le_bytes());
            h.update(bytes);
        };
        field("specgraph-key", b"1");
        field("type", self.type_name.as_bytes());
        field("version", &self.version.to_le_bytes());
        if let NodeOrigin::Plugin {
            plugin, version, ..
        } = &self.origin
        {
            field("plugin", plugin.as_bytes());
            field("plugin-version", version.as_bytes());
        }
        field("params", self.instance.canonical_params().as_bytes());
        for v in [self.grid.start, self.grid.end, self.grid.step] {
            field("grid", &v.to_le_bytes());
        }
        for (port, index, out, _) in inputs {
            field("input", port.as_bytes());
            // A list element's place is part of the key (order matters); one-value ports
            // hash as before, so existing cache entries stay valid.
            if let Some(k) = index {
                field("index", &(*k as u64).to_le_bytes());
            }
            match out {
                Some(o) => field("hash", &o.hash.0),
                None => field("absent", b""),
            }
        }
        // Declared files are already resolved (crate::files): they enter by content alone,
        // so every way of naming the graph gives one key. The path as the user wrote it is in
        // the params above.
        let files: Vec<(PathBuf, FileDigest)> = self
            .instance
            .file_dependencies(&self.base_dir)
            .into_iter()
            .map(|f| {
                let d = digest(&f);
                (f, d)
            })
            .collect();
        for (_, d) in &files {
            match d {
                FileDigest::Content(c) => field("file-content", &c.0),
                FileDigest::Unreadable => field("file-unreadable", b""),
            }
        }
        // A sink's result is the files it wrote, and relative output paths land in the graph's
        // folder: two graphs with the same text in two folders must not share a sink's entry
        // (the second would never write its files). The folder enters as its canonical path,
        // which is the same for every way of naming the graph, symlinks included.
        if self.sink && self.instance.writes_files() {
            let dir =
                std::fs::canonicalize(&self.base_dir).unwrap_or_else(|_| self.base_dir.clone());
            field("sink-folder", dir.to_string_lossy().as_bytes());
        }
        (Key::from_hasher(h), files)
    }

    /// A cached sink result is only good while the files it wrote are still there, unchanged;
    /// `Err` when a record does not decode (an entry of another build: not a result at all).
    pub(super) fn sink_is_intact(&self, r: &NodeResult) -> Result<bool, String> {
        if !self.sink {
            return Ok(true);
        }
        // Only the ports that can hold file records are decoded: a cached run of a sink such as
        // `synthetic_capture` need not decode its exposure stack to know its files are there.
        for (port, o) in r
            .outputs
            .iter()
            .filter(|(p, _)| self.file_ports.contains(p))
        {
            match o.value().map(|v| v.as_ref()) {
                Ok(Value::Files(files)) => {
                    if !files
                        .iter()
                        .all(|f| digest(&f.path) == FileDigest::Content(Hash(f.hash)))
                    {
                        return Ok(false);
                    }
                }
                Ok(_) => {}
                Err(e) => return Err(format!("output `{port}`: {e}")),
            }
        }
        Ok(true)
    }
}

impl Hash {
    pub(super) fn from_hasher(h: blake3::Hasher) -> Hash {
        Hash(*h.finalize().as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::{EvalContext, Inputs, NodeError, Outputs};

    struct Fixed;
    impl crate::node::NodeInstance for Fixed {
        fn canonical_params(&self) -> String {
            "(gain:1.0)".into()
        }
        fn evaluate(&self, _: &EvalContext, _: &Inputs) -> Result<Outputs, NodeError> {
            Ok(Outputs::default())
        }
    }

    fn node(origin: NodeOrigin) -> NodeRef {
        NodeRef {
            id: "n".into(),
            type_name: "gain".into(),
            version: 1,
            origin,
            sink: false,
            file_ports: Vec::new(),
            instance: Arc::new(Fixed),
            grid: crate::grid::SpectralGrid::DEFAULT,
            base_dir: PathBuf::from("."),
        }
    }

    fn plugin(name: &str, version: &str, path: &str) -> NodeOrigin {
        NodeOrigin::Plugin {
            plugin: name.into(),
            version: version.into(),
            path: path.into(),
        }
    }

    #[test]
    fn a_plugin_nodes_key_includes_plugin_name_and_version_but_not_its_path() {
        let k = |o| node(o).key(&[]).0;
        let base = k(plugin("filmic", "0.1.0", "/a/libfilmic.so"));
        assert_eq!(base, k(plugin("filmic", "0.1.0", "/elsewhere/copy.so")));
        assert_ne!(base, k(plugin("filmic", "0.1.1", "/a/libfilmic.so")));
        assert_ne!(base, k(plugin("other", "0.1.0", "/a/libfilmic.so")));
        assert_ne!(base, k(NodeOrigin::Builtin));
    }
}
