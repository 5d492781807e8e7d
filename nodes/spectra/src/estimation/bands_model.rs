//! The band optimiser's model: Gaussian bands parametrised by 2N unbounded variables, the ridge
//! least-squares reconstruction W_v of the training products, and the ΔE00 relighting objective
//! that Nelder–Mead (argmin) minimises.

use std::path::Path;

use argmin::core::CostFunction;
use nalgebra::DMatrix;
use rayon::prelude::*;
use specgraph_types::SpectralGrid;

use super::camera::gaussian_row;
use super::products::Products;
use crate::colour::difference::delta_e_ciede2000;
use crate::colour::lab::xyz_to_lab;
use crate::colour::observer::Observer;
use crate::colour::xyz::TristimulusWeights;
use crate::spectral::illuminants::IlluminantSpec;

/// One light of the objective: its tristimulus weights and the true CIELAB of every sample.
pub(crate) struct Light {
    pub(crate) tw: TristimulusWeights,
    pub(crate) lab: Vec<[f64; 3]>,
}

pub(crate) fn lights(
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
pub(crate) fn reconstruction(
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

/// ΔE00 of each sample under `light`, reconstructed from its band values `b` (row-major
/// samples × N) through `w` (L × N), in sample order: `f(i, ΔE00)`. The one kernel of the
/// optimiser's objective (`errors`) and of the accuracy table (`accuracy::errors_by_case`).
pub(crate) fn each_delta_e(
    light: &Light,
    b: &[f64],
    w: &[f64],
    n: usize,
    l: usize,
    mut f: impl FnMut(usize, f64),
) {
    // M = TW · W (3 × N): straight from band values to XYZ under this light.
    let m: Vec<f64> = (0..3)
        .flat_map(|c| {
            let tw = &light.tw.w[c * l..(c + 1) * l];
            (0..n).map(move |j| (0..l).map(|k| tw[k] * w[k * n + j]).sum::<f64>())
        })
        .collect();
    for (i, truth) in light.lab.iter().enumerate() {
        let bi = &b[i * n..(i + 1) * n];
        let xyz = [0, 1, 2].map(|c| {
            m[c * n..(c + 1) * n]
                .iter()
                .zip(bi)
                .map(|(a, x)| a * x)
                .sum::<f64>()
        });
        f(
            i,
            delta_e_ciede2000(*truth, xyz_to_lab(xyz, light.tw.white)),
        );
    }
}

/// Mean and max ΔE00 per light of reconstructing `products` with bands `s` and `w`.
pub(crate) fn errors(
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
            let (mut sum, mut max) = (0.0, 0.0f64);
            each_delta_e(light, &b, w, n, l, |_, de| {
                sum += de;
                max = max.max(de);
            });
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
pub(crate) type Solved = (Vec<f64>, Vec<f64>, Vec<(f64, f64)>);

/// The search problem: 2N unbounded variables → N centres and N FWHMs.
#[derive(Clone, Copy)]
pub(crate) struct Problem<'a> {
    pub(crate) n: usize,
    pub(crate) grid: SpectralGrid,
    pub(crate) centres: (f64, f64),
    pub(crate) fwhm: (f64, f64),
    pub(crate) ridge: f64,
    pub(crate) products: &'a Products,
    pub(crate) lights: &'a [Light],
}

impl Problem<'_> {
    pub(crate) fn shape(&self, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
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

    pub(crate) fn unshape(&self, centres: &[f64], fwhms: &[f64]) -> Vec<f64> {
        let (c0, c1) = self.centres;
        let (w0, w1) = self.fwhm;
        centres
            .iter()
            .map(|c| logit((c - c0) / (c1 - c0)))
            .chain(fwhms.iter().map(|w| logit((w - w0) / (w1 - w0))))
            .collect()
    }

    /// S (N × L, each row summing to 1), or None if a band has no weight on the grid.
    pub(crate) fn sensitivity(&self, centres: &[f64], fwhms: &[f64]) -> Option<Vec<f64>> {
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
    pub(crate) fn solve(&self, centres: &[f64], fwhms: &[f64]) -> Option<Solved> {
        let l = self.grid.len();
        let s = self.sensitivity(centres, fwhms)?;
        let b = self.products.bands(&s, self.n, l);
        let w = reconstruction(self.products, &b, self.n, l, self.ridge)?;
        let e = errors(self.products, self.lights, &s, &w, self.n, l);
        Some((s, w, e))
    }
}

/// Mean over the lights of the per-light mean ΔE00.
pub(crate) fn mean_of(e: &[(f64, f64)]) -> f64 {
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
