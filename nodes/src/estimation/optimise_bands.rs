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
//! - **Search** (`search`): `Local`, the default, is Nelder–Mead (argmin) from equally spaced
//!   bands of FWHM = spacing, restarted `restarts` times around the best vertex (Nelder–Mead's
//!   simplex collapses early in 12–16 dimensions; a restart is the standard remedy). It can stop
//!   at a local optimum. `Global(starts: K, seed: S)` polishes the shipped optimum's bands (this
//!   node at its defaults for this N), equally spaced bands and K seeded random band sets, each
//!   by the same Nelder–Mead, with every light's training mean held to the shipped optimum's,
//!   and returns the best that is no worse on any training light, or the shipped optimum itself
//!   (`specgraph_spectra::estimation::global_search`). Cost: (K + 2) local searches plus the
//!   shipped one, in parallel. Deterministic either way: fixed starts, fixed training products,
//!   costs summed in a fixed order, starts compared in start order — the same bits on any
//!   thread count.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `bands` | 6 | N (2..=16) |
//! | `training` | `["ces99"]` | reflectance sets the bands are trained on: shipped (`ces99`, or `builtin:ces99`) or a spectral CSV of your own (`csv:PATH`, relative to the graph) |
//! | `held_out` | `["rawtoaces_190", "cri_tcs"]` | sets the result is also reported on (not trained on), named as `training` |
//! | `exclude_colorchecker` | true | drop every training / held-out spectrum within 0.05 RMS of a ColorChecker patch |
//! | `illuminants` | `["D50", "D65", "A", "FL2", "FL11", "LED-B3"]` | the lights of the objective |
//! | `pairs`, `triples` | 300, 300 | products of two / three distinct reflectances (chosen by a fixed pseudo-random sequence) |
//! | `centres_nm` | `(400, 700)` | the box the centres stay in (start: equally spaced inside it) |
//! | `fwhm_nm` | `(10, 160)` | the box the FWHMs stay in |
//! | `ridge` | 1e-6 | λ of W_v relative to tr(B Bᵀ)/N |
//! | `max_iters` | 1000 | Nelder–Mead iterations per start |
//! | `restarts` | 1 | restarts around the best vertex (per start) |
//! | `search` | `Local` | `Local` or `Global(starts: K, seed: S)` (K ≤ 256): see Search |
//!
//! No inputs. Outputs: `sensitivity` (the N×L bands; the BandSet's name records the centres,
//! FWHMs and the training error, so an EXR rendered in these bands carries them in its header),
//! `reconstruction` (W_v, L×N), `report` (Table: per band its centre and FWHM, then the mean and
//! max ΔE00 per illuminant on the training and held-out sets, and those of the starting bands),
//! `accuracy` (Table: per set (`training`, `held-out`), band set (`optimised`; with `Global`
//! also `shipped`) and illuminant, then `all`, the mean and max ΔE00 of single reflections and
//! of products apart).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use specgraph_core::{
    EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, SpectralGrid, Value,
};
use specgraph_spectra::estimation::global_search::Search;
use specgraph_spectra::estimation::optimise::{OptimiseError, OptimiseSpec};
use specgraph_spectra::estimation::training::ReflectanceSource;
use specgraph_spectra::spectral::table::SpectralTable;

// The optimiser is `specgraph_spectra::estimation::optimise`; re-exported for its callers.
pub use specgraph_spectra::estimation::optimise::{OptimisedBands, MAX_BANDS, MAX_PRODUCTS};

pub const DOC: &str = "Optimised virtual cameras: N Gaussian bands (centres, FWHMs) and their \
ridge least-squares reconstruction W_v minimising the mean ΔE00 of relighting training \
reflectances and their products of two and three under a set of illuminants (Nelder–Mead, \
argmin; `search: Global(starts, seed)` for a guarded multi-start never worse than the shipped \
optimum on any training light). Outputs sensitivity, reconstruction, report, accuracy (singles \
and products apart).";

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
    pub search: Search,
}

impl Default for OptimiseBands {
    /// The optimiser's defaults ([`OptimiseSpec::default`]), so they are written once.
    fn default() -> Self {
        let s = OptimiseSpec::default();
        OptimiseBands {
            bands: s.bands,
            training: s.training,
            held_out: s.held_out,
            exclude_colorchecker: s.exclude_colorchecker,
            illuminants: s.illuminants,
            pairs: s.pairs,
            triples: s.triples,
            centres_nm: s.centres_nm,
            fwhm_nm: s.fwhm_nm,
            ridge: s.ridge,
            max_iters: s.max_iters,
            restarts: s.restarts,
            search: s.search,
        }
    }
}

impl OptimiseBands {
    /// The params as the optimiser takes them.
    pub fn spec(&self) -> OptimiseSpec {
        OptimiseSpec {
            bands: self.bands,
            training: self.training.clone(),
            held_out: self.held_out.clone(),
            exclude_colorchecker: self.exclude_colorchecker,
            illuminants: self.illuminants.clone(),
            pairs: self.pairs,
            triples: self.triples,
            centres_nm: self.centres_nm,
            fwhm_nm: self.fwhm_nm,
            ridge: self.ridge,
            max_iters: self.max_iters,
            restarts: self.restarts,
            search: self.search,
            base_dir: PathBuf::new(),
        }
    }

    /// The `csv:` entries of `training` and `held_out`, resolved against `base_dir`.
    fn csv_files(&self, base_dir: &Path) -> Vec<PathBuf> {
        self.training
            .iter()
            .chain(&self.held_out)
            .filter_map(|e| ReflectanceSource::parse(e).ok()?.file(base_dir))
            .collect()
    }

    /// Run the optimisation on `grid`, `csv:` sets read relative to `base_dir` (`cancelled` is
    /// polled between restarts).
    pub fn optimise(
        &self,
        grid: SpectralGrid,
        base_dir: &Path,
        cancelled: &(dyn Fn() -> bool + Sync),
    ) -> Result<OptimisedBands, NodeError> {
        let spec = OptimiseSpec {
            base_dir: base_dir.to_path_buf(),
            ..self.spec()
        };
        spec.optimise(grid, cancelled).map_err(|e| match e {
            OptimiseError::Invalid(m) => NodeError::Invalid(m),
            OptimiseError::Cancelled => NodeError::Cancelled,
        })
    }
}

impl Node for OptimiseBands {
    const TYPE: &'static str = "optimise_bands";
    const VERSION: u32 = 2;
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
            PortSpec::output(
                "accuracy",
                PortType::Table,
                "ΔE00 per set and illuminant, singles and products apart",
            ),
        ]
    }
    fn check(&self) -> Result<(), String> {
        self.spec().check()
    }
    fn files(&self, base_dir: &Path) -> Vec<PathBuf> {
        self.csv_files(base_dir)
    }
    fn check_files(&self, base_dir: &Path) -> Result<(), String> {
        for path in self.csv_files(base_dir) {
            SpectralTable::read(&path).map_err(|e| e.to_string())?;
        }
        Ok(())
    }
    fn evaluate(&self, ctx: &EvalContext, _inputs: &Inputs) -> Result<Outputs, NodeError> {
        let o = self.optimise(ctx.grid, &ctx.base_dir, &|| ctx.cancelled())?;
        let table = o.table();
        let accuracy = o.accuracy_table();
        Ok(
            Outputs::one("sensitivity", Value::Sensitivity(o.sensitivity))
                .with("reconstruction", Value::LinearMap(o.reconstruction))
                .with("report", Value::Table(table))
                .with("accuracy", Value::Table(accuracy)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_params_are_errors() {
        let mut n = OptimiseBands {
            bands: 1,
            ..Default::default()
        };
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
            .optimise(SpectralGrid::DEFAULT, Path::new(""), &|| false)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("nope"), "{e}");
    }

    #[test]
    fn the_global_search_reads_from_ron_and_its_starts_are_bounded() {
        let n: OptimiseBands =
            ron::from_str("(bands: 6, search: Global(starts: 8, seed: 28))").unwrap();
        assert_eq!(
            n.spec().search,
            Search::Global {
                starts: 8,
                seed: 28
            }
        );
        assert_eq!(OptimiseBands::default().search, Search::Local);
        let too_many = OptimiseBands {
            search: Search::Global {
                starts: 257,
                seed: 1,
            },
            ..Default::default()
        };
        let e = too_many.check().unwrap_err();
        assert!(e.contains("≤ 256") && e.contains("257"), "{e}");
    }

    #[test]
    fn the_spec_carries_every_param() {
        let n = OptimiseBands::default();
        let s = n.spec();
        assert_eq!((s.bands, s.pairs, s.restarts), (6, 300, 1));
        assert_eq!(s.training, n.training);
        assert_eq!(s.fwhm_nm, n.fwhm_nm);
    }
}
