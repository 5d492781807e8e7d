//! Error against a reference: relMSE (Rousselle et al. 2011), a reference split in two
//! independent halves whose own noise is subtracted, and the time a curve reaches an error.

/// relMSE's ε (Rousselle et al. 2011): keeps near-black reference pixels from dominating.
pub(super) const REL_MSE_EPS: f64 = 1e-2;

/// Mean over the selected pixels and every channel of (x − r)² / (d² + ε): relMSE of x against
/// r, weighted by the reference d (normally d = r).
pub(super) fn rel_mse_weighted(
    x: &[f32],
    r: &[f32],
    d: &[f32],
    channels: usize,
    keep: &dyn Fn(usize) -> bool,
) -> f64 {
    let (mut s, mut n) = (0.0f64, 0usize);
    for (p, ((a, b), c)) in x
        .chunks_exact(channels)
        .zip(r.chunks_exact(channels))
        .zip(d.chunks_exact(channels))
        .enumerate()
    {
        if !keep(p) {
            continue;
        }
        for ((&a, &b), &c) in a.iter().zip(b).zip(c) {
            let (a, b, c) = (a as f64, b as f64, c as f64);
            s += (a - b) * (a - b) / (c * c + REL_MSE_EPS);
            n += 1;
        }
    }
    s / n.max(1) as f64
}

/// relMSE of x against r (ε = [`REL_MSE_EPS`]).
pub(super) fn rel_mse(x: &[f32], r: &[f32], channels: usize, keep: impl Fn(usize) -> bool) -> f64 {
    rel_mse_weighted(x, r, r, channels, &keep)
}

/// A reference made of two independent half renders r₁, r₂: its mean r̄ and the means of the
/// pixel sets' relMSE of r̄ itself. A render x independent of r̄ has
/// E[(x − r̄)²] = E[(x − μ)²] + Var r̄ and Var r̄ = E[(r₁ − r₂)²] / 4, so subtracting the
/// halves' term removes the reference's own noise from x's relMSE (what remains estimates
/// x's error against the true image μ).
pub(super) struct SplitReference {
    mean: Vec<f32>,
    halves: [Vec<f32>; 2],
    channels: usize,
}

impl SplitReference {
    pub(super) fn new(a: Vec<f32>, b: Vec<f32>, channels: usize) -> Self {
        let mean = a.iter().zip(&b).map(|(x, y)| 0.5 * (x + y)).collect();
        SplitReference {
            mean,
            halves: [a, b],
            channels,
        }
    }

    /// The reference's own noise in relMSE units over the selected pixels.
    pub(super) fn floor(&self, keep: &dyn Fn(usize) -> bool) -> f64 {
        rel_mse_weighted(
            &self.halves[0],
            &self.halves[1],
            &self.mean,
            self.channels,
            keep,
        ) / 4.0
    }

    /// x's relMSE against the true image: against r̄, less the reference's own noise.
    pub(super) fn rel_mse(&self, x: &[f32], keep: &dyn Fn(usize) -> bool) -> f64 {
        rel_mse_weighted(x, &self.mean, &self.mean, self.channels, keep) - self.floor(keep)
    }
}

/// The time at which a curve of (seconds, relMSE) points (increasing time) reaches `target`,
/// interpolated linearly in log–log (relMSE ∝ t^−k between neighbours); beyond the ends, the
/// nearest segment is extended (flagged `true`).
pub(super) fn time_to_reach(curve: &[(f64, f64)], target: f64) -> (f64, bool) {
    let ln = |v: f64| v.max(1e-300).ln();
    let seg = |i: usize| {
        let ((t0, e0), (t1, e1)) = (curve[i], curve[i + 1]);
        let f = (ln(target) - ln(e0)) / (ln(e1) - ln(e0));
        (ln(t0) + f * (ln(t1) - ln(t0))).exp()
    };
    for i in 0..curve.len() - 1 {
        let (hi, lo) = (curve[i].1, curve[i + 1].1);
        if target <= hi && target >= lo {
            return (seg(i), false);
        }
    }
    if target > curve[0].1 {
        (seg(0), true)
    } else {
        (seg(curve.len() - 2), true)
    }
}
