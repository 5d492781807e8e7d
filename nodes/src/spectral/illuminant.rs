//! `illuminant` — an illuminant spectrum E(λ) on the run's grid.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `spec` | `"D65"` | a CIE name (`A`, `C`, `D50`, `D55`, `D65`, `D75`, `ID50`, `ID65`, `F1`…`F12`/`FL1`…, `FL3.1`…`FL3.15`, `HP1`…`HP5`, `LED-B1`…`LED-B5`, `LED-BH1`, `LED-RGB1`, `LED-V1`, `LED-V2`), `E`, `daylight:<K>[:unrounded]`, `blackbody:<K>`, or `csv:<path>[#column]` |
//! | `normalise` | `At560` | `At560`: 100 at 560 nm (the CIE tables' convention); `Y100`: Σ E(λ) ȳ(λ) Δλ = 100 (CIE 1931 2°, summed at 1 nm) |
//!
//! Output `out`: the relative SPD on the graph's grid (tables interpolated linearly, as CIE 015
//! §7.2.2 recommends for SPDs). See `spectral::illuminants` for the grammar.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use specgraph_core::{
    EvalContext, Illuminant as IlluminantValue, Inputs, Node, NodeError, Outputs, PortSpec,
    PortType, Value,
};

use specgraph_spectra::spectral::illuminants::IlluminantSpec;

pub const DOC: &str = "An illuminant spectrum E(λ) on the graph's grid: a CIE table (`A`, `D65`, \
`F11`, `LED-B3`, …), `E`, `daylight:<K>[:unrounded]`, `blackbody:<K>` or `csv:<path>[#column]`. \
Param `normalise`: `At560` (100 at 560 nm, default) or `Y100` (luminance Y = 100).";

/// How the SPD is scaled. In RON a bare identifier: `normalise: Y100`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Normalisation {
    #[default]
    At560,
    Y100,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Illuminant {
    pub spec: String,
    pub normalise: Normalisation,
}

impl Default for Illuminant {
    fn default() -> Self {
        Illuminant {
            spec: "D65".into(),
            normalise: Normalisation::At560,
        }
    }
}

impl Node for Illuminant {
    const TYPE: &'static str = "illuminant";
    const VERSION: u32 = 2;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        Vec::new()
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output(
            "out",
            PortType::Illuminant,
            "E(λ) on the graph's grid",
        )]
    }
    fn check(&self) -> Result<(), String> {
        IlluminantSpec::parse(&self.spec)
            .map(|_| ())
            .map_err(|e| e.to_string())
    }
    fn files(&self, base_dir: &std::path::Path) -> Vec<PathBuf> {
        IlluminantSpec::parse(&self.spec)
            .ok()
            .and_then(|s| s.file(base_dir))
            .into_iter()
            .collect()
    }
    fn evaluate(&self, ctx: &EvalContext, _inputs: &Inputs) -> Result<Outputs, NodeError> {
        let spec = IlluminantSpec::parse(&self.spec).map_err(NodeError::invalid)?;
        if let Some(w) = spec.range_warning() {
            ctx.warn(w);
        }
        let mut values = spec
            .spd(&ctx.grid, &ctx.base_dir)
            .map_err(NodeError::invalid)?;
        match self.normalise {
            // The tables are 100 at 560 nm already; CSVs and computed SPDs are rescaled.
            Normalisation::At560 => {
                let at = spec
                    .spd(
                        &specgraph_core::SpectralGrid {
                            start: 560.0,
                            end: 561.0,
                            step: 1.0,
                        },
                        &ctx.base_dir,
                    )
                    .map_err(NodeError::invalid)?;
                let v560 = at.first().copied().unwrap_or(0.0);
                if v560.is_nan() || v560 <= 0.0 {
                    return Err(NodeError::invalid(format!(
                        "illuminant `{}` is not positive at 560 nm, cannot normalise it there",
                        self.spec
                    )));
                }
                if (v560 - 100.0).abs() > 1e-9 {
                    values.iter_mut().for_each(|v| *v *= 100.0 / v560);
                }
            }
            Normalisation::Y100 => {
                // Luminance from the SPD at its source resolution (1 nm), Δλ in nm.
                let fine = specgraph_spectra::spectral::resample::fine_grid(&ctx.grid);
                let on_fine = spec.spd(&fine, &ctx.base_dir).map_err(NodeError::invalid)?;
                let cmfs = specgraph_spectra::colour::observer::Observer::CIE1931_2
                    .cmfs(&fine)
                    .map_err(NodeError::invalid)?;
                let y: f64 =
                    on_fine.iter().zip(&cmfs.y).map(|(e, y)| e * y).sum::<f64>() * fine.step;
                if y.is_nan() || y <= 0.0 {
                    return Err(NodeError::invalid(format!(
                        "illuminant `{}` has no luminance, cannot normalise it to Y = 100",
                        self.spec
                    )));
                }
                values.iter_mut().for_each(|v| *v *= 100.0 / y);
            }
        }
        Ok(Outputs::one(
            "out",
            Value::Illuminant(IlluminantValue {
                name: self.spec.clone(),
                grid: ctx.grid,
                values,
            }),
        ))
    }
}
