//! `to_xyz` — spectra × illuminant × observer → CIE XYZ (Y of the perfect white = 100).
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `observer` | `CIE1931_2` | `CIE1931_2`, `CIE1964_10`, `CIE2015_2`, `CIE2015_10` |
//! | `integration` | `Fine` | `Fine`: sum at ≤ 1 nm with the SPD at its source resolution and the reflectance Sprague-interpolated (exact for spiky SPDs on coarse grids); `Grid`: plain sum on the run grid |
//!
//! Inputs: `spectra` (Samples, spectral layout), `illuminant`. Output `out`: Samples with an
//! XYZ layout carrying the white (the XYZ of the perfect reflecting diffuser), so that CIELAB
//! downstream is relative to the illuminant's own white. CIE 015:2018 eq. 7.1–7.3.

use serde::{Deserialize, Serialize};
use specgraph_core::{
    ChannelLayout, EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, SampleSet,
    Value,
};

use super::observer::Observer;
use super::xyz::{Integration, TristimulusWeights};

pub const DOC: &str = "Spectra × illuminant × CIE observer → XYZ, normalised so the perfect \
reflecting diffuser has Y = 100 (CIE 015:2018 eq. 7.1–7.3). `integration: Fine` (default) sums at \
1 nm with the SPD at its source resolution, so FL-type lines survive a 10 nm grid; `Grid` sums on \
the run grid. Params: `observer` (CIE1931_2, CIE1964_10, CIE2015_2, CIE2015_10), `integration`.";

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ToXyz {
    pub observer: Observer,
    pub integration: Integration,
}

impl Node for ToXyz {
    const TYPE: &'static str = "to_xyz";
    const VERSION: u32 = 2;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        vec![
            PortSpec::input("spectra", PortType::Samples, "reflectance spectra"),
            PortSpec::input("illuminant", PortType::Illuminant, "E(λ)"),
        ]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output("out", PortType::Samples, "XYZ per sample")]
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let spectra = inputs.samples("spectra")?;
        let illum = inputs.illuminant("illuminant")?;
        let ChannelLayout::Spectral(grid) = &spectra.layout else {
            return Err(NodeError::invalid(format!(
                "input `spectra` must be spectral, got {}",
                spectra.layout.describe()
            )));
        };
        if *grid != illum.grid || *grid != ctx.grid {
            return Err(NodeError::invalid(format!(
                "spectra ({grid}) and illuminant ({}) are on different grids",
                illum.grid
            )));
        }
        let w = TristimulusWeights::for_illuminant(
            self.observer,
            illum,
            &ctx.base_dir,
            self.integration,
        )
        .map_err(NodeError::invalid)?;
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
        out.attrs.insert("illuminant".into(), illum.name.clone());
        Ok(Outputs::one("out", Value::Samples(out)))
    }
}
