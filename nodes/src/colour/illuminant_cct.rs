//! `illuminant_cct` — the correlated colour temperature and Duv of an illuminant.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `method` | `Ohno2013` | `Ohno2013` or `Robertson1968` (see `colour::cct`) |
//! | `integration` | `Fine` | `Fine`: the SPD's chromaticity by a 1 nm sum (`to_xyz`'s `Fine`); `Grid`: a plain sum on the run grid |
//!
//! Input `illuminant`. Output `out`: a Table `illuminant,x,y,u,v,CCT,Duv,method,chromaticity`.
//! Row 1 (`chromaticity` = `SPD`) is computed from the SPD over the run grid's range with the
//! CIE 1931 2° observer (CIE 015:2018 §9.5), summed as `integration` says. For the CIE illuminants whose chromaticity the CIE publishes (A, C, D50, D55, D65, D75,
//! E, FL2, FL7, FL11), row 2 (`CIE published xy`) is the same computation from that published,
//! rounded chromaticity.
//!
//! Why two rows: the CCT of D65 is *nominally* 6504 K (6500 K on the c2 = 1.4380e-2 scale of
//! 1964, × 1.4388/1.4380 = 6503.6 K, rounded). Its published xy (0.3127, 0.3290) gives 6504.3 K
//! (Ohno 2013; 6503.7 K Robertson 1968). Its tabulated SPD gives a chromaticity that depends on
//! how it is summed, and a kelvin of CCT is 1e-5 in x: over 380–780 nm at 5 nm x, y = 0.312721,
//! 0.329031 (colour-science agrees to 1e-9) → 6503.0 K (Robertson 6502.4 K); at 1 nm with the
//! SPD linearly interpolated (CIE S 014-2's 1 nm D65) → 6501.9 K; over 360–780 nm at 5 nm →
//! 6503.7 K. `specgraph-bench colour` prints them side by side. Both rows are reported so that
//! neither is mistaken for the other.

use serde::{Deserialize, Serialize};
use specgraph_core::{
    Cell, EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Table, Value,
};

use specgraph_spectra::colour::cct::{xy_to_cct, xy_to_uv1960, CctMethod};
use specgraph_spectra::colour::observer::Observer;
use specgraph_spectra::colour::xyz::{chromaticity, Integration, TristimulusWeights};

pub const DOC: &str = "Reports an illuminant's chromaticity, correlated colour temperature and \
Duv (CIE 1931 2°, Ohno 2013 or Robertson 1968) as a table: from the SPD, and for CIE illuminants \
also from the CIE's published chromaticity (D65: 6503.0 K from its SPD summed at 5 nm, 6504 K \
from (0.3127, 0.3290)). Params: `method`, `integration` (Fine, Grid).";

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IlluminantCct {
    pub method: CctMethod,
    pub integration: Integration,
}

/// (x, y, CCT, Duv) of an illuminant value.
pub fn illuminant_cct(
    illum: &specgraph_core::Illuminant,
    base: &std::path::Path,
    method: CctMethod,
) -> Result<(f64, f64, f64, f64), NodeError> {
    illuminant_cct_with(illum, base, method, Integration::Fine)
}

/// [`illuminant_cct`] with a choice of summation.
pub fn illuminant_cct_with(
    illum: &specgraph_core::Illuminant,
    base: &std::path::Path,
    method: CctMethod,
    integration: Integration,
) -> Result<(f64, f64, f64, f64), NodeError> {
    let w = TristimulusWeights::for_illuminant(Observer::CIE1931_2, illum, base, integration)
        .map_err(NodeError::invalid)?;
    let (x, y) = chromaticity(w.white);
    let (t, duv) = xy_to_cct(x, y, method);
    Ok((x, y, t, duv))
}

/// The CIE's published chromaticity of a named illuminant for the CIE 1931 2° observer
/// (CIE 015:2018 Tables 11.3–11.4, as rounded there; `nodes/spectra/data/illuminant_whitepoints_xy.csv`).
/// Names are matched without case and with `F` for `FL` (`F11` = `FL11`).
pub fn published_xy(name: &str) -> Option<(f64, f64)> {
    let text = specgraph_spectra::spectral::data::text("illuminant_whitepoints_xy.csv")?;
    let canon = |s: &str| {
        let u = s.trim().to_ascii_uppercase();
        match u.strip_prefix("FL") {
            Some(rest) => format!("F{rest}"),
            None => u,
        }
    };
    let want = canon(name);
    text.lines().skip(1).find_map(|l| {
        let f: Vec<&str> = l.split(',').collect();
        if f.len() == 4 && f[0] == "CIE 1931 2 Degree Standard Observer" && canon(f[1]) == want {
            Some((f[2].parse().ok()?, f[3].parse().ok()?))
        } else {
            None
        }
    })
}

impl Node for IlluminantCct {
    const TYPE: &'static str = "illuminant_cct";
    const VERSION: u32 = 2;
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
        let (x, y, t, duv) =
            illuminant_cct_with(illum, &ctx.base_dir, self.method, self.integration)?;
        let row = |x: f64, y: f64, t: f64, duv: f64, source: &str| {
            let (u, v) = xy_to_uv1960(x, y);
            vec![
                Cell::Text(illum.name.clone()),
                Cell::Num(x),
                Cell::Num(y),
                Cell::Num(u),
                Cell::Num(v),
                Cell::Num(t),
                Cell::Num(duv),
                Cell::Text(format!("{:?}", self.method)),
                Cell::Text(source.into()),
            ]
        };
        let mut rows = vec![row(x, y, t, duv, "SPD")];
        if let Some((px, py)) = published_xy(&illum.name) {
            let (pt, pduv) = xy_to_cct(px, py, self.method);
            rows.push(row(px, py, pt, pduv, "CIE published xy"));
        }
        let table = Table {
            columns: [
                "illuminant",
                "x",
                "y",
                "u",
                "v",
                "CCT",
                "Duv",
                "method",
                "chromaticity",
            ]
            .map(String::from)
            .to_vec(),
            rows,
        };
        Ok(Outputs::one("out", Value::Table(table)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::SpectralGrid;

    fn cct_rows(spec: &str, integration: Integration) -> Vec<Vec<Cell>> {
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, std::path::Path::new("."));
        let mut out = crate::spectral::illuminant::Illuminant {
            spec: spec.into(),
            ..Default::default()
        }
        .evaluate(&ctx, &Inputs::new())
        .unwrap();
        let e = out.take("out").unwrap();
        let mut t = IlluminantCct {
            integration,
            ..Default::default()
        }
        .evaluate(&ctx, &Inputs::new().with("illuminant", e))
        .unwrap();
        let Some(Value::Table(t)) = t.take("out") else {
            panic!()
        };
        t.rows
    }

    fn num(c: &Cell) -> f64 {
        match c {
            Cell::Num(v) => *v,
            _ => f64::NAN,
        }
    }

    #[test]
    fn d65_reports_its_spd_cct_and_the_nominal_6504_k_of_its_published_xy() {
        // References: colour-science uv_to_CCT_Ohno2013 of the D65 SPD's chromaticity by the
        // 5 nm sum is 6502.97 K (tests/fixtures/misc_colour_science.csv), and CIE 015:2018
        // gives D65 a nominal CCT of 6504 K with published x, y = 0.3127, 0.3290. The two rows
        // must show both, labelled.
        let rows = cct_rows("D65", Integration::Grid);
        assert_eq!(rows.len(), 2);
        assert!(matches!(&rows[0][8], Cell::Text(s) if s == "SPD"));
        assert!((num(&rows[0][5]) - 6502.97).abs() < 0.5, "{:?}", rows[0]);
        assert!(matches!(&rows[1][8], Cell::Text(s) if s == "CIE published xy"));
        assert_eq!((num(&rows[1][1]), num(&rows[1][2])), (0.3127, 0.329));
        assert!((num(&rows[1][5]) - 6504.0).abs() <= 1.0, "{:?}", rows[1]);
        // An illuminant the CIE publishes no chromaticity for has only the SPD row.
        assert_eq!(cct_rows("blackbody:3000", Integration::Fine).len(), 1);
        // The 1 nm sum of the linearly interpolated SPD is a different chromaticity (module
        // doc: 6501.9 K); it stays within the spread of the ways of summing D65, 6501–6504 K.
        let fine = cct_rows("D65", Integration::Fine);
        assert!(
            (6501.0..6504.0).contains(&num(&fine[0][5])),
            "{:?}",
            fine[0]
        );
        assert_eq!(published_xy("F11"), published_xy("FL11"));
        assert!(published_xy("FL11").is_some());
    }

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
