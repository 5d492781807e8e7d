//! `band_project` — project spectra onto the N bands of a virtual camera: b = S_v r
//! (the "unified representation" of Uchiyama et al. 2004).
//!
//! No params.
//!
//! Inputs: `image` — a spectral Image or Samples set (on the sensitivity's grid);
//! `sensitivity` — the virtual (or any) camera S_v; optional `reconstruction` — the Wiener
//! matrix of S_v that turns the bands back into spectra (Step B), recorded in the output's
//! attrs (`reconstruction`, JSON) so an N-band EXR carries it in its header.
//! Output `out`: the same kind as the input, in the camera's layout (`Bands(BandSet)`).
//!
//! On an image this composes into the pending per-pixel map (design.md §3.3):
//! `band_project(wiener_estimate(rgb))` is one N×3 matrix on the RGB pixels.

use serde::{Deserialize, Serialize};
use specgraph_core::{
    ChannelLayout, EvalContext, Inputs, LinearMap, Node, NodeError, Outputs, PortSpec, PortType,
    Value,
};

use super::wiener_estimate::apply_map;

pub const DOC: &str =
    "Projects spectra onto a camera's bands, b = S_v r (Uchiyama et al. 2004). On \
images it composes into the pending per-pixel map; on Samples it applies directly. An optional \
`reconstruction` matrix is recorded in the output's attrs (and so in an EXR header).";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct BandProject {}

impl Node for BandProject {
    const TYPE: &'static str = "band_project";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        vec![
            PortSpec::input(
                "image",
                PortType::ImageOrSamples,
                "spectral Image or Samples",
            ),
            PortSpec::input(
                "sensitivity",
                PortType::Sensitivity,
                "the virtual camera S_v",
            ),
            PortSpec::optional(
                "reconstruction",
                PortType::LinearMap,
                "W_v, recorded in the output's attrs",
            ),
        ]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output(
            "out",
            PortType::ImageOrSamples,
            "band values (Image or Samples, as the input)",
        )
        .follows("image")]
    }
    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let s = inputs.sensitivity("sensitivity")?;
        let input = inputs.get("image").ok_or_else(|| NodeError::MissingInput {
            port: "image".into(),
        })?;
        let layout = match input {
            Value::Image(i) => i.logical_layout(),
            Value::Samples(x) => &x.layout,
            _ => &ChannelLayout::Mask,
        };
        if !matches!(layout, ChannelLayout::Mask) && *layout != ChannelLayout::Spectral(s.grid) {
            return Err(NodeError::invalid(format!(
                "band_project needs spectra on the sensitivity's grid {}, got {}",
                s.grid,
                layout.describe()
            )));
        }
        let map = LinearMap {
            input: ChannelLayout::Spectral(s.grid),
            output: s.output.clone(),
            data: s.data.clone(),
        };
        let mut out = apply_map(ctx, &map, input, "image")?;
        if let Some(w) = inputs.linear_map_opt("reconstruction")? {
            if w.input != s.output {
                ctx.warn(format!(
                    "`reconstruction` reads {}, the bands are {}",
                    w.input.describe(),
                    s.output.describe()
                ));
            }
            let json = serde_json::to_string(w)
                .map_err(|e| NodeError::invalid(format!("cannot serialise the matrix: {e}")))?;
            match &mut out {
                Value::Image(i) => {
                    i.attrs.insert("reconstruction".into(), json);
                }
                Value::Samples(x) => {
                    x.attrs.insert("reconstruction".into(), json);
                }
                _ => {}
            }
        }
        Ok(Outputs::one("out", out))
    }
}
