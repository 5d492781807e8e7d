//! The exposure scale of a merge (`white`): one factor for the whole image, all channels (so
//! the camera's white balance is kept), that puts a white or grey card, or the scene's
//! brightest pixels, at a known reflectance; then a perfect white reflector reads 1 in the
//! brightest channel, as a Wiener matrix expects.

use serde::{Deserialize, Serialize};

use crate::Error;

/// Exposure normalisation after the merge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub enum White {
    /// Relative units of the response (with `Recover`: g(Zmid) = 0).
    #[default]
    None,
    /// One global factor so the brightest channel's mean over the rectangle is `reflectance`.
    Patch {
        x: usize,
        y: usize,
        width: usize,
        height: usize,
        reflectance: f64,
    },
    /// One given global factor.
    Scale(f64),
    /// One global factor so the `percentile` (0–100) of the pixels' brightest channel equals
    /// `reflectance`: e.g. `Auto(percentile: 99.0, reflectance: 0.9)` takes the scene's top 1 %
    /// to be lit white paper, when no card was photographed.
    Auto { percentile: f64, reflectance: f64 },
}

impl White {
    /// Whether the settings can give a factor at all.
    pub fn check(&self) -> Result<(), Error> {
        match self {
            White::None => Ok(()),
            White::Scale(k) if !(k.is_finite() && *k > 0.0) => Err(Error::WhiteScale(*k)),
            White::Scale(_) => Ok(()),
            White::Auto {
                percentile,
                reflectance,
            } => {
                if !(0.0..=100.0).contains(percentile) {
                    Err(Error::WhitePercentile(*percentile))
                } else if !(reflectance.is_finite() && *reflectance > 0.0) {
                    Err(Error::WhiteReflectance(*reflectance))
                } else {
                    Ok(())
                }
            }
            White::Patch {
                width,
                height,
                reflectance,
                ..
            } => {
                if *width == 0 || *height == 0 {
                    Err(Error::WhiteEmptyPatch)
                } else if !(reflectance.is_finite() && *reflectance > 0.0) {
                    Err(Error::WhiteReflectance(*reflectance))
                } else {
                    Ok(())
                }
            }
        }
    }

    /// The factor that maps the interleaved image `data` (`height × width × channels`, row 0
    /// at the top) to the reference scale (1 for `None`).
    pub fn factor(
        &self,
        data: &[f32],
        width: usize,
        height: usize,
        channels: usize,
    ) -> Result<f64, Error> {
        self.check()?;
        if let White::Scale(k) = self {
            return Ok(*k);
        }
        if let White::Auto {
            percentile,
            reflectance,
        } = self
        {
            let mut peaks: Vec<f32> = data
                .chunks_exact(channels.max(1))
                .map(|p| p.iter().copied().fold(0.0f32, f32::max))
                .filter(|v| v.is_finite())
                .collect();
            if peaks.is_empty() {
                return Err(Error::WhiteEmptyImage);
            }
            // Nearest rank on the sorted values: deterministic, no interpolation.
            peaks.sort_by(f32::total_cmp);
            let i = ((peaks.len() - 1) as f64 * percentile / 100.0).round() as usize;
            let v = f64::from(peaks[i]);
            if v.is_nan() || v <= 0.0 {
                return Err(Error::WhiteDarkPercentile {
                    percentile: *percentile,
                    value: v,
                });
            }
            return Ok(reflectance / v);
        }
        let White::Patch {
            x,
            y,
            width: pw,
            height: ph,
            reflectance,
        } = self
        else {
            return Ok(1.0);
        };
        let (x1, y1) = (x.saturating_add(*pw), y.saturating_add(*ph));
        if x1 > width || y1 > height {
            return Err(Error::WhiteOutside {
                x: *x,
                x1,
                y: *y,
                y1,
                width,
                height,
            });
        }
        let ch = channels;
        // Per-channel sums in f64, sequentially: deterministic for any thread count.
        let mut sums = vec![0.0f64; ch];
        for row in *y..y1 {
            for col in *x..x1 {
                let p = (row * width + col) * ch;
                for (c, s) in sums.iter_mut().enumerate() {
                    *s += f64::from(data[p + c]);
                }
            }
        }
        let n = (pw * ph) as f64;
        let brightest = sums.iter().map(|s| s / n).fold(0.0, f64::max);
        if !(brightest.is_finite() && brightest > 0.0) {
            return Err(Error::WhiteBlackPatch {
                x: *x,
                y: *y,
                brightest,
            });
        }
        Ok(reflectance / brightest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_white_mode_gives_its_factor() {
        // A 2×2 RGB image; hand-computed factors.
        let data = [
            0.1, 0.2, 0.3, /**/ 0.4, 0.5, 0.6, //
            0.7, 0.8, 0.9, /**/ 1.0, 2.0, 0.0,
        ];
        let f = |w: White| w.factor(&data, 2, 2, 3);
        assert_eq!(f(White::None), Ok(1.0));
        assert_eq!(f(White::Scale(2.5)), Ok(2.5));
        // Patch over the top row: channel means 0.25, 0.35, 0.45 → 0.9 / 0.45 = 2.
        let top = White::Patch {
            x: 0,
            y: 0,
            width: 2,
            height: 1,
            reflectance: 0.9,
        };
        let k = f(top).unwrap();
        assert!((k - 2.0).abs() < 1e-6, "{k}");
        // Auto at the 100th percentile: the brightest channel of the brightest pixel, 2.0.
        let auto = White::Auto {
            percentile: 100.0,
            reflectance: 1.0,
        };
        assert_eq!(f(auto), Ok(0.5));
        let outside = White::Patch {
            x: 1,
            y: 0,
            width: 2,
            height: 1,
            reflectance: 0.9,
        };
        assert!(f(outside)
            .unwrap_err()
            .to_string()
            .contains("outside the 2×2 image"));
        assert_eq!(f(White::Scale(0.0)), Err(Error::WhiteScale(0.0)));
        let black = White::Patch {
            x: 0,
            y: 0,
            width: 1,
            height: 1,
            reflectance: 0.9,
        };
        assert!(black.factor(&[0.0; 12], 2, 2, 3).is_err());
    }
}
