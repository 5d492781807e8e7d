//! `camera_albedo` — the RGB albedo a conventional (RGB) IBL renderer gives a measured surface:
//! the camera's response to the reflectance under the capture illuminant, per channel relative
//! to the response to the perfect white.
//!
//! No params.
//!
//! Inputs: `spectra` (reflectances, Samples on the run's grid), `sensitivity` (the camera that
//! captured the environment, RGB or any C channels), `illuminant` (the capture light E_c).
//! Output `out`: Samples in the camera's layout, ρ_c = (A r)_c / (A 1)_c with A = S·diag(E_c).
//!
//! Why this albedo: the RGB environment map is camera RGB under E_c, c_env = A f_back. An RGB
//! renderer multiplies channel by channel, so a surface must leave a white light unchanged
//! (ρ(white) = 1 in every channel) and should otherwise give, under a flat white environment,
//! exactly the camera's reading of the surface under the capture light: ρ_c · (A 1)_c = (A r)_c.
//! That is the per-channel normalisation above — the most faithful RGB albedo the camera can
//! define, so the RGB IBL baseline of the evaluation is not handicapped by its materials.

use serde::{Deserialize, Serialize};
use specgraph_core::{
    ChannelLayout, EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, SampleSet,
    Value,
};

use specgraph_spectra::estimation::wiener::system_matrix;

pub const DOC: &str = "The RGB albedo of reflectances for a conventional RGB renderer: the \
capture camera's response under the capture illuminant, per channel relative to the perfect \
white's, ρ_c = (A r)_c / (A 1)_c with A = S·diag(E). No params.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct CameraAlbedo {}

/// ρ_c = (A r)_c / (A 1)_c for every spectrum of `set`; `a` is C×L row-major.
pub fn camera_albedo(a: &[f64], channels: usize, set: &SampleSet) -> Result<Vec<f64>, String> {
    let l = set.channels();
    if a.len() != channels * l {
        return Err(format!(
            "the camera matrix is {} values, not {channels}×{l}",
            a.len()
        ));
    }
    let white: Vec<f64> = a.chunks_exact(l).map(|row| row.iter().sum()).collect();
    if let Some(c) = white.iter().position(|w| !(*w > 0.0 && w.is_finite())) {
        return Err(format!(
            "camera channel {c} sees nothing under this illuminant: no albedo can be defined"
        ));
    }
    let mut out = Vec::with_capacity(set.len() * channels);
    for i in 0..set.len() {
        let r = set.row(i);
        for (row, w) in a.chunks_exact(l).zip(&white) {
            out.push(row.iter().zip(r).map(|(x, y)| x * y).sum::<f64>() / w);
        }
    }
    Ok(out)
}

impl Node for CameraAlbedo {
    const TYPE: &'static str = "camera_albedo";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        vec![
            PortSpec::input("spectra", PortType::Samples, "reflectance spectra"),
            PortSpec::input("sensitivity", PortType::Sensitivity, "the capture camera"),
            PortSpec::input(
                "illuminant",
                PortType::Illuminant,
                "the capture illuminant E_c",
            ),
        ]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output(
            "out",
            PortType::Samples,
            "camera-RGB albedo (white = 1 per channel)",
        )]
    }
    fn evaluate(&self, _ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let set = inputs.samples("spectra")?;
        let s = inputs.sensitivity("sensitivity")?;
        let e = inputs.illuminant("illuminant")?;
        if set.layout != ChannelLayout::Spectral(s.grid) || e.grid != s.grid {
            return Err(NodeError::invalid(format!(
                "`spectra` ({}), `sensitivity` ({}) and `illuminant` ({}) must share one grid",
                set.layout.describe(),
                s.grid,
                e.grid
            )));
        }
        let a = system_matrix(s, Some(&e.values)).map_err(|x| NodeError::invalid(x.to_string()))?;
        let data = camera_albedo(&a, s.channels(), set).map_err(NodeError::invalid)?;
        let mut out = SampleSet::new(s.output.clone(), set.names.clone(), data);
        out.attrs = set.attrs.clone();
        out.attrs
            .insert("albedo".into(), format!("camera response under {}", e.name));
        Ok(Outputs::one("out", Value::Samples(out)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::{Illuminant, SpectralGrid};
    use std::path::Path;

    #[test]
    fn white_is_one_and_a_grey_is_its_reflectance_in_every_channel() {
        // By construction (module doc): ρ(1) = 1 per channel, and a flat reflectance k gives k
        // in every channel whatever the camera and light (A k1 = k A 1).
        let grid = SpectralGrid::DEFAULT;
        let ctx = EvalContext::standalone(grid, Path::new("."));
        let cam = specgraph_spectra::estimation::camera::CameraSpec::parse("builtin:nikon_d5100")
            .unwrap()
            .sensitivity("builtin:nikon_d5100", &grid, Path::new("."))
            .unwrap();
        let e = specgraph_spectra::spectral::illuminants::IlluminantSpec::parse("A")
            .unwrap()
            .spd(&grid, Path::new("."))
            .unwrap();
        let l = grid.len();
        let mut data = vec![1.0; l];
        data.extend(vec![0.25; l]);
        // A ramp: its albedo must equal (A r)_c / (A 1)_c computed here by hand from S and E.
        let ramp: Vec<f64> = (0..l).map(|i| i as f64 / (l - 1) as f64).collect();
        data.extend(ramp.iter().copied());
        let set = SampleSet::new(
            ChannelLayout::Spectral(grid),
            vec!["white".into(), "grey".into(), "ramp".into()],
            data,
        );
        let out = CameraAlbedo {}
            .evaluate(
                &ctx,
                &Inputs::new()
                    .with("spectra", Value::Samples(set))
                    .with("sensitivity", Value::Sensitivity(cam.clone()))
                    .with(
                        "illuminant",
                        Value::Illuminant(Illuminant {
                            name: "A".into(),
                            grid,
                            values: e.clone(),
                        }),
                    ),
            )
            .unwrap()
            .take("out");
        let Some(Value::Samples(out)) = out else {
            panic!("no samples")
        };
        for c in 0..3 {
            assert!((out.row(0)[c] - 1.0).abs() < 1e-12);
            assert!((out.row(1)[c] - 0.25).abs() < 1e-12);
            let num: f64 = (0..l).map(|k| cam.row(c)[k] * e[k] * ramp[k]).sum();
            let den: f64 = (0..l).map(|k| cam.row(c)[k] * e[k]).sum();
            assert!((out.row(2)[c] - num / den).abs() < 1e-12);
        }
        assert_eq!(out.layout, cam.output);
    }
}
