//! Summary statistics of colour differences: mean, median and percentiles by linear
//! interpolation between order statistics (numpy's default), computed sequentially so that
//! they are the same bits on every run.

/// Summary statistics of ΔE values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeltaEStats {
    pub count: usize,
    pub mean: f64,
    pub median: f64,
    pub p95: f64,
    pub max: f64,
}

/// Percentile `q` ∈ [0, 1] of sorted values, linear between order statistics.
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (pos - lo as f64) * (sorted[hi] - sorted[lo])
}

pub fn stats(values: &[f64]) -> DeltaEStats {
    let mut s: Vec<f64> = values.to_vec();
    s.sort_by(f64::total_cmp);
    // A sequential sum: the same bits on every run.
    let mean = if s.is_empty() {
        f64::NAN
    } else {
        s.iter().sum::<f64>() / s.len() as f64
    };
    DeltaEStats {
        count: s.len(),
        mean,
        median: percentile(&s, 0.5),
        p95: percentile(&s, 0.95),
        max: s.last().copied().unwrap_or(f64::NAN),
    }
}
