//! `optimise_bands` — optimised virtual cameras (issue 16): N non-negative Gaussian bands, and
//! the reconstruction W_v that goes with them, chosen to minimise the mean CIEDE2000 of
//! *relighting* over training reflectances × illuminants.
//!
//! The seed paper fixes six bands and names "the number of bands and their positions" as open.
//! What a band set must do in Step A + B is (Fig. 3): carry a product of spectra through the
//! render as a product of band values, b = (S r₁) ⊙ (S r₂) ⊙ …, and give it back as r̂ = W_v b,
//! which Step B multiplies by any E(λ) and integrates with the CMFs. So the objective is
//!
//!   J(S) = mean over samples s, illuminants E of ΔE00( Lab_E(Π r_k), Lab_E(W_v(S) · ⊙_k S r_k) ),
//!
//! with single reflectances and the products of two and three of them (interreflection: the
//! render's band products approximate these), CIELAB relative to E's white.
//!
//! - **Bands**: Gaussian, centre cᵢ and FWHM wᵢ, each normalised to sum 1 (the `gaussian:`
//!   cameras' form: non-negative and smooth by construction, and the same projection cost in
//!   Step A as any N-band camera: an N×L matrix). The optimiser works on unbounded variables
//!   mapped by a logistic onto cᵢ ∈ `centres_nm` and wᵢ ∈ `fwhm_nm`.
//! - **W_v**: for a given S, the ridge least-squares reconstruction of the training products,
//!   W = R Bᵀ (B Bᵀ + λ I)⁻¹ (R: true spectra, B: their band values, λ = `ridge` · tr(B Bᵀ)/N).
//!   Minimising the spectral error also minimises every linear (XYZ) error under any light:
//!   the unregularised minimiser R B⁺ zeroes the gradient of ‖A(W B − R)‖ for every A. So W is
//!   solved in closed form, and only S (2N numbers) is searched.
//! - **Search**: Nelder–Mead (argmin), from equally spaced bands of FWHM = spacing, restarted
//!   `restarts` times around the best vertex (Nelder–Mead's simplex collapses early in 12–16
//!   dimensions; a restart is the standard remedy). Deterministic: fixed start, fixed
//!   deterministic training products, and a cost summed in a fixed order.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `bands` | 6 | N (2..=16) |
//! | `training` | `["ces99"]` | builtin reflectance sets the bands are trained on |
//! | `held_out` | `["rawtoaces_190", "cri_tcs"]` | builtin sets the result is also reported on (not trained on) |
//! | `exclude_colorchecker` | true | drop every training / held-out spectrum within 0.05 RMS of a ColorChecker patch |
//! | `illuminants` | `["D50", "D65", "A", "FL2", "FL11", "LED-B3"]` | the lights of the objective |
//! | `pairs`, `triples` | 300, 300 | products of two / three distinct reflectances (chosen by a fixed pseudo-random sequence) |
//! | `centres_nm` | `(400, 700)` | the box the centres stay in (start: equally spaced inside it) |
//! | `fwhm_nm` | `(10, 160)` | the box the FWHMs stay in |
//! | `ridge` | 1e-6 | λ of W_v relative to tr(B Bᵀ)/N |
//! | `max_iters` | 1000 | Nelder–Mead iterations per start |
//! | `restarts` | 1 | restarts around the best vertex |
//!
//! No inputs. Outputs: `sensitivity` (the N×L bands; the BandSet's name records the centres,
//! FWHMs and the training error, so an EXR rendered in these bands carries them in its header),
//! `reconstruction` (W_v, L×N), `report` (Table: per band its centre and FWHM, then the mean and
//! max ΔE00 per illuminant on the training and held-out sets, and those of the starting bands).

use std::path::Path;

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use nalgebra::DMatrix;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use specgraph_core::{
    Cell, ChannelLayout, EvalContext, Inputs, LinearMap, Node, NodeError, Outputs, PortSpec,
    PortType, SampleSet, Sensitivity, SpectralGrid, Table, Value,
};

use specgraph_spectra::colour::difference::delta_e_ciede2000;
use specgraph_spectra::colour::lab::xyz_to_lab;
use specgraph_spectra::colour::observer::Observer;
use specgraph_spectra::colour::xyz::TristimulusWeights;
use specgraph_spectra::estimation::camera::{gaussian_bands, gaussian_row};
use specgraph_spectra::estimation::training::{training_set, without_colorchecker};
use specgraph_spectra::spectral::illuminants::IlluminantSpec;

pub const DOC: &str = "Optimised virtual cameras: N Gaussian bands (centres, FWHMs) and their \
ridge least-squares reconstruction W_v minimising the mean ΔE00 of relighting training \
reflectances and their products of two and three under a set of illuminants (Nelder–Mead, \
argmin). Outputs sensitivity, reconstruction, report.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OptimiseBands {
    pub bands: usize,
    pub training: Vec<String>,
    pub held_out: Vec<String>,
    pub exclude_colorchecker: bool,
    pub illuminants: Vec<String>,
    pub pairs: usize,
    pub triples: usize,
    pub centres_nm: (f64, f64),
    pub fwhm_nm: (f64, f64),
    pub ridge: f64,
    pub max_iters: u64,
    pub restarts: usize,
}

impl Default for OptimiseBands {
    fn default() -> Self {
        OptimiseBands {
            bands: 6,
            training: vec!["ces99".into()],
            held_out: vec!["rawtoaces_190".into(), "cri_tcs".into()],
            exclude_colorchecker: true,
            illuminants: ["D50", "D65", "A", "FL2", "FL11", "LED-B3"]
                .map(String::from)
                .to_vec(),
            pairs: 300,
            triples: 300,
            centres_nm: (400.0, 700.0),
            fwhm_nm: (10.0, 160.0),
            ridge: 1e-6,
            max_iters: 1000,
            restarts: 1,
        }
    }
}

/// Largest N: the tracer's fast paths go to 16 bands, and 2N is already a large simplex.
pub const MAX_BANDS: usize = 16;
/// Largest number of products of each order (the cost is linear in it).
pub const MAX_PRODUCTS: usize = 100_000;

/// Training (or held-out) spectra and products: R (T × L, true spectra) and, per sample, the
/// indices of the reflectances it multiplies.
struct Products {
    /// The base reflectances, row-major `count × L`.
    base: Vec<f64>,
    /// For each sample, 1 to 3 indices into `base`.
    terms: Vec<Vec<usize>>,
    /// The true product spectra, row-major `terms.len() × L`.
    truth: Vec<f64>,
}

/// splitmix64 (Steele, Lea & Flood 2014): a fixed, portable sequence for choosing products.
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Products {
    fn new(set: &SampleSet, pairs: usize, triples: usize) -> Products {
        let l = set.layout.channels();
        let count = set.len();
        let mut terms: Vec<Vec<usize>> = (0..count).map(|i| vec![i]).collect();
        let mut state = 0x5eed_0016_u64;
        for (order, how_many) in [(2usize, pairs), (3, triples)] {
            if count < order {
                continue;
            }
            for _ in 0..how_many {
                let mut t: Vec<usize> = Vec::with_capacity(order);
                while t.len() < order {
                    let i = (splitmix(&mut state) % count as u64) as usize;
                    if !t.contains(&i) {
                        t.push(i);
                    }
                }
                terms.push(t);
            }
        }
        let mut truth = Vec::with_capacity(terms.len() * l);
        for t in &terms {
            for k in 0..l {
                truth.push(t.iter().map(|&i| set.data[i * l + k]).product::<f64>());
            }
        }
        Products {
            base: set.data.clone(),
            terms,
            truth,
        }
    }

    fn len(&self) -> usize {
        self.terms.len()
    }

    /// Band values of every sample: B (T × N), the products of the bases' projections.
    fn bands(&self, s: &[f64], n: usize, l: usize) -> Vec<f64> {
        let count = self.base.len() / l;
        let mut proj = vec![0.0; count * n];
        for i in 0..count {
            let r = &self.base[i * l..(i + 1) * l];
            for b in 0..n {
                proj[i * n + b] = s[b * l..(b + 1) * l]
                    .iter()
                    .zip(r)
                    .map(|(a, x)| a * x)
                    .sum();
            }
        }
        let mut out = Vec::with_capacity(self.len() * n);
        for t in &self.terms {
            for b in 0..n {
                out.push(t.iter().map(|&i| proj[i * n + b]).product::<f64>());
            }
        }
        out
    }
}

/// One light of the objective: its tristimulus weights and the true CIELAB of every sample.
struct Light {
    tw: TristimulusWeights,
    lab: Vec<[f64; 3]>,
}

fn lights(
    names: &[String],
    grid: &SpectralGrid,
    products: &Products,
) -> Result<Vec<Light>, String> {
    let cmfs = Observer::CIE1931_2.cmfs(grid).map_err(|e| e.to_string())?;
    let l = grid.len();
    names
        .iter()
        .map(|name| {
            let e = IlluminantSpec::parse(name)
                .and_then(|s| s.spd(grid, Path::new(".")))
                .map_err(|e| format!("illuminant `{name}`: {e}"))?;
            let tw = TristimulusWeights::new(&cmfs, &e);
            let lab = (0..products.len())
                .map(|i| xyz_to_lab(tw.xyz(&products.truth[i * l..(i + 1) * l]), tw.white))
                .collect();
            Ok(Light { tw, lab })
        })
        .collect()
}

/// W = R Bᵀ (B Bᵀ + λ I)⁻¹, row-major L × N; None if the system is singular.
fn reconstruction(
    products: &Products,
    b: &[f64],
    n: usize,
    l: usize,
    ridge: f64,
) -> Option<Vec<f64>> {
    let t = products.len();
    let bm = DMatrix::from_row_slice(t, n, b);
    let rm = DMatrix::from_row_slice(t, l, &products.truth);
    let mut g = bm.transpose() * &bm;
    let lambda = ridge * g.trace() / n as f64;
    for i in 0..n {
        g[(i, i)] += lambda;
    }
    // Wᵀ = G⁻¹ Bᵀ R (G symmetric positive definite): one Cholesky solve.
    let rhs = bm.transpose() * rm;
    let wt = g.cholesky()?.solve(&rhs);
    let w = wt.transpose();
    Some(
        (0..l)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| w[(i, j)])
            .collect(),
    )
}

/// Mean and max ΔE00 per light of reconstructing `products` with bands `s` and `w`.
fn errors(
    products: &Products,
    lights: &[Light],
    s: &[f64],
    w: &[f64],
    n: usize,
    l: usize,
) -> Vec<(f64, f64)> {
    let b = products.bands(s, n, l);
    lights
        .par_iter()
        .map(|light| {
            // M = TW · W (3 × N): straight from band values to XYZ under this light.
            let m: Vec<f64> = (0..3)
                .flat_map(|c| {
                    let tw = &light.tw.w[c * l..(c + 1) * l];
                    (0..n).map(move |j| (0..l).map(|k| tw[k] * w[k * n + j]).sum::<f64>())
                })
                .collect();
            let (mut sum, mut max) = (0.0, 0.0f64);
            for (i, truth) in light.lab.iter().enumerate() {
                let bi = &b[i * n..(i + 1) * n];
                let xyz = [0, 1, 2].map(|c| {
                    m[c * n..(c + 1) * n]
                        .iter()
                        .zip(bi)
                        .map(|(a, x)| a * x)
                        .sum::<f64>()
                });
                let de = delta_e_ciede2000(*truth, xyz_to_lab(xyz, light.tw.white));
                sum += de;
                max = max.max(de);
            }
            (sum / light.lab.len().max(1) as f64, max)
        })
        .collect()
}

fn logistic(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

fn logit(p: f64) -> f64 {
    let p = p.clamp(1e-9, 1.0 - 1e-9);
    (p / (1.0 - p)).ln()
}

/// A solved point: S (N × L), W (L × N) and (mean, max) ΔE00 per light.
type Solved = (Vec<f64>, Vec<f64>, Vec<(f64, f64)>);

/// The search problem: 2N unbounded variables → N centres and N FWHMs.
#[derive(Clone, Copy)]
struct Problem<'a> {
    n: usize,
    grid: SpectralGrid,
    centres: (f64, f64),
    fwhm: (f64, f64),
    ridge: f64,
    products: &'a Products,
    lights: &'a [Light],
}

impl Problem<'_> {
    fn shape(&self, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let (c0, c1) = self.centres;
        let (w0, w1) = self.fwhm;
        let c = x[..self.n]
            .iter()
            .map(|&v| c0 + (c1 - c0) * logistic(v))
            .collect();
        let w = x[self.n..]
            .iter()
            .map(|&v| w0 + (w1 - w0) * logistic(v))
            .collect();
        (c, w)
    }

    fn unshape(&self, centres: &[f64], fwhms: &[f64]) -> Vec<f64> {
        let (c0, c1) = self.centres;
        let (w0, w1) = self.fwhm;
        centres
            .iter()
            .map(|c| logit((c - c0) / (c1 - c0)))
            .chain(fwhms.iter().map(|w| logit((w - w0) / (w1 - w0))))
            .collect()
    }

    /// S (N × L, each row summing to 1), or None if a band has no weight on the grid.
    fn sensitivity(&self, centres: &[f64], fwhms: &[f64]) -> Option<Vec<f64>> {
        let mut s = Vec::with_capacity(self.n * self.grid.len());
        for (&c, &w) in centres.iter().zip(fwhms) {
            let row = gaussian_row(&self.grid, c, w);
            let sum: f64 = row.iter().sum();
            if !(sum.is_finite() && sum > 1e-12) {
                return None;
            }
            s.extend(row.iter().map(|v| v / sum));
        }
        Some(s)
    }

    /// (S, W, per-light errors) of a point, or None if it is degenerate.
    fn solve(&self, centres: &[f64], fwhms: &[f64]) -> Option<Solved> {
        let l = self.grid.len();
        let s = self.sensitivity(centres, fwhms)?;
        let b = self.products.bands(&s, self.n, l);
        let w = reconstruction(self.products, &b, self.n, l, self.ridge)?;
        let e = errors(self.products, self.lights, &s, &w, self.n, l);
        Some((s, w, e))
    }
}

/// Mean over the lights of the per-light mean ΔE00.
fn mean_of(e: &[(f64, f64)]) -> f64 {
    e.iter().map(|x| x.0).sum::<f64>() / e.len().max(1) as f64
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        let (c, w) = self.shape(x);
        // A degenerate point (a band with no weight, a singular system) is simply bad.
        Ok(self.solve(&c, &w).map_or(1e6, |(_, _, e)| mean_of(&e)))
    }
}

/// What one optimisation gives.
pub struct OptimisedBands {
    pub centres: Vec<f64>,
    pub fwhms: Vec<f64>,
    pub sensitivity: Sensitivity,
    pub reconstruction: LinearMap,
    /// Per illuminant: (name, training mean, training max, held-out mean, held-out max,
    /// starting-bands training mean).
    pub per_light: Vec<(String, f64, f64, f64, f64, f64)>,
    pub training_mean: f64,
    pub held_out_mean: f64,
    pub start_mean: f64,
    pub training_samples: usize,
    pub held_out_samples: usize,
}

fn load_sets(names: &[String], grid: SpectralGrid, exclude: bool) -> Result<SampleSet, String> {
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let set = training_set(&refs, grid)?;
    if exclude {
        Ok(without_colorchecker(&set, grid)?.0)
    } else {
        Ok(set)
    }
}

impl OptimiseBands {
    fn check_params(&self) -> Result<(), String> {
        if !(2..=MAX_BANDS).contains(&self.bands) {
            return Err(format!(
                "bands must be in 2..={MAX_BANDS}, got {}",
                self.bands
            ));
        }
        if self.training.is_empty() {
            return Err("training names no reflectance set".into());
        }
        if self.illuminants.is_empty() {
            return Err("illuminants is empty".into());
        }
        for i in &self.illuminants {
            IlluminantSpec::parse(i).map_err(|e| format!("illuminant `{i}`: {e}"))?;
        }
        if self.pairs > MAX_PRODUCTS || self.triples > MAX_PRODUCTS {
            return Err(format!("pairs and triples must be ≤ {MAX_PRODUCTS}"));
        }
        let ok_box = |(a, b): (f64, f64)| a.is_finite() && b.is_finite() && a < b;
        if !ok_box(self.centres_nm) || !ok_box(self.fwhm_nm) || self.fwhm_nm.0 <= 0.0 {
            return Err(format!(
                "centres_nm {:?} and fwhm_nm {:?} must be (low, high) with low < high (FWHM > 0)",
                self.centres_nm, self.fwhm_nm
            ));
        }
        if !(self.ridge >= 0.0 && self.ridge.is_finite()) {
            return Err(format!("ridge must be ≥ 0, got {}", self.ridge));
        }
        Ok(())
    }

    /// Run the optimisation on `grid` (`cancelled` is polled between restarts).
    pub fn optimise(
        &self,
        grid: SpectralGrid,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<OptimisedBands, NodeError> {
        self.check_params().map_err(NodeError::invalid)?;
        let n = self.bands;
        let train_set = load_sets(&self.training, grid, self.exclude_colorchecker)
            .map_err(NodeError::invalid)?;
        if train_set.len() < n {
            return Err(NodeError::invalid(format!(
                "{} training spectra for {n} bands: too few",
                train_set.len()
            )));
        }
        let train = Products::new(&train_set, self.pairs, self.triples);
        let train_lights = lights(&self.illuminants, &grid, &train).map_err(NodeError::invalid)?;
        let problem = Problem {
            n,
            grid,
            centres: self.centres_nm,
            fwhm: self.fwhm_nm,
            ridge: self.ridge,
            products: &train,
            lights: &train_lights,
        };
        // Start: equally spaced bands, FWHM = spacing (the `gaussian:` cameras' rule).
        let (c0, c1) = self.centres_nm;
        let spacing = (c1 - c0) / n as f64;
        let start_c: Vec<f64> = (0..n).map(|i| c0 + spacing * (i as f64 + 0.5)).collect();
        // Inside the FWHM box (max/min rather than clamp: no panic on a narrow box).
        let start_w = vec![
            spacing
                .min(self.fwhm_nm.1 * 0.99)
                .max(self.fwhm_nm.0 * 1.01);
            n
        ];
        let start_mean = problem
            .solve(&start_c, &start_w)
            .map(|(_, _, e)| mean_of(&e))
            .ok_or_else(|| NodeError::invalid("the starting bands are degenerate"))?;
        let mut best = problem.unshape(&start_c, &start_w);
        let mut step = 0.6;
        for _ in 0..=self.restarts {
            if cancelled() {
                return Err(NodeError::Cancelled);
            }
            let mut simplex = vec![best.clone()];
            for k in 0..2 * n {
                let mut v = best.clone();
                v[k] += step;
                simplex.push(v);
            }
            let solver = NelderMead::new(simplex)
                .with_sd_tolerance(1e-7)
                .map_err(|e| NodeError::invalid(format!("Nelder–Mead: {e}")))?;
            let res = Executor::new(problem, solver)
                .configure(|s| s.max_iters(self.max_iters))
                .run()
                .map_err(|e| NodeError::invalid(format!("Nelder–Mead: {e}")))?;
            if let Some(p) = res.state().get_best_param() {
                best = p.clone();
            }
            step *= 0.5;
        }
        let (centres, fwhms) = problem.shape(&best);
        // Report the bands in wavelength order (the optimiser may swap two).
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| centres[a].total_cmp(&centres[b]));
        let centres: Vec<f64> = order.iter().map(|&i| centres[i]).collect();
        let fwhms: Vec<f64> = order.iter().map(|&i| fwhms[i]).collect();
        let (s, w, train_e) = problem
            .solve(&centres, &fwhms)
            .ok_or_else(|| NodeError::invalid("the optimised bands are degenerate"))?;
        let start_e = problem
            .solve(&start_c, &start_w)
            .map(|(_, _, e)| e)
            .unwrap_or_default();

        let held_set = load_sets(&self.held_out, grid, self.exclude_colorchecker)
            .map_err(NodeError::invalid)?;
        let held = Products::new(&held_set, self.pairs, self.triples);
        let held_lights = lights(&self.illuminants, &grid, &held).map_err(NodeError::invalid)?;
        let held_e = if !held.terms.is_empty() {
            errors(&held, &held_lights, &s, &w, n, grid.len())
        } else {
            vec![(f64::NAN, f64::NAN); self.illuminants.len()]
        };
        let training_mean = mean_of(&train_e);
        let fmt = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:.1}"))
                .collect::<Vec<_>>()
                .join(",")
        };
        let name = format!(
            "optimised:{n} centres_nm=[{}] fwhm_nm=[{}] training={} illuminants={} \
             training_mean_de00={training_mean:.4}",
            fmt(&centres),
            fmt(&fwhms),
            self.training.join("+"),
            self.illuminants.join("+"),
        );
        let sensitivity =
            gaussian_bands(&name, &grid, &centres, &fwhms).map_err(NodeError::invalid)?;
        debug_assert!(sensitivity
            .data
            .iter()
            .zip(&s)
            .all(|(a, b)| (a - b).abs() < 1e-12));
        let reconstruction = LinearMap {
            input: sensitivity.output.clone(),
            output: ChannelLayout::Spectral(grid),
            data: w,
        };
        let per_light = self
            .illuminants
            .iter()
            .enumerate()
            .map(|(i, name)| {
                (
                    name.clone(),
                    train_e[i].0,
                    train_e[i].1,
                    held_e[i].0,
                    held_e[i].1,
                    start_e.get(i).map_or(f64::NAN, |e| e.0),
                )
            })
            .collect();
        Ok(OptimisedBands {
            centres,
            fwhms,
            sensitivity,
            reconstruction,
            per_light,
            training_mean,
            held_out_mean: mean_of(&held_e),
            start_mean,
            training_samples: train.len(),
            held_out_samples: held.len(),
        })
    }
}

impl OptimisedBands {
    /// The `report` table: `what, illuminant, value`.
    pub fn table(&self) -> Table {
        let mut rows = Vec::new();
        let row = |what: String, ill: &str, v: f64| {
            vec![Cell::Text(what), Cell::Text(ill.into()), Cell::Num(v)]
        };
        for (i, (c, w)) in self.centres.iter().zip(&self.fwhms).enumerate() {
            rows.push(row(format!("band {} centre nm", i + 1), "", *c));
            rows.push(row(format!("band {} fwhm nm", i + 1), "", *w));
        }
        for (name, tm, tx, hm, hx, sm) in &self.per_light {
            rows.push(row("training mean de00".into(), name, *tm));
            rows.push(row("training max de00".into(), name, *tx));
            rows.push(row("held-out mean de00".into(), name, *hm));
            rows.push(row("held-out max de00".into(), name, *hx));
            rows.push(row("start training mean de00".into(), name, *sm));
        }
        rows.push(row("training mean de00".into(), "all", self.training_mean));
        rows.push(row("held-out mean de00".into(), "all", self.held_out_mean));
        rows.push(row(
            "start training mean de00".into(),
            "all",
            self.start_mean,
        ));
        rows.push(row(
            "training samples".into(),
            "",
            self.training_samples as f64,
        ));
        rows.push(row(
            "held-out samples".into(),
            "",
            self.held_out_samples as f64,
        ));
        Table {
            columns: vec!["what".into(), "illuminant".into(), "value".into()],
            rows,
        }
    }
}

/// The centres and FWHMs back from the `report` table written as CSV by `write_table`
/// (`what,illuminant,value`), for the band-shape plot.
pub fn bands_from_report_csv(text: &str) -> Result<(Vec<f64>, Vec<f64>), String> {
    let (mut centres, mut fwhms) = (Vec::new(), Vec::new());
    for (i, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let [what, _, value] = f[..] else {
            return Err(format!("line {}: {} fields, expected 3", i + 1, f.len()));
        };
        let what = what.trim_matches('"');
        let v = || {
            value
                .trim()
                .parse::<f64>()
                .map_err(|_| format!("line {}: `{value}` is not a number", i + 1))
        };
        if what.ends_with(" centre nm") {
            centres.push(v()?);
        } else if what.ends_with(" fwhm nm") {
            fwhms.push(v()?);
        }
    }
    if centres.is_empty() || centres.len() != fwhms.len() {
        return Err(format!(
            "{} centres and {} FWHMs",
            centres.len(),
            fwhms.len()
        ));
    }
    Ok((centres, fwhms))
}

/// A plot of band sets (label, centres, FWHMs): one panel per set, each band's normalised
/// sensitivity against wavelength on the default grid (RGB8, 1100 × 300 per set).
pub fn band_shapes_png(sets: &[(String, Vec<f64>, Vec<f64>)]) -> Result<Vec<u8>, String> {
    use plotters::prelude::*;
    specgraph_formats::font::register_font()?;
    let grid = SpectralGrid::DEFAULT;
    let (w, h) = (1100u32, 300 * sets.len().max(1) as u32);
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let e = |x: &dyn std::fmt::Display| x.to_string();
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let panels = root.split_evenly((sets.len().max(1), 1));
        for (panel, (label, centres, fwhms)) in panels.iter().zip(sets) {
            let s = gaussian_bands(label, &grid, centres, fwhms)?;
            let top = s.data.iter().copied().fold(0.0f64, f64::max) * 1.1;
            let mut chart = ChartBuilder::on(panel)
                .caption(label, ("sans-serif", 18))
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(56)
                .build_cartesian_2d(grid.start..grid.end, 0.0..top.max(1e-6))
                .map_err(|x| e(&x))?;
            chart
                .configure_mesh()
                .x_desc("wavelength (nm)")
                .y_desc("weight (band sums to 1)")
                .label_style(("sans-serif", 13))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(|x| e(&x))?;
            let wl = grid.wavelengths();
            for (b, c) in centres.iter().enumerate() {
                // The band's colour: a rough hue of its centre, violet → red.
                let t = ((c - 400.0) / 300.0).clamp(0.0, 1.0);
                let col = HSLColor(0.75 * (1.0 - t), 0.85, 0.42);
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        wl.iter()
                            .zip(s.row(b))
                            .map(|(x, y)| (*x, *y))
                            .collect::<Vec<_>>(),
                        col.stroke_width(2),
                    )))
                    .map_err(|x| e(&x))?;
            }
        }
        root.present().map_err(|x| e(&x))?;
    }
    specgraph_formats::png::rgb8_png(w as usize, h as usize, &buf).map_err(|e| e.to_string())
}

impl Node for OptimiseBands {
    const TYPE: &'static str = "optimise_bands";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        Vec::new()
    }
    fn outputs() -> Vec<PortSpec> {
        vec![
            PortSpec::output(
                "sensitivity",
                PortType::Sensitivity,
                "the N optimised bands (N×L)",
            ),
            PortSpec::output(
                "reconstruction",
                PortType::LinearMap,
                "W_v: bands → spectra (L×N)",
            ),
            PortSpec::output(
                "report",
                PortType::Table,
                "bands and training / held-out ΔE00",
            ),
        ]
    }
    fn check(&self) -> Result<(), String> {
        self.check_params()
    }
    fn evaluate(&self, ctx: &EvalContext, _inputs: &Inputs) -> Result<Outputs, NodeError> {
        let o = self.optimise(ctx.grid, &|| ctx.cancelled())?;
        let table = o.table();
        Ok(
            Outputs::one("sensitivity", Value::Sensitivity(o.sensitivity))
                .with("reconstruction", Value::LinearMap(o.reconstruction))
                .with("report", Value::Table(table)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small(bands: usize) -> OptimiseBands {
        OptimiseBands {
            bands,
            pairs: 60,
            triples: 60,
            max_iters: 150,
            restarts: 0,
            illuminants: vec!["D65".into(), "A".into(), "FL11".into()],
            ..Default::default()
        }
    }

    #[test]
    fn products_are_the_products_of_their_terms() {
        // Brute force: every product sample is Π r_k at every wavelength, and its band values
        // are Π (S r_k) per band.
        let grid = SpectralGrid::DEFAULT;
        let set = load_sets(&["cri_tcs".into()], grid, false).unwrap();
        let p = Products::new(&set, 5, 5);
        assert_eq!(p.len(), set.len() + 10);
        let l = grid.len();
        let last = &p.terms[p.len() - 1];
        assert_eq!(last.len(), 3);
        for k in [0, 40, 80] {
            let want: f64 = last.iter().map(|&i| set.row(i)[k]).product();
            assert_eq!(p.truth[(p.len() - 1) * l + k], want);
        }
        let s = gaussian_bands("t", &grid, &[450.0, 600.0], &[40.0, 60.0]).unwrap();
        let b = p.bands(&s.data, 2, l);
        let proj = |i: usize, band: usize| -> f64 {
            s.row(band).iter().zip(set.row(i)).map(|(a, x)| a * x).sum()
        };
        for band in 0..2 {
            let want: f64 = last.iter().map(|&i| proj(i, band)).product();
            assert!((b[(p.len() - 1) * 2 + band] - want).abs() < 1e-15);
        }
    }

    #[test]
    fn with_identity_bands_the_reconstruction_is_exact() {
        // Analytic: with L one-sample bands (S = I) the products of band values are the
        // products of spectra, so B = R and W (the projection onto R's row space, up to the
        // tiny ridge) gives every training product back: ΔE00 = 0 to rounding.
        let grid = SpectralGrid::DEFAULT;
        let set = load_sets(&["cri_tcs".into()], grid, false).unwrap();
        let p = Products::new(&set, 20, 20);
        let l = grid.len();
        let s: Vec<f64> = (0..l * l)
            .map(|k| if k / l == k % l { 1.0 } else { 0.0 })
            .collect();
        let b = p.bands(&s, l, l);
        let w = reconstruction(&p, &b, l, l, 1e-10).unwrap();
        let lights = lights(&["FL11".into()], &grid, &p).unwrap();
        let e = errors(&p, &lights, &s, &w, l, l);
        assert!(e[0].1 < 1e-3, "{e:?}");
    }

    #[test]
    fn optimising_beats_the_start_is_deterministic_and_reports_held_out() {
        let node = small(4);
        let a = node.optimise(SpectralGrid::DEFAULT, &|| false).unwrap();
        assert!(
            a.training_mean < a.start_mean,
            "optimised {} vs start {}",
            a.training_mean,
            a.start_mean
        );
        assert!(a.held_out_mean.is_finite() && a.held_out_samples > 100);
        // Non-negative bands, each summing to 1, centres inside the box, in order.
        for b in 0..4 {
            let row = a.sensitivity.row(b);
            assert!(row.iter().all(|v| *v >= 0.0));
            assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
        assert!(a.centres.windows(2).all(|w| w[0] <= w[1]));
        assert!(a.centres.iter().all(|c| (400.0..=700.0).contains(c)));
        let b = node.optimise(SpectralGrid::DEFAULT, &|| false).unwrap();
        assert_eq!(a.sensitivity.data, b.sensitivity.data);
        assert_eq!(a.reconstruction.data, b.reconstruction.data);
        // The name carries the bands and the training error (it goes into EXR headers).
        let ChannelLayout::Bands(set) = &a.sensitivity.output else {
            panic!("not bands")
        };
        assert!(
            set.name.starts_with("optimised:4 centres_nm=["),
            "{}",
            set.name
        );
        assert!(set.name.contains("training_mean_de00="), "{}", set.name);
    }

    #[test]
    fn bad_params_are_errors() {
        let mut n = small(1);
        assert!(n.check().unwrap_err().contains("bands must be in 2..=16"));
        n.bands = 4;
        n.illuminants = vec!["FL99".into()];
        assert!(n.check().unwrap_err().contains("FL99"));
        n.illuminants = vec!["D65".into()];
        n.centres_nm = (700.0, 400.0);
        assert!(n.check().unwrap_err().contains("low < high"));
        n.centres_nm = (400.0, 700.0);
        n.training = vec!["nope".into()];
        let e = n
            .optimise(SpectralGrid::DEFAULT, &|| false)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("nope"), "{e}");
    }
}
