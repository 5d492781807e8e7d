//! Sharding a render by tile rows (issue 12, balanced in issue 21): shard I/N is tile rows I,
//! I+N, I+2N, … A scene's cost is not spread evenly down the image (paper.ron: sky above, the
//! plate and the chrome sphere below), so contiguous runs of rows left one shard with most of
//! the work; interleaved rows give every shard a sample of every band of the image, and their
//! counts differ by at most one tile row. Every pixel depends only on its own samples, so a
//! shard's rows are the same bits as those rows of the whole render, and [`assemble_rows`]
//! puts them back in place.

use crate::error::RenderError;
use crate::integrator::TILE;

/// How many tile rows an image `height` pixels high has: the most shards it splits into.
pub fn tile_rows(height: u32) -> u32 {
    height.div_ceil(TILE)
}

/// Shard `index`/`count`'s tile rows: index, index + count, index + 2·count, …
pub fn shard_tile_rows(height: u32, index: usize, count: usize) -> Result<Vec<u32>, RenderError> {
    let tile_rows = tile_rows(height) as usize;
    if count == 0 || index >= count || count > tile_rows {
        return Err(RenderError::invalid(format!(
            "shard {index}/{count}: a {height}-pixel-high image splits into 1..={tile_rows} shards"
        )));
    }
    Ok((index..tile_rows)
        .step_by(count)
        .map(|t| t as u32)
        .collect())
}

/// The image rows (first, end) that each of `tile_rows` covers, in that order.
pub fn pixel_row_spans(height: u32, tile_rows: &[u32]) -> Vec<(usize, usize)> {
    let h = height as usize;
    tile_rows
        .iter()
        .map(|&t| {
            let y0 = (t * TILE) as usize;
            (y0, (y0 + TILE as usize).min(h))
        })
        .collect()
}

/// One shard's part of an image: the pixel rows of its spans, one after the other.
#[derive(Clone, Copy, Debug)]
pub struct ShardPart<'a> {
    pub values: &'a [f32],
    /// (first, end) image rows, as [`pixel_row_spans`] gives them.
    pub spans: &'a [(usize, usize)],
}

/// A `height`-row image of `row` values per row from its shards' parts. The caller checks
/// that every part holds exactly its spans' rows.
pub fn assemble_rows(row: usize, height: usize, parts: &[ShardPart]) -> Vec<f32> {
    let mut data = vec![0.0f32; height * row];
    for ShardPart { values, spans } in parts {
        let mut at = 0;
        for &(y0, y1) in spans.iter() {
            let len = (y1 - y0) * row;
            data[y0 * row..y1 * row].copy_from_slice(&values[at..at + len]);
            at += len;
        }
    }
    data
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_interleave_tile_rows_and_assemble_back_in_place() {
        // By hand: 50 rows are 4 tile rows (16, 16, 16, 2); 2 shards take {0, 2} and {1, 3}.
        assert_eq!(tile_rows(50), 4);
        assert_eq!(shard_tile_rows(50, 0, 2).unwrap(), vec![0, 2]);
        assert_eq!(shard_tile_rows(50, 1, 2).unwrap(), vec![1, 3]);
        assert_eq!(pixel_row_spans(50, &[1, 3]), vec![(16, 32), (48, 50)]);
        for (index, count) in [(0, 5), (3, 3), (0, 0)] {
            assert!(shard_tile_rows(50, index, count).is_err());
        }
        // Round trip: split an image whose value is its row number, assemble, compare.
        let whole: Vec<f32> = (0..50).flat_map(|y| [y as f32; 3]).collect();
        let spans: Vec<Vec<(usize, usize)>> = (0..3)
            .map(|i| pixel_row_spans(50, &shard_tile_rows(50, i, 3).unwrap()))
            .collect();
        let parts: Vec<Vec<f32>> = spans
            .iter()
            .map(|s| {
                s.iter()
                    .flat_map(|&(a, b)| whole[a * 3..b * 3].to_vec())
                    .collect()
            })
            .collect();
        let refs: Vec<ShardPart> = parts
            .iter()
            .zip(&spans)
            .map(|(p, s)| ShardPart {
                values: p,
                spans: s,
            })
            .collect();
        assert_eq!(assemble_rows(3, 50, &refs), whole);
    }
}
