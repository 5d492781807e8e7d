//! `to_xyz` — spectra × illuminant × observer → CIE XYZ (Y of the perfect white = 100).
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `observer` | `CIE1931_2` | `CIE1931_2`, `CIE1964_10`, `CIE2015_2`, `CIE2015_10` |
//! | `integration` | `Auto` | `Auto`: the CIE 015 sum on the run grid (`Grid`) when the grid samples every datum of the illuminant (FL11's 5 nm table on a 5 nm grid — what colour-science computes), else `Fine`; `Fine`: sum at ≤ 1 nm with the SPD at its source resolution and the reflectance Sprague-interpolated (right for spiky SPDs on grids coarser than their data, FL11 on 10 nm); `Grid`: plain sum on the run grid (`colour::xyz` module doc) |
//!
//! Inputs: `spectra` — spectral Samples **or an Image** (its logical layout spectral, e.g.
//! `wiener_estimate` → `illuminant_multiply`); `illuminant`. Output `out`: the same kind with an
//! XYZ layout carrying the white (the XYZ of the perfect reflecting diffuser), so that CIELAB
//! downstream is relative to the illuminant's own white. CIE 015:2018 eq. 7.1–7.3.
//!
//! A **reflective** input (the default) is weighted by k E(λ) x̄(λ); an **emissive** one (attr
//! `spectral_kind = emissive`, from `illuminant_multiply`: already F·E) by k x̄(λ) only, with
//! the same k = 100 / Σ E ȳ, so both routes give Y = 100 for the perfect diffuser
//! (`TristimulusWeights::for_radiance`).
//!
//! On an image the 3×L weights are composed into the pending per-pixel map (design.md §3.3):
//! nothing is computed per pixel and no L-band image exists; after `wiener_estimate` the image
//! is one 3×N map on its N-band pixels.

use serde::{Deserialize, Serialize};
use specgraph_core::{
    ChannelLayout, EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, SampleSet,
    Value,
};

use specgraph_formats::exr::SpectralKind;

use specgraph_spectra::colour::observer::Observer;
use specgraph_spectra::colour::xyz::{Integration, TristimulusWeights};

pub const DOC: &str = "Spectra × illuminant × CIE observer → XYZ, normalised so the perfect \
reflecting diffuser has Y = 100 (CIE 015:2018 eq. 7.1–7.3). `integration: Auto` (default) is the \
CIE 015 sum on the run grid when the grid samples all the illuminant's data (e.g. FL11 on 5 nm, as \
colour-science) and `Fine` on coarser grids; `Fine` sums at 1 nm with the SPD at its source \
resolution, so FL-type lines survive a 10 nm grid; `Grid` always sums on the run grid. Accepts spectral Samples or Images (composed into the pending per-pixel map); \
emissive inputs (from `illuminant_multiply`) are weighted by the CMFs only. Params: `observer` (CIE1931_2, CIE1964_10, CIE2015_2, CIE2015_10), `integration`.";

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ToXyz {
    pub observer: Observer,
    pub integration: Integration,
}

impl Node for ToXyz {
    const TYPE: &'static str = "to_xyz";
    const VERSION: u32 = 4;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        vec![
            PortSpec::input(
                "spectra",
                PortType::ImageOrSamples,
                "spectra: Samples or an Image (reflective, or emissive after illuminant_multiply)",
            ),
            PortSpec::input("illuminant", PortType::Illuminant, "E(λ)"),
        ]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output(
            "out",
            PortType::ImageOrSamples,
            "XYZ (Samples or Image, as the input)",
        )
        .follows("spectra")]
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let illum = inputs.illuminant("illuminant")?;
        let input = inputs
            .get("spectra")
            .ok_or_else(|| NodeError::MissingInput {
                port: "spectra".into(),
            })?;
        let (layout, attrs) = match input {
            Value::Samples(s) => (&s.layout, &s.attrs),
            Value::Image(i) => (i.logical_layout(), &i.attrs),
            other => {
                return Err(NodeError::InputType {
                    port: "spectra".into(),
                    expected: "Samples or Image".into(),
                    found: other.port_type().name().into(),
                })
            }
        };
        let ChannelLayout::Spectral(grid) = layout else {
            return Err(NodeError::invalid(format!(
                "input `spectra` must be spectral, got {}",
                layout.describe()
            )));
        };
        if *grid != illum.grid || *grid != ctx.grid {
            return Err(NodeError::invalid(format!(
                "spectra ({grid}) and illuminant ({}) are on different grids",
                illum.grid
            )));
        }
        let emissive = SpectralKind::of(attrs) == SpectralKind::Emissive;
        let w = if emissive {
            TristimulusWeights::for_radiance(self.observer, illum, &ctx.base_dir, self.integration)
        } else {
            TristimulusWeights::for_illuminant(
                self.observer,
                illum,
                &ctx.base_dir,
                self.integration,
            )
        }
        .map_err(NodeError::invalid)?;
        let out = match input {
            Value::Image(img) => {
                let mut o = img.then_linear(&w.linear_map(self.observer));
                o.attrs.remove(SpectralKind::ATTR);
                o.attrs
                    .entry("illuminant".into())
                    .or_insert_with(|| illum.name.clone());
                Value::Image(o)
            }
            Value::Samples(spectra) => {
                let mut data = Vec::with_capacity(spectra.len() * 3);
                for i in 0..spectra.len() {
                    data.extend(w.xyz(spectra.row(i)));
                }
                let mut out = SampleSet::new(
                    ChannelLayout::Xyz {
                        observer: self.observer.name().into(),
                        white: w.white,
                    },
                    spectra.names.clone(),
                    data,
                );
                out.attrs = spectra.attrs.clone();
                out.attrs.remove(SpectralKind::ATTR);
                out.attrs.insert("illuminant".into(), illum.name.clone());
                Value::Samples(out)
            }
            _ => unreachable!("checked above"),
        };
        Ok(Outputs::one("out", out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::illuminant_multiply::IlluminantMultiply;
    use specgraph_core::{Illuminant, Image, SpectralGrid};
    use std::path::Path;

    fn eval(node: &impl Node, ctx: &EvalContext, inputs: Inputs) -> Value {
        node.evaluate(ctx, &inputs)
            .unwrap()
            .map
            .remove("out")
            .unwrap()
    }

    #[test]
    fn images_compose_the_same_xyz_as_samples_and_radiance_equals_reflectance_on_the_grid() {
        // Round trip: the XYZ of an image (composed into its pending map, then materialised)
        // equals the Samples path on the same spectra; and on the Grid route ×E then the
        // radiance weights k x̄ is the same sum as the reflectance weights k E x̄ (CIE 015 eq.
        // 7.1 regrouped), so the two routes agree to rounding.
        let g = SpectralGrid::DEFAULT;
        let ctx = EvalContext::standalone(g, Path::new("."));
        let e = specgraph_spectra::spectral::illuminants::IlluminantSpec::parse("F11")
            .unwrap()
            .spd(&g, Path::new("."))
            .unwrap();
        let illum = Value::Illuminant(Illuminant {
            name: "F11".into(),
            grid: g,
            values: e,
        });
        let wl = g.wavelengths();
        let spectra: Vec<f64> = (0..6)
            .flat_map(|k| {
                wl.iter()
                    .map(move |l| 0.3 + 0.2 * ((l - 400.0) / (30.0 + 9.0 * k as f64)).cos())
            })
            .collect();
        let layout = ChannelLayout::Spectral(g);
        let names = (0..6).map(|k| format!("s{k}")).collect();
        let set = SampleSet::new(layout.clone(), names, spectra.clone());
        let img = Image::new(3, 2, layout, spectra.iter().map(|&v| v as f32).collect());
        for how in [Integration::Grid, Integration::Fine] {
            let node = ToXyz {
                integration: how,
                ..Default::default()
            };
            let with = |v: Value| {
                Inputs::new()
                    .with("spectra", v)
                    .with("illuminant", illum.clone())
            };
            let Value::Samples(s) = eval(&node, &ctx, with(Value::Samples(set.clone()))) else {
                panic!("samples")
            };
            let Value::Image(i) = eval(&node, &ctx, with(Value::Image(img.clone()))) else {
                panic!("image")
            };
            assert!(i.pending.is_some() && i.stored_channels() == 81);
            assert_eq!(i.logical_layout(), &s.layout);
            let m = i.materialize();
            for (a, b) in m.data.iter().zip(&s.data) {
                assert!(
                    (*a as f64 - b).abs() < 1e-4 * b.abs().max(1.0),
                    "{a} vs {b}"
                );
            }
            let rad = eval(
                &IlluminantMultiply {},
                &ctx,
                Inputs::new()
                    .with("image", Value::Samples(set.clone()))
                    .with("illuminant", illum.clone()),
            );
            let Value::Samples(r) = eval(&node, &ctx, with(rad)) else {
                panic!("samples")
            };
            assert_eq!(r.layout, s.layout, "same white either way");
            // Fine: the reflectance route re-evaluates F11 at 1 nm, the radiance route
            // interpolates the 5 nm product E·r; on F11's lines they differ by ~0.3 %.
            let tol = if how == Integration::Grid { 1e-9 } else { 5e-3 };
            for (a, b) in r.data.iter().zip(&s.data) {
                assert!(
                    (a - b).abs() < tol * b.abs().max(1.0),
                    "{how:?}: {a} vs {b}"
                );
            }
        }
    }
}
