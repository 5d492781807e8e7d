//! How `optimise_bands` searches the 2N band variables (issue 28): issue 16's local search, and
//! a guarded multi-start search a user can trust for their own lights.
//!
//! - **Local** (the default, unchanged since issue 16): Nelder–Mead (Nelder & Mead 1965, through
//!   argmin) from equally spaced bands, restarted around its best vertex. It stops at a local
//!   optimum: trained for eleven lights it gave 1.08 ΔE00 under FL11 where the shipped bands,
//!   trained on other lights, gave 0.45 (issue 28).
//! - **Global**: the same Nelder–Mead polish from several starts — the shipped optimum's bands
//!   (`optimise_bands` at its defaults for this N, [`shipped_optimum`]), equally spaced bands, and
//!   `starts` seeded random band sets (splitmix64, so the same on every machine) — on a
//!   *constrained* objective: the mean ΔE00 over the lights subject to, per light, a training
//!   mean no worse than the shipped optimum's, by a quadratic penalty aimed a margin inside
//!   each bound (Nocedal & Wright, *Numerical Optimization*, 2nd ed., §17.1; smooth, which
//!   Nelder–Mead needs: on an exact ℓ1 penalty's kinks it stalled a few thousandths outside
//!   the bounds). The polished
//!   candidates are then checked exactly, and the best one that is no worse on any light wins;
//!   if none beats the shipped optimum, its bands *and* its W_v are returned as they are. So a
//!   global result is never worse on any training light than the shipped optimum, by
//!   construction, not by luck.
//!
//! Starts run in parallel (rayon) but are collected in start order and compared in that order,
//! ties to the earlier start, so the result is the same bits on any thread count.
//!
//! Why not a crate's global method: argmin (already used for Nelder–Mead) has particle swarm and
//! simulated annealing but no CMA-ES or differential evolution, and both draw from `rand`
//! generators (particle swarm seeded from entropy by default; `StdRng`'s stream is not promised
//! stable across rand versions); a multi-start of the local method we already use, seeded by a
//! fixed splitmix64, keeps the bits stable and adds no dependency.

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::bands_model::{mean_of, Problem};
use super::products::splitmix;

/// How the band variables are searched (the `search` param of `optimise_bands`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Search {
    /// Nelder–Mead from equally spaced bands (issue 16; what shipped graphs compute).
    #[default]
    Local,
    /// Nelder–Mead from the shipped optimum, equally spaced bands and `starts` seeded band
    /// sets, constrained per light to be no worse than the shipped optimum on the training set.
    Global { starts: usize, seed: u64 },
}

/// Largest number of seeded starts (each costs one local search).
pub const MAX_STARTS: usize = 256;

/// Weight of the quadratic penalty on a light's training mean above its target: 0.01 ΔE00 over
/// costs 0.1, well above the gain in mean ΔE00 such an excess could buy.
const PENALTY: f64 = 1000.0;

/// How far below each light's bound the search aims: Nelder–Mead stops within a few thousandths
/// of ΔE00 of a penalty's kink, on either side (seen on eleven lights, issue 28), so it aims
/// this much inside and the exact check of the candidates decides.
pub(crate) const MARGIN: f64 = 0.01;

/// The constrained objective: mean ΔE00 + PENALTY · Σ max(0, eᵢ − (refᵢ − MARGIN))².
#[derive(Clone, Copy)]
pub(crate) struct Guarded<'a> {
    pub(crate) problem: Problem<'a>,
    /// Per light, the shipped optimum's training mean ΔE00.
    pub(crate) reference: &'a [f64],
}

impl CostFunction for Guarded<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        let (c, w) = self.problem.shape(x);
        Ok(self.problem.solve(&c, &w).map_or(1e6, |(_, _, e)| {
            let excess: f64 = e
                .iter()
                .zip(self.reference)
                .map(|(ei, r)| (ei.0 - (r - MARGIN)).max(0.0).powi(2))
                .sum();
            mean_of(&e) + PENALTY * excess
        }))
    }
}

/// Why a search stopped early.
#[derive(Debug)]
pub(crate) enum SearchStop {
    Cancelled,
    Solver(String),
}

/// Nelder–Mead from `start` (a simplex of steps 0.6 along each axis), restarted `restarts` times
/// around its best vertex with the step halved; `cancelled` is polled before each run.
pub(crate) fn nelder_mead<C>(
    cost: C,
    start: Vec<f64>,
    max_iters: u64,
    restarts: usize,
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<f64>, SearchStop>
where
    C: CostFunction<Param = Vec<f64>, Output = f64> + Clone,
{
    let dims = start.len();
    let mut best = start;
    let mut step = 0.6;
    for _ in 0..=restarts {
        if cancelled() {
            return Err(SearchStop::Cancelled);
        }
        let mut simplex = vec![best.clone()];
        for k in 0..dims {
            let mut v = best.clone();
            v[k] += step;
            simplex.push(v);
        }
        let solver = NelderMead::new(simplex)
            .with_sd_tolerance(1e-7)
            .map_err(|e| SearchStop::Solver(format!("Nelder–Mead: {e}")))?;
        let res = Executor::new(cost.clone(), solver)
            .configure(|s| s.max_iters(max_iters))
            .run()
            .map_err(|e| SearchStop::Solver(format!("Nelder–Mead: {e}")))?;
        if let Some(p) = res.state().get_best_param() {
            best = p.clone();
        }
        step *= 0.5;
    }
    Ok(best)
}

/// The `k`-th seeded start: N centres uniform in the centre box (sorted), FWHMs uniform in
/// half to one and a half times the equal spacing, inside the FWHM box.
pub(crate) fn seeded_start(problem: &Problem, seed: u64, k: usize) -> Vec<f64> {
    let n = problem.n;
    let (c0, c1) = problem.centres;
    let (w0, w1) = problem.fwhm;
    let mut state = seed ^ (k as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
    // Uniform in [0, 1) from the top 53 bits.
    let mut uniform = || (splitmix(&mut state) >> 11) as f64 / (1u64 << 53) as f64;
    let mut centres: Vec<f64> = (0..n).map(|_| c0 + (c1 - c0) * uniform()).collect();
    centres.sort_by(f64::total_cmp);
    let spacing = (c1 - c0) / n as f64;
    let fwhms: Vec<f64> = (0..n)
        .map(|_| {
            (spacing * (0.5 + uniform()))
                .min(w1 - (w1 - w0) * 0.01)
                .max(w0 + (w1 - w0) * 0.01)
        })
        .collect();
    problem.unshape(&centres, &fwhms)
}

/// Every start of a global search polished by Nelder–Mead on the guarded objective, in start
/// order: `fixed` first (the shipped optimum's bands, equally spaced bands), then the seeded ones.
pub(crate) fn polish_starts(
    guarded: Guarded,
    fixed: Vec<Vec<f64>>,
    starts: usize,
    seed: u64,
    max_iters: u64,
    restarts: usize,
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<Vec<f64>>, SearchStop> {
    let mut all = fixed;
    all.extend((0..starts).map(|k| seeded_start(&guarded.problem, seed, k)));
    // `collect` keeps start order whatever thread polished which start.
    all.into_par_iter()
        .map(|x| nelder_mead(guarded, x, max_iters, restarts, cancelled))
        .collect()
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use specgraph_types::SpectralGrid;

    use super::super::bands_model::{errors, lights};
    use super::super::optimise::{shipped_optimum, OptimiseSpec};
    use super::super::products::Products;
    use super::super::training::training_set;
    use super::*;

    /// The must-show's eleven lights: daylight, A, fluorescent, LED, high-pressure sodium.
    const LIGHTS: [&str; 11] = [
        "D65", "A", "FL2", "FL7", "FL11", "LED-B1", "LED-B3", "LED-RGB1", "LED-V1", "HP1", "HP2",
    ];

    /// A smaller configuration of docs/accuracy.md's: N = 6 for the eleven lights, trained on
    /// the CIE 13.3 TCS and their products, two seeded starts.
    fn eleven_lights() -> OptimiseSpec {
        OptimiseSpec {
            bands: 6,
            training: vec!["cri_tcs".into()],
            held_out: vec!["cqs_vs".into()],
            exclude_colorchecker: false,
            illuminants: LIGHTS.map(String::from).to_vec(),
            pairs: 60,
            triples: 60,
            max_iters: 200,
            restarts: 0,
            search: Search::Global { starts: 2, seed: 7 },
            ..Default::default()
        }
    }

    #[test]
    fn a_global_search_is_never_worse_than_the_shipped_optimum_on_any_training_light() {
        // Independent expectation: the shipped optimum (the default search at N = 6), its own
        // S and W_v applied to the same training products under the same lights.
        let spec = eleven_lights();
        let grid = SpectralGrid::DEFAULT;
        let o = spec.optimise(grid, &|| false).unwrap();
        let shipped = shipped_optimum(6, grid, &|| false).unwrap();
        let set = training_set(&["cri_tcs"], grid, Path::new("")).unwrap();
        let train = Products::new(&set, 60, 60);
        let ls = lights(&spec.illuminants, &grid, &train).unwrap();
        let want = errors(&train, &ls, &shipped.s, &shipped.w, 6, grid.len());
        assert_eq!(o.per_light.len(), 11);
        for (i, (name, mean, ..)) in o.per_light.iter().enumerate() {
            assert!(*mean <= want[i].0, "{name}: {mean} > shipped {}", want[i].0);
            assert_eq!(o.shipped_training[i], want[i], "{name}");
        }
        if o.kept_shipped {
            assert_eq!(o.sensitivity.data, shipped.s);
            assert_eq!(o.reconstruction.data, shipped.w);
        } else {
            assert!(o.training_mean < mean_of(&want));
        }
        // The accuracy table has both band sets on both sets.
        let sets: Vec<(&str, &str)> = o
            .accuracy
            .iter()
            .map(|a| (a.set.as_str(), a.bands.as_str()))
            .collect();
        assert_eq!(
            sets,
            [
                ("training", "optimised"),
                ("held-out", "optimised"),
                ("training", "shipped"),
                ("held-out", "shipped")
            ]
        );
    }

    #[test]
    fn a_global_search_gives_the_same_bits_on_one_and_two_threads_and_on_a_repeat() {
        let spec = OptimiseSpec {
            bands: 4,
            illuminants: vec!["D65".into(), "FL11".into(), "HP1".into()],
            search: Search::Global { starts: 3, seed: 1 },
            ..eleven_lights()
        };
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| spec.optimise(SpectralGrid::DEFAULT, &|| false).unwrap())
        };
        let (one, two, again) = (run(1), run(2), run(2));
        for other in [&two, &again] {
            assert_eq!(one.sensitivity.data, other.sensitivity.data);
            assert_eq!(one.reconstruction.data, other.reconstruction.data);
            assert_eq!(one.per_light, other.per_light);
            assert_eq!(one.accuracy, other.accuracy);
        }
    }

    #[test]
    fn seeded_starts_differ_by_index_and_stay_in_their_boxes() {
        let grid = SpectralGrid::DEFAULT;
        let set = training_set(&["cri_tcs"], grid, Path::new("")).unwrap();
        let train = Products::new(&set, 0, 0);
        let ls = lights(&["D65".into()], &grid, &train).unwrap();
        let problem = Problem {
            n: 6,
            grid,
            centres: (400.0, 700.0),
            fwhm: (10.0, 160.0),
            ridge: 1e-6,
            products: &train,
            lights: &ls,
        };
        let a = seeded_start(&problem, 28, 0);
        let b = seeded_start(&problem, 28, 1);
        assert_ne!(a, b);
        assert_eq!(a, seeded_start(&problem, 28, 0));
        let (c, w) = problem.shape(&a);
        assert!(c.windows(2).all(|p| p[0] <= p[1]), "{c:?}");
        assert!(c.iter().all(|x| (400.0..=700.0).contains(x)));
        assert!(w.iter().all(|x| (10.0..=160.0).contains(x)), "{w:?}");
    }
}
