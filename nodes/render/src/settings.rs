//! The settings of one render and their limits.

use serde::{Deserialize, Serialize};

use crate::error::RenderError;
use crate::firefly::FireflyControl;

/// Which estimators light the scene: MIS of both (the default) or one alone, for the
/// convergence tests that show the three agree.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Strategy {
    #[default]
    Mis,
    /// Only BSDF-sampled rays that escape see the environment.
    BsdfOnly,
    /// Only environment samples light non-delta surfaces.
    LightOnly,
}

/// What one render does: image size, samples, depth, seed, strategy, adaptive sampling, time
/// budget and firefly control (`nband_trace`'s params of the same names).
#[derive(Clone, Copy, Debug)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    /// Samples per pixel; with adaptive sampling, the most any pixel takes.
    pub spp: u32,
    pub max_depth: u32,
    pub seed: u64,
    pub strategy: Strategy,
    /// Adaptive sampling: stop a pixel once the relative error of its mean at 95 % confidence
    /// is below this (0 = off, every pixel takes `spp`). See `integrator::Convergence`.
    pub noise_threshold: f32,
    /// Adaptive sampling: samples every pixel takes before its error is first tested (tests run at
    /// multiples of `integrator::PASS_SPP`).
    pub min_spp: u32,
    /// Stop after the last whole pass that fits in this many seconds (0 = no budget). See
    /// `integrator::render` for what stays deterministic.
    pub time_budget_s: f32,
    /// The biased firefly controls, off by default (`firefly`).
    pub firefly: FireflyControl,
}

impl RenderSettings {
    /// Uniform sampling at `spp`, no adaptivity, no time budget.
    pub fn uniform(width: u32, height: u32, spp: u32, max_depth: u32, seed: u64) -> Self {
        RenderSettings {
            width,
            height,
            spp,
            max_depth,
            seed,
            strategy: Strategy::Mis,
            noise_threshold: 0.0,
            min_spp: DEFAULT_MIN_SPP,
            time_budget_s: 0.0,
            firefly: FireflyControl::default(),
        }
    }
}

/// The adaptive sampler's default warm-up: enough samples for a usable variance estimate
/// (Cycles' `adaptive_min_samples` default is of this order).
pub const DEFAULT_MIN_SPP: u32 = 16;

/// Largest accepted image side and pixel count: checked before anything is allocated.
pub const MAX_SIDE: u32 = 16384;
pub const MAX_PIXELS: u64 = 1 << 26;
pub const MAX_SPP: u32 = 1 << 20;
pub const MAX_DEPTH: u32 = 1024;

impl RenderSettings {
    /// The settings' limits, checked before anything is allocated; the message says which
    /// setting is wrong and what it may be.
    pub fn check(&self) -> Result<(), RenderError> {
        let bad = |m: String| Err(RenderError::Invalid(m));
        if self.width == 0 || self.height == 0 {
            return bad(format!(
                "image size {}×{} is empty: width and height must be ≥ 1",
                self.width, self.height
            ));
        }
        if self.width > MAX_SIDE
            || self.height > MAX_SIDE
            || self.width as u64 * self.height as u64 > MAX_PIXELS
        {
            return bad(format!(
                "image size {}×{} is too large (at most {MAX_SIDE} per side and {MAX_PIXELS} pixels)",
                self.width, self.height
            ));
        }
        if self.spp == 0 || self.spp > MAX_SPP {
            return bad(format!("spp must be in 1..={MAX_SPP}, got {}", self.spp));
        }
        if !(self.noise_threshold.is_finite() && self.noise_threshold >= 0.0) {
            return bad(format!(
                "noise_threshold must be a finite number ≥ 0 (0 = off), got {}",
                self.noise_threshold
            ));
        }
        if self.min_spp < 2 {
            return bad(format!(
                "min_spp must be ≥ 2 (a variance needs two samples), got {}",
                self.min_spp
            ));
        }
        if !(self.time_budget_s.is_finite() && self.time_budget_s >= 0.0) {
            return bad(format!(
                "time_budget_s must be a finite number of seconds ≥ 0 (0 = none), got {}",
                self.time_budget_s
            ));
        }
        self.firefly.check()?;
        if self.max_depth == 0 || self.max_depth > MAX_DEPTH {
            return bad(format!(
                "max_depth must be in 1..={MAX_DEPTH}, got {}",
                self.max_depth
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_limit_is_a_clear_error() {
        // The limits as documented in `nband_trace`'s param table.
        let ok = RenderSettings::uniform(320, 240, 64, 8, 0);
        ok.check().unwrap();
        let cases: [(RenderSettings, &str); 8] = [
            (RenderSettings { width: 0, ..ok }, "empty"),
            (RenderSettings { width: 20000, ..ok }, "too large"),
            (
                RenderSettings {
                    width: 16384,
                    height: 16384,
                    ..ok
                },
                "too large",
            ),
            (
                RenderSettings { spp: 0, ..ok },
                "spp must be in 1..=1048576",
            ),
            (
                RenderSettings {
                    noise_threshold: f32::NAN,
                    ..ok
                },
                "noise_threshold",
            ),
            (RenderSettings { min_spp: 1, ..ok }, "min_spp must be ≥ 2"),
            (
                RenderSettings {
                    time_budget_s: -1.0,
                    ..ok
                },
                "time_budget_s",
            ),
            (
                RenderSettings { max_depth: 0, ..ok },
                "max_depth must be in 1..=1024",
            ),
        ];
        for (s, needle) in cases {
            let e = s.check().unwrap_err().to_string();
            assert!(e.contains(needle), "{s:?}: {e}");
        }
    }
}
