//! Wiener estimation of spectra from camera (or virtual band) values, and its representation
//! as a per-pixel linear map.
//!
//! Model (design.md §1, step 2): c = A r + n with A = S · diag(E) (C×L), the camera's
//! sensitivity S under the illuminant E it saw the scene with, scaled by one factor so that a
//! perfect white reflector reads 1 in the brightest channel ([`system_matrix`]); r has prior
//! second-moment matrix K, n is white noise of variance σ². The linear minimum-mean-square-error
//! estimate is (Pratt & Mancill 1976; Haneishi et al. 2000):
//!
//!   W = K Aᵀ (A K Aᵀ + σ² I)⁻¹,   r̂ = W c.
//!
//! `A K Aᵀ + σ² I` is C×C, symmetric positive definite for σ > 0; we solve
//! (A K Aᵀ + σ² I) Wᵀ = A K by Cholesky, falling back to an SVD least-squares solve (singular
//! values below 1e-12·max dropped) when it is singular (σ = 0 with a rank-deficient A K Aᵀ).
//! No inverse is ever formed.
//!
//! **Priors.** `Training` with the *correlation* form: K = (1/n) Σ r rᵀ over the training set
//! (the usual form in spectral imaging); the estimate is linear. `Training` with the
//! *mean-centred* form: K = (1/n) Σ (r − m)(r − m)ᵀ, and the estimate is affine,
//! r̂ = m + W (c − A m) = W c + b with b = (I − W A) m. `Markov(ρ)`: K_ij = ρ^|i−j| (a first-order
//! Markov process with unit variance).
//!
//! **Noise.** `Sigma(σ)`: σ in camera units (white = 1). `Snr(dB)`: σ² = tr(A K Aᵀ)/C · 10^(−dB/10),
//! the mean signal power of the prior over the noise power.
//!
//! **The linear-map representation** (a `Value::LinearMap`, output `Spectral(grid)`):
//! - linear (correlation or Markov prior): an L×C map whose input layout is the camera's
//!   output layout (`CameraRgb` / `Bands`), so it composes as any other per-pixel stage;
//! - affine (mean-centred prior): an L×(C+1) map in **homogeneous coordinates**, `[W | b]`, whose
//!   input layout is `Named([<camera channel names>…, "1"])` ([`HOMOGENEOUS_CHANNEL`]): the last
//!   input is the constant 1. [`apply_to_samples`] appends the 1 to each vector. On an image,
//!   [`apply_to_image`] appends a constant-1 channel to the *stored* pixels (a (C+1)-channel copy of
//!   the small input, never the L-band output) and extends the pending map with it, so the whole
//!   chain stays one linear pending map and every downstream linear stage composes correctly
//!   (N·[W | b] = [N W | N b]).

use std::sync::Arc;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use specgraph_types::{ChannelLayout, Image, LinearMap, SampleSet, Sensitivity, SpectralGrid};

/// The name of the constant input channel of a homogeneous (affine) map.
pub const HOMOGENEOUS_CHANNEL: &str = "1";

/// The prior on reflectances.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Prior {
    /// Second moments of the `training` spectra; `centred: true` = mean-centred covariance and
    /// an affine estimate.
    Training {
        #[serde(default)]
        centred: bool,
    },
    /// First-order Markov correlation K_ij = ρ^|i−j|.
    Markov { rho: f64 },
}

impl Default for Prior {
    fn default() -> Self {
        Prior::Training { centred: false }
    }
}

/// The noise model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Noise {
    /// Standard deviation in camera units (white = 1).
    Sigma(f64),
    /// Signal-to-noise ratio in dB over the prior's mean signal power.
    Snr(f64),
}

impl Default for Noise {
    fn default() -> Self {
        Noise::Snr(50.0)
    }
}

/// A solved Wiener estimator: r̂ = W c + offset.
#[derive(Clone, Debug, PartialEq)]
pub struct WienerMatrix {
    pub grid: SpectralGrid,
    /// The layout of the camera values it reads.
    pub input: ChannelLayout,
    /// Row-major L×C.
    pub w: Vec<f64>,
    /// b = (I − W A) m for the mean-centred prior; `None` for a linear estimator.
    pub offset: Option<Vec<f64>>,
    /// The noise variance σ² used.
    pub sigma2: f64,
}

/// Why an estimator could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WienerError {
    #[error("{0}")]
    Invalid(String),
}

/// A = S · diag(E) · k (C×L, row-major), with k such that the perfect white reflector (r = 1)
/// reads 1 in the brightest channel. `illuminant = None` is a flat E = 1.
pub fn system_matrix(s: &Sensitivity, illuminant: Option<&[f64]>) -> Result<Vec<f64>, WienerError> {
    let l = s.grid.len();
    let c = s.channels();
    if s.data.len() != c * l {
        return Err(WienerError::Invalid(format!(
            "sensitivity has {} values for {c}×{l}",
            s.data.len()
        )));
    }
    if let Some(e) = illuminant {
        if e.len() != l {
            return Err(WienerError::Invalid(format!(
                "illuminant has {} samples, the sensitivity's grid {} has {l}",
                e.len(),
                s.grid
            )));
        }
    }
    let mut a = s.data.clone();
    if let Some(e) = illuminant {
        for row in a.chunks_exact_mut(l) {
            for (v, ei) in row.iter_mut().zip(e) {
                *v *= ei;
            }
        }
    }
    let white = (0..c)
        .map(|j| a[j * l..(j + 1) * l].iter().sum::<f64>())
        .fold(0.0, f64::max);
    if !(white > 0.0 && white.is_finite()) {
        return Err(WienerError::Invalid(
            "the camera sees nothing under this illuminant (A · 1 = 0)".into(),
        ));
    }
    for v in &mut a {
        *v /= white;
    }
    Ok(a)
}

/// Prior mean (if centred) and L×L second-moment matrix K.
pub fn prior_matrix(
    prior: &Prior,
    grid: &SpectralGrid,
    training: Option<&SampleSet>,
) -> Result<(Option<DVector<f64>>, DMatrix<f64>), WienerError> {
    let l = grid.len();
    match prior {
        Prior::Markov { rho } => {
            if !(0.0..1.0).contains(rho) {
                return Err(WienerError::Invalid(format!(
                    "Markov rho must be in [0, 1), got {rho}"
                )));
            }
            Ok((
                None,
                DMatrix::from_fn(l, l, |i, j| rho.powi((i as i32 - j as i32).abs())),
            ))
        }
        Prior::Training { centred } => {
            let t = training.ok_or_else(|| {
                WienerError::Invalid(
                    "prior `Training` needs spectra on the `training` input".into(),
                )
            })?;
            if t.layout != ChannelLayout::Spectral(*grid) {
                return Err(WienerError::Invalid(format!(
                    "training spectra are {}, the camera's grid is {grid}",
                    t.layout.describe()
                )));
            }
            if t.len() < 2 {
                return Err(WienerError::Invalid(format!(
                    "the training set has {} spectra; at least 2 are needed",
                    t.len()
                )));
            }
            let n = t.len();
            let r = DMatrix::from_row_slice(n, l, &t.data);
            let mean = if *centred {
                Some(DVector::from_fn(l, |j, _| r.column(j).sum() / n as f64))
            } else {
                None
            };
            let mut centred_r = r;
            if let Some(m) = &mean {
                for mut row in centred_r.row_iter_mut() {
                    for j in 0..l {
                        row[j] -= m[j];
                    }
                }
            }
            let k = centred_r.transpose() * &centred_r / n as f64;
            Ok((mean, k))
        }
    }
}

/// Solve the Wiener estimator for the camera `s` under `illuminant` (None = flat).
pub fn solve(
    s: &Sensitivity,
    illuminant: Option<&[f64]>,
    prior: &Prior,
    training: Option<&SampleSet>,
    noise: Noise,
) -> Result<WienerMatrix, WienerError> {
    let l = s.grid.len();
    let c = s.channels();
    let a = DMatrix::from_row_slice(c, l, &system_matrix(s, illuminant)?);
    let (mean, k) = prior_matrix(prior, &s.grid, training)?;
    let ak = &a * &k; // C×L
    let aka = &ak * a.transpose(); // C×C
    let sigma2 = match noise {
        Noise::Sigma(sd) => {
            if !(sd >= 0.0 && sd.is_finite()) {
                return Err(WienerError::Invalid(format!(
                    "noise sigma must be ≥ 0, got {sd}"
                )));
            }
            sd * sd
        }
        Noise::Snr(db) => {
            if !db.is_finite() {
                return Err(WienerError::Invalid(format!(
                    "SNR must be finite, got {db}"
                )));
            }
            aka.trace() / c as f64 * 10f64.powf(-db / 10.0)
        }
    };
    let m = &aka + DMatrix::identity(c, c) * sigma2;
    // (A K Aᵀ + σ² I) Wᵀ = A K  (both sides C×L; K symmetric).
    let wt = match m.clone().cholesky() {
        Some(ch) => ch.solve(&ak),
        None => {
            let svd = m.svd(true, true);
            let tol = 1e-12 * svd.singular_values.max();
            svd.solve(&ak, tol)
                .map_err(|e| WienerError::Invalid(format!("cannot solve the Wiener system: {e}")))?
        }
    };
    let w = wt.transpose(); // L×C
    let offset = mean.map(|m| {
        // b = m − W A m (affine estimate r̂ = m + W (c − A m)).
        let am = &a * &m;
        let b = &m - &w * am;
        b.iter().copied().collect::<Vec<f64>>()
    });
    let mut w_rows = Vec::with_capacity(l * c);
    for i in 0..l {
        for j in 0..c {
            w_rows.push(w[(i, j)]);
        }
    }
    Ok(WienerMatrix {
        grid: s.grid,
        input: s.output.clone(),
        w: w_rows,
        offset,
        sigma2,
    })
}

impl WienerMatrix {
    pub fn channels(&self) -> usize {
        self.input.channels()
    }

    /// The `Value::LinearMap` form (module doc): L×C, or L×(C+1) homogeneous for an affine one.
    pub fn to_linear_map(&self) -> LinearMap {
        let (l, c) = (self.grid.len(), self.channels());
        match &self.offset {
            None => LinearMap {
                input: self.input.clone(),
                output: ChannelLayout::Spectral(self.grid),
                data: self.w.clone(),
            },
            Some(b) => {
                let mut names = self.input.channel_names();
                names.push(HOMOGENEOUS_CHANNEL.into());
                let mut data = Vec::with_capacity(l * (c + 1));
                for (row, bi) in self.w.chunks_exact(c).zip(b) {
                    data.extend_from_slice(row);
                    data.push(*bi);
                }
                LinearMap {
                    input: ChannelLayout::Named(names),
                    output: ChannelLayout::Spectral(self.grid),
                    data,
                }
            }
        }
    }
}

/// Whether `map` is homogeneous (its last input is the constant 1).
pub fn is_homogeneous(map: &LinearMap) -> bool {
    matches!(&map.input, ChannelLayout::Named(n) if n.last().map(String::as_str) == Some(HOMOGENEOUS_CHANNEL))
}

/// The number of real (non-constant) inputs of `map`.
pub fn real_inputs(map: &LinearMap) -> usize {
    map.cols() - usize::from(is_homogeneous(map))
}

/// Check that vectors of `layout` can feed `map`; returns a warning for a soft mismatch (same
/// channel count, different camera name), an error for a different channel count.
pub fn check_input(map: &LinearMap, layout: &ChannelLayout) -> Result<Option<String>, String> {
    let need = real_inputs(map);
    if layout.channels() != need {
        return Err(format!(
            "the map reads {need} channels, the input has {} ({})",
            layout.channels(),
            layout.describe()
        ));
    }
    let expected_names: Vec<String> = match &map.input {
        ChannelLayout::Named(n) if is_homogeneous(map) => n[..need].to_vec(),
        other => {
            if other != layout {
                return Ok(Some(format!(
                    "the map was made for {}, the input is {}",
                    other.describe(),
                    layout.describe()
                )));
            }
            return Ok(None);
        }
    };
    if expected_names != layout.channel_names() {
        return Ok(Some(format!(
            "the map's inputs are {expected_names:?}, the input's channels are {:?}",
            layout.channel_names()
        )));
    }
    Ok(None)
}

/// r̂ = M x (+ offset) for every vector of a sample set.
pub fn apply_to_samples(map: &LinearMap, set: &SampleSet) -> SampleSet {
    let hom = is_homogeneous(map);
    let (rows, cin) = (map.rows(), set.channels());
    let mut out = Vec::with_capacity(set.len() * rows);
    let mut x = vec![0.0; map.cols()];
    let mut y = vec![0.0; rows];
    for i in 0..set.len() {
        x[..cin].copy_from_slice(set.row(i));
        if hom {
            x[cin] = 1.0;
        }
        map.apply(&x, &mut y);
        out.extend_from_slice(&y);
    }
    let mut s = SampleSet::new(map.output.clone(), set.names.clone(), out);
    s.attrs = set.attrs.clone();
    s
}

/// Compose `map` after the image's logical channels without materialising (module doc): a
/// linear map goes straight into the pending map; a homogeneous one first appends a constant-1
/// channel to the stored pixels.
pub fn apply_to_image(map: &LinearMap, image: &Image) -> Image {
    if !is_homogeneous(map) {
        return image.then_linear(map);
    }
    use rayon::prelude::*;
    let cs = image.stored_channels();
    let mut data = vec![0f32; image.pixels() * (cs + 1)];
    data.par_chunks_mut((cs + 1) * 4096)
        .zip(image.data.par_chunks(cs * 4096))
        .for_each(|(o, s)| {
            for (op, sp) in o.chunks_exact_mut(cs + 1).zip(s.chunks_exact(cs)) {
                op[..cs].copy_from_slice(sp);
                op[cs] = 1.0;
            }
        });
    let mut names = image.layout.channel_names();
    names.push(HOMOGENEOUS_CHANNEL.into());
    let stored = ChannelLayout::Named(names);
    // The existing pending map P (or the identity) extended to blockdiag(P, 1).
    let (p_rows, p_data): (usize, Vec<f64>) = match &image.pending {
        Some(p) => (p.rows(), p.data.clone()),
        None => (
            cs,
            (0..cs * cs)
                .map(|k| if k / cs == k % cs { 1.0 } else { 0.0 })
                .collect(),
        ),
    };
    let mut ext = vec![0.0; (p_rows + 1) * (cs + 1)];
    for r in 0..p_rows {
        ext[r * (cs + 1)..r * (cs + 1) + cs].copy_from_slice(&p_data[r * cs..(r + 1) * cs]);
    }
    ext[p_rows * (cs + 1) + cs] = 1.0;
    let pending = LinearMap {
        input: stored.clone(),
        output: map.input.clone(),
        data: ext,
    };
    Image {
        width: image.width,
        height: image.height,
        layout: stored,
        data: Arc::new(data),
        pending: Some(Arc::new(map.compose(&pending))),
        attrs: image.attrs.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimation::camera::CameraSpec;
    use std::path::Path;

    fn sens(spec: &str) -> Sensitivity {
        CameraSpec::parse(spec)
            .unwrap()
            .sensitivity(spec, &SpectralGrid::DEFAULT, Path::new("."))
            .unwrap()
    }

    fn brute_force_wiener(a: &DMatrix<f64>, k: &DMatrix<f64>, s2: f64) -> DMatrix<f64> {
        // The textbook formula with an explicit inverse: fine for a well-conditioned check.
        let c = a.nrows();
        let m = a * k * a.transpose() + DMatrix::identity(c, c) * s2;
        k * a.transpose() * m.try_inverse().unwrap()
    }

    #[test]
    fn the_stable_solve_equals_the_textbook_formula() {
        let s = sens("builtin:nikon_d5100");
        let w = solve(
            &s,
            None,
            &Prior::Markov { rho: 0.98 },
            None,
            Noise::Sigma(0.01),
        )
        .unwrap();
        let a = DMatrix::from_row_slice(3, 81, &system_matrix(&s, None).unwrap());
        let (_, k) =
            prior_matrix(&Prior::Markov { rho: 0.98 }, &SpectralGrid::DEFAULT, None).unwrap();
        let reference = brute_force_wiener(&a, &k, 1e-4);
        for i in 0..81 {
            for j in 0..3 {
                let (x, y) = (w.w[i * 3 + j], reference[(i, j)]);
                assert!(
                    (x - y).abs() <= 1e-9 * (1.0 + y.abs()),
                    "{i},{j}: {x} vs {y}"
                );
            }
        }
    }

    #[test]
    fn with_no_noise_and_n_equals_l_identity_bands_reconstruct_exactly() {
        // S_v = I (L bands of width one sample, the design's N = L ground truth): W = K (K + 0)⁻¹ = I
        // for an invertible Markov K, so r̂ = r exactly.
        let l = 81;
        let s = Sensitivity {
            output: ChannelLayout::Named((0..l).map(|i| format!("b{i:02}")).collect()),
            grid: SpectralGrid::DEFAULT,
            data: (0..l * l)
                .map(|k| if k / l == k % l { 1.0 } else { 0.0 })
                .collect(),
        };
        let w = solve(
            &s,
            None,
            &Prior::Markov { rho: 0.9 },
            None,
            Noise::Sigma(0.0),
        )
        .unwrap();
        for i in 0..l {
            for j in 0..l {
                let expect = if i == j { 1.0 } else { 0.0 };
                assert!((w.w[i * l + j] - expect).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn the_affine_estimate_matches_m_plus_w_c_minus_am_on_samples_and_images() {
        // Training set: three smooth spectra. Affine form r̂ = m + W (c − A m) computed by hand
        // versus the homogeneous map on a sample set and on an image with a pending map.
        let g = SpectralGrid::DEFAULT;
        let wl = g.wavelengths();
        let spectra: Vec<f64> = (0..5)
            .flat_map(|k| {
                wl.iter().map(move |w| {
                    0.3 + 0.1 * k as f64 + 0.2 * ((w - 380.0) / (60.0 + 20.0 * k as f64)).sin()
                })
            })
            .collect();
        let names = (0..5).map(|k| format!("t{k}")).collect();
        let training = SampleSet::new(ChannelLayout::Spectral(g), names, spectra.clone());
        let s = sens("builtin:canon_5d_mark_ii");
        let wm = solve(
            &s,
            None,
            &Prior::Training { centred: true },
            Some(&training),
            Noise::Snr(40.0),
        )
        .unwrap();
        let map = wm.to_linear_map();
        assert!(is_homogeneous(&map));
        let a = system_matrix(&s, None).unwrap();
        let m: Vec<f64> = (0..81)
            .map(|j| (0..5).map(|i| spectra[i * 81 + j]).sum::<f64>() / 5.0)
            .collect();
        let am: Vec<f64> = (0..3)
            .map(|c| (0..81).map(|j| a[c * 81 + j] * m[j]).sum())
            .collect();
        let cam = [0.2, 0.5, 0.7];
        let by_hand: Vec<f64> = (0..81)
            .map(|i| {
                m[i] + (0..3)
                    .map(|c| wm.w[i * 3 + c] * (cam[c] - am[c]))
                    .sum::<f64>()
            })
            .collect();
        let set = SampleSet::new(s.output.clone(), vec!["p".into()], cam.to_vec());
        let est = apply_to_samples(&map, &set);
        for (e, h) in est.data.iter().zip(&by_hand) {
            assert!((e - h).abs() < 1e-12);
        }
        // Image path: stored values are 2× the camera values, with a pending ×0.5 map.
        let stored = ChannelLayout::Named(vec!["x".into(), "y".into(), "z".into()]);
        let img = Image::new(
            1,
            1,
            stored.clone(),
            cam.iter().map(|v| (2.0 * v) as f32).collect(),
        );
        let half = LinearMap {
            input: stored,
            output: s.output.clone(),
            data: vec![0.5, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.5],
        };
        let out = apply_to_image(&map, &img.then_linear(&half));
        assert_eq!(out.stored_channels(), 4);
        assert_eq!(out.channels(), 81);
        let mat = out.materialize();
        for (i, (m, h)) in mat.data.iter().zip(&by_hand).enumerate() {
            assert!((f64::from(*m) - h).abs() < 1e-5, "{i}");
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let s = sens("builtin:nikon_d5100");
        assert!(solve(
            &s,
            None,
            &Prior::Training { centred: false },
            None,
            Noise::default()
        )
        .is_err());
        assert!(solve(
            &s,
            None,
            &Prior::Markov { rho: 1.5 },
            None,
            Noise::default()
        )
        .is_err());
        assert!(solve(
            &s,
            Some(&[0.0; 81]),
            &Prior::Markov { rho: 0.9 },
            None,
            Noise::default()
        )
        .is_err());
        assert!(solve(
            &s,
            Some(&[1.0; 10]),
            &Prior::Markov { rho: 0.9 },
            None,
            Noise::default()
        )
        .is_err());
    }
}
