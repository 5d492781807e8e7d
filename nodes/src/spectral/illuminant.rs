//! `illuminant` — an illuminant spectrum E(λ) on the run's grid.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `spec` | `"D65"` | a CIE name (`A`, `D50`, `D65`, `F1`…`F12`/`FL1`…, `LED-B1`…), `daylight:<K>`, `blackbody:<K>`, or `csv:<path>[#column]` |
//!
//! Output `out`: the SPD, relative, 100 at 560 nm. See `spectral::illuminants` for the grammar.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use specgraph_core::{
    EvalContext, Illuminant as IlluminantValue, Inputs, Node, NodeError, Outputs, PortSpec,
    PortType, Value,
};

use super::illuminants::IlluminantSpec;

pub const DOC: &str = "An illuminant spectrum E(λ) on the graph's grid: a CIE table (`A`, `D65`, \
`F11`, `LED-B3`, …), `daylight:<K>`, `blackbody:<K>` or `csv:<path>[#column]`; 100 at 560 nm.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Illuminant {
    pub spec: String,
}

impl Default for Illuminant {
    fn default() -> Self {
        Illuminant { spec: "D65".into() }
    }
}

impl Node for Illuminant {
    const TYPE: &'static str = "illuminant";
    const VERSION: u32 = 1;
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
    fn files(&self) -> Vec<PathBuf> {
        IlluminantSpec::parse(&self.spec)
            .ok()
            .and_then(|s| s.file(Path::new("")))
            .into_iter()
            .collect()
    }
    fn evaluate(&self, ctx: &EvalContext, _inputs: &Inputs) -> Result<Outputs, NodeError> {
        let spec = IlluminantSpec::parse(&self.spec).map_err(NodeError::invalid)?;
        let values = spec
            .spd(&ctx.grid, &ctx.base_dir)
            .map_err(NodeError::invalid)?;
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
