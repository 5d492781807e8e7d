//! A response model made into what the merge uses: g = ln(relative exposure) for every code
//! 0..=max of the bit depth, per channel.

use crate::monotone::make_monotone;
use crate::recover::recover_response;
use crate::robertson::{refine_robertson, Refine};
use crate::weights::Weights;
use crate::{Error, Frame};

/// How code values relate to exposure.
#[derive(Clone, Debug, PartialEq)]
pub enum Model {
    /// Solve for g (D&M eq. 3, [`recover_response`]) with smoothness weight `lambda` on
    /// `samples` pixels per channel, then (8-bit stacks) `refine`, then, with `monotone`, the
    /// non-decreasing fit.
    Recover {
        lambda: f64,
        samples: usize,
        refine: Refine,
        monotone: bool,
    },
    /// g given: one curve per channel, a value per code 0..=max (a response read from a table;
    /// [`log_table`] takes a table's exposures to ln).
    Given(Vec<Vec<f64>>),
    /// exposure = (Z / Zmax)^γ (γ = 1: linear); code 0 taken as half a code.
    Power(f64),
}

/// ln of relative exposures. Non-positive exposures (code 0 of a linear table) are taken as
/// half the smallest positive one, so ln stays finite; their hat weight is 0 anyway.
pub fn log_table(values: &[f64]) -> Vec<f64> {
    let floor = values
        .iter()
        .copied()
        .filter(|v| *v > 0.0)
        .fold(f64::INFINITY, f64::min);
    let floor = if floor.is_finite() {
        floor / 2.0
    } else {
        1e-12
    };
    values
        .iter()
        .map(|&v| if v > 0.0 { v.ln() } else { floor.ln() })
        .collect()
}

/// Expand a per-level curve to every code of the bit depth (16-bit: linear in the level).
pub fn expand_levels(g_levels: &[f64], bit_depth: u32) -> Vec<f64> {
    if bit_depth == 8 {
        return g_levels.to_vec();
    }
    let n = g_levels.len();
    (0..=u16::MAX as usize)
        .map(|z| {
            let pos = z as f64 / 65535.0 * (n - 1) as f64;
            let i = (pos.floor() as usize).min(n - 2);
            let t = pos - i as f64;
            g_levels[i] * (1.0 - t) + g_levels[i + 1] * t
        })
        .collect()
}

/// g per channel and code for `model` on the stack (`weights` are Robertson's merge weights).
/// `frames` must pass [`crate::frame::check_stack`].
pub fn curves(
    frames: &[Frame<'_>],
    model: Model,
    weights: Weights,
) -> Result<Vec<Vec<f64>>, Error> {
    let first = frames.first().ok_or(Error::EmptyStack)?;
    let (ch, bit) = (first.channels, first.bit_depth);
    let max = first.max_code() as usize;
    match model {
        Model::Recover {
            lambda,
            samples,
            refine,
            monotone,
        } => {
            if !lambda.is_finite() || lambda < 0.0 || samples < 2 {
                return Err(Error::BadRecover);
            }
            let mut g: Vec<Vec<f64>> = (0..ch)
                .map(|c| recover_response(frames, c, lambda, samples))
                .collect::<Result<_, _>>()?;
            if let (Refine::Robertson { iterations, pixels }, 8) = (refine, bit) {
                refine_robertson(frames, &mut g, weights, iterations, pixels);
            }
            if monotone {
                g.iter_mut().for_each(|g| make_monotone(g));
            }
            Ok(g.into_iter().map(|g| expand_levels(&g, bit)).collect())
        }
        Model::Given(g) => {
            let codes = g.first().map_or(0, Vec::len);
            if g.len() != ch || g.iter().any(|c| c.len() != max + 1) {
                return Err(Error::BadCurves {
                    curves: g.len(),
                    codes,
                    channels: ch,
                    expected: max + 1,
                });
            }
            Ok(g)
        }
        Model::Power(gamma) if !(gamma.is_finite() && gamma > 0.0) => Err(Error::BadGamma(gamma)),
        Model::Power(gamma) => {
            let lin: Vec<f64> = (0..=max)
                .map(|z| ((z as f64).max(0.5) / max as f64).powf(gamma))
                .collect();
            Ok(vec![log_table(&lin); ch])
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_exposures_get_half_the_smallest_positive_one() {
        let g = log_table(&[0.0, 0.25, 1.0]);
        assert_eq!(g, vec![0.125f64.ln(), 0.25f64.ln(), 0.0]);
        assert_eq!(log_table(&[0.0]), vec![1e-12f64.ln()]);
    }

    #[test]
    fn sixteen_bit_codes_interpolate_the_levels() {
        // Level i sits at code i·65535/255 = 257·i: a curve linear in the level is linear in
        // the code (analytic), and the ends are the end levels.
        let lv: Vec<f64> = (0..256).map(|i| i as f64).collect();
        let g = expand_levels(&lv, 16);
        assert_eq!(g.len(), 65536);
        assert_eq!((g[0], g[65535]), (0.0, 255.0));
        assert!((g[257 * 100] - 100.0).abs() < 1e-9);
        assert!((g[257 * 100 + 128] - (100.0 + 128.0 / 257.0)).abs() < 1e-9);
        assert_eq!(expand_levels(&lv, 8), lv);
    }

    #[test]
    fn a_power_model_is_the_log_of_the_normalised_code() {
        let codes = [0u16, 255];
        let f = [
            Frame {
                time: 1.0,
                width: 1,
                height: 1,
                channels: 1,
                bit_depth: 8,
                codes: &codes[..1],
            },
            Frame {
                time: 2.0,
                width: 1,
                height: 1,
                channels: 1,
                bit_depth: 8,
                codes: &codes[1..],
            },
        ];
        let g = curves(&f, Model::Power(2.0), Weights::Snr).unwrap();
        assert_eq!(g.len(), 1);
        assert!((g[0][51] - 2.0 * 0.2f64.ln()).abs() < 1e-12);
        assert!((g[0][0] - 2.0 * (0.5f64 / 255.0).ln()).abs() < 1e-12);
        assert_eq!(
            curves(&f, Model::Power(0.0), Weights::Snr),
            Err(Error::BadGamma(0.0))
        );
        assert!(matches!(
            curves(&f, Model::Given(vec![vec![0.0; 3]]), Weights::Snr),
            Err(Error::BadCurves { .. })
        ));
    }
}
