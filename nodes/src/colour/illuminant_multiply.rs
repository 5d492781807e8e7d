//! `illuminant_multiply` — reflectance × illuminant: I(λ) = F(λ) E(λ), the observed light of the
//! seed paper's eq. 1–3 (Step B, after the Wiener reconstruction).
//!
//! No params.
//!
//! Inputs: `image` — an Image or a Samples set with a spectral logical layout (on the
//! illuminant's grid), e.g. the output of `wiener_estimate`; `illuminant` — E(λ).
//! Output `out`: the same kind, still `Spectral(grid)`, marked emissive (attr
//! `spectral_kind = emissive`, so `to_xyz`/`display` integrate it with the CMFs only and an EXR
//! gets Fichet `S0.` channels) and with attr `illuminant` = E's name.
//!
//! On an image this is a per-pixel linear map, diag(E), composed into the pending map (design.md
//! §3.3): no L-band image is allocated; `reconstruct → illuminant_multiply` stays one L×N map on
//! the N-band pixels. On Samples it multiplies directly (f64).
//!
//! An input that is already emissive is multiplied again, with a warning (light × light is
//! rarely meant).

use serde::{Deserialize, Serialize};
use specgraph_core::{
    ChannelLayout, EvalContext, Inputs, LinearMap, Node, NodeError, Outputs, PortSpec, PortType,
    Value,
};

use specgraph_formats::exr::SpectralKind;

pub const DOC: &str = "Reflectance × illuminant, I(λ) = F(λ) E(λ) (seed paper eq. 1–3). On images \
diag(E) is composed into the pending per-pixel map (no L-band image is allocated); on Samples it \
multiplies directly. The output is marked emissive (`spectral_kind`), so `to_xyz` and `display` \
integrate it with the CMFs only. No params.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct IlluminantMultiply {}

/// diag(E) as a per-pixel map on `Spectral(grid)`.
pub fn diagonal(values: &[f64], layout: &ChannelLayout) -> LinearMap {
    let l = values.len();
    let mut data = vec![0.0; l * l];
    for (i, e) in values.iter().enumerate() {
        data[i * l + i] = *e;
    }
    LinearMap {
        input: layout.clone(),
        output: layout.clone(),
        data,
    }
}

impl Node for IlluminantMultiply {
    const TYPE: &'static str = "illuminant_multiply";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        vec![
            PortSpec::input(
                "image",
                PortType::ImageOrSamples,
                "spectral reflectance: an Image or a Samples set",
            ),
            PortSpec::input("illuminant", PortType::Illuminant, "E(λ)"),
        ]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output(
            "out",
            PortType::ImageOrSamples,
            "radiance F·E (Image or Samples, as the input)",
        )
        .follows("image")]
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let illum = inputs.illuminant("illuminant")?;
        let input = inputs.get("image").ok_or_else(|| NodeError::MissingInput {
            port: "image".into(),
        })?;
        let (layout, attrs) = match input {
            Value::Image(i) => (i.logical_layout(), &i.attrs),
            Value::Samples(s) => (&s.layout, &s.attrs),
            other => {
                return Err(NodeError::InputType {
                    port: "image".into(),
                    expected: "Image or Samples".into(),
                    found: other.port_type().name().into(),
                })
            }
        };
        let ChannelLayout::Spectral(grid) = layout else {
            return Err(NodeError::invalid(format!(
                "`image` must be spectral (put `wiener_estimate` before this node), got {}",
                layout.describe()
            )));
        };
        if *grid != illum.grid || illum.values.len() != grid.len() {
            return Err(NodeError::invalid(format!(
                "the input is on {grid}, illuminant `{}` on {}",
                illum.name, illum.grid
            )));
        }
        if SpectralKind::of(attrs) == SpectralKind::Emissive {
            ctx.warn(format!(
                "the input is already a radiance (× `{}`); multiplying it by `{}` again",
                attrs.get("illuminant").map(String::as_str).unwrap_or("?"),
                illum.name
            ));
        }
        let mark = |a: &mut std::collections::BTreeMap<String, String>| {
            SpectralKind::Emissive.mark(a);
            a.insert("illuminant".into(), illum.name.clone());
        };
        let out = match input {
            Value::Image(i) => {
                let mut o = i.then_linear(&diagonal(&illum.values, layout));
                mark(&mut o.attrs);
                Value::Image(o)
            }
            Value::Samples(s) => {
                let mut o = s.clone();
                for row in o.data.chunks_exact_mut(grid.len()) {
                    for (v, e) in row.iter_mut().zip(&illum.values) {
                        *v *= e;
                    }
                }
                mark(&mut o.attrs);
                Value::Samples(o)
            }
            _ => unreachable!("checked above"),
        };
        Ok(Outputs::one("out", out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::{Illuminant, Image, SampleSet, SpectralGrid};

    fn grid() -> SpectralGrid {
        SpectralGrid::new(400.0, 700.0, 100.0).unwrap()
    }

    #[test]
    fn images_compose_diag_e_and_samples_multiply_directly() {
        // Analytic: I = r·E per wavelength; the image keeps its pixels and gains a pending map.
        let g = grid();
        let e = Illuminant {
            name: "test".into(),
            grid: g,
            values: vec![1.0, 2.0, 3.0, 4.0],
        };
        let layout = ChannelLayout::Spectral(g);
        let img = Image::new(
            1,
            2,
            layout.clone(),
            vec![0.5, 0.5, 1.0, 0.0, 1.0, 2.0, 3.0, 4.0],
        );
        let ctx = EvalContext::standalone(g, std::path::Path::new("."));
        let run = |v: Value| {
            IlluminantMultiply {}
                .evaluate(
                    &ctx,
                    &Inputs::new()
                        .with("image", v)
                        .with("illuminant", Value::Illuminant(e.clone())),
                )
                .unwrap()
                .map
                .remove("out")
                .unwrap()
        };
        let Value::Image(out) = run(Value::Image(img.clone())) else {
            panic!("image in, image out")
        };
        assert!(
            std::sync::Arc::ptr_eq(&out.data, &img.data),
            "pixels not copied"
        );
        assert_eq!(out.attrs["spectral_kind"], "emissive");
        let m = out.materialize();
        assert_eq!(*m.data, vec![0.5, 1.0, 3.0, 0.0, 1.0, 4.0, 9.0, 16.0]);
        let s = SampleSet::new(layout, vec!["a".into()], vec![0.5, 0.5, 1.0, 0.0]);
        let Value::Samples(o) = run(Value::Samples(s)) else {
            panic!("samples in, samples out")
        };
        assert_eq!(o.data, vec![0.5, 1.0, 3.0, 0.0]);
        assert_eq!(o.attrs["illuminant"], "test");
    }

    #[test]
    fn non_spectral_or_off_grid_inputs_are_errors() {
        let g = grid();
        let ctx = EvalContext::standalone(g, std::path::Path::new("."));
        let e = Illuminant {
            name: "test".into(),
            grid: SpectralGrid::DEFAULT,
            values: vec![1.0; 81],
        };
        for img in [
            Image::new(1, 1, ChannelLayout::Spectral(g), vec![1.0; 4]),
            Image::new(1, 1, ChannelLayout::Named(vec!["a".into()]), vec![1.0]),
        ] {
            let r = IlluminantMultiply {}.evaluate(
                &ctx,
                &Inputs::new()
                    .with("image", Value::Image(img))
                    .with("illuminant", Value::Illuminant(e.clone())),
            );
            assert!(matches!(r, Err(NodeError::Invalid(_))));
        }
    }
}
