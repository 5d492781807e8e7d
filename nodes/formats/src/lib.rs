//! specgraph-formats: the file formats of specgraph's images, as bytes — OpenEXR with the
//! spectral layout of Fichet et al. 2021 and the `specgraph.*` header of a relightable image
//! ([`exr`]), PNG ([`png`], with the PNG of a deferred display image), and the ΔE study's plot
//! ([`evaluation_plot`]). See README.md.
//!
//! **Architecture Invariant:** this crate depends on `specgraph-types` and never on
//! `specgraph-core` or `specgraph-nodes`; it encodes and decodes bytes and may read a file a
//! caller names, but never writes one (the sinks in `specgraph-nodes` write atomically).

pub mod evaluation_plot;
pub mod exr;
pub mod font;
pub mod png;
