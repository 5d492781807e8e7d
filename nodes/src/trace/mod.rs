//! Step A's renderer: the N-band path tracer (`nband_trace`) and its parts, one concept per
//! file in pbrt-v4's manner.
//!
//! - [`bands`]: the N-band value type, monomorphised by capacity so small N is cheap.
//! - [`sampler`]: per-pixel Owen-scrambled Sobol samples (thread-count independent).
//! - [`distribution`]: piecewise-constant 1D/2D distributions.
//! - [`scene`]: the RON scene description; [`shapes`], [`mesh`], [`mesh_io`]: geometry.
//! - [`environment`]: the equirectangular N-band environment and its importance sampling.
//! - [`bsdf`]: diffuse, glossy paint, metal and the seed paper's model.
//! - [`accel`]: obvhs BVH; [`camera`]: pinhole; [`integrator`]: the path tracer.
//! - [`prepare`]: scene + inputs → a renderable scene; [`nband_trace`]: the node.
//! - [`standard`]: the standard scene, benchmark entry points and export helpers.

pub mod accel;
pub mod bands;
pub mod bsdf;
pub mod camera;
pub mod distribution;
pub mod environment;
pub mod integrator;
pub mod mesh;
pub mod mesh_io;
pub mod nband_trace;
pub mod prepare;
pub mod sampler;
pub mod scene;
pub mod shapes;
pub mod standard;

pub use nband_trace::NBandTrace;
