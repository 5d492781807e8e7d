//! Putting a sharded `nband_trace` render back together: each shard's `image`, `mask` and
//! `spp` rows in place (`specgraph_render::shards` does the arithmetic), checked to tile the
//! whole image, and the whole image's mean spp.

use specgraph_core::{NodeError, Outputs, Value};
use specgraph_render::shards;

use super::prepare::node_error;

/// The whole `image`, `mask` and `spp` of a `width × height` render from its shards' outputs
/// (shard I of N holds tile rows I, I+N, …, `specgraph_render::shards`), and the whole
/// image's `nband_trace.mean_spp`.
pub fn assemble_shards(width: u32, height: u32, parts: Vec<Outputs>) -> Result<Outputs, NodeError> {
    let count = parts.len();
    if count == 0 {
        return Err(NodeError::invalid("no shards to assemble"));
    }
    let (w, h) = (width as usize, height as usize);
    // Each shard's tile rows, in the order its image holds them, as (first, last) image
    // rows.
    let mut shard_rows = Vec::with_capacity(count);
    for index in 0..count {
        let rows = shards::shard_tile_rows(height, index, count).map_err(node_error)?;
        shard_rows.push(shards::pixel_row_spans(height, &rows));
    }
    let mut out = Outputs::default();
    for port in ["image", "mask", "spp"] {
        let mut images = Vec::with_capacity(count);
        for (i, p) in parts.iter().enumerate() {
            match p.map.get(port) {
                Some(Value::Image(img)) => images.push(img),
                _ => {
                    return Err(NodeError::invalid(format!(
                        "shard {i}/{count} has no `{port}` image"
                    )))
                }
            }
        }
        let first = images[0];
        let c = first.data.len() / (first.width * first.height).max(1);
        let fits = images.iter().zip(&shard_rows).all(|(img, spans)| {
            let rows: usize = spans.iter().map(|(a, b)| b - a).sum();
            img.width == w
                && img.height == rows
                && img.layout == first.layout
                && img.data.len() == w * rows * c
        });
        if !fits || c == 0 {
            return Err(NodeError::invalid(format!(
                "the shards' `{port}` images do not tile a {width}×{height} image"
            )));
        }
        let placed: Vec<shards::ShardPart> = images
            .iter()
            .zip(&shard_rows)
            .map(|(img, spans)| shards::ShardPart {
                values: &img.data,
                spans,
            })
            .collect();
        let data = shards::assemble_rows(w * c, h, &placed);
        let mut whole = first.clone();
        whole.height = h;
        whole.data = std::sync::Arc::new(data);
        out.map.insert(port.into(), Value::Image(whole));
    }
    // The whole image's mean spp, as `render_tiles` writes it (an exact integer sum).
    if let (Some(Value::Image(spp)), Some(Value::Image(image))) =
        (out.map.get("spp").cloned(), out.map.get_mut("image"))
    {
        image
            .attrs
            .insert("nband_trace.mean_spp".into(), mean_spp(&spp.data));
    }
    Ok(out)
}

/// The `nband_trace.mean_spp` attribute: the mean of a per-pixel spp map, to 3 decimals.
pub fn mean_spp(spp: &[f32]) -> String {
    let total: u64 = spp.iter().map(|&s| s as u64).sum();
    format!("{:.3}", total as f64 / spp.len().max(1) as f64)
}
