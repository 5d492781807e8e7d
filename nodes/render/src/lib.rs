//! specgraph's N-band path tracer as plain maths, one concept per file in pbrt-v4's manner.
//! It knows nothing of nodes or the engine: plain slices and its own types in, an N-band
//! image out; it reads mesh files but writes none. The node `nband_trace`
//! (`specgraph-nodes`, `trace/`) is a thin adapter over it.
//!
//! - [`bands`]: the N-band value type, monomorphised by capacity so small N is cheap.
//! - [`sampler`]: per-pixel Owen-scrambled Sobol samples (thread-count independent).
//! - [`distribution`]: piecewise-constant 1D/2D distributions; [`alias`]: their O(1) alias sampler.
//! - [`scene`]: the RON scene description; [`shapes`], [`mesh`], [`mesh_io`]: geometry.
//! - [`standard_scene`]: the standard scene and the synthetic sky and paint that light it.
//! - [`environment`]: the equirectangular N-band environment and its importance sampling.
//! - [`bsdf`]: diffuse, glossy paint, metal and the seed paper's model.
//! - [`accel`]: obvhs BVH traversal, [`bvh_build`]: its build; [`camera`]: pinhole.
//! - [`prepare`]: scene + environment + reflectances → a renderable scene.
//! - [`settings`]: what one render does, and its limits; [`integrator`]: the path tracer;
//!   [`progress`]: its progress bar; [`shards`]: a render split by tile rows and put back together.
//! - [`firefly`]: the biased firefly controls (indirect clamp, path regularisation), off by
//!   default, and their tallies.
//! - [`error`]: the crate's error type.

pub mod accel;
pub mod alias;
pub mod bands;
pub mod bsdf;
pub mod bvh_build;
pub mod camera;
pub mod distribution;
pub mod environment;
pub mod error;
pub mod firefly;
pub mod integrator;
pub mod mesh;
pub mod mesh_io;
pub mod prepare;
pub mod progress;
pub mod sampler;
pub mod scene;
pub mod settings;
pub mod shapes;
pub mod shards;
pub mod standard_scene;

pub use error::RenderError;
