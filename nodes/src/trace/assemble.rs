//! Putting a sharded `nband_trace` render back together: each shard's `image`, `mask`, `spp`,
//! `albedo` and `normal` rows in place (`specgraph_render::shards` does the arithmetic),
//! checked to tile the whole image, and the whole image's mean spp and firefly tallies.

use specgraph_core::{NodeError, Outputs, Value};
use specgraph_render::shards;

use super::firefly_report;
use super::prepare::node_error;

/// The whole outputs of a `width × height` render from its shards' outputs (shard I of N
/// holds tile rows I, I+N, …, `specgraph_render::shards`), and the whole image's
/// `nband_trace.mean_spp` and firefly attributes.
pub fn assemble_shards(
    width: u32,
    height: u32,
    parts: Vec<Outputs>,
    clamp_indirect: Option<f64>,
    regularise: Option<f64>,
) -> Result<Outputs, NodeError> {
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
    let mut shard_attrs = Vec::with_capacity(count);
    for p in &parts {
        if let Some(Value::Image(img)) = p.map.get("image") {
            shard_attrs.push(img.attrs.clone());
        }
    }
    for port in ["image", "mask", "spp", "albedo", "normal"] {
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
        // Features not asked for (`features: false`) are 0×0 in every shard, and in the whole.
        if port != "image" && images.iter().all(|i| i.width == 0 && i.height == 0) {
            out.map.insert(port.into(), Value::Image(first.clone()));
            continue;
        }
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
        // The whole render's firefly tallies: the shards' integer sums.
        let refs: Vec<_> = shard_attrs.iter().collect();
        if let Some(total) = firefly_report::merged(&refs) {
            firefly_report::record(&mut image.attrs, &total, clamp_indirect, regularise);
        }
    }
    Ok(out)
}

/// The `nband_trace.mean_spp` attribute: the mean of a per-pixel spp map, to 3 decimals.
pub fn mean_spp(spp: &[f32]) -> String {
    let total: u64 = spp.iter().map(|&s| s as u64).sum();
    format!("{:.3}", total as f64 / spp.len().max(1) as f64)
}
