//! The ΔE00 heat-map picture of `relight_delta_e`: the per-pixel ΔE on the object in a "hot"
//! ramp (the one `delta_e` uses: monotone in luminance, so it reads in greyscale too), the rest
//! of the frame as the reference's CIELAB lightness in dim grey for context, enlarged by an
//! integer factor (nearest neighbour, so every rendered pixel stays a visible square), with a
//! colour bar and a two-line caption. Text is DejaVu Sans (the font `chromaticity_plot` ships).

use plotters::prelude::*;

use crate::colour::delta_e::hot;
use crate::display::chromaticity_plot::register_font;

/// The two caption lines.
pub struct HeatmapCaption {
    pub title: String,
    pub stats: String,
}

const CAPTION_H: usize = 46;
const BAR_W: usize = 96;
/// The enlarged picture is at least this wide (a 128-pixel render is shown ×3).
const MIN_SHOWN_WIDTH: usize = 360;
const MAX_SCALE: usize = 8;

/// Grey for a pixel off the object: L* 0..100 → 20..110 (dim, so the heat colours stand out).
fn context_grey(lightness: f64) -> u8 {
    let l = if lightness.is_finite() {
        lightness.clamp(0.0, 100.0)
    } else {
        100.0
    };
    (20.0 + 0.9 * l).round() as u8
}

/// RGB8 PNG bytes of the heat map; `de` and `lightness` are `width × height`, row-major.
pub fn heatmap_png(
    width: usize,
    height: usize,
    de: &[Option<f64>],
    lightness: &[f64],
    max: f64,
    caption: &HeatmapCaption,
) -> Result<Vec<u8>, String> {
    if de.len() != width * height || lightness.len() != width * height {
        return Err(format!(
            "{} ΔE values and {} lightness values for a {width}×{height} image",
            de.len(),
            lightness.len()
        ));
    }
    if width == 0 || height == 0 || width > 16384 || height > 16384 {
        return Err(format!("cannot draw a {width}×{height} heat map"));
    }
    register_font()?;
    let scale = MIN_SHOWN_WIDTH.div_ceil(width).clamp(1, MAX_SCALE);
    let (sw, sh) = (width * scale, height * scale);
    let (cw, ch) = (sw + BAR_W, sh + CAPTION_H);
    let mut buf = vec![255u8; cw * ch * 3];
    for y in 0..sh {
        for x in 0..sw {
            let p = (y / scale) * width + x / scale;
            let rgb = match de[p] {
                Some(v) => hot(v / max),
                None => [context_grey(lightness[p]); 3],
            };
            let o = ((y + CAPTION_H) * cw + x) * 3;
            buf[o..o + 3].copy_from_slice(&rgb);
        }
    }
    {
        let root = BitMapBackend::with_buffer(&mut buf, (cw as u32, ch as u32)).into_drawing_area();
        let e = |x: &dyn std::fmt::Display| x.to_string();
        let text = |s: &str, size: u32| (s.to_string(), ("sans-serif", size).into_font());
        let (t, f) = text(&caption.title, 16);
        root.draw(&Text::new(t, (6, 4), f)).map_err(|x| e(&x))?;
        let (t, f) = text(&caption.stats, 14);
        root.draw(&Text::new(t, (6, 24), f)).map_err(|x| e(&x))?;
        // The colour bar: ΔE = max at the top, 0 at the bottom of the picture's height.
        let (bx, by0, by1) = (sw as i32 + 14, CAPTION_H as i32 + 8, ch as i32 - 8);
        let span = (by1 - by0).max(1);
        for y in by0..by1 {
            let t = f64::from(by1 - 1 - y) / f64::from(span - 1).max(1.0);
            let [r, g, b] = hot(t);
            root.draw(&Rectangle::new(
                [(bx, y), (bx + 18, y + 1)],
                RGBColor(r, g, b).filled(),
            ))
            .map_err(|x| e(&x))?;
        }
        root.draw(&Rectangle::new([(bx, by0), (bx + 18, by1)], BLACK))
            .map_err(|x| e(&x))?;
        for k in 0..=4 {
            let v = max * f64::from(k) / 4.0;
            let y = by1 - 1 - ((f64::from(span - 1)) * f64::from(k) / 4.0).round() as i32;
            let label = if k == 4 {
                format!("≥{v:.3}")
            } else {
                format!("{v:.3}")
            };
            let label = trim_zeros(&label);
            root.draw(&PathElement::new(vec![(bx + 18, y), (bx + 23, y)], BLACK))
                .map_err(|x| e(&x))?;
            root.draw(&Text::new(
                label,
                (bx + 26, y - 6),
                ("sans-serif", 12).into_font(),
            ))
            .map_err(|x| e(&x))?;
        }
        root.draw(&Text::new(
            "ΔE00",
            (bx - 4, CAPTION_H as i32 - 12),
            ("sans-serif", 12).into_font(),
        ))
        .map_err(|x| e(&x))?;
        root.present().map_err(|x| e(&x))?;
    }
    specgraph_formats::png::rgb8_png(cw, ch, &buf).map_err(|e| e.to_string())
}

/// "2.500" → "2.5", "5.000" → "5".
fn trim_zeros(s: &str) -> String {
    if !s.contains('.') {
        return s.to_string();
    }
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn object_pixels_use_the_ramp_and_others_the_lightness_grey() {
        // A 2×1 image: pixel 0 on the object at ΔE = max/3 (the ramp's pure red, 3t = 1),
        // pixel 1 off the object at L* = 50 (grey 20 + 0.9·50 = 65). Scale 360/2 capped at 8.
        let png = heatmap_png(
            2,
            1,
            &[Some(5.0 / 3.0), None],
            &[80.0, 50.0],
            5.0,
            &HeatmapCaption {
                title: "t".into(),
                stats: "s".into(),
            },
        )
        .unwrap();
        let img = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!(img.width() as usize, 2 * 8 + BAR_W, "scale is capped at 8");
        let y = CAPTION_H as u32 + 3;
        assert_eq!(img.get_pixel(3, y).0, [255, 0, 0]);
        assert_eq!(img.get_pixel(8 + 3, y).0, [65, 65, 65]);
        assert!(heatmap_png(
            2,
            2,
            &[None],
            &[0.0],
            1.0,
            &HeatmapCaption {
                title: String::new(),
                stats: String::new()
            }
        )
        .is_err());
        assert_eq!(trim_zeros("2.500"), "2.5");
        assert_eq!(trim_zeros("≥5.000"), "≥5");
    }
}
