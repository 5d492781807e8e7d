//! `filmic_tone` — a filmic tone curve for HDR results (example plugin).
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `exposure` | `0.0` | exposure adjustment in stops, applied before the curve |
//! | `curve` | `Aces` | `Aces` (Narkowicz 2015 fit of the ACES RRT+ODT) or `Hable` (Uncharted 2, white point 11.2) |
//!
//! Input `image`: any linear image (display RGB or bands). Output `out`: the same layout, every
//! channel mapped through the curve into [0, 1]. Rows run on the host's thread pool; the output
//! is written straight into a host-allocated buffer.

use serde::{Deserialize, Serialize};
use specgraph_plugin_sdk::*;

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum Curve {
    #[default]
    Aces,
    Hable,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FilmicTone {
    pub exposure: f32,
    pub curve: Curve,
}

/// Narkowicz (2015), "ACES Filmic Tone Mapping Curve": f(x) = x(2.51x + 0.03) / (x(2.43x + 0.59) + 0.14).
pub fn aces(x: f32) -> f32 {
    let x = x.max(0.0);
    ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
}

/// Hable (2010), the Uncharted 2 operator, normalised so that the white point W = 11.2 maps to 1.
pub fn hable(x: f32) -> f32 {
    fn h(x: f32) -> f32 {
        let (a, b, c, d, e, f) = (0.15, 0.50, 0.10, 0.20, 0.02, 0.30);
        ((x * (a * x + c * b) + d * e) / (x * (a * x + b) + d * f)) - e / f
    }
    (h(x.max(0.0)) / h(11.2)).clamp(0.0, 1.0)
}

impl PluginNode for FilmicTone {
    const TYPE: &'static str = "filmic_tone";
    const VERSION: u32 = 1;
    const DOC: &'static str = "A filmic tone curve (ACES fit or Hable) for HDR images, per channel, after an exposure in stops.";

    fn inputs() -> Vec<Port> {
        vec![Port::input("image", PortType::Image, "a linear HDR image")]
    }
    fn outputs() -> Vec<Port> {
        vec![Port::output(
            "out",
            PortType::Image,
            "the tone-mapped image, in [0, 1]",
        )]
    }
    fn check(&self) -> Result<(), String> {
        if !self.exposure.is_finite() || self.exposure.abs() > 30.0 {
            return Err(format!(
                "exposure {} stops is out of range (±30)",
                self.exposure
            ));
        }
        Ok(())
    }
    fn evaluate(&self, cx: &Context, inputs: &Inputs) -> Result<Outputs, String> {
        let img = inputs.image("image")?;
        let gain = 2f32.powf(self.exposure);
        let curve = match self.curve {
            Curve::Aces => aces,
            Curve::Hable => hable,
        };
        let row = img.width * img.channels;
        let out = cx.alloc_image("out", img.width, img.height, img.channels, &img.layout)?;
        // Each row is written by exactly one iteration: the result does not depend on threads.
        let out_ptr = RowWriter(out.as_mut_ptr());
        let src = img.data;
        cx.parallel_for(img.height, |y| {
            let dst = out_ptr.row(y, row);
            for (d, s) in dst.iter_mut().zip(&src[y * row..(y + 1) * row]) {
                *d = curve(s * gain);
            }
        });
        Ok(Outputs::new())
    }
}

/// Hands each parallel iteration its own row of the output buffer.
struct RowWriter(*mut f32);
// SAFETY: iterations write disjoint rows.
unsafe impl Sync for RowWriter {}
impl RowWriter {
    #[allow(clippy::mut_from_ref)]
    fn row(&self, y: usize, len: usize) -> &mut [f32] {
        // SAFETY: row y of a buffer of height × len floats, written by iteration y only.
        unsafe { std::slice::from_raw_parts_mut(self.0.add(y * len), len) }
    }
}

declare_plugin!(name: "filmic", version: "0.1.0", nodes: [FilmicTone]);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_curves_hit_their_published_anchor_points() {
        // Narkowicz's fit: f(0) = 0, and it saturates to 2.51/2.43 > 1 before the clamp.
        assert_eq!(aces(0.0), 0.0);
        assert!((aces(0.18) - 0.2669).abs() < 1e-3, "{}", aces(0.18));
        assert_eq!(aces(100.0), 1.0);
        // Hable's operator maps its white point to 1 by construction.
        assert!((hable(11.2) - 1.0).abs() < 1e-6);
        assert!(hable(0.0).abs() < 1e-6);
        // Both are monotonic on [0, 16].
        let xs: Vec<f32> = (0..1600).map(|i| i as f32 * 0.01).collect();
        for f in [aces as fn(f32) -> f32, hable] {
            assert!(xs.windows(2).all(|w| f(w[1]) >= f(w[0])));
        }
    }
}
