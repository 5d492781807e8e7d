//! The maths of the ΔE study: its table format.

pub mod report;
