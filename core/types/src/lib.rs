//! specgraph-types: the vocabulary the engine and the maths crates share — the wavelength
//! grid of a run, the values that flow on a graph's edges, how a path a graph names becomes a
//! file, the one atomic write, and "did you mean". See ARCHITECTURE.md.
//!
//! **Architecture Invariant:** this crate depends on no other specgraph crate and knows no
//! node, no cache and no colour science; the maths crates under `nodes/` depend on it and
//! never on `specgraph-core`, so they can never name `Node`.

pub mod atomic;
pub mod excerpt;
pub mod files;
pub mod grid;
pub mod raw;
pub mod suggest;
pub mod value;

pub use grid::SpectralGrid;
pub use value::*;
