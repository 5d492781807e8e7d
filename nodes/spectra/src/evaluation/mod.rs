//! The maths of the evaluations: the ΔE study's table format (`report`), the estimation
//! stage's own checks against the ColorChecker (`estimation`), a render's ΔE00 against a
//! reference after relighting (`relight`), and summary statistics of ΔE (`statistics`).

pub mod estimation;
pub mod relight;
pub mod report;
pub mod statistics;
