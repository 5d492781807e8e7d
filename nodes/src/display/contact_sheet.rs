//! A labelled contact sheet: several PNGs (one per value of a `--sweep`) tiled in a grid, each
//! with its label underneath, so a relighting sweep can be compared at a glance.

use std::path::PathBuf;

use plotters::prelude::*;

use super::chromaticity_plot::register_font;
use specgraph_formats::png::rgb8_png;

/// Height of the label band under each tile, in pixels.
const LABEL: usize = 30;
/// Gap between tiles.
const GAP: usize = 8;
/// Largest sheet we build (pixels), so a sweep of huge renders cannot exhaust memory.
const MAX_PIXELS: usize = 1 << 27;
/// Largest tile PNG read.
const MAX_TILE_FILE_BYTES: u64 = 1 << 30;

/// One tile's pixels as 8-bit RGB.
struct Tile {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Tile {
    fn of(codes: &specgraph_capture::raster::Codes) -> Tile {
        Tile {
            width: codes.width,
            height: codes.height,
            rgb: codes.to_rgb8(),
        }
    }
}

/// Tile `tiles` (label, PNG path) into one PNG, `columns` per row (0 = a near-square grid).
pub fn contact_sheet(tiles: &[(String, PathBuf)], columns: usize) -> Result<Vec<u8>, String> {
    if tiles.is_empty() {
        return Err("a contact sheet needs at least one image".into());
    }
    let mut images = Vec::with_capacity(tiles.len());
    for (label, path) in tiles {
        // The tiles are this run's PNGs, read back bounded like every input (a path swapped
        // for a FIFO meanwhile must not hang the sweep).
        let bytes = specgraph_core::files::read_limited(path, MAX_TILE_FILE_BYTES)
            .map_err(|e| e.to_string())?;
        let codes =
            specgraph_capture::raster::decode_bytes(path, &bytes).map_err(|e| e.to_string())?;
        images.push((label.clone(), Tile::of(&codes)));
    }
    let tw = images.iter().map(|(_, i)| i.width).max().unwrap_or(1);
    let th = images.iter().map(|(_, i)| i.height).max().unwrap_or(1);
    let cols = if columns == 0 {
        (images.len() as f64).sqrt().ceil() as usize
    } else {
        columns
    }
    .clamp(1, images.len());
    let rows = images.len().div_ceil(cols);
    let (w, h) = (
        cols * tw + (cols + 1) * GAP,
        rows * (th + LABEL) + (rows + 1) * GAP,
    );
    if w.saturating_mul(h) > MAX_PIXELS {
        return Err(format!("a {w}×{h} contact sheet is too large"));
    }
    let mut buf = vec![255u8; w * h * 3];
    for (k, (_, img)) in images.iter().enumerate() {
        let (x0, y0) = (
            GAP + (k % cols) * (tw + GAP),
            GAP + (k / cols) * (th + LABEL + GAP),
        );
        for (y, row) in img.rgb.chunks_exact((img.width * 3).max(1)).enumerate() {
            let o = ((y0 + y) * w + x0) * 3;
            buf[o..o + row.len()].copy_from_slice(row);
        }
    }
    register_font()?;
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w as u32, h as u32)).into_drawing_area();
        let style = TextStyle::from(("sans-serif", 18).into_font()).color(&BLACK);
        for (k, (label, img)) in images.iter().enumerate() {
            let x = GAP + (k % cols) * (tw + GAP);
            let y = GAP + (k / cols) * (th + LABEL + GAP) + img.height + 6;
            root.draw_text(label, &style, (x as i32, y as i32))
                .map_err(|e| format!("cannot draw a label: {e}"))?;
        }
        root.present()
            .map_err(|e| format!("cannot draw the sheet: {e}"))?;
    }
    rgb8_png(w, h, &buf).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_land_where_the_grid_puts_them() {
        let dir = tempfile::tempdir().unwrap();
        let mut tiles = Vec::new();
        for (i, c) in [[255u8, 0, 0], [0, 255, 0], [0, 0, 255]].iter().enumerate() {
            let rgb: Vec<u8> = (0..20 * 10).flat_map(|_| *c).collect();
            let p = dir.path().join(format!("{i}.png"));
            std::fs::write(&p, rgb8_png(20, 10, &rgb).unwrap()).unwrap();
            tiles.push((format!("tile {i}"), p));
        }
        let png = contact_sheet(&tiles, 2).unwrap();
        let sheet = image::load_from_memory(&png).unwrap().to_rgb8();
        // 2 columns, 2 rows: width = 2·20 + 3·GAP, height = 2·(10 + LABEL) + 3·GAP.
        assert_eq!(sheet.width() as usize, 2 * 20 + 3 * GAP);
        assert_eq!(sheet.height() as usize, 2 * (10 + LABEL) + 3 * GAP);
        // The centre of each tile has its colour.
        let at = |k: usize| {
            let (x, y) = (
                GAP + (k % 2) * (20 + GAP) + 10,
                GAP + (k / 2) * (10 + LABEL + GAP) + 5,
            );
            sheet.get_pixel(x as u32, y as u32).0
        };
        assert_eq!(at(0), [255, 0, 0]);
        assert_eq!(at(1), [0, 255, 0]);
        assert_eq!(at(2), [0, 0, 255]);
        // Labels are drawn: some dark pixels in the label band under tile 0.
        let dark = (0..20u32)
            .flat_map(|x| (0..LABEL as u32).map(move |y| (x, y)))
            .filter(|&(x, y)| sheet.get_pixel(GAP as u32 + x, (GAP + 10) as u32 + y).0[0] < 128)
            .count();
        assert!(dark > 5, "no label drawn");
    }
}
