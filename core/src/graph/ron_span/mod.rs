//! A small RON parser that keeps the byte span of every value, and a printer back to RON.
//!
//! The `ron` crate deserializes straight into typed structs and forgets where things were, but
//! graph diagnostics must point at the line and column of an id, an input or a param, and
//! `--set` overrides must edit a node's params *as RON* before its type sees them. So the graph
//! loader first parses the file into this tree of [`RonNode`]s, validates the graph's own shape
//! on it, and hands each node's params to `ron` (via `NodeType::configure`) either as the exact
//! source slice or, after overrides, as [`print`]ed text.
//!
//! The grammar is the subset of RON 0.8 a graph file can meaningfully hold: structs (named or
//! not), tuples (named or not), lists, maps, strings (escaped and raw), numbers, bools, chars,
//! bare identifiers (unit enum variants, `None`, `inf`), unit `()`, `//` and nested `/* */`
//! comments and trailing commas. Extensions (`#![enable(..)]`) and byte strings are not
//! accepted: a graph file has no use for them.
//!
//! Nothing here panics on any input: every byte access goes through `get`, and nesting is
//! limited to [`MAX_DEPTH`] so hostile input cannot overflow the stack.
//!
//! One concept per file: [`tree`] (the span tree), [`edit`] (`--set` edits on it), [`parser`]
//! (structure) and [`literals`] (strings, chars, numbers), [`chars`] (identifier bytes),
//! [`print`] (back to RON).

mod chars;
mod edit;
mod literals;
mod parser;
mod print;
mod tree;

pub use parser::parse;
pub use print::print;
pub use tree::{Field, MapEntry, RonNode, RonValue, SyntaxError, MAX_DEPTH};

#[cfg(test)]
mod tests;
