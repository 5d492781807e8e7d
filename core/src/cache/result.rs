//! A node's result: its outputs by port, and the entry bytes they are stored as.

use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;

use super::blob::{self, BlobData, BlobRef};
use super::entry;

use super::hash::Hash;
use super::hash::Key;
use super::output::{Encoded, Output};
use super::store::Store;

/// All outputs of one node evaluation, by port.
#[derive(Clone, Default)]
pub struct NodeResult {
    pub outputs: BTreeMap<String, Output>,
}

impl NodeResult {
    pub fn bytes(&self) -> u64 {
        self.outputs.values().map(|o| o.byte_size).sum()
    }

    /// Encode every output for a persistent store: one [`entry`], and the blobs it refers
    /// to (each once), which must be stored before it. A value computed in this process is
    /// not encoded again: its encoding was kept when it was hashed.
    pub fn to_entry(&self, key: &Key) -> Result<(Vec<u8>, Vec<BlobData>), String> {
        let mut list = Vec::with_capacity(self.outputs.len());
        for (name, o) in &self.outputs {
            let (bytes, blobs) = match &o.cell.fresh {
                Some((b, bl)) => (std::borrow::Cow::Borrowed(b), bl.clone()),
                None => {
                    let v = o.value().map_err(|e| format!("output `{name}`: {e}"))?;
                    let (b, bl) = blob::encode_refs(v)
                        .map_err(|e| format!("output `{name}` cannot be encoded: {e}"))?;
                    (std::borrow::Cow::Owned(b), bl)
                }
            };
            list.push((name.as_str(), o.hash, o.byte_size, bytes, blobs));
        }
        let refs: Vec<Vec<BlobRef>> = list
            .iter()
            .map(|l| l.4.iter().map(|(r, _)| *r).collect())
            .collect();
        let outs: Vec<entry::OutputRef> = list
            .iter()
            .zip(&refs)
            .map(|((n, h, s, b, _), r)| entry::OutputRef {
                name: n,
                hash: *h,
                byte_size: *s,
                blobs: r,
                bytes: b,
            })
            .collect();
        let bytes = entry::encode(key, &outs);
        let mut blobs: Vec<BlobData> = Vec::new();
        for (r, d) in list.into_iter().flat_map(|l| l.4) {
            if !blobs.iter().any(|(b, _)| *b == r) {
                blobs.push((r, d));
            }
        }
        Ok((bytes, blobs))
    }

    /// The outputs of a verified entry, left encoded; their blobs are read from `source`
    /// when they are decoded (or taken from `held`).
    pub fn from_entry(
        e: entry::Entry,
        source: Option<Arc<dyn Store>>,
        held: &HashMap<Hash, Arc<Vec<f32>>>,
    ) -> NodeResult {
        let buf = Arc::new(e.bytes);
        let mut r = NodeResult::default();
        for o in e.outputs {
            let held = o
                .blobs
                .iter()
                .filter_map(|b| Some((b.hash, held.get(&b.hash)?.clone())))
                .collect();
            let out = Output::encoded(
                o.hash,
                o.byte_size,
                Encoded {
                    buf: buf.clone(),
                    range: o.range,
                    deflated: o.deflated,
                    blobs: o.blobs,
                    held,
                    source: source.clone(),
                },
            );
            r.outputs.insert(o.name, out);
        }
        r
    }
}
