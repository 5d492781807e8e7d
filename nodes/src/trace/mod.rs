//! Step A's renderer as nodes: thin adapters over `specgraph_render` (the tracer's maths, in
//! `nodes/render/`), which knows nothing of nodes or the engine's values.
//!
//! - [`nband_trace`]: the node (params, ports, checks, evaluation, sharding).
//! - [`prepare`]: the node's inputs (`env`, `materials`, the scene file) → a renderable scene.
//! - [`outputs`]: a render's buffers as the node's output images.
//! - [`firefly_report`]: what the firefly controls did, as attributes and a note.
//! - [`assemble`]: a sharded render's outputs put back together.
//! - [`denoise`]: the node `denoise`, a render's bands through Open Image Denoise
//!   (`specgraph_denoise`, in `nodes/denoise/`), still relightable.

pub mod assemble;
pub mod denoise;
pub mod firefly_report;
pub mod nband_trace;
pub mod outputs;
pub mod prepare;

pub use denoise::Denoise;
pub use nband_trace::NBandTrace;
