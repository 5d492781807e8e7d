//! `Bands<C>`: one N-band radiance, reflectance or throughput value carried along a path.
//!
//! The band count N is chosen at run time (3..=128, design.md §1) but the inner loop of a path
//! tracer must not pay for 128 bands when it carries 6. So every value is a fixed-capacity array
//! `[f32; C]` whose first N entries are used and whose tail is kept at exactly zero; the renderer
//! is monomorphised for C ∈ {4, 8, 16, 32, 64, 128} and dispatches on N once per render
//! ([`band_capacity`]). Element-wise arithmetic on a fixed-size array compiles to straight-line
//! SIMD, so N = 6 costs two SSE registers, N = 81 costs 128 lanes. Zero is absorbing for every
//! operation used here (+, ×, scaling), so the padding never leaks into the first N bands.

use std::ops::{Add, AddAssign, Mul, MulAssign};

/// An N-band value with capacity `C ≥ N`; entries `N..C` are zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bands<const C: usize>(pub [f32; C]);

impl<const C: usize> Bands<C> {
    pub const ZERO: Self = Bands([0.0; C]);

    /// `v` in every one of the first `n` bands (a flat spectrum, the paper's `w = [k, …, k]`).
    #[inline]
    pub fn flat(v: f32, n: usize) -> Self {
        let mut b = [0.0; C];
        for x in b.iter_mut().take(n) {
            *x = v;
        }
        Bands(b)
    }

    /// The first `min(C, s.len())` bands from a slice.
    #[inline]
    pub fn from_slice(s: &[f32]) -> Self {
        let mut b = [0.0; C];
        for (d, v) in b.iter_mut().zip(s) {
            *d = *v;
        }
        Bands(b)
    }

    /// `data[start..start + n]`, the rest zero, from a buffer that may go on past those n
    /// values (a texel row, n bands per texel). Where C values fit from `start` it reads them
    /// as one fixed-size block and zeroes the lanes ≥ n by a select: a constant-length copy the
    /// compiler keeps in registers, where copying n values with n known only at run time
    /// (`from_slice`) is a `memcpy` call, measured at ~5 % of a render. The same values either
    /// way.
    #[inline]
    pub fn from_window(data: &[f32], start: usize, n: usize) -> Self {
        if let Some(w) = data
            .get(start..start + C)
            .and_then(|w| <&[f32; C]>::try_from(w).ok())
        {
            return Bands(std::array::from_fn(|k| if k < n { w[k] } else { 0.0 }));
        }
        Self::from_slice(&data[start..start + n.min(C)])
    }

    #[inline]
    pub fn scale(self, s: f32) -> Self {
        let mut b = self.0;
        for x in b.iter_mut() {
            *x *= s;
        }
        Bands(b)
    }

    /// The largest band: Russian roulette's survival estimate.
    #[inline]
    pub fn max_value(&self) -> f32 {
        self.0.iter().fold(0.0f32, |m, &v| m.max(v))
    }

    /// Sum of all bands (the padding adds zero).
    #[inline]
    pub fn sum(&self) -> f32 {
        self.0.iter().sum()
    }

    #[inline]
    pub fn is_black(&self) -> bool {
        self.0.iter().all(|&v| v == 0.0)
    }

    /// True when every band is finite: a NaN or ∞ sample is dropped rather than poisoning a pixel.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.0.iter().all(|v| v.is_finite())
    }
}

impl<const C: usize> Add for Bands<C> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        let mut b = self.0;
        for (x, y) in b.iter_mut().zip(o.0) {
            *x += y;
        }
        Bands(b)
    }
}

impl<const C: usize> AddAssign for Bands<C> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        for (x, y) in self.0.iter_mut().zip(o.0) {
            *x += y;
        }
    }
}

impl<const C: usize> Mul for Bands<C> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        let mut b = self.0;
        for (x, y) in b.iter_mut().zip(o.0) {
            *x *= y;
        }
        Bands(b)
    }
}

impl<const C: usize> MulAssign for Bands<C> {
    #[inline]
    fn mul_assign(&mut self, o: Self) {
        for (x, y) in self.0.iter_mut().zip(o.0) {
            *x *= y;
        }
    }
}

impl<const C: usize> Mul<f32> for Bands<C> {
    type Output = Self;
    #[inline]
    fn mul(self, s: f32) -> Self {
        self.scale(s)
    }
}

/// The capacity the renderer is instantiated with for `n` bands: the smallest of
/// 4, 8, 16, 32, 64, 128 that holds `n`, or `None` past 128.
pub fn band_capacity(n: usize) -> Option<usize> {
    [4, 8, 16, 32, 64, 128].into_iter().find(|&c| n <= c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn padding_stays_zero_through_arithmetic() {
        // The invariant the module relies on: bands past N stay exactly 0.
        let a = Bands::<8>::from_slice(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let b = Bands::<8>::flat(0.5, 6);
        let c = (a * b + a).scale(3.0);
        assert_eq!(c.0[6], 0.0);
        assert_eq!(c.0[7], 0.0);
        // (1·0.5 + 1)·3 = 4.5
        assert_eq!(c.0[0], 4.5);
        assert_eq!(c.sum(), 4.5 * 21.0);
    }

    #[test]
    fn capacity_is_the_smallest_that_fits() {
        assert_eq!(band_capacity(3), Some(4));
        assert_eq!(band_capacity(6), Some(8));
        assert_eq!(band_capacity(81), Some(128));
        assert_eq!(band_capacity(128), Some(128));
        assert_eq!(band_capacity(129), None);
    }

    #[test]
    fn window_reads_the_same_values_as_a_slice() {
        // Reference: from_slice of exactly the n values, at every start of a buffer of 3-band
        // and 6-band texels, including the last texels where no full C-wide block fits.
        let data: Vec<f32> = (0..60).map(|i| i as f32 + 0.5).collect();
        for n in [3usize, 6] {
            for start in (0..=data.len() - n).step_by(n) {
                let want = Bands::<8>::from_slice(&data[start..start + n]);
                assert_eq!(
                    Bands::<8>::from_window(&data, start, n),
                    want,
                    "n {n}, start {start}"
                );
                assert_eq!(
                    Bands::<4>::from_window(&data, start, n.min(4)),
                    Bands::<4>::from_slice(&data[start..start + n.min(4)])
                );
            }
        }
    }
}
