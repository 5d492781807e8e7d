//! The maths of the evaluations: the ΔE study's table format (`report`), the estimation
//! stage's own checks against the ColorChecker (`estimation`), a render's ΔE00 against a
//! reference after relighting (`relight`), summary statistics of ΔE (`statistics`),
//! and how two sample sets are paired for a comparison (`pairing`).

pub mod estimation;
pub mod pairing;
pub mod relight;
pub mod report;
pub mod statistics;
