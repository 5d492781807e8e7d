//! `wiener_matrix` — the Wiener estimation matrix W = K Aᵀ (A K Aᵀ + σ² I)⁻¹ of a camera.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `prior` | `Training(centred: false)` | `Training(centred: false)` (correlation of the `training` spectra), `Training(centred: true)` (mean-centred covariance; affine estimate), `Markov(rho: 0.98)` (K_ij = ρ^\|i−j\|) |
//! | `noise` | `Snr(50.0)` | `Sigma(σ)` in camera units (white = 1) or `Snr(dB)` over the prior's mean signal power |
//!
//! Inputs: `sensitivity` (the camera: measured RGB or a virtual camera), `illuminant` (the
//! light the camera saw the scene under, A = S · diag(E); absent = flat, as for a virtual
//! camera), `training` (reflectance spectra for the `Training` prior; pick sets that exclude
//! what you will measure).
//!
//! Output `out`: a LinearMap from the camera's layout to `Spectral(grid)`; for the mean-centred
//! prior a homogeneous L×(C+1) map `[W | b]` whose last input is the constant 1 (see
//! `estimation::wiener`: that is how the affine estimate r̂ = m + W (c − A m) stays one
//! composable linear map). Camera values must be scaled so that a perfect white under the
//! capture illuminant reads 1 in the brightest channel. Solved by Cholesky (SVD fallback),
//! never with an explicit inverse.

use serde::{Deserialize, Serialize};
use specgraph_core::{EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Value};

use specgraph_spectra::estimation::wiener::{solve, Noise, Prior};

pub const DOC: &str = "The Wiener estimation matrix W = K Aᵀ (A K Aᵀ + σ² I)⁻¹ (A = S·diag(E)) from a \
camera sensitivity, an optional capture illuminant and a prior (`Training(centred)` on the \
`training` spectra, or `Markov(rho)`), with noise `Sigma(σ)` or `Snr(dB)`. Mean-centred priors give \
a homogeneous [W | b] map whose last input is the constant 1.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct WienerMatrixNode {
    pub prior: Prior,
    pub noise: Noise,
}

impl Node for WienerMatrixNode {
    const TYPE: &'static str = "wiener_matrix";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        vec![
            PortSpec::input("sensitivity", PortType::Sensitivity, "the camera (C×L)"),
            PortSpec::optional(
                "illuminant",
                PortType::Illuminant,
                "the capture illuminant E (absent = flat)",
            ),
            PortSpec::optional(
                "training",
                PortType::Samples,
                "training reflectances for the Training prior",
            ),
        ]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output(
            "out",
            PortType::LinearMap,
            "camera values → spectra (L×C, or L×(C+1) homogeneous)",
        )]
    }
    fn check(&self) -> Result<(), String> {
        match self.prior {
            Prior::Markov { rho } if !(0.0..1.0).contains(&rho) => {
                return Err(format!("Markov rho must be in [0, 1), got {rho}"))
            }
            _ => {}
        }
        match self.noise {
            Noise::Sigma(s) if !(s >= 0.0 && s.is_finite()) => {
                Err(format!("noise Sigma must be ≥ 0, got {s}"))
            }
            Noise::Snr(d) if !d.is_finite() => Err(format!("noise Snr must be finite, got {d}")),
            _ => Ok(()),
        }
    }
    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let s = inputs.sensitivity("sensitivity")?;
        let e = inputs.illuminant_opt("illuminant")?;
        if let Some(e) = e {
            if e.grid != s.grid {
                return Err(NodeError::invalid(format!(
                    "illuminant `{}` is on {}, the sensitivity on {}",
                    e.name, e.grid, s.grid
                )));
            }
        }
        let training = inputs.samples_opt("training")?;
        if training.is_some() && matches!(self.prior, Prior::Markov { .. }) {
            ctx.warn("`training` is connected but the prior is Markov: the spectra are ignored");
        }
        let w = solve(
            s,
            e.map(|e| e.values.as_slice()),
            &self.prior,
            training,
            self.noise,
        )
        .map_err(NodeError::invalid)?;
        Ok(Outputs::one("out", Value::LinearMap(w.to_linear_map())))
    }
}
