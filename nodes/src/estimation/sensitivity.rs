//! `sensitivity` — the spectral sensitivity of a measured or virtual camera on the graph's grid.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `camera` | `"builtin:nikon_d5100"` | `builtin:nikon_d5100`, `builtin:canon_5d_mark_ii`, `builtin:sigma_sd_merrill` (raw sensors), `builtin:srgb`, `builtin:display_p3` (display-referred: linear display RGB, for JPEG/PNG brackets), `csv:<path>`, `gaussian:<N>:<start>-<end>:<fwhm>`, `box:<N>:<start>-<end>`, `identity` (one band per grid sample, S_v = I: full-spectral) |
//!
//! Output `out`: a C×L Sensitivity whose output layout is `CameraRgb { camera }` for a measured
//! camera or `Bands(BandSet)` for a virtual one. Normalisation: each virtual band's weights sum
//! to 1 (a flat reflectance 1 gives 1 in every band); a measured camera is scaled by one factor
//! so its brightest channel's weights sum to 1, and is zero outside its measured range. Details
//! in `estimation::camera`.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use specgraph_core::{EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Value};

use specgraph_spectra::estimation::camera::CameraSpec;

pub const DOC: &str = "The spectral sensitivity of a camera on the graph's grid: measured \
(`builtin:nikon_d5100`, `builtin:canon_5d_mark_ii`, `builtin:sigma_sd_merrill`, `csv:<path>`), \
display-referred (`builtin:srgb`, `builtin:display_p3`: linear display RGB, the model for JPEG/PNG \
brackets) or \
virtual (`gaussian:<N>:<start>-<end>:<fwhm>`, `box:<N>:<start>-<end>`, `identity` = one band \
per grid sample; each band sums to 1).";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensitivityNode {
    pub camera: String,
}

impl Default for SensitivityNode {
    fn default() -> Self {
        SensitivityNode {
            camera: "builtin:nikon_d5100".into(),
        }
    }
}

impl Node for SensitivityNode {
    const TYPE: &'static str = "sensitivity";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        Vec::new()
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output(
            "out",
            PortType::Sensitivity,
            "C×L sensitivity (camera RGB or virtual bands)",
        )]
    }
    fn check(&self) -> Result<(), String> {
        CameraSpec::parse(&self.camera).map(|_| ())
    }
    fn files(&self, base_dir: &std::path::Path) -> Vec<PathBuf> {
        CameraSpec::parse(&self.camera)
            .ok()
            .and_then(|s| {
                s.file()
                    .map(|p| specgraph_core::files::resolve(base_dir, p))
            })
            .into_iter()
            .collect()
    }
    fn evaluate(&self, ctx: &EvalContext, _inputs: &Inputs) -> Result<Outputs, NodeError> {
        let spec = CameraSpec::parse(&self.camera).map_err(NodeError::Invalid)?;
        let s = spec
            .sensitivity(&self.camera, &ctx.grid, &ctx.base_dir)
            .map_err(NodeError::Invalid)?;
        Ok(Outputs::one("out", Value::Sensitivity(s)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::SpectralGrid;

    #[test]
    fn a_csv_camera_is_read_relative_to_the_graph_and_its_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        // Two channels, flat 1 and 2: after normalisation the brighter one sums to 1 and the
        // other to 1/2 (analytic).
        let mut csv = String::from("wavelength_nm,a,b\n");
        for w in (380..=780).step_by(10) {
            csv.push_str(&format!("{w},1,2\n"));
        }
        std::fs::write(dir.path().join("cam.csv"), csv).unwrap();
        std::fs::write(dir.path().join("bad.csv"), "wavelength_nm,a\n400,x\n").unwrap();
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
        let node = SensitivityNode {
            camera: "csv:cam.csv".into(),
        };
        // Declared resolved against the graph folder (core::files).
        assert_eq!(node.files(dir.path()), vec![dir.path().join("cam.csv")]);
        let mut out = node.evaluate(&ctx, &Inputs::new()).unwrap();
        let Some(Value::Sensitivity(s)) = out.take("out") else {
            panic!()
        };
        assert_eq!(s.channels(), 2);
        assert!((s.row(1).iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!((s.row(0).iter().sum::<f64>() - 0.5).abs() < 1e-12);
        let e = SensitivityNode {
            camera: "csv:bad.csv".into(),
        }
        .evaluate(&ctx, &Inputs::new())
        .unwrap_err()
        .to_string();
        assert!(e.contains("bad.csv:2:2"), "{e}");
    }
}
