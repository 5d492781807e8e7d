//! The band optimiser (issue 16) behind the `optimise_bands` node: N Gaussian bands and their
//! reconstruction W_v chosen by Nelder–Mead (argmin) to minimise the mean ΔE00 of relighting
//! training reflectances and their products (the model: [`super::bands_model`]).

use std::path::{Path, PathBuf};

use specgraph_types::{
    Cell, ChannelLayout, LinearMap, SampleSet, Sensitivity, SpectralGrid, Table,
};

use super::accuracy::{accuracy_table, errors_by_case, Accuracy};
use super::bands_model::{errors, lights, mean_of, Light, Problem};
use super::camera::gaussian_bands;
use super::global_search::{nelder_mead, polish_starts, Guarded, Search, SearchStop, MAX_STARTS};
use super::products::Products;
use super::training::{training_set, without_colorchecker, ReflectanceSource};
use crate::spectral::illuminants::IlluminantSpec;

/// What the optimiser is asked (the `optimise_bands` node's params; see its module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct OptimiseSpec {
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
    /// Local (issue 16, the default) or the guarded multi-start global search (issue 28).
    pub search: Search,
    /// The folder `csv:` entries of `training` and `held_out` are relative to (the graph's).
    pub base_dir: PathBuf,
}

impl Default for OptimiseSpec {
    /// The `optimise_bands` node's defaults.
    fn default() -> Self {
        OptimiseSpec {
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
            search: Search::Local,
            base_dir: PathBuf::new(),
        }
    }
}

/// Why an optimisation stopped: bad params or data, or `cancelled` said so.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum OptimiseError {
    #[error("{0}")]
    Invalid(String),
    #[error("cancelled")]
    Cancelled,
}

fn invalid(message: impl std::fmt::Display) -> OptimiseError {
    OptimiseError::Invalid(message.to_string())
}

/// Largest N: the tracer's fast paths go to 16 bands, and 2N is already a large simplex.
pub const MAX_BANDS: usize = 16;
/// Largest number of products of each order (the cost is linear in it).
pub const MAX_PRODUCTS: usize = 100_000;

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
    /// ΔE00 per light, singles and products apart, on the training and held-out sets, of the
    /// result and (global search) of the shipped optimum.
    pub accuracy: Vec<Accuracy>,
    /// The global search found nothing better than the shipped optimum on every training
    /// light, and returned it.
    pub kept_shipped: bool,
    /// Global search: the shipped optimum's (mean, max) training ΔE00 per light, the bounds the
    /// result is held to; empty for the local search.
    pub shipped_training: Vec<(f64, f64)>,
}

fn load_sets(
    names: &[String],
    grid: SpectralGrid,
    exclude: bool,
    base_dir: &Path,
) -> Result<SampleSet, String> {
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let set = training_set(&refs, grid, base_dir)?;
    if exclude {
        Ok(without_colorchecker(&set, grid)?.0)
    } else {
        Ok(set)
    }
}

impl OptimiseSpec {
    /// The params' own checks (no data loaded).
    pub fn check(&self) -> Result<(), String> {
        if !(2..=MAX_BANDS).contains(&self.bands) {
            return Err(format!(
                "bands must be in 2..={MAX_BANDS}, got {}",
                self.bands
            ));
        }
        if self.training.is_empty() {
            return Err("training names no reflectance set".into());
        }
        for (list, entries) in [("training", &self.training), ("held_out", &self.held_out)] {
            for e in entries {
                ReflectanceSource::parse(e).map_err(|m| format!("{list} `{e}`: {m}"))?;
            }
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
        if let Search::Global { starts, .. } = self.search {
            if starts > MAX_STARTS {
                return Err(format!(
                    "search: Global starts must be ≤ {MAX_STARTS}, got {starts}"
                ));
            }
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
        cancelled: &(dyn Fn() -> bool + Sync),
    ) -> Result<OptimisedBands, OptimiseError> {
        self.check().map_err(invalid)?;
        let n = self.bands;
        let l = grid.len();
        let train_set = load_sets(
            &self.training,
            grid,
            self.exclude_colorchecker,
            &self.base_dir,
        )
        .map_err(invalid)?;
        if train_set.len() < n {
            return Err(invalid(format!(
                "{} training spectra for {n} bands: too few",
                train_set.len()
            )));
        }
        let train = Products::new(&train_set, self.pairs, self.triples);
        let train_lights = lights(&self.illuminants, &grid, &train).map_err(invalid)?;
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
        let start_e = problem
            .solve(&start_c, &start_w)
            .map(|(_, _, e)| e)
            .ok_or_else(|| invalid("the starting bands are degenerate"))?;
        let start_mean = mean_of(&start_e);
        let start_x = problem.unshape(&start_c, &start_w);
        let (chosen, shipped) = match self.search {
            Search::Local => {
                let best = nelder_mead(problem, start_x, self.max_iters, self.restarts, cancelled)
                    .map_err(stopped)?;
                let chosen = solved(&problem, &best)
                    .ok_or_else(|| invalid("the optimised bands are degenerate"))?;
                (chosen, None)
            }
            Search::Global { starts, seed } => {
                let shipped = shipped_optimum(n, grid, cancelled)?;
                let shipped_e = errors(&train, &train_lights, &shipped.s, &shipped.w, n, l);
                let reference: Vec<f64> = shipped_e.iter().map(|e| e.0).collect();
                let reference_e = shipped_e.clone();
                let guarded = Guarded {
                    problem,
                    reference: &reference,
                };
                let fixed = vec![problem.unshape(&shipped.centres, &shipped.fwhms), start_x];
                let candidates = polish_starts(
                    guarded,
                    fixed,
                    starts,
                    seed,
                    self.max_iters,
                    self.restarts,
                    cancelled,
                )
                .map_err(stopped)?;
                // Exactly, in start order: the best candidate no worse on any light than the
                // shipped optimum, else the shipped optimum itself (bands and W_v).
                let best = best_no_worse(
                    candidates.iter().filter_map(|x| solved(&problem, x)),
                    &reference,
                    mean_of(&shipped_e),
                );
                let chosen = best.unwrap_or_else(|| Chosen {
                    centres: shipped.centres.clone(),
                    fwhms: shipped.fwhms.clone(),
                    s: shipped.s.clone(),
                    w: shipped.w.clone(),
                    train_e: shipped_e,
                    kept_shipped: true,
                });
                (chosen, Some((shipped, reference_e)))
            }
        };
        let Chosen {
            centres,
            fwhms,
            s,
            w,
            train_e,
            kept_shipped,
        } = chosen;

        let held_set = load_sets(
            &self.held_out,
            grid,
            self.exclude_colorchecker,
            &self.base_dir,
        )
        .map_err(invalid)?;
        let held = Products::new(&held_set, self.pairs, self.triples);
        let held_lights = lights(&self.illuminants, &grid, &held).map_err(invalid)?;
        let held_e = if !held.terms.is_empty() {
            errors(&held, &held_lights, &s, &w, n, l)
        } else {
            vec![(f64::NAN, f64::NAN); self.illuminants.len()]
        };
        let by_case = |set: &str, bands: &str, p: &Products, ls: &[Light], s: &[f64], w: &[f64]| {
            let e = errors_by_case(p, ls, s, w, n, l);
            Accuracy {
                set: set.into(),
                bands: bands.into(),
                per_light: self.illuminants.iter().cloned().zip(e).collect(),
            }
        };
        let mut accuracy = vec![by_case(
            "training",
            "optimised",
            &train,
            &train_lights,
            &s,
            &w,
        )];
        if !held.terms.is_empty() {
            accuracy.push(by_case(
                "held-out",
                "optimised",
                &held,
                &held_lights,
                &s,
                &w,
            ));
        }
        if let Some((sh, _)) = &shipped {
            accuracy.push(by_case(
                "training",
                "shipped",
                &train,
                &train_lights,
                &sh.s,
                &sh.w,
            ));
            if !held.terms.is_empty() {
                accuracy.push(by_case(
                    "held-out",
                    "shipped",
                    &held,
                    &held_lights,
                    &sh.s,
                    &sh.w,
                ));
            }
        }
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
        let sensitivity = gaussian_bands(&name, &grid, &centres, &fwhms).map_err(invalid)?;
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
                    start_e[i].0,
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
            accuracy,
            kept_shipped,
            shipped_training: shipped.map(|(_, e)| e).unwrap_or_default(),
        })
    }
}

/// A solved band set of a search: sorted bands, S, W_v and the training errors per light.
struct Chosen {
    centres: Vec<f64>,
    fwhms: Vec<f64>,
    s: Vec<f64>,
    w: Vec<f64>,
    train_e: Vec<(f64, f64)>,
    kept_shipped: bool,
}

/// The global search's choice (issue 28): of `candidates`, in order, the one with the lowest
/// mean training error among those no worse than `reference` (the shipped optimum's per-light
/// means) on every light and better than `shipped_mean` on average; `None` keeps the shipped
/// optimum.
fn best_no_worse(
    candidates: impl Iterator<Item = Chosen>,
    reference: &[f64],
    shipped_mean: f64,
) -> Option<Chosen> {
    let mut best: Option<Chosen> = None;
    for c in candidates {
        let no_worse = c.train_e.iter().zip(reference).all(|(e, r)| e.0 <= *r);
        let to_beat = best.as_ref().map_or(shipped_mean, |b| mean_of(&b.train_e));
        if no_worse && mean_of(&c.train_e) < to_beat {
            best = Some(c);
        }
    }
    best
}

/// The bands of search point `x` in wavelength order (the optimiser may swap two), solved.
fn solved(problem: &Problem, x: &[f64]) -> Option<Chosen> {
    let (centres, fwhms) = problem.shape(x);
    let mut order: Vec<usize> = (0..problem.n).collect();
    order.sort_by(|&a, &b| centres[a].total_cmp(&centres[b]));
    let centres: Vec<f64> = order.iter().map(|&i| centres[i]).collect();
    let fwhms: Vec<f64> = order.iter().map(|&i| fwhms[i]).collect();
    let (s, w, train_e) = problem.solve(&centres, &fwhms)?;
    Some(Chosen {
        centres,
        fwhms,
        s,
        w,
        train_e,
        kept_shipped: false,
    })
}

fn stopped(stop: SearchStop) -> OptimiseError {
    match stop {
        SearchStop::Cancelled => OptimiseError::Cancelled,
        SearchStop::Solver(m) => OptimiseError::Invalid(m),
    }
}

/// The shipped optimum for N bands on `grid`: what `optimise_bands` gives at its defaults
/// (CES99 minus the ColorChecker, D50, D65, A, FL2, FL11, LED-B3, the local search).
pub struct ShippedOptimum {
    pub centres: Vec<f64>,
    pub fwhms: Vec<f64>,
    /// S (N × L) and W_v (L × N), row-major.
    pub s: Vec<f64>,
    pub w: Vec<f64>,
}

/// Computes the shipped optimum (the default search, ~2.5 s for N = 6), so it is the same on
/// any grid the user runs, never a stale copy.
pub fn shipped_optimum(
    n: usize,
    grid: SpectralGrid,
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<ShippedOptimum, OptimiseError> {
    let o = OptimiseSpec {
        bands: n,
        ..OptimiseSpec::default()
    }
    .optimise(grid, cancelled)?;
    Ok(ShippedOptimum {
        centres: o.centres,
        fwhms: o.fwhms,
        s: o.sensitivity.data,
        w: o.reconstruction.data,
    })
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

    /// The `accuracy` table ([`accuracy_table`]).
    pub fn accuracy_table(&self) -> Table {
        accuracy_table(&self.accuracy)
    }
}

#[cfg(test)]
mod tests {
    use super::super::bands_model::reconstruction;
    use super::*;

    fn small(bands: usize) -> OptimiseSpec {
        OptimiseSpec {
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
        let set = load_sets(&["cri_tcs".into()], grid, false, Path::new("")).unwrap();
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
        let set = load_sets(&["cri_tcs".into()], grid, false, Path::new("")).unwrap();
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
    fn a_users_csv_trains_exactly_as_the_same_shipped_set() {
        // Round trip (issue 28): the CIE 13.3 TCS file the crate ships, given back as a user's
        // `csv:` file relative to a folder, is the same spectra, so the optimiser finds the same
        // bands bit for bit, trained and held out on it.
        let dir = std::env::temp_dir().join(format!("specgraph-csv-train-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join("tcs.csv"),
            include_str!("../../data/reflectance_cri_tcs01_14_cie1995_360_830_5nm.csv"),
        )
        .unwrap();
        let base = OptimiseSpec {
            training: vec!["cri_tcs".into()],
            held_out: vec!["cri_tcs".into()],
            exclude_colorchecker: false,
            ..small(3)
        };
        let user = OptimiseSpec {
            training: vec!["csv:tcs.csv".into()],
            held_out: vec!["csv:tcs.csv".into()],
            base_dir: dir.clone(),
            ..base.clone()
        };
        let a = base.optimise(SpectralGrid::DEFAULT, &|| false).unwrap();
        let b = user.optimise(SpectralGrid::DEFAULT, &|| false).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(a.sensitivity.data, b.sensitivity.data);
        assert_eq!(a.reconstruction.data, b.reconstruction.data);
        assert_eq!(a.training_mean, b.training_mean);
        assert_eq!(a.held_out_mean, b.held_out_mean);
        // 14 TCS spectra, then `small`'s 60 pairs and 60 triples of them.
        assert_eq!((b.training_samples, b.held_out_samples), (134, 134));
        // A missing file is an error naming it; an unknown shipped name is caught by `check`.
        let missing = OptimiseSpec {
            training: vec!["csv:nowhere.csv".into()],
            ..user
        };
        let e = missing
            .optimise(SpectralGrid::DEFAULT, &|| false)
            .err()
            .unwrap();
        assert!(e.to_string().contains("nowhere.csv"), "{e}");
        let e = OptimiseSpec {
            held_out: vec!["ces98".into()],
            ..small(3)
        }
        .check()
        .unwrap_err();
        assert!(e.contains("held_out `ces98`") && e.contains("ces99"), "{e}");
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
    fn cancelling_stops_the_search() {
        let e = small(3).optimise(SpectralGrid::DEFAULT, &|| true).err();
        assert_eq!(e, Some(OptimiseError::Cancelled));
    }

    #[test]
    fn the_global_choice_refuses_a_candidate_better_on_average_but_worse_on_one_light() {
        // Hand-made per-light means against a shipped optimum of (0.40, 0.50, 0.60), mean 0.50:
        // `a` is better on average (0.45) but worse under the first light, as the full
        // eleven-light search's best candidates were under D65 and A; `b` is no worse anywhere
        // and better on average (0.49); `c` is better still (0.47) but worse under the last.
        let cand = |e: [f64; 3]| Chosen {
            centres: vec![e[0]],
            fwhms: Vec::new(),
            s: Vec::new(),
            w: Vec::new(),
            train_e: e.iter().map(|&m| (m, 0.0)).collect(),
            kept_shipped: false,
        };
        let reference = [0.40, 0.50, 0.60];
        let picked = best_no_worse(
            [
                cand([0.41, 0.40, 0.54]),
                cand([0.40, 0.48, 0.59]),
                cand([0.30, 0.50, 0.61]),
            ]
            .into_iter(),
            &reference,
            0.50,
        );
        assert_eq!(picked.map(|c| c.train_e[1].0), Some(0.48));
        // Nothing beats it: the shipped optimum stays.
        let none = best_no_worse([cand([0.41, 0.40, 0.54])].into_iter(), &reference, 0.50);
        assert!(none.is_none());
    }
}
