//! How far a merge is from a ground truth: relative errors over every pixel and channel, the
//! statistic issue 4's acceptance bounds are stated in (median ≤ 1.5 %, p95 ≤ 5 % after one
//! global scale). The tests of three crates and the benchmark judge merges by these, so they
//! live here, once; the benchmark's harnesses (synthetic brackets through files, leave-one-out
//! on real photographs) are `bench/src/capture/`.

/// Median and p95 of |e − t| / t over the values with positive truth, with no fitted scale:
/// for merges put on the absolute scale (`white: Patch(..)`).
pub fn absolute_relative_errors(estimate: &[f32], truth: &[f32]) -> (f64, f64) {
    let mut errs: Vec<f64> = truth
        .iter()
        .zip(estimate)
        .filter(|(t, _)| **t > 0.0)
        .map(|(t, e)| f64::from((e - t).abs() / t))
        .collect();
    if errs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    errs.sort_by(f64::total_cmp);
    (errs[errs.len() / 2], errs[errs.len() * 95 / 100])
}

/// Relative errors after one global scale s = median(truth / estimate), over every pixel and
/// channel with positive truth: (median, p95). The scale is what `Recover`'s arbitrary units need.
pub fn relative_errors(estimate: &[f32], truth: &[f32]) -> (f64, f64) {
    let ratios: Vec<f64> = truth
        .iter()
        .zip(estimate)
        .filter(|(t, e)| **t > 0.0 && **e > 0.0)
        .map(|(t, e)| f64::from(*t) / f64::from(*e))
        .collect();
    let mut sorted = ratios.clone();
    sorted.sort_by(f64::total_cmp);
    let s = sorted.get(sorted.len() / 2).copied().unwrap_or(1.0);
    let mut errs: Vec<f64> = truth
        .iter()
        .zip(estimate)
        .filter(|(t, _)| **t > 0.0)
        .map(|(t, e)| (f64::from(*e) * s - f64::from(*t)).abs() / f64::from(*t))
        .collect();
    errs.sort_by(f64::total_cmp);
    let q = |f: f64| {
        errs.get(((errs.len() as f64 - 1.0) * f).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    (q(0.5), q(0.95))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scaled_copy_has_no_relative_error_but_an_absolute_one() {
        // estimate = truth / 2 exactly (powers of two): after the fitted scale 2 no error;
        // without it every error is 0.5.
        let truth = [0.25f32, 1.0, 4.0, 0.0];
        let half: Vec<f32> = truth.iter().map(|t| t / 2.0).collect();
        assert_eq!(relative_errors(&half, &truth), (0.0, 0.0));
        assert_eq!(absolute_relative_errors(&half, &truth), (0.5, 0.5));
        assert!(absolute_relative_errors(&[1.0], &[0.0]).0.is_nan());
    }
}
