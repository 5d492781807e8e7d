//! `write_table` — a CSV of colorimetric values per sample, or of any table.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `path` | `"out/table.csv"` | output file, relative to the graph's folder |
//! | `profiles` | `["srgb"]` | display profiles (see `display::profile`) whose RGB columns follow |
//! | `adaptation` | `None` | chromatic adaptation to each display's white (`None`, `VonKries`, `Bradford`, `Cat02`, `Cat16`) |
//! | `cct` | `false` | add `CCT,Duv` of each row's chromaticity (Ohno 2013; meaningful for light sources) |
//!
//! Input `colours` (port type `SamplesOrTable`): Samples with an XYZ layout (from `to_xyz`), or a Table
//! (`hdr_merge.response`, `illuminant_cct`, `delta_e` statistics…), which is written as is: its
//! column names as the header, numbers in Rust's shortest round-trip form, text quoted when it
//! needs to be (RFC 4180); `profiles`, `adaptation` and `cct` apply to XYZ samples only.
//!
//! Columns for XYZ samples:
//! `name,X,Y,Z,x,y,L,a,b` — XYZ on the Y(white) = 100 scale, chromaticity x, y, and CIELAB
//! relative to the white the XYZ carry (the illuminant's perfect diffuser) — then
//! `u_prime,v_prime` (CIE 1976 UCS), then per profile `<id>_R_lin,<id>_G_lin,<id>_B_lin`
//! (linear display RGB, white = 1, unclipped), `<id>_R,<id>_G,<id>_B` (8-bit codes after
//! clipping) and `<id>_in_gamut` (`true`/`false`, tolerance `display::encode::GAMUT_EPS`), then
//! `CCT,Duv` when asked.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use specgraph_core::{
    Cell, ChannelLayout, EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Table,
    Value,
};

use specgraph_spectra::colour::adaptation::{mat3_vec, Cat};
use specgraph_spectra::colour::cct::{xy_to_cct, CctMethod};
use specgraph_spectra::colour::lab::xyz_to_lab;
use specgraph_spectra::colour::xyz::{chromaticity, uv_prime};
use specgraph_spectra::display::encode::{out_of_gamut, DisplayEncoder, Gamut};
use specgraph_spectra::display::profile::DisplayProfile;

pub const DOC: &str = "Writes a CSV `name,X,Y,Z,x,y,L,a,b,u_prime,v_prime` of XYZ samples (CIELAB \
relative to the illuminant's white), then per display profile linear RGB, 8-bit codes and an \
in-gamut flag, optionally CCT and Duv; or any Table (e.g. `hdr_merge.response`) as is. Params: path, \
profiles, adaptation, cct. Written atomically.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WriteTable {
    pub path: PathBuf,
    pub profiles: Vec<String>,
    pub adaptation: Cat,
    pub cct: bool,
}

impl Default for WriteTable {
    fn default() -> Self {
        WriteTable {
            path: "out/table.csv".into(),
            profiles: vec!["srgb".into()],
            adaptation: Cat::None,
            cct: false,
        }
    }
}

/// A profile id usable in a column name: `primaries:panel.csv` → `primaries_panel_csv`.
fn column_id(id: &str) -> String {
    id.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// A CSV field: quoted when it holds a comma, a quote or a newline (RFC 4180).
pub fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A Table as CSV: the header, then one line per row. Rows must have one cell per column.
pub fn table_csv(t: &Table) -> Result<String, String> {
    let mut s = t
        .columns
        .iter()
        .map(|c| field(c))
        .collect::<Vec<_>>()
        .join(",");
    s.push('\n');
    for (i, row) in t.rows.iter().enumerate() {
        if row.len() != t.columns.len() {
            return Err(format!(
                "table row {} has {} cells for {} columns",
                i + 1,
                row.len(),
                t.columns.len()
            ));
        }
        let cells: Vec<String> = row
            .iter()
            .map(|c| match c {
                Cell::Num(v) => v.to_string(),
                Cell::Text(t) => field(t),
                Cell::Bool(b) => b.to_string(),
            })
            .collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    Ok(s)
}

impl Node for WriteTable {
    const TYPE: &'static str = "write_table";
    const VERSION: u32 = 3;
    const DOC: &'static str = DOC;
    const SINK: bool = true;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::input(
            "colours",
            PortType::SamplesOrTable,
            "XYZ samples (to_xyz), or any Table",
        )]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output("out", PortType::Files, "the written CSV")]
    }
    fn check(&self) -> Result<(), String> {
        if self.path.as_os_str().is_empty() {
            return Err("`path` is empty".into());
        }
        for p in &self.profiles {
            DisplayProfile::check_spec(p, "").map_err(|e| e.to_string())?;
        }
        Ok(())
    }
    fn files(&self, base_dir: &std::path::Path) -> Vec<PathBuf> {
        self.profiles
            .iter()
            .flat_map(|p| DisplayProfile::files(p, "", base_dir))
            .collect()
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let colours = match inputs.get("colours") {
            Some(Value::Table(t)) => {
                let csv = table_csv(t).map_err(NodeError::invalid)?;
                let rec = super::write_atomic(&ctx.resolve(&self.path), csv.as_bytes())?;
                return Ok(Outputs::one("out", Value::Files(vec![rec])));
            }
            Some(Value::Samples(s)) => s,
            Some(other) => {
                return Err(NodeError::invalid(format!(
                    "input `colours` must be XYZ samples or a Table, got {}",
                    other.port_type().name()
                )))
            }
            None => {
                return Err(NodeError::MissingInput {
                    port: "colours".into(),
                })
            }
        };
        let ChannelLayout::Xyz { white, .. } = &colours.layout else {
            return Err(NodeError::invalid(format!(
                "input `colours` must be XYZ, got {}",
                colours.layout.describe()
            )));
        };
        let mut displays = Vec::new();
        for p in &self.profiles {
            let prof = DisplayProfile::parse(p, "", &ctx.base_dir).map_err(NodeError::invalid)?;
            let m = prof.xyz_to_linear_rgb_matrix(self.adaptation, *white, 100.0);
            let enc = DisplayEncoder::new(prof.transfer.clone(), Gamut::Clip, prof.luminance());
            displays.push((prof, m, enc));
        }
        let mut csv = String::from("name,X,Y,Z,x,y,L,a,b,u_prime,v_prime");
        for (prof, _, _) in &displays {
            let id = column_id(&prof.id);
            for suffix in ["R_lin", "G_lin", "B_lin", "R", "G", "B", "in_gamut"] {
                let _ = write!(csv, ",{}", field(&format!("{id}_{suffix}")));
            }
        }
        if self.cct {
            csv.push_str(",CCT,Duv");
        }
        csv.push('\n');
        for (i, name) in colours.names.iter().enumerate() {
            let r = colours.row(i);
            let xyz = [r[0], r[1], r[2]];
            let (x, y) = chromaticity(xyz);
            let lab = xyz_to_lab(xyz, *white);
            let (up, vp) = uv_prime(xyz);
            let _ = write!(
                csv,
                "{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{up:.6},{vp:.6}",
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
            for (_, m, enc) in &displays {
                let lin = mat3_vec(m, xyz);
                let codes = enc.map(lin).map(|v| v as f32);
                let _ = write!(
                    csv,
                    ",{:.6},{:.6},{:.6},{},{},{},{}",
                    lin[0],
                    lin[1],
                    lin[2],
                    enc.code_u8(0, codes[0]),
                    enc.code_u8(1, codes[1]),
                    enc.code_u8(2, codes[2]),
                    !out_of_gamut(lin)
                );
            }
            if self.cct {
                let (t, duv) = xy_to_cct(x, y, CctMethod::Ohno2013);
                let _ = write!(csv, ",{t:.3},{duv:.6}");
            }
            csv.push('\n');
        }
        let rec = super::write_atomic(&ctx.resolve(&self.path), csv.as_bytes())?;
        Ok(Outputs::one("out", Value::Files(vec![rec])))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::{SampleSet, SpectralGrid};

    fn write(dir: &std::path::Path, v: Value) -> Result<String, NodeError> {
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir);
        let node = WriteTable {
            path: "t.csv".into(),
            ..Default::default()
        };
        node.evaluate(&ctx, &Inputs::new().with("colours", v))?;
        Ok(std::fs::read_to_string(dir.join("t.csv")).unwrap())
    }

    #[test]
    fn a_table_is_written_as_is_and_reads_back_exactly() {
        // Round trip: every number is written in shortest round-trip form, so parsing the CSV
        // gives back the same f64 bits; a text cell with a comma is quoted (RFC 4180).
        let dir = tempfile::tempdir().unwrap();
        let vals = [0.0, 1.0 / 3.0, 2.5e-9, 123456.789];
        let t = Table {
            columns: vec!["code".into(), "R".into(), "note".into(), "ok".into()],
            rows: vals
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    vec![
                        Cell::Num(i as f64),
                        Cell::Num(*v),
                        Cell::Text(format!("a,{i}")),
                        Cell::Bool(i % 2 == 0),
                    ]
                })
                .collect(),
        };
        let text = write(dir.path(), Value::Table(t)).unwrap();
        let mut rdr = csv::Reader::from_reader(text.as_bytes());
        assert_eq!(rdr.headers().unwrap(), vec!["code", "R", "note", "ok"]);
        for (i, rec) in rdr.records().enumerate() {
            let rec = rec.unwrap();
            assert_eq!(rec[1].parse::<f64>().unwrap().to_bits(), vals[i].to_bits());
            assert_eq!(&rec[2], format!("a,{i}"));
            assert_eq!(&rec[3], if i % 2 == 0 { "true" } else { "false" });
        }
    }

    #[test]
    fn xyz_samples_keep_the_header_contract_and_other_values_are_errors() {
        // The engine issue's contract: the first columns are name,X,Y,Z,x,y,L,a,b. A sample
        // equal to the white has x, y of the white and L* = 100, a* = b* = 0 (CIE 015 eq. 8.1).
        let dir = tempfile::tempdir().unwrap();
        let white = [95.047, 100.0, 108.883];
        let s = SampleSet::new(
            ChannelLayout::Xyz {
                white,
                observer: "CIE 1931 2°".into(),
            },
            vec!["white".into()],
            white.to_vec(),
        );
        let text = write(dir.path(), Value::Samples(s)).unwrap();
        let mut lines = text.lines();
        assert!(lines
            .next()
            .unwrap()
            .starts_with("name,X,Y,Z,x,y,L,a,b,u_prime,v_prime,srgb_R_lin"));
        let row: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(row[0], "white");
        assert!((row[6].parse::<f64>().unwrap() - 100.0).abs() < 1e-6);
        assert!(row[7].parse::<f64>().unwrap().abs() < 1e-6);
        let img =
            specgraph_core::Image::new(1, 1, ChannelLayout::Named(vec!["a".into()]), vec![0.0]);
        let e = write(dir.path(), Value::Image(img))
            .unwrap_err()
            .to_string();
        assert!(e.contains("XYZ samples or a Table"), "{e}");
    }
}
