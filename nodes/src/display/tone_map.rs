//! `tone_map` — a look at HDR data: an HDR merge, a camera-RGB or linear-RGB image → a viewable
//! sRGB-encoded image for `write_image` to a `.png`.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `exposure` | `0.0` | exposure in stops: the linear values are multiplied by 2^exposure (after `auto_exposure`) |
//! | `auto_exposure` | `true` | first scale so the log-average luminance is 0.18 (Reinhard et al. 2002's "key" of a normal scene), so an HDR merge in relative units is neither black nor white; `false` = the values as they are |
//! | `curve` | `Filmic` | `Filmic` (Narkowicz's fit of the ACES RRT + ODT, 2016: a toe and a soft shoulder), `Reinhard` (x / (1 + x), Reinhard et al. 2002 eq. 3), `Clip` (no curve: clipped at 1) |
//!
//! Input `image`: 1 or 3 channels of linear values — `hdr_merge`'s camera RGB, linear display
//! RGB (`display` with any encoding but `U8`/`U16`/`F32` done: its deferred images are linear),
//! or CIE XYZ (converted to linear sRGB, colorimetrically, Y of its white = 1). Spectral images
//! are refused (`to_xyz` them first: a spectrum has no RGB without an observer), and so are
//! already-encoded display values. Output `out`: an image in the layout `DisplayRgb { srgb,
//! encoded }` (or one `Y` channel) with values in [0, 1], which `write_image` writes to PNG code
//! for code.
//!
//! The maths, per pixel: v = 2^exposure · s · x per channel, where s = 0.18 / exp(mean ln(δ + Y))
//! (Reinhard et al. 2002 eq. 1, δ = 1e-6, Y the Rec. 709 luminance 0.2126 R + 0.7152 G +
//! 0.0722 B — for camera RGB an approximation, it only sets the exposure) or 1; then the curve
//! per channel (neutral stays neutral; saturated highlights drift towards white, as in film),
//! then the sRGB encoding (IEC 61966-2-1). Camera RGB is shown as if it were linear sRGB: that
//! is right for the display-referred models (`builtin:srgb`) and a preview otherwise.

use serde::{Deserialize, Serialize};
use specgraph_core::{
    ChannelLayout, EvalContext, Image, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Value,
};

use specgraph_spectra::colour::adaptation::mat3_vec;
use specgraph_spectra::display::deferred::ATTR as DISPLAY_ENCODING;
use specgraph_spectra::display::profile::{DisplayProfile, Transfer};

pub const DOC: &str =
    "A viewable sRGB image from HDR data (an hdr_merge, camera RGB, linear RGB or \
XYZ): exposure in stops (after an automatic 0.18 log-average key unless `auto_exposure: false`), a \
`Filmic` (ACES fit), `Reinhard` or `Clip` curve per channel, then the sRGB encoding. Write it with \
`write_image` to a .png. Params: exposure, auto_exposure, curve.";

/// The tone curve. In RON a bare identifier: `curve: Reinhard`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum ToneCurve {
    #[default]
    Filmic,
    Reinhard,
    Clip,
}

impl ToneCurve {
    /// Linear scene value (≥ 0) → display-linear value in [0, 1].
    pub fn apply(self, x: f64) -> f64 {
        let x = if x.is_finite() { x.max(0.0) } else { 0.0 };
        match self {
            // Narkowicz (2016), "ACES Filmic Tone Mapping Curve": a rational fit of the ACES
            // reference rendering + sRGB output transform, input pre-scaled by 0.6 as he
            // suggests so that 0.18 stays close to mid grey.
            ToneCurve::Filmic => {
                let x = 0.6 * x;
                (x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
            }
            ToneCurve::Reinhard => x / (1.0 + x),
            ToneCurve::Clip => x.min(1.0),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ToneMap {
    pub exposure: f64,
    pub auto_exposure: bool,
    pub curve: ToneCurve,
}

impl Default for ToneMap {
    fn default() -> Self {
        ToneMap {
            exposure: 0.0,
            auto_exposure: true,
            curve: ToneCurve::Filmic,
        }
    }
}

/// Rec. 709 / sRGB luminance weights (ITU-R BT.709-6 item 3.2).
const LUMA: [f64; 3] = [0.2126, 0.7152, 0.0722];
/// The key of a normal-key scene (Reinhard et al. 2002 §2).
const KEY: f64 = 0.18;

impl ToneMap {
    /// The factor the linear values are multiplied by before the curve.
    fn scale(&self, px: &[f32], channels: usize) -> f64 {
        let mut s = 2f64.powf(self.exposure);
        if self.auto_exposure {
            // Sequential f64 sum: the same bits on any thread count.
            let (mut sum, mut n) = (0.0f64, 0usize);
            for p in px.chunks_exact(channels) {
                let y = if channels == 3 {
                    (0..3).map(|c| LUMA[c] * f64::from(p[c])).sum::<f64>()
                } else {
                    f64::from(p[0])
                };
                if y.is_finite() {
                    sum += (1e-6 + y.max(0.0)).ln();
                    n += 1;
                }
            }
            if n > 0 {
                let log_avg = (sum / n as f64).exp();
                if log_avg > 1e-5 {
                    s *= KEY / log_avg;
                }
            }
        }
        s
    }
}

impl Node for ToneMap {
    const TYPE: &'static str = "tone_map";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::input(
            "image",
            PortType::Image,
            "linear HDR values: camera RGB, linear RGB or XYZ (1 or 3 channels)",
        )]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output(
            "out",
            PortType::Image,
            "sRGB-encoded values in 0..1 (write_image → .png)",
        )]
    }
    fn check(&self) -> Result<(), String> {
        if !self.exposure.is_finite() || self.exposure.abs() > 64.0 {
            return Err(format!(
                "`exposure` is in stops and must be within ±64, got {}",
                self.exposure
            ));
        }
        Ok(())
    }

    fn evaluate(&self, _ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        self.check().map_err(NodeError::Invalid)?;
        let img = inputs.image("image")?;
        let layout = img.logical_layout().clone();
        let to_rgb =
            match &layout {
                ChannelLayout::Spectral(_) | ChannelLayout::Bands(_) => {
                    return Err(NodeError::invalid(format!(
                        "`image` is {}: a spectrum has no RGB without an observer — connect \
                     `to_xyz` (and `display` for a chosen display) first",
                        layout.describe()
                    )))
                }
                ChannelLayout::DisplayRgb { encoded: true, .. } => return Err(NodeError::invalid(
                    "`image` is already display-encoded; tone-map linear values (an HDR merge, \
                     `display` with `encoding: Linear`, or XYZ)",
                )),
                ChannelLayout::Xyz { white, .. } => {
                    let srgb = DisplayProfile::builtin("srgb").map_err(NodeError::invalid)?;
                    let y = if white[1] > 0.0 { white[1] } else { 1.0 };
                    Some(srgb.xyz_to_rgb.map(|r| r.map(|v| v / y)))
                }
                _ => None,
            };
        let ch = layout.channels();
        if ch != 1 && ch != 3 {
            return Err(NodeError::invalid(format!(
                "`image` has {ch} channels ({}); tone_map takes 1 or 3",
                layout.describe()
            )));
        }
        let m = img.materialize();
        let mut lin: Vec<f32> = m.data.to_vec();
        if let Some(mat) = to_rgb {
            for p in lin.chunks_exact_mut(3) {
                let v = mat3_vec(&mat, [0, 1, 2].map(|c| f64::from(p[c])));
                for (o, x) in p.iter_mut().zip(v) {
                    *o = x as f32;
                }
            }
        }
        let s = self.scale(&lin, ch);
        let srgb = Transfer::Srgb;
        for v in lin.iter_mut() {
            *v = srgb.encode(0, self.curve.apply(s * f64::from(*v))) as f32;
        }
        let out_layout = if ch == 3 {
            ChannelLayout::DisplayRgb {
                space: "srgb".into(),
                encoded: true,
            }
        } else {
            ChannelLayout::Named(vec!["Y".into()])
        };
        let mut out = Image::new(img.width, img.height, out_layout, lin);
        out.attrs = img.attrs.clone();
        out.attrs.remove(DISPLAY_ENCODING);
        out.attrs.insert(
            "tone_map".into(),
            format!(
                "{:?}, ×{s:.6e} ({} stops{})",
                self.curve,
                self.exposure,
                if self.auto_exposure {
                    ", auto key 0.18"
                } else {
                    ""
                }
            ),
        );
        Ok(Outputs::one("out", Value::Image(out)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::SpectralGrid;
    use std::path::Path;

    fn run(node: &ToneMap, img: Image) -> Result<Image, NodeError> {
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, Path::new("."));
        let mut out = node.evaluate(&ctx, &Inputs::new().with("image", Value::Image(img)))?;
        match out.take("out") {
            Some(Value::Image(i)) => Ok(i),
            _ => panic!("no image"),
        }
    }

    fn rgb(px: &[[f32; 3]]) -> Image {
        Image::new(
            px.len(),
            1,
            ChannelLayout::CameraRgb {
                camera: "srgb".into(),
            },
            px.iter().flatten().copied().collect(),
        )
    }

    fn srgb_decode(e: f32) -> f64 {
        Transfer::Srgb.decode(0, f64::from(e))
    }

    #[test]
    fn the_curves_match_their_formulas() {
        // Analytic: Reinhard x/(1+x) at 1 stop over 1.0 is 2/3; Clip keeps 0.5 and clips 4;
        // Filmic is 0 at 0, monotone, below 1 at 1 and saturates to 1 well above it.
        let manual = |curve| ToneMap {
            exposure: 1.0,
            auto_exposure: false,
            curve,
        };
        let out = run(&manual(ToneCurve::Reinhard), rgb(&[[1.0, 0.25, 0.0]])).unwrap();
        assert!((srgb_decode(out.data[0]) - 2.0 / 3.0).abs() < 1e-6);
        assert!((srgb_decode(out.data[1]) - 1.0 / 3.0).abs() < 1e-6);
        assert_eq!(out.data[2], 0.0);
        let out = run(&manual(ToneCurve::Clip), rgb(&[[0.25, 2.0, 0.0]])).unwrap();
        assert!((srgb_decode(out.data[0]) - 0.5).abs() < 1e-6);
        assert_eq!(out.data[1], 1.0);
        let f = |x: f64| ToneCurve::Filmic.apply(x);
        assert_eq!(f(0.0), 0.0);
        let xs: Vec<f64> = (0..200).map(|k| 0.05 * k as f64).collect();
        assert!(xs.windows(2).all(|w| f(w[1]) >= f(w[0])));
        assert!(f(1.0) < 1.0 && f(100.0) == 1.0 && f(f64::NAN) == 0.0);
        assert_eq!(
            out.layout,
            ChannelLayout::DisplayRgb {
                space: "srgb".into(),
                encoded: true
            }
        );
    }

    #[test]
    fn auto_exposure_puts_the_log_average_at_the_key_and_ignores_the_scale() {
        // Reinhard et al. 2002 eq. 1: a uniform grey y of any radiance maps to 0.18 · y / (y + δ)
        // before the curve (δ = 1e-6 keeps black pixels finite), so the merged image's arbitrary
        // scale does not matter; a neutral stays neutral.
        let node = ToneMap {
            curve: ToneCurve::Clip,
            ..Default::default()
        };
        for scale in [1e-3f32, 1.0, 250.0] {
            let out = run(&node, rgb(&[[scale; 3], [scale; 3]])).unwrap();
            let s = f64::from(scale);
            let want = 0.18 * s / (s + 1e-6);
            for v in out.data.iter() {
                assert!((srgb_decode(*v) - want).abs() < 1e-5, "{scale}: {v}");
            }
        }
        let two_stops = ToneMap {
            exposure: 2.0,
            ..node
        };
        let out = run(&two_stops, rgb(&[[3.0; 3]])).unwrap();
        assert!((srgb_decode(out.data[0]) - 0.72).abs() < 1e-5);
    }

    #[test]
    fn xyz_is_shown_as_srgb_and_spectra_are_refused() {
        // The D65 white at Y = 100 (the layout's white) is sRGB white: equal channels.
        let white = [95.047, 100.0, 108.883];
        let img = Image::new(
            1,
            1,
            ChannelLayout::Xyz {
                observer: "CIE 1931 2°".into(),
                white,
            },
            white.iter().map(|&v| v as f32).collect(),
        );
        let node = ToneMap {
            auto_exposure: false,
            curve: ToneCurve::Clip,
            ..Default::default()
        };
        let out = run(&node, img).unwrap();
        assert!(
            out.data.iter().all(|v| (v - 1.0).abs() < 1e-3),
            "{:?}",
            out.data
        );
        let spectral = Image::new(
            1,
            1,
            ChannelLayout::Spectral(SpectralGrid::DEFAULT),
            vec![0.5; 81],
        );
        let e = run(&node, spectral).unwrap_err().to_string();
        assert!(e.contains("to_xyz"), "{e}");
        let bad = ToneMap {
            exposure: f64::NAN,
            ..Default::default()
        };
        assert!(bad.check().unwrap_err().contains("stops"));
    }
}
