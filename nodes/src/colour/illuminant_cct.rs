//! `illuminant_cct` — the correlated colour temperature and Duv of an illuminant.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `method` | `Ohno2013` | `Ohno2013` or `Robertson1968` (see `colour::cct`) |
//!
//! Input `illuminant`. Output `out`: a one-row Table `illuminant,x,y,u,v,CCT,Duv,method`, the
//! chromaticity from the SPD at 1 nm (its source resolution, `to_xyz`'s `Fine` integration)
//! with the CIE 1931 2° observer, as CIE 015:2018 §9.5 defines CCT.

use serde::{Deserialize, Serialize};
use specgraph_core::{
    Cell, EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Table, Value,
};

use super::cct::{xy_to_cct, xy_to_uv1960, CctMethod};
use super::observer::Observer;
use super::xyz::{chromaticity, Integration, TristimulusWeights};

pub const DOC: &str = "Reports an illuminant's chromaticity, correlated colour temperature and \
Duv (CIE 1931 2°, Ohno 2013 or Robertson 1968) as a one-row table. Param: `method`.";

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IlluminantCct {
    pub method: CctMethod,
}

/// (x, y, CCT, Duv) of an illuminant value.
pub fn illuminant_cct(
    illum: &specgraph_core::Illuminant,
    base: &std::path::Path,
    method: CctMethod,
) -> Result<(f64, f64, f64, f64), NodeError> {
    let w = TristimulusWeights::for_illuminant(Observer::CIE1931_2, illum, base, Integration::Fine)
        .map_err(NodeError::invalid)?;
    let (x, y) = chromaticity(w.white);
    let (t, duv) = xy_to_cct(x, y, method);
    Ok((x, y, t, duv))
}

impl Node for IlluminantCct {
    const TYPE: &'static str = "illuminant_cct";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::input("illuminant", PortType::Illuminant, "E(λ)")]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output(
            "out",
            PortType::Table,
            "x, y, u, v, CCT, Duv",
        )]
    }
    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let illum = inputs.illuminant("illuminant")?;
        let (x, y, t, duv) = illuminant_cct(illum, &ctx.base_dir, self.method)?;
        let (u, v) = xy_to_uv1960(x, y);
        let table = Table {
            columns: ["illuminant", "x", "y", "u", "v", "CCT", "Duv", "method"]
                .map(String::from)
                .to_vec(),
            rows: vec![vec![
                Cell::Text(illum.name.clone()),
                Cell::Num(x),
                Cell::Num(y),
                Cell::Num(u),
                Cell::Num(v),
                Cell::Num(t),
                Cell::Num(duv),
                Cell::Text(format!("{:?}", self.method)),
            ]],
        };
        Ok(Outputs::one("out", Value::Table(table)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::SpectralGrid;

    #[test]
    fn blackbody_2856_reports_2856_k_and_zero_duv() {
        // Analytic: a Planckian radiator's CCT is its temperature and its Duv is 0 (the small
        // residual is the 380–780 nm range of the run grid vs the locus's 360–830 nm).
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, std::path::Path::new("."));
        let mut out = crate::spectral::illuminant::Illuminant {
            spec: "blackbody:2856".into(),
            ..Default::default()
        }
        .evaluate(&ctx, &Inputs::new())
        .unwrap();
        let Some(Value::Illuminant(e)) = out.take("out") else {
            panic!()
        };
        let (_, _, t, duv) =
            illuminant_cct(&e, ctx.base_dir.as_path(), CctMethod::Ohno2013).unwrap();
        assert!((t - 2856.0).abs() < 0.5 && duv.abs() < 5e-5, "{t} {duv}");
    }
}
