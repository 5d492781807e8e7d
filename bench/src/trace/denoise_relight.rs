//! The `denoise` section's colour figures: a 6-band frame relit through Step B's nodes
//! (`wiener_estimate` → `illuminant_multiply` → `to_xyz`, as `specgraph relight` runs them),
//! its mean CIEDE2000 against the reference's, and the side-by-side sRGB picture.

use specgraph_nodes::colour::illuminant_multiply::IlluminantMultiply;
use specgraph_nodes::colour::to_xyz::ToXyz;
use specgraph_spectra::colour::difference::delta_e_ciede2000;
use specgraph_spectra::colour::lab::xyz_to_lab;

use super::common::*;
use super::peer::illuminant_values;

/// The illuminants of the relight figure: (the project's spec, the name printed).
pub(super) const RELIGHT_ILLUMINANTS: [(&str, &str); 3] =
    [("D65", "D65"), ("A", "A"), ("FL11", "F11")];

impl StepB {
    /// XYZ (a perfect diffuser under the illuminant at Y = 100) of every pixel of a 6-band
    /// frame relit under `spec`.
    pub(super) fn xyz(&self, frame: &[f32], w: u32, h: u32, spec: &str) -> Vec<f32> {
        let image = Image::new(w as usize, h as usize, self.bands.clone(), frame.to_vec());
        let estimated = eval(
            &WienerEstimate::default(),
            Inputs::new()
                .with("image", Value::Image(image))
                .with("matrix", self.wiener.clone()),
            "out",
        );
        let illuminant = eval(
            &IlluminantNode {
                spec: spec.into(),
                ..Default::default()
            },
            Inputs::new(),
            "out",
        );
        let lit = eval(
            &IlluminantMultiply {},
            Inputs::new()
                .with("image", estimated)
                .with("illuminant", illuminant.clone()),
            "out",
        );
        let xyz = eval(
            &ToXyz {
                observer: Observer::CIE1931_2,
                integration: Default::default(),
            },
            Inputs::new()
                .with("spectra", lit)
                .with("illuminant", illuminant),
            "out",
        );
        match xyz {
            Value::Image(i) => i.materialize().data.to_vec(),
            _ => panic!("to_xyz: not an image"),
        }
    }
}

/// The white `spec`'s Lab is taken against: the perfect diffuser's XYZ under it, scaled so its
/// Y is the reference's 99th-percentile Y (the frame is radiance of a sky-lit scene, brighter
/// than a diffuser under the illuminant; the same exposure `specgraph relight --y-white` sets).
pub(super) fn lab_white(reference_xyz: &[f32], spec: &str) -> [f64; 3] {
    let cmfs = match Observer::CIE1931_2.cmfs(&grid()) {
        Ok(c) => c,
        Err(e) => panic!("CMFs: {e}"),
    };
    let white = TristimulusWeights::new(&cmfs, &illuminant_values(spec)).white;
    let y = percentile_y(reference_xyz, 0.99);
    white.map(|c| c * y / white[1])
}

fn percentile_y(xyz: &[f32], q: f64) -> f64 {
    let mut ys: Vec<f32> = xyz.chunks_exact(3).map(|p| p[1]).collect();
    ys.sort_by(|a, b| a.total_cmp(b));
    let i = ((ys.len() as f64 - 1.0) * q).round() as usize;
    ys.get(i).map_or(100.0, |&y| (y as f64).max(1e-6))
}

/// Mean ΔE00 of `a` against `b` (XYZ, 3 per pixel) over the selected pixels.
pub(super) fn mean_delta_e(
    a: &[f32],
    b: &[f32],
    white: [f64; 3],
    keep: &dyn Fn(usize) -> bool,
) -> f64 {
    let lab = |p: &[f32]| xyz_to_lab([p[0] as f64, p[1] as f64, p[2] as f64], white);
    let (mut sum, mut n) = (0.0, 0usize);
    for (i, (x, y)) in a.chunks_exact(3).zip(b.chunks_exact(3)).enumerate() {
        if keep(i) {
            sum += delta_e_ciede2000(lab(x), lab(y));
            n += 1;
        }
    }
    sum / n.max(1) as f64
}

/// 8-bit sRGB of XYZ pixels with `white` (Lab's white) shown as display white: XYZ scaled to
/// Y = 1 at the white, IEC 61966-2-1's matrix and curve, clipped.
pub(super) fn srgb8(xyz: &[f32], white: [f64; 3]) -> Vec<u8> {
    const M: [[f64; 3]; 3] = [
        [3.2406, -1.5372, -0.4986],
        [-0.9689, 1.8758, 0.0415],
        [0.0557, -0.2040, 1.0570],
    ];
    let curve = |v: f64| {
        let v = v.clamp(0.0, 1.0);
        let s = if v <= 0.003_130_8 {
            12.92 * v
        } else {
            1.055 * v.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0).round() as u8
    };
    xyz.chunks_exact(3)
        .flat_map(|p| {
            let v = [p[0], p[1], p[2]].map(|c| c as f64 / white[1]);
            M.map(|r| curve(r[0] * v[0] + r[1] * v[1] + r[2] * v[2]))
        })
        .collect()
}

/// Frames of the same size (8-bit RGB) side by side with a `gap`-pixel black gutter, as one
/// PNG.
pub(super) fn side_by_side_png(frames: &[Vec<u8>], w: u32, h: u32, gap: usize) -> Vec<u8> {
    let (w, h) = (w as usize, h as usize);
    let total_w = frames.len() * w + gap * frames.len().saturating_sub(1);
    let mut rgb = vec![0u8; total_w * h * 3];
    for (k, f) in frames.iter().enumerate() {
        let x0 = k * (w + gap);
        for y in 0..h {
            let dst = (y * total_w + x0) * 3;
            rgb[dst..dst + w * 3].copy_from_slice(&f[y * w * 3..(y + 1) * w * 3]);
        }
    }
    match specgraph_formats::png::rgb8_png(total_w, h, &rgb) {
        Ok(b) => b,
        Err(e) => panic!("PNG: {e}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const D65_WHITE: [f64; 3] = [95.047, 100.0, 108.883];

    #[test]
    fn srgb_shows_white_as_white_and_mid_grey_at_its_code() {
        // 18 % of the white is linear 0.18, sRGB-encoded 0.4614 → code 118 (IEC 61966-2-1).
        let grey = D65_WHITE.map(|c| (0.18 * c) as f32);
        let white = D65_WHITE.map(|c| c as f32);
        let px = srgb8(&[white, grey, [0.0; 3]].concat(), D65_WHITE);
        for c in &px[0..3] {
            assert!(*c >= 254, "white shown as {:?}", &px[0..3]);
        }
        for c in &px[3..6] {
            assert!((117..=119).contains(c), "mid grey shown as {:?}", &px[3..6]);
        }
        assert_eq!(&px[6..9], &[0, 0, 0]);
    }

    #[test]
    fn frames_are_placed_left_to_right_with_a_black_gutter() {
        let (w, h, gap) = (3u32, 2u32, 1usize);
        let frame = |v: u8| vec![v; (w * h * 3) as usize];
        let png = side_by_side_png(&[frame(10), frame(20), frame(30)], w, h, gap);
        let img = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!((img.width(), img.height()), (3 * w + 2, h));
        let at = |x: u32| img.get_pixel(x, 1).0[0];
        assert_eq!(
            [at(0), at(2), at(3), at(4), at(7), at(10)],
            [10, 10, 0, 20, 0, 30]
        );
    }

    #[test]
    fn delta_e_is_zero_on_equal_pixels_and_counts_only_the_kept_ones() {
        let a = [50.0f32, 50.0, 50.0, 20.0, 30.0, 40.0];
        let mut b = a;
        b[3] = 60.0;
        assert_eq!(mean_delta_e(&a, &a, D65_WHITE, &|_| true), 0.0);
        assert_eq!(mean_delta_e(&a, &b, D65_WHITE, &|i| i == 0), 0.0);
        // Two pixels, one equal: the mean is half the differing pixel's ΔE00.
        let one = mean_delta_e(&a[3..], &b[3..], D65_WHITE, &|_| true);
        assert!(one > 1.0);
        let both = mean_delta_e(&a, &b, D65_WHITE, &|_| true);
        assert!((both - one / 2.0).abs() < 1e-12, "{both} vs {one}/2");
    }
}
