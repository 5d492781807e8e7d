//! The benchmark's band-shape plot (`evaluate` section): the optimised band sets read back
//! from their `report` tables, drawn against wavelength.

use specgraph_core::SpectralGrid;
use specgraph_formats::font::register_font;
use specgraph_spectra::estimation::camera::gaussian_bands;

/// The centres and FWHMs back from the `report` table written as CSV by `write_table`
/// (`what,illuminant,value`), for the band-shape plot.
pub fn bands_from_report_csv(text: &str) -> Result<(Vec<f64>, Vec<f64>), String> {
    let (mut centres, mut fwhms) = (Vec::new(), Vec::new());
    for (i, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let [what, _, value] = f[..] else {
            return Err(format!("line {}: {} fields, expected 3", i + 1, f.len()));
        };
        let what = what.trim_matches('"');
        let v = || {
            value
                .trim()
                .parse::<f64>()
                .map_err(|_| format!("line {}: `{value}` is not a number", i + 1))
        };
        if what.ends_with(" centre nm") {
            centres.push(v()?);
        } else if what.ends_with(" fwhm nm") {
            fwhms.push(v()?);
        }
    }
    if centres.is_empty() || centres.len() != fwhms.len() {
        return Err(format!(
            "{} centres and {} FWHMs",
            centres.len(),
            fwhms.len()
        ));
    }
    Ok((centres, fwhms))
}

/// A plot of band sets (label, centres, FWHMs): one panel per set, each band's normalised
/// sensitivity against wavelength on the default grid (RGB8, 1100 × 300 per set).
pub fn band_shapes_png(sets: &[(String, Vec<f64>, Vec<f64>)]) -> Result<Vec<u8>, String> {
    use plotters::prelude::*;
    register_font()?;
    let grid = SpectralGrid::DEFAULT;
    let (w, h) = (1100u32, 300 * sets.len().max(1) as u32);
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let e = |x: &dyn std::fmt::Display| x.to_string();
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let panels = root.split_evenly((sets.len().max(1), 1));
        for (panel, (label, centres, fwhms)) in panels.iter().zip(sets) {
            let s = gaussian_bands(label, &grid, centres, fwhms)?;
            let top = s.data.iter().copied().fold(0.0f64, f64::max) * 1.1;
            let mut chart = ChartBuilder::on(panel)
                .caption(label, ("sans-serif", 18))
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(56)
                .build_cartesian_2d(grid.start..grid.end, 0.0..top.max(1e-6))
                .map_err(|x| e(&x))?;
            chart
                .configure_mesh()
                .x_desc("wavelength (nm)")
                .y_desc("weight (band sums to 1)")
                .label_style(("sans-serif", 13))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(|x| e(&x))?;
            let wl = grid.wavelengths();
            for (b, c) in centres.iter().enumerate() {
                // The band's colour: a rough hue of its centre, violet → red.
                let t = ((c - 400.0) / 300.0).clamp(0.0, 1.0);
                let col = HSLColor(0.75 * (1.0 - t), 0.85, 0.42);
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        wl.iter()
                            .zip(s.row(b))
                            .map(|(x, y)| (*x, *y))
                            .collect::<Vec<_>>(),
                        col.stroke_width(2),
                    )))
                    .map_err(|x| e(&x))?;
            }
        }
        root.present().map_err(|x| e(&x))?;
    }
    specgraph_formats::png::rgb8_png(w as usize, h as usize, &buf).map_err(|e| e.to_string())
}
