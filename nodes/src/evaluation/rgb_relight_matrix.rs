//! `rgb_relight_matrix` — the colour pipeline of conventional RGB image-based lighting asked to
//! show the scene under another light: white-balance the camera-RGB render from the capture
//! illuminant to the target (von Kries, diagonal in camera space), then camera RGB → XYZ by a
//! 3×3 characterisation fitted for the target. One LinearMap, camera RGB → XYZ.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `observer` | `CIE1931_2` | colour-matching functions of the XYZ target |
//! | `integration` | `Fine` | tristimulus sums, as `to_xyz` |
//! | `white_preserving` | `true` | constrain the 3×3 fit to map the white exactly (Finlayson & Drew 1996); `false` = plain least squares |
//!
//! Inputs: `sensitivity` (the capture camera S, C×L), `capture` (E_c, the light the environment
//! was photographed under), `target` (E_t), `training` (reflectance spectra for the fit).
//! Output `out`: a C → 3 LinearMap from the camera's layout to `Xyz` relative to E_t's white.
//!
//! Maths. A_x = S·diag(E_x)·k_x, each scaled so the perfect white reads 1 in its brightest
//! channel (`estimation::wiener::system_matrix`, the convention of the captured RGB), and
//! w_x = A_x·1 the white's camera RGB under E_x.
//! 1. White balance (von Kries in camera space): D = diag(w_t / w_c): a render made with the
//!    capture light's RGB becomes an estimate of the camera's RGB under E_t; exact for the white
//!    and for any surface whose camera response scales like the white's (the von Kries
//!    assumption — it fails for narrow-band lights such as FL11, which is the point).
//! 2. Characterisation under the target: M (3×C) minimises Σ_r ‖M A_t r − T_t r‖² over the
//!    training reflectances (T_t: CIE 015 tristimulus weights of E_t, Y_white = 100), each row
//!    subject to M w_t = T_t·1 when `white_preserving` (a Lagrange multiplier: m = m_ls +
//!    G⁻¹w (x_w − wᵀm_ls)/(wᵀG⁻¹w), G = C Cᵀ over the training RGB C).
//!
//! Output = M·D. Why it is the fair "conventional" baseline: each step is the best a 3-channel
//! pipeline can do with the same camera and the same measured spectra — the characterisation is
//! fitted for the very light being simulated (not reused from the capture light), neutrals are
//! exact by construction, and the RGB albedo (`camera_albedo`) is the camera's own reading of
//! the paint. What remains is what RGB IBL cannot avoid: channel-wise products of camera RGB
//! instead of spectral products, and a light change done by three gains.

use serde::{Deserialize, Serialize};
use specgraph_core::{
    ChannelLayout, EvalContext, Inputs, LinearMap, Node, NodeError, Outputs, PortSpec, PortType,
    SampleSet, Value,
};

use specgraph_spectra::colour::observer::Observer;
use specgraph_spectra::colour::xyz::{Integration, TristimulusWeights};
use specgraph_spectra::estimation::wiener::system_matrix;

pub const DOC: &str = "Conventional RGB IBL relighting as one camera RGB → XYZ map: von Kries \
white balance in camera space from the capture illuminant to the target (D = diag(w_t/w_c)), then \
a 3×3 characterisation fitted on `training` spectra under the target (white-preserving by \
default). Params: observer, integration, white_preserving.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RgbRelightMatrix {
    pub observer: Observer,
    pub integration: Integration,
    pub white_preserving: bool,
}

impl Default for RgbRelightMatrix {
    fn default() -> Self {
        RgbRelightMatrix {
            observer: Observer::CIE1931_2,
            integration: Integration::Fine,
            white_preserving: true,
        }
    }
}

/// The white-balance gains w_t / w_c (step 1 of the module doc).
pub fn von_kries_gains(a_capture: &[f64], a_target: &[f64], l: usize) -> Result<Vec<f64>, String> {
    let white = |a: &[f64]| -> Vec<f64> { a.chunks_exact(l).map(|r| r.iter().sum()).collect() };
    let (wc, wt) = (white(a_capture), white(a_target));
    wc.iter()
        .zip(&wt)
        .enumerate()
        .map(|(c, (x, y))| {
            if *x > 0.0 && x.is_finite() && y.is_finite() {
                Ok(y / x)
            } else {
                Err(format!(
                    "camera channel {c} sees nothing under the capture illuminant"
                ))
            }
        })
        .collect()
}

/// M (3×C, row-major) fitting camera values `a_t`·r to XYZ `tw`·r over `training` (step 2).
pub fn fit_characterisation(
    a_t: &[f64],
    channels: usize,
    tw: &TristimulusWeights,
    training: &SampleSet,
    white_preserving: bool,
) -> Result<Vec<f64>, String> {
    use nalgebra::{DMatrix, DVector};
    let l = tw.grid.len();
    if training.len() < channels {
        return Err(format!(
            "the training set has {} spectra; a {channels}-channel fit needs at least {channels}",
            training.len()
        ));
    }
    let a = DMatrix::from_row_slice(channels, l, a_t);
    let r = DMatrix::from_column_slice(l, training.len(), &training.data);
    let cam = &a * &r; // C×n
    let t = DMatrix::from_row_slice(3, l, &tw.w);
    let xyz = &t * &r; // 3×n
    let g = &cam * cam.transpose();
    let ch = g.cholesky().ok_or_else(|| {
        "the training spectra's camera responses are linearly dependent: use a richer set"
            .to_string()
    })?;
    let w = DVector::from_iterator(channels, a.row_iter().map(|row| row.sum()));
    let ginv_w = ch.solve(&w);
    let w_ginv_w = w.dot(&ginv_w);
    let mut m = Vec::with_capacity(3 * channels);
    for i in 0..3 {
        let rhs = &cam * xyz.row(i).transpose();
        let mut mi = ch.solve(&rhs);
        if white_preserving {
            let xw = tw.white[i];
            mi += &ginv_w * ((xw - w.dot(&mi)) / w_ginv_w);
        }
        m.extend(mi.iter().copied());
    }
    Ok(m)
}

impl Node for RgbRelightMatrix {
    const TYPE: &'static str = "rgb_relight_matrix";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        vec![
            PortSpec::input("sensitivity", PortType::Sensitivity, "the capture camera"),
            PortSpec::input(
                "capture",
                PortType::Illuminant,
                "the capture illuminant E_c",
            ),
            PortSpec::input("target", PortType::Illuminant, "the target illuminant E_t"),
            PortSpec::input(
                "training",
                PortType::Samples,
                "reflectances for the 3×3 fit",
            ),
        ]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output(
            "out",
            PortType::LinearMap,
            "camera RGB (under E_c) → XYZ under E_t",
        )]
    }
    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let s = inputs.sensitivity("sensitivity")?;
        let ec = inputs.illuminant("capture")?;
        let et = inputs.illuminant("target")?;
        let training = inputs.samples("training")?;
        let grid = s.grid;
        if ec.grid != grid || et.grid != grid || training.layout != ChannelLayout::Spectral(grid) {
            return Err(NodeError::invalid(format!(
                "the camera ({grid}), `capture` ({}), `target` ({}) and `training` ({}) must \
                 share one grid",
                ec.grid,
                et.grid,
                training.layout.describe()
            )));
        }
        let l = grid.len();
        let invalid = |x: String| NodeError::invalid(x);
        let a_c = system_matrix(s, Some(&ec.values)).map_err(|x| invalid(x.to_string()))?;
        let a_t = system_matrix(s, Some(&et.values)).map_err(|x| invalid(x.to_string()))?;
        let gains = von_kries_gains(&a_c, &a_t, l).map_err(invalid)?;
        let tw =
            TristimulusWeights::for_illuminant(self.observer, et, &ctx.base_dir, self.integration)
                .map_err(NodeError::invalid)?;
        let c = s.channels();
        let m =
            fit_characterisation(&a_t, c, &tw, training, self.white_preserving).map_err(invalid)?;
        let data: Vec<f64> = (0..3 * c).map(|k| m[k] * gains[k % c]).collect();
        Ok(Outputs::one(
            "out",
            Value::LinearMap(LinearMap {
                input: s.output.clone(),
                output: ChannelLayout::Xyz {
                    observer: self.observer.name().into(),
                    white: tw.white,
                },
                data,
            }),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::{Illuminant, SpectralGrid};
    use std::path::Path;

    fn illuminant(spec: &str, grid: SpectralGrid) -> Illuminant {
        let values = specgraph_spectra::spectral::illuminants::IlluminantSpec::parse(spec)
            .unwrap()
            .spd(&grid, Path::new("."))
            .unwrap();
        Illuminant {
            name: spec.into(),
            grid,
            values,
        }
    }

    fn run(capture: &str, target: &str, white_preserving: bool) -> (LinearMap, SampleSet) {
        let grid = SpectralGrid::DEFAULT;
        let ctx = EvalContext::standalone(grid, Path::new("."));
        let cam = specgraph_spectra::estimation::camera::CameraSpec::parse("builtin:nikon_d5100")
            .unwrap()
            .sensitivity("builtin:nikon_d5100", &grid, Path::new("."))
            .unwrap();
        let training = specgraph_spectra::estimation::training::builtin_set("ces99", grid).unwrap();
        let node = RgbRelightMatrix {
            white_preserving,
            ..Default::default()
        };
        let out = node
            .evaluate(
                &ctx,
                &Inputs::new()
                    .with("sensitivity", Value::Sensitivity(cam))
                    .with("capture", Value::Illuminant(illuminant(capture, grid)))
                    .with("target", Value::Illuminant(illuminant(target, grid)))
                    .with("training", Value::Samples(training.clone())),
            )
            .unwrap()
            .take("out");
        let Some(Value::LinearMap(m)) = out else {
            panic!("no map")
        };
        (m, training)
    }

    #[test]
    fn the_capture_white_lands_on_the_target_white() {
        // Module doc: D maps w_c to w_t and the constrained M maps w_t to T_t·1, so the
        // captured white (camera RGB A_c·1) must come out as the target's white XYZ.
        let grid = SpectralGrid::DEFAULT;
        let cam = specgraph_spectra::estimation::camera::CameraSpec::parse("builtin:nikon_d5100")
            .unwrap()
            .sensitivity("builtin:nikon_d5100", &grid, Path::new("."))
            .unwrap();
        let e65 = illuminant("D65", grid);
        let a_c = system_matrix(&cam, Some(&e65.values)).unwrap();
        let wc: Vec<f64> = a_c
            .chunks_exact(grid.len())
            .map(|r| r.iter().sum())
            .collect();
        for target in ["D65", "A", "FL11"] {
            let (m, _) = run("D65", target, true);
            let mut xyz = [0.0; 3];
            m.apply(&wc, &mut xyz);
            let ChannelLayout::Xyz { white, .. } = m.output else {
                panic!("not XYZ")
            };
            for c in 0..3 {
                assert!(
                    (xyz[c] - white[c]).abs() < 1e-9,
                    "{target}: {xyz:?} vs {white:?}"
                );
            }
            assert!((white[1] - 100.0).abs() < 1e-9);
        }
    }

    #[test]
    fn the_fit_is_least_squares_and_the_constraint_costs_little() {
        // Under the capture light (D = I) the unconstrained M is the least-squares solution:
        // its residual is orthogonal to the camera responses (normal equations, Σ (M c − x) cᵀ
        // = 0). The white-preserving fit has a larger, but not much larger, residual.
        let grid = SpectralGrid::DEFAULT;
        let l = grid.len();
        let cam = specgraph_spectra::estimation::camera::CameraSpec::parse("builtin:nikon_d5100")
            .unwrap()
            .sensitivity("builtin:nikon_d5100", &grid, Path::new("."))
            .unwrap();
        let e = illuminant("D65", grid);
        let a = system_matrix(&cam, Some(&e.values)).unwrap();
        let tw = TristimulusWeights::for_illuminant(
            Observer::CIE1931_2,
            &e,
            Path::new("."),
            Integration::Fine,
        )
        .unwrap();
        let residual = |m: &LinearMap, training: &SampleSet| {
            let (mut normal, mut sse) = ([[0.0f64; 3]; 3], 0.0);
            for i in 0..training.len() {
                let r = training.row(i);
                let c: Vec<f64> = (0..3)
                    .map(|k| (0..l).map(|j| a[k * l + j] * r[j]).sum())
                    .collect();
                let x = tw.xyz(r);
                let mut y = [0.0; 3];
                m.apply(&c, &mut y);
                for row in 0..3 {
                    let d = y[row] - x[row];
                    sse += d * d;
                    for col in 0..3 {
                        normal[row][col] += d * c[col];
                    }
                }
            }
            (normal, sse)
        };
        let (free, training) = run("D65", "D65", false);
        let (normal, sse_free) = residual(&free, &training);
        for row in normal {
            for v in row {
                assert!(v.abs() < 1e-8, "normal equations violated: {v}");
            }
        }
        let (fixed, _) = run("D65", "D65", true);
        let (_, sse_fixed) = residual(&fixed, &training);
        assert!(
            sse_fixed >= sse_free && sse_fixed < 2.0 * sse_free,
            "{sse_fixed} vs {sse_free}"
        );
    }
}
