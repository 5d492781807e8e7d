//! `wiener_estimate` — spectra from camera (or band) values through a Wiener matrix: r̂ = W c.
//!
//! No params.
//!
//! Inputs: `image` — an Image (camera RGB / N bands) **or** a Samples set; `matrix` — the
//! LinearMap from `wiener_matrix`. Output `out`: the same kind as the input, with spectral
//! channels.
//!
//! On an image this is a per-pixel linear map, so nothing is computed here: the matrix is
//! composed into the image's pending map (design.md §3.3), and e.g. `band_project` after it
//! turns the chain into one N×C matrix applied once by whoever materialises the result. A
//! homogeneous (mean-centred, affine) matrix appends a constant-1 channel to the stored pixels
//! (a (C+1)-channel copy of the input, never the L-band image); see `estimation::wiener`. On a
//! Samples set the map is applied directly (f64).
//!
//! A channel-count mismatch is an error; a layout mismatch with the same count (e.g. camera
//! `unknown` read from a foreign EXR) is a warning.

use serde::{Deserialize, Serialize};
use specgraph_core::{EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Value};

use specgraph_spectra::estimation::wiener::{apply_to_image, apply_to_samples, check_input};

pub const DOC: &str = "Spectra from camera or band values through a Wiener matrix (r̂ = W c). On \
images it composes into the pending per-pixel map (no L-band image is allocated); on Samples it \
applies directly.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct WienerEstimate {}

/// Apply a per-pixel linear map to an Image (composed, not materialised) or a Samples set.
pub fn apply_map(
    ctx: &EvalContext,
    map: &specgraph_core::LinearMap,
    input: &Value,
    port: &str,
) -> Result<Value, NodeError> {
    let layout = match input {
        Value::Image(i) => i.logical_layout().clone(),
        Value::Samples(s) => s.layout.clone(),
        other => {
            return Err(NodeError::InputType {
                port: port.into(),
                expected: "Image or Samples".into(),
                found: other.port_type().name().into(),
            })
        }
    };
    if let Some(w) = check_input(map, &layout).map_err(NodeError::Invalid)? {
        ctx.warn(w);
    }
    if let Value::Image(i) = input {
        if let Some(w) =
            specgraph_spectra::estimation::camera::raw_sensor_warning(&i.attrs, &layout, &map.input)
        {
            ctx.warn(w);
        }
    }
    Ok(match input {
        Value::Image(i) => Value::Image(apply_to_image(map, i)),
        Value::Samples(s) => Value::Samples(apply_to_samples(map, s)),
        _ => unreachable!("checked above"),
    })
}

impl Node for WienerEstimate {
    const TYPE: &'static str = "wiener_estimate";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        vec![
            PortSpec::input(
                "image",
                PortType::ImageOrSamples,
                "an Image or a Samples set of camera values",
            ),
            PortSpec::input("matrix", PortType::LinearMap, "the Wiener matrix"),
        ]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output(
            "out",
            PortType::ImageOrSamples,
            "spectra (Image or Samples, as the input)",
        )
        .follows("image")]
    }
    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let map = inputs.linear_map("matrix")?;
        let input = inputs.get("image").ok_or_else(|| NodeError::MissingInput {
            port: "image".into(),
        })?;
        Ok(Outputs::one("out", apply_map(ctx, map, input, "image")?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::{ChannelLayout, Image, LinearMap, SpectralGrid};
    use specgraph_spectra::estimation::camera::CAPTURE_FORMAT_ATTR;
    use std::path::Path;

    fn warnings(format: Option<&str>, image_camera: &str, map_camera: &str) -> Vec<String> {
        let g = SpectralGrid::DEFAULT;
        let ctx = EvalContext::standalone(g, Path::new("."));
        let mut img = Image::new(
            2,
            1,
            ChannelLayout::CameraRgb {
                camera: image_camera.into(),
            },
            vec![0.5; 6],
        );
        if let Some(f) = format {
            img.attrs.insert(CAPTURE_FORMAT_ATTR.into(), f.into());
        }
        let map = LinearMap {
            input: ChannelLayout::CameraRgb {
                camera: map_camera.into(),
            },
            output: ChannelLayout::Spectral(g),
            data: vec![0.01; 3 * g.len()],
        };
        apply_map(&ctx, &map, &Value::Image(img), "image").unwrap();
        ctx.take_warnings()
    }

    #[test]
    fn jpeg_brackets_through_a_raw_sensor_model_are_warned_about() {
        // Issue 15: in-camera JPEGs are display-referred; a raw sensor's sensitivities are the
        // wrong model for them. The warning names the fix; the display-referred model, raw
        // files, and brackets declared as that sensor's own rendering are not warned about.
        let w = warnings(Some("JPEG"), "camera", "canon_5d_mark_ii");
        assert!(
            w.iter()
                .any(|m| m.contains("display-referred") && m.contains("builtin:srgb")),
            "{w:?}"
        );
        let quiet = |w: Vec<String>| !w.iter().any(|m| m.contains("display-referred"));
        assert!(quiet(warnings(Some("JPEG"), "srgb", "srgb")));
        assert!(quiet(warnings(None, "camera", "canon_5d_mark_ii")));
        assert!(quiet(warnings(Some("PNG"), "nikon_d5100", "nikon_d5100")));
    }
}
