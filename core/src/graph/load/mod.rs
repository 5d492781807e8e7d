//! Loading a graph file: RON text → a validated [`Graph`], or a [`LoadError`] listing every
//! problem found (design.md §3.1).
//!
//! The file is parsed once into a span tree ([`ron_span`]), and every check runs on that tree so
//! each [`Diagnostic`] can point at the exact id, type, input or param it is about. Checks do not
//! stop at the first problem: as in rust-analyzer, a user fixing a graph wants the whole list.
//! Only a RON syntax error stops loading, because after one there is no tree to check.
//!
//! Order of work, and why:
//! 1. the top level and each node entry's own fields (`id`, `type`, `params`, `inputs`);
//! 2. ids (duplicates) and `--set` overrides naming unknown nodes;
//! 3. params: each node type configures itself from the exact source slice of its params (so
//!    `ron`'s error position maps straight back into the file) or, after `--set`, from the
//!    edited tree printed back to RON;
//! 4. inputs: ports, referenced nodes and output ports, port types, missing required inputs;
//! 5. cycles, over every reference that named an existing node, so a cycle is reported even
//!    when one of its edges also has a type problem;
//! 6. port types again, with each union output narrowed to the kind that reaches the input it
//!    follows ([`kinds`](super::kinds)): an image through Step B into a samples-only port.
//!
//! One file per step: [`pipeline`] runs them in that order over a [`loader::Loader`], which
//! holds the text and the diagnostics; [`fields`] (1, 2), [`params`] (3), [`inputs`] (4),
//! [`cycles`] (5), [`carried`] (6); [`text`] maps offsets to lines and columns.

mod carried;
mod cycles;
mod fields;
mod inputs;
mod loader;
mod params;
mod pipeline;
mod text;

pub use pipeline::{load_file, load_str};
