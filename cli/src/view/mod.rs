//! `specgraph view FILE.exr [--port P] [--no-open] [--illuminant FILE]… [--html out.html]`:
//! the relightable EXR in a browser, relit live on the GPU (issue 11). The page is the front
//! end in `viewer/` (built assets committed in `viewer/dist/`, embedded, so `cargo build` needs
//! no npm).
//!
//! One concept per file: `page.rs` (the image and the page's tables), `choices.rs` (what a
//! request may choose: the shipped illuminants and the files the server was started with),
//! `routes.rs` (the fixed routes, answered from memory), `http.rs` (the loopback HTTP server:
//! worker pool, limits, Host check), `command.rs` (the command). The threat model is
//! SECURITY.md's "The viewer".

mod choices;
mod command;
mod error;
mod http;
mod page;
mod routes;

pub use command::{view, ViewArgs};

#[cfg(test)]
mod tests;
