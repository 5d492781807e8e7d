//! `display` — XYZ (or spectral) samples or images → display RGB through a display profile.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `profile` | `"srgb"` | `srgb` (matrix derived from IEC 61966-2-1's primaries and white), `srgb_iec` (the standard's printed 4-digit matrices, as colour-science), `adobe_rgb`, `display_p3`, `rec2020`, or `primaries:<csv>` (measured R, G, B SPDs) |
//! | `transfer` | `""` | override of the profile's response: `linear`, `srgb`, `gamma:<γ>`, `bt1886[:<γ>:<Lw>:<Lb>]`, `lut:<csv>` |
//! | `adaptation` | `None` | `None` (colorimetric), `VonKries`, `Bradford`, `Cat02`, `Cat16`: source white = the input's illuminant white, destination = the display white |
//! | `gamut` | `Clip` | `Clip` or `PreserveHue` |
//! | `encoding` | `U8` | `U8`, `U16`, `F32` (encoded, unquantised), `Linear` (gamut-mapped linear RGB) |
//! | `y_white` | `100.0` | the Y that maps to display white (XYZ from `to_xyz` have Y = 100 for the perfect diffuser) |
//! | `observer` | `CIE1931_2` | for spectral inputs |
//!
//! Inputs: `colours` — Samples or an Image, XYZ or spectral (a spectral input is a reflectance
//! and needs `illuminant`; an emissive spectral input — after `illuminant_multiply` — is a
//! radiance, integrated with the CMFs only); `illuminant` (optional). Outputs: `out`, `gamut` —
//! a Table `count,out_of_gamut,fraction`.
//!
//! **Samples** are encoded here: the output has an encoded DisplayRgb layout; U8/U16 values are
//! code/255 or code/65535, so a file writer recovers the codes exactly.
//!
//! **Images are deferred** (design.md §3.3; see `display::deferred`): the display's linear part
//! is composed into the image's pending map — after `wiener_estimate → illuminant_multiply →
//! to_xyz` that makes ONE 3×N (3×(N+1) affine) map on the stored N-band pixels — and the output
//! layout is `DisplayRgb { encoded: false }` (linear, un-gamut-mapped RGB is what its pixels
//! mean). The transfer curve, gamut mode and encoding travel in the image attr
//! `display_encoding` (JSON, LUTs embedded); `write_image` to a `.png` applies map + gamut +
//! curve + quantisation in one fused pass (`encode::encode_image_u8`). The `gamut` table is
//! counted with one read-only pass over the stored pixels. `display::deferred::encoded_image`
//! gives the encoded values as an image for consumers that want numbers.

use serde::{Deserialize, Serialize};
use specgraph_core::{
    ChannelLayout, EvalContext, Inputs, LinearMap, Node, NodeError, Outputs, PortSpec, PortType,
    SampleSet, Value,
};

use specgraph_spectra::colour::adaptation::Cat;
use specgraph_spectra::colour::observer::Observer;
use specgraph_spectra::colour::xyz::{Integration, TristimulusWeights};
pub use specgraph_spectra::display::deferred::Encoding;
use specgraph_spectra::display::encode::{out_of_gamut, DisplayEncoder, Gamut};
use specgraph_spectra::display::profile::{DisplayProfile, Transfer};

pub const DOC: &str = "XYZ or spectral samples/images → display RGB: display profile (built-in \
sRGB, Adobe RGB, Display P3, Rec.2020, or measured primary spectra), chromatic adaptation, gamut \
handling (Clip, PreserveHue), response curve and 8/16-bit or float encoding, in one fused pass; \
reports the out-of-gamut fraction. Params: profile, transfer, adaptation, gamut, encoding, \
y_white, observer.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Display {
    pub profile: String,
    pub transfer: String,
    pub adaptation: Cat,
    pub gamut: Gamut,
    pub encoding: Encoding,
    pub y_white: f64,
    pub observer: Observer,
}

impl Default for Display {
    fn default() -> Self {
        Display {
            profile: "srgb".into(),
            transfer: String::new(),
            adaptation: Cat::None,
            gamut: Gamut::Clip,
            encoding: Encoding::U8,
            y_white: 100.0,
            observer: Observer::CIE1931_2,
        }
    }
}

/// The linear part of a display conversion, as a map from the input's logical layout to
/// linear display RGB, and the white it adapts from.
pub struct DisplayChain {
    pub profile: DisplayProfile,
    pub encoder: DisplayEncoder,
    /// logical input layout → linear display RGB.
    pub map: LinearMap,
}

impl Display {
    /// The profile, encoder and the linear map from `layout` (Xyz or Spectral) to linear RGB.
    pub fn chain(
        &self,
        ctx: &EvalContext,
        layout: &ChannelLayout,
        illuminant: Option<&specgraph_core::Illuminant>,
    ) -> Result<DisplayChain, NodeError> {
        self.chain_for(ctx, layout, illuminant, false)
    }

    /// As [`chain`](Self::chain); `emissive` says a spectral input is a radiance F·E (from
    /// `illuminant_multiply`), integrated with the CMFs only.
    pub fn chain_for(
        &self,
        ctx: &EvalContext,
        layout: &ChannelLayout,
        illuminant: Option<&specgraph_core::Illuminant>,
        emissive: bool,
    ) -> Result<DisplayChain, NodeError> {
        let profile = DisplayProfile::parse(&self.profile, &self.transfer, &ctx.base_dir)
            .map_err(NodeError::invalid)?;
        let transfer = match self.encoding {
            Encoding::Linear => Transfer::Linear,
            _ => profile.transfer.clone(),
        };
        let encoder = DisplayEncoder::new(transfer, self.gamut, profile.luminance());
        let (to_xyz, white) = match layout {
            ChannelLayout::Xyz { white, .. } => (None, *white),
            ChannelLayout::Spectral(grid) => {
                let illum = illuminant.ok_or_else(|| {
                    NodeError::invalid("a spectral input is a reflectance: connect `illuminant`")
                })?;
                if illum.grid != *grid {
                    return Err(NodeError::invalid(format!(
                        "input is on {grid}, the illuminant on {}",
                        illum.grid
                    )));
                }
                let w = if emissive {
                    TristimulusWeights::for_radiance(
                        self.observer,
                        illum,
                        &ctx.base_dir,
                        Integration::Auto,
                    )
                } else {
                    TristimulusWeights::for_illuminant(
                        self.observer,
                        illum,
                        &ctx.base_dir,
                        Integration::Auto,
                    )
                }
                .map_err(NodeError::invalid)?;
                (Some(w.linear_map(self.observer)), w.white)
            }
            other => {
                return Err(NodeError::invalid(format!(
                    "`display` needs XYZ or spectral input, got {}",
                    other.describe()
                )))
            }
        };
        let m = profile.xyz_to_linear_rgb_matrix(self.adaptation, white, self.y_white);
        let out_layout = ChannelLayout::DisplayRgb {
            space: profile.id.clone(),
            encoded: false,
        };
        let xyz_layout = ChannelLayout::Xyz {
            observer: self.observer.name().into(),
            white,
        };
        let rgb = LinearMap {
            input: xyz_layout,
            output: out_layout,
            data: m.iter().flatten().copied().collect(),
        };
        let map = match to_xyz {
            Some(t) => rgb.compose(&t),
            None => LinearMap {
                input: layout.clone(),
                ..rgb
            },
        };
        Ok(DisplayChain {
            profile,
            encoder,
            map,
        })
    }

    fn out_layout(&self, profile: &DisplayProfile) -> ChannelLayout {
        ChannelLayout::DisplayRgb {
            space: profile.id.clone(),
            encoded: self.encoding != Encoding::Linear,
        }
    }

    /// Encoded display values of one linear RGB, as stored in the output (code/max for U8/U16).
    pub fn encode_rgb(&self, enc: &DisplayEncoder, lin: [f64; 3]) -> [f64; 3] {
        let m = enc.map(lin);
        [0, 1, 2].map(|c| match self.encoding {
            Encoding::Linear => m[c],
            Encoding::F32 => enc.transfer.encode(c, m[c]),
            Encoding::U8 => enc.code_u8(c, m[c] as f32) as f64 / 255.0,
            Encoding::U16 => (enc.transfer.encode(c, m[c]) * 65535.0).round() / 65535.0,
        })
    }
}

fn is_emissive(attrs: &std::collections::BTreeMap<String, String>) -> bool {
    specgraph_formats::exr::SpectralKind::of(attrs)
        == specgraph_formats::exr::SpectralKind::Emissive
}

mod image;

use specgraph_spectra::display::gamut_table::gamut_table;

impl Node for Display {
    const TYPE: &'static str = "display";
    const VERSION: u32 = 3;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        vec![
            PortSpec::input(
                "colours",
                PortType::ImageOrSamples,
                "XYZ or spectral Samples or Image",
            ),
            PortSpec::optional(
                "illuminant",
                PortType::Illuminant,
                "E(λ), for spectral inputs",
            ),
        ]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![
            PortSpec::output(
                "out",
                PortType::ImageOrSamples,
                "display RGB (same kind as the input)",
            )
            .follows("colours"),
            PortSpec::output("gamut", PortType::Table, "out-of-gamut count and fraction"),
        ]
    }
    fn check(&self) -> Result<(), String> {
        DisplayProfile::check_spec(&self.profile, &self.transfer).map_err(|e| e.to_string())?;
        if !(self.y_white > 0.0 && self.y_white.is_finite()) {
            return Err(format!("`y_white` must be positive, got {}", self.y_white));
        }
        Ok(())
    }
    fn files(&self, base_dir: &std::path::Path) -> Vec<std::path::PathBuf> {
        DisplayProfile::files(&self.profile, &self.transfer, base_dir)
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let illum = inputs.illuminant_opt("illuminant")?;
        match inputs.get("colours") {
            Some(Value::Samples(s)) => {
                let chain = self.chain_for(ctx, &s.layout, illum, is_emissive(&s.attrs))?;
                let mut data = Vec::with_capacity(s.len() * 3);
                let mut oog = 0;
                let mut lin = [0.0; 3];
                for i in 0..s.len() {
                    chain.map.apply(s.row(i), &mut lin);
                    oog += out_of_gamut(lin) as usize;
                    data.extend(self.encode_rgb(&chain.encoder, lin));
                }
                let mut out =
                    SampleSet::new(self.out_layout(&chain.profile), s.names.clone(), data);
                out.attrs = s.attrs.clone();
                out.attrs
                    .insert("display_profile".into(), chain.profile.name.clone());
                Ok(Outputs::one("out", Value::Samples(out))
                    .with("gamut", Value::Table(gamut_table(s.len(), oog))))
            }
            Some(Value::Image(img)) => {
                let chain =
                    self.chain_for(ctx, img.logical_layout(), illum, is_emissive(&img.attrs))?;
                let (out, oog) = self.defer_image(img, &chain)?;
                Ok(Outputs::one("out", Value::Image(out))
                    .with("gamut", Value::Table(gamut_table(img.pixels(), oog))))
            }
            Some(other) => Err(NodeError::InputType {
                port: "colours".into(),
                expected: "Samples or Image".into(),
                found: other.port_type().name().into(),
            }),
            None => Err(NodeError::MissingInput {
                port: "colours".into(),
            }),
        }
    }
}
