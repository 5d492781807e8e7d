//! Tracer figures (issue 5), each beside its baseline measured in the same run:
//!
//! - **peer**: the standard scene (100k-triangle torus knot, glossy paint, synthetic sky) at
//!   equal resolution, spp and depth in specgraph (6 bands per path) and in Mitsuba 3
//!   (`llvm_ad_spectral`, `scalar_spectral`; 4 wavelengths per path), from the same OBJ and
//!   environment EXR, via `bench/mitsuba_trace.py`: samples/s of each and the ratio; the mean
//!   object radiance of a grey Lambertian knot under a grey sky in both (must agree to 1%);
//! - **cost per illuminant**: 10 illuminants, Mitsuba re-rendering each, specgraph rendering
//!   once and relighting 10 times (Step B: `wiener_estimate` with the virtual camera's Wiener
//!   matrix, `illuminant`, `display` → 8-bit sRGB);
//! - **scaling**: samples/s for N = 3, 6, 12, 81 bands and 10k, 100k, 1M triangles, as a ratio to
//!   the N = 6, 100k row; also written to `docs/trace_scaling.md`.
//!
//! `cargo run --release -p specgraph-bench -- trace` (all three), `trace-peer`, `trace-scaling`;
//! `trace-bvh-quality` ([`bvh_quality`]: render time through each BVH build preset) alone.
//! One file per part: [`peer`] (the Mitsuba comparison and the cost per illuminant),
//! [`mitsuba`] (running `mitsuba_trace.py`, reading its output), [`export`] (the mesh and
//! environments both renderers read), [`convergence`] (time to equal relMSE) over
//! [`error_metrics`] (relMSE, split references), [`adaptive`], [`scaling`]; `denoise`
//! (issue 26: noisy, clamped and denoised against a reference) over [`denoise_relight`].
//! Files (meshes, EXRs, Mitsuba's images) go to `out/bench_trace/`. If Mitsuba cannot be
//! installed the peer rows say why and the rest still runs.

mod adaptive;
mod bvh_quality;
mod common;
mod convergence;
mod denoise;
mod denoise_relight;
mod error_metrics;
mod export;
mod idle;
mod mitsuba;
mod options;
mod paired;
mod peer;
mod rays;
mod scaling;
mod stats;
mod worker;

pub use options::VALUE_FLAGS;

pub use adaptive::run_adaptive;
pub use bvh_quality::run_bvh_quality;
pub use denoise::run_denoise;
pub use peer::run_peer;
pub use scaling::run_scaling;
