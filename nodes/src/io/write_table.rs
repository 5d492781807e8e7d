//! `write_table` — a CSV of colorimetric values per sample.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `path` | `"out/table.csv"` | output file, relative to the graph's folder |
//!
//! Input `colours`: Samples with an XYZ layout (from `to_xyz`). Columns:
//! `name,X,Y,Z,x,y,L,a,b` — XYZ on the Y(white) = 100 scale, chromaticity x, y, and CIELAB
//! relative to the white the XYZ carry (the illuminant's perfect diffuser).

use std::fmt::Write as _;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use specgraph_core::{
    ChannelLayout, EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Value,
};

use crate::colour::lab::xyz_to_lab;
use crate::colour::xyz::chromaticity;

pub const DOC: &str = "Writes a CSV `name,X,Y,Z,x,y,L,a,b` of XYZ samples (CIELAB relative to the \
illuminant's white). The file is written atomically.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WriteTable {
    pub path: PathBuf,
}

impl Default for WriteTable {
    fn default() -> Self {
        WriteTable {
            path: "out/table.csv".into(),
        }
    }
}

/// A CSV field: quoted when it holds a comma, a quote or a newline (RFC 4180).
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

impl Node for WriteTable {
    const TYPE: &'static str = "write_table";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;
    const SINK: bool = true;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::input("colours", PortType::Samples, "XYZ samples")]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output("out", PortType::Files, "the written CSV")]
    }
    fn check(&self) -> Result<(), String> {
        if self.path.as_os_str().is_empty() {
            return Err("`path` is empty".into());
        }
        Ok(())
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let colours = inputs.samples("colours")?;
        let ChannelLayout::Xyz { white, .. } = &colours.layout else {
            return Err(NodeError::invalid(format!(
                "input `colours` must be XYZ, got {}",
                colours.layout.describe()
            )));
        };
        let mut csv = String::from("name,X,Y,Z,x,y,L,a,b\n");
        for (i, name) in colours.names.iter().enumerate() {
            let r = colours.row(i);
            let xyz = [r[0], r[1], r[2]];
            let (x, y) = chromaticity(xyz);
            let lab = xyz_to_lab(xyz, *white);
            let _ = writeln!(
                csv,
                "{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
                field(name),
                xyz[0],
                xyz[1],
                xyz[2],
                x,
                y,
                lab[0],
                lab[1],
                lab[2]
            );
        }
        let rec = super::write_atomic(&ctx.resolve(&self.path), csv.as_bytes())?;
        Ok(Outputs::one("out", Value::Files(vec![rec])))
    }
}
