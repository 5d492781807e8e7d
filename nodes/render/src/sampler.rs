//! A padded, Owen-scrambled Sobol sampler seeded per pixel (pbrt-v4's `PaddedSobolSampler`).
//!
//! Every sample is a pure function of (render seed, pixel index, sample index, dimension), so
//! an image is bit-identical whatever the thread count or tile order (design.md §3.2). Each
//! request for a 1D or 2D value takes the next "dimension"; its points are the first one or two
//! Sobol dimensions (van der Corput and the (0,2)-sequence partner, Kollig & Keller 2002),
//! Owen-scrambled with a hash of (seed, pixel, dimension).
//!
//! Padding needs one more ingredient: two requests that both use Sobol dimension 0 with only
//! different scrambles are *nested-correlated* (the first digit of one decides the first digit
//! of the other), which keeps an estimate from converging past a few effective samples. As in
//! Burley 2020 ("Practical Hash-based Owen Scrambling", the shuffled scrambled Sobol sequence)
//! and pbrt-v4's padded sampler, each request therefore also shuffles the sample index with its
//! own nested permutation, which keeps every aligned power-of-two block of samples a (0,m,2)-net.

/// SplitMix64's finaliser: a bijective 64-bit mixer (Steele et al. 2014).
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Sobol dimension 1 (the second), bit by bit: generator columns v_0 = 2³¹,
/// v_{k+1} = v_k ⊕ (v_k >> 1); the point is the XOR of the columns of i's set bits. The
/// reference for [`sobol_dim1`] (and what builds its table).
const fn sobol_dim1_bitwise(mut i: u32) -> u32 {
    let mut v = 1u32 << 31;
    let mut r = 0u32;
    while i != 0 {
        if i & 1 != 0 {
            r ^= v;
        }
        i >>= 1;
        v ^= v >> 1;
    }
    r
}

/// The point is linear in i over GF(2), so it is the XOR of the points of i's four bytes, each
/// looked up in a 256-entry table (4 KiB, built at compile time): four loads instead of a
/// 32-step loop (the shuffled sample indices use all 32 bits).
const SOBOL_DIM1_BYTES: [[u32; 256]; 4] = {
    let mut t = [[0u32; 256]; 4];
    let mut k = 0;
    while k < 4 {
        let mut b = 0;
        while b < 256 {
            t[k][b] = sobol_dim1_bitwise((b as u32) << (8 * k));
            b += 1;
        }
        k += 1;
    }
    t
};

/// Sobol dimension 1 of index i (the same bits as [`sobol_dim1_bitwise`]).
#[inline]
fn sobol_dim1(i: u32) -> u32 {
    let [b0, b1, b2, b3] = i.to_le_bytes();
    SOBOL_DIM1_BYTES[0][b0 as usize]
        ^ SOBOL_DIM1_BYTES[1][b1 as usize]
        ^ SOBOL_DIM1_BYTES[2][b2 as usize]
        ^ SOBOL_DIM1_BYTES[3][b3 as usize]
}

/// Laine–Karras style hash-based Owen scrambling (pbrt-v4 `FastOwenScrambler`): flips each
/// digit depending only on the digits above it, which is what keeps elementary intervals intact.
#[inline]
fn owen_scramble(mut v: u32, seed: u32) -> u32 {
    v = v.reverse_bits();
    v ^= v.wrapping_mul(0x3d20_adea);
    v = v.wrapping_add(seed);
    v = v.wrapping_mul((seed >> 16) | 1);
    v ^= v.wrapping_mul(0x0552_6c56);
    v ^= v.wrapping_mul(0x53a2_2864);
    v.reverse_bits()
}

/// 32 fixed-point bits → [0, 1), keeping 24 bits so the result is exactly representable.
#[inline]
fn to_unit(v: u32) -> f32 {
    (v >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// The sample stream of one (pixel, sample index).
pub struct PixelSampler {
    key: u64,
    index: u32,
    dim: u64,
}

impl PixelSampler {
    pub fn new(seed: u64, pixel: u64, index: u32) -> Self {
        PixelSampler {
            key: mix64(seed ^ mix64(pixel.wrapping_add(0x9e37_79b9_7f4a_7c15))),
            index,
            dim: 0,
        }
    }

    #[inline]
    fn next_seed(&mut self) -> u32 {
        let h = mix64(self.key ^ mix64(self.dim.wrapping_add(1)));
        self.dim += 1;
        (h >> 32) as u32
    }

    /// This request's shuffled sample index and its two scramble seeds.
    #[inline]
    fn request(&mut self) -> (u32, u32, u32) {
        let s = self.next_seed();
        let h = mix64(s as u64 ^ self.key);
        let index = owen_scramble(self.index, (h >> 32) as u32);
        (index, s, h as u32)
    }

    pub fn get1d(&mut self) -> f32 {
        let (i, s, _) = self.request();
        to_unit(owen_scramble(i.reverse_bits(), s))
    }

    pub fn get2d(&mut self) -> [f32; 2] {
        let (i, s0, s1) = self.request();
        [
            to_unit(owen_scramble(i.reverse_bits(), s0)),
            to_unit(owen_scramble(sobol_dim1(i), s1)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_d_points_are_stratified_in_every_elementary_interval() {
        // A (0,2)-sequence (Sobol dims 0,1) puts exactly one of 16 points in each of the 16
        // intervals of every shape 1×16, 2×8, 4×4, 8×2, 16×1 (Niederreiter 1992); Owen scrambling
        // preserves this. Brute-force check over all shapes.
        let pts: Vec<[f32; 2]> = (0..16)
            .map(|i| {
                let mut s = PixelSampler::new(7, 1234, i);
                s.get2d()
            })
            .collect();
        for kx in 0..=4u32 {
            let (nx, ny) = (1usize << kx, 1usize << (4 - kx));
            let mut seen = vec![0; 16];
            for p in &pts {
                let cx = (p[0] * nx as f32) as usize;
                let cy = (p[1] * ny as f32) as usize;
                seen[cy * nx + cx] += 1;
            }
            assert!(seen.iter().all(|&c| c == 1), "shape {nx}x{ny}: {seen:?}");
        }
    }

    #[test]
    fn padded_dimensions_are_not_nested_correlated() {
        // Brute force over 1024 samples: the first 1D value of two different requests must
        // fall in all four quadrants [0,½)², [0,½)×[½,1), … about equally (independent
        // uniforms give 256 each). Without the index shuffle they land in only two.
        let mut q = [0usize; 4];
        for i in 0..1024 {
            let mut s = PixelSampler::new(3, 77, i);
            let a = s.get2d()[0];
            let b = s.get1d();
            q[(a >= 0.5) as usize * 2 + (b >= 0.5) as usize] += 1;
        }
        assert!(q.iter().all(|&c| (200..=312).contains(&c)), "{q:?}");
    }

    #[test]
    fn different_pixels_and_dimensions_get_different_points() {
        let a = PixelSampler::new(0, 1, 0).get1d();
        let b = PixelSampler::new(0, 2, 0).get1d();
        let mut s = PixelSampler::new(0, 1, 0);
        let (c, d) = (s.get1d(), s.get1d());
        assert_ne!(a, b);
        assert_ne!(c, d);
        assert_eq!(a, c, "same pixel, index and dimension must repeat exactly");
    }

    #[test]
    fn table_sobol_matches_the_bitwise_generator() {
        // Reference: the 32-step generator loop, over every single bit, small indices and a
        // hashed spread of full-width ones.
        let mut idx: Vec<u32> = (0..4096).collect();
        idx.extend((0..32).map(|b| 1u32 << b));
        idx.extend((0..100_000u64).map(|k| (mix64(k) >> 32) as u32));
        idx.push(u32::MAX);
        for i in idx {
            assert_eq!(sobol_dim1(i), sobol_dim1_bitwise(i), "index {i:#x}");
        }
    }
}
