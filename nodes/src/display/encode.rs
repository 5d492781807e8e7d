//! The per-pixel display encode kernel: N stored channels → 3×N matrix → gamut handling →
//! transfer curve → quantisation, in one pass over the pixels (design.md §3.3: the pending
//! per-pixel map is fused here, never materialised).
//!
//! The 8-bit path is exact and branch-light: code k is the number of decision thresholds
//! t_j = EOTF((j − ½)/255), j = 1…255, at or below the linear value (monotone curves make this
//! equal to round(255 · encode(v))). A 4096-bucket table gives the code at each bucket's start
//! and a short forward scan finishes it, so no `powf` runs per pixel. Thresholds are rounded up
//! to the next f32 so that comparing an f32 pixel against them is exact.
//!
//! Determinism: pixels are independent; rayon splits the image into fixed chunks of whole
//! pixels, and the only reduction (the out-of-gamut count) is an integer sum.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::profile::Transfer;

/// Out-of-gamut handling. In RON a bare identifier: `gamut: PreserveHue`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Gamut {
    /// Clip each channel to [0, 1].
    #[default]
    Clip,
    /// Desaturate toward the white point at constant luminance until every channel fits
    /// (hue and luminance kept; luminance itself clipped to [0, 1] when it is out of range).
    PreserveHue,
}

/// A linear RGB value counts as out of gamut when a channel is below −ε or above 1 + ε
/// (ε absorbs the rounding of white points given to four decimals).
pub const GAMUT_EPS: f64 = 1e-4;

pub fn out_of_gamut(rgb: [f64; 3]) -> bool {
    rgb.iter()
        .any(|&c| c.is_nan() || !(-GAMUT_EPS..=1.0 + GAMUT_EPS).contains(&c))
}

/// Bring a linear RGB into [0, 1]³ (see [`Gamut`]); `lum` is the display's luminance row.
#[inline]
pub fn map_gamut<T: Copy + Into<f64>>(rgb: [f64; 3], lum: [T; 3], gamut: Gamut) -> [f64; 3] {
    match gamut {
        Gamut::Clip => rgb.map(|c| if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) }),
        Gamut::PreserveHue => {
            if rgb.iter().all(|&c| (0.0..=1.0).contains(&c)) {
                return rgb;
            }
            if rgb.iter().any(|c| c.is_nan()) {
                return [0.0; 3];
            }
            let y = (lum[0].into() * rgb[0] + lum[1].into() * rgb[1] + lum[2].into() * rgb[2])
                .clamp(0.0, 1.0);
            let mut t = 1.0f64;
            for &c in &rgb {
                if c < 0.0 {
                    t = t.min(y / (y - c));
                } else if c > 1.0 {
                    t = t.min((1.0 - y) / (c - y));
                }
            }
            let t = t.clamp(0.0, 1.0);
            rgb.map(|c| (y + t * (c - y)).clamp(0.0, 1.0))
        }
    }
}

const BUCKETS: usize = 4096;

/// Everything the kernel needs besides the matrix: the per-channel 8-bit tables, the transfer
/// for the 16-bit and float paths, the gamut mode and the luminance row.
#[derive(Clone, Debug)]
pub struct DisplayEncoder {
    pub transfer: Transfer,
    pub gamut: Gamut,
    pub luminance: [f32; 3],
    /// thresholds[c][k] for k = 1..=255: code ≥ k iff v ≥ thresholds[c][k]. Index 0 unused.
    thresholds: [[f32; 256]; 3],
    /// Code at the start of each bucket [b/4096, (b+1)/4096).
    bucket_code: [Vec<u8>; 3],
}

/// Smallest f32 ≥ x (x finite and ≥ 0).
fn f32_at_or_above(x: f64) -> f32 {
    let t = x as f32;
    if (t as f64) < x {
        f32::from_bits(t.to_bits() + 1)
    } else {
        t
    }
}

impl DisplayEncoder {
    pub fn new(transfer: Transfer, gamut: Gamut, luminance: [f64; 3]) -> DisplayEncoder {
        let mut thresholds = [[0.0f32; 256]; 3];
        let mut bucket_code: [Vec<u8>; 3] = Default::default();
        for c in 0..3 {
            for (k, th) in thresholds[c].iter_mut().enumerate().skip(1) {
                let t = transfer.decode(c, (k as f64 - 0.5) / 255.0).max(0.0);
                *th = f32_at_or_above(t);
            }
            // Monotone curves give increasing thresholds; enforce it so the scan terminates
            // on a pathological LUT too.
            for k in 2..256 {
                if thresholds[c][k] < thresholds[c][k - 1] {
                    thresholds[c][k] = thresholds[c][k - 1];
                }
            }
            let mut code = 0usize;
            bucket_code[c] = (0..BUCKETS)
                .map(|b| {
                    let v = (b as f64 / BUCKETS as f64) as f32;
                    while code < 255 && v >= thresholds[c][code + 1] {
                        code += 1;
                    }
                    code as u8
                })
                .collect();
        }
        DisplayEncoder {
            transfer,
            gamut,
            luminance: luminance.map(|v| v as f32),
            thresholds,
            bucket_code,
        }
    }

    /// 8-bit code of a linear value already in [0, 1] (anything else is clamped; NaN → 0).
    #[inline(always)]
    pub fn code_u8(&self, c: usize, v: f32) -> u8 {
        if v.is_nan() || v <= 0.0 {
            return 0;
        }
        if v >= 1.0 {
            return 255;
        }
        let b = ((v * BUCKETS as f32) as usize).min(BUCKETS - 1);
        let th = &self.thresholds[c];
        let mut code = self.bucket_code[c][b] as usize;
        while code < 255 && v >= th[code + 1] {
            code += 1;
        }
        code as u8
    }

    /// Linear RGB → gamut-mapped linear RGB (f64, for sample sets).
    pub fn map(&self, rgb: [f64; 3]) -> [f64; 3] {
        map_gamut(rgb, self.luminance, self.gamut)
    }
}

/// Why the kernel refused its arguments.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EncodeError {
    #[error("encode: {0}")]
    Shape(String),
}

fn check_shapes(
    src: usize,
    channels: usize,
    matrix: usize,
    out: usize,
) -> Result<usize, EncodeError> {
    if channels == 0 || matrix != 3 * channels {
        return Err(EncodeError::Shape(format!(
            "matrix has {matrix} entries, expected 3 × {channels}"
        )));
    }
    if !src.is_multiple_of(channels) {
        return Err(EncodeError::Shape(format!(
            "{src} values are not whole pixels of {channels} channels"
        )));
    }
    let px = src / channels;
    if out != px * 3 {
        return Err(EncodeError::Shape(format!(
            "output holds {out} values, {px} pixels need {}",
            px * 3
        )));
    }
    Ok(px)
}

/// Pixels per parallel chunk: fixed, so the split never depends on the thread count.
const CHUNK: usize = 8192;

#[inline(always)]
fn linear_rgb<const N: usize>(m: &[f32], p: &[f32]) -> [f32; 3] {
    let mut o = [0.0f32; 3];
    for (r, out) in o.iter_mut().enumerate() {
        let row = &m[r * N..(r + 1) * N];
        let mut acc = 0.0f32;
        for k in 0..N {
            acc += row[k] * p[k];
        }
        *out = acc;
    }
    o
}

#[inline(always)]
fn linear_rgb_dyn(m: &[f32], p: &[f32], n: usize) -> [f32; 3] {
    let mut o = [0.0f32; 3];
    for (r, out) in o.iter_mut().enumerate() {
        let row = &m[r * n..(r + 1) * n];
        *out = row.iter().zip(p).map(|(a, b)| a * b).sum();
    }
    o
}

#[inline(always)]
fn gamut_f32(rgb: [f32; 3], enc: &DisplayEncoder) -> ([f32; 3], bool) {
    let eps = GAMUT_EPS as f32;
    let out = rgb
        .iter()
        .any(|&c| c.is_nan() || !(-eps..=1.0 + eps).contains(&c));
    if enc.gamut == Gamut::Clip || !out {
        // Clipping is done by the quantisers themselves (`code_u8`, `Transfer::encode` clamp
        // to [0, 1] and send NaN to 0), so the common path does no f64 work.
        return (rgb, out);
    }
    let m = map_gamut(rgb.map(f64::from), enc.luminance, enc.gamut);
    (m.map(|v| v as f32), out)
}

/// The fused Step B display kernel, 8-bit: `out[3p..3p+3] = quantise(transfer(gamut(M · src_p)))`
/// for every pixel p of `src` (interleaved, `channels` per pixel). `matrix` is row-major
/// 3 × channels and already holds everything linear (XYZ→RGB, adaptation, 1/Y_white, the
/// image's pending map). Returns the number of pixels whose linear RGB was out of gamut.
pub fn encode_image_u8(
    src: &[f32],
    channels: usize,
    matrix: &[f32],
    enc: &DisplayEncoder,
    out: &mut [u8],
) -> Result<usize, EncodeError> {
    check_shapes(src.len(), channels, matrix.len(), out.len())?;
    let counts: Vec<usize> = out
        .par_chunks_mut(CHUNK * 3)
        .zip(src.par_chunks(CHUNK * channels))
        .map(|(o, s)| {
            let mut n = 0;
            macro_rules! body {
                ($lin:expr) => {
                    for (op, sp) in o.chunks_exact_mut(3).zip(s.chunks_exact(channels)) {
                        let (rgb, oog) = gamut_f32($lin(sp), enc);
                        n += oog as usize;
                        op[0] = enc.code_u8(0, rgb[0]);
                        op[1] = enc.code_u8(1, rgb[1]);
                        op[2] = enc.code_u8(2, rgb[2]);
                    }
                };
            }
            match channels {
                3 => body!(|p: &[f32]| linear_rgb::<3>(matrix, p)),
                6 => body!(|p: &[f32]| linear_rgb::<6>(matrix, p)),
                _ => body!(|p: &[f32]| linear_rgb_dyn(matrix, p, channels)),
            }
            n
        })
        .collect();
    Ok(counts.iter().sum())
}

/// As [`encode_image_u8`], 16-bit codes: round(65535 · encode(v)) with the exact curve.
pub fn encode_image_u16(
    src: &[f32],
    channels: usize,
    matrix: &[f32],
    enc: &DisplayEncoder,
    out: &mut [u16],
) -> Result<usize, EncodeError> {
    check_shapes(src.len(), channels, matrix.len(), out.len())?;
    let counts: Vec<usize> = out
        .par_chunks_mut(CHUNK * 3)
        .zip(src.par_chunks(CHUNK * channels))
        .map(|(o, s)| {
            let mut n = 0;
            for (op, sp) in o.chunks_exact_mut(3).zip(s.chunks_exact(channels)) {
                let (rgb, oog) = gamut_f32(linear_rgb_dyn(matrix, sp, channels), enc);
                n += oog as usize;
                for c in 0..3 {
                    let e = enc.transfer.encode(c, rgb[c] as f64);
                    op[c] = (e * 65535.0).round().clamp(0.0, 65535.0) as u16;
                }
            }
            n
        })
        .collect();
    Ok(counts.iter().sum())
}

/// As [`encode_image_u8`], unquantised encoded floats in [0, 1]; with `Transfer::Linear` this
/// is gamut-mapped linear RGB.
pub fn encode_image_f32(
    src: &[f32],
    channels: usize,
    matrix: &[f32],
    enc: &DisplayEncoder,
    out: &mut [f32],
) -> Result<usize, EncodeError> {
    check_shapes(src.len(), channels, matrix.len(), out.len())?;
    let counts: Vec<usize> = out
        .par_chunks_mut(CHUNK * 3)
        .zip(src.par_chunks(CHUNK * channels))
        .map(|(o, s)| {
            let mut n = 0;
            for (op, sp) in o.chunks_exact_mut(3).zip(s.chunks_exact(channels)) {
                let (rgb, oog) = gamut_f32(linear_rgb_dyn(matrix, sp, channels), enc);
                n += oog as usize;
                for c in 0..3 {
                    op[c] = enc.transfer.encode(c, rgb[c] as f64) as f32;
                }
            }
            n
        })
        .collect();
    Ok(counts.iter().sum())
}

/// Benchmark: encode a `width × height` XYZ image to sRGB 8-bit and copy the same number of
/// source bytes with `memcpy`, in the same run. Returns (encode ms, memcpy ms), best of `reps`.
pub fn bench_encode_vs_memcpy(width: usize, height: usize, reps: usize) -> (f64, f64) {
    use std::time::Instant;
    let px = width * height;
    // A smooth, deterministic XYZ ramp covering in- and out-of-gamut colours.
    let src: Vec<f32> = (0..px * 3)
        .map(|i| ((i * 2654435761usize) % 1000) as f32 / 1000.0)
        .collect();
    let profile = match super::profile::DisplayProfile::builtin("srgb") {
        Ok(p) => p,
        Err(_) => return (f64::NAN, f64::NAN),
    };
    let m = profile.xyz_to_rgb;
    let matrix: Vec<f32> = m.iter().flatten().map(|&v| v as f32).collect();
    let enc = DisplayEncoder::new(profile.transfer.clone(), Gamut::Clip, profile.luminance());
    let mut out = vec![0u8; px * 3];
    let mut copy = vec![0f32; px * 3];
    let (mut best_e, mut best_c) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..reps.max(1) {
        let t = Instant::now();
        let _ = encode_image_u8(&src, 3, &matrix, &enc, &mut out);
        best_e = best_e.min(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        copy.copy_from_slice(&src);
        std::hint::black_box(&copy);
        best_c = best_c.min(t.elapsed().as_secs_f64() * 1e3);
    }
    std::hint::black_box(&out);
    (best_e, best_c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn u8_codes_equal_rounding_of_the_exact_curve() {
        // Brute-force reference: round(255 · encode(v)) with the closed-form curve, over a dense
        // sweep of linear values, for the sRGB curve and a pure 2.2 power (steep at black).
        for tr in [Transfer::Srgb, Transfer::Gamma(2.2), Transfer::Linear] {
            let enc = DisplayEncoder::new(tr.clone(), Gamut::Clip, [0.2126, 0.7152, 0.0722]);
            let mut mismatches = 0;
            for i in 0..=200_000 {
                let v = i as f32 / 200_000.0;
                let want = (tr.encode(0, v as f64) * 255.0).round() as u8;
                let got = enc.code_u8(0, v);
                if got != want {
                    // Only exact ties in the encoded domain may differ, by one code.
                    assert!((got as i32 - want as i32).abs() <= 1);
                    mismatches += 1;
                }
            }
            assert!(mismatches <= 2, "{tr:?}: {mismatches}");
            assert_eq!(enc.code_u8(0, -1.0), 0);
            assert_eq!(enc.code_u8(0, f32::NAN), 0);
            assert_eq!(enc.code_u8(0, 7.0), 255);
        }
    }

    #[test]
    fn preserve_hue_keeps_luminance_and_lands_in_gamut() {
        // Analytic: mixing with grey (Y, Y, Y) keeps Y = lum · rgb and the hue direction.
        let lum = [0.2126, 0.7152, 0.0722];
        let rgb = [1.3, 0.2, -0.1];
        let y: f64 = lum.iter().zip(&rgb).map(|(a, b)| a * b).sum();
        let m = map_gamut(rgb, lum, Gamut::PreserveHue);
        let y2: f64 = lum.iter().zip(&m).map(|(a, b)| a * b).sum();
        assert!((y - y2).abs() < 1e-12);
        assert!(m.iter().all(|&c| (0.0..=1.0).contains(&c)));
        // The result is on the segment from grey to the input: (m − y) ∥ (rgb − y).
        let t = (m[0] - y) / (rgb[0] - y);
        for c in 0..3 {
            assert!(((m[c] - y) - t * (rgb[c] - y)).abs() < 1e-12);
        }
        assert!(m.iter().any(|&c| c == 0.0 || (c - 1.0).abs() < 1e-12));
    }

    #[test]
    fn kernel_is_identical_for_any_thread_count_and_checks_shapes() {
        let src: Vec<f32> = (0..3 * 50_000)
            .map(|i| ((i * 7919) % 1201) as f32 / 1000.0)
            .collect();
        let m = [3.24f32, -1.54, -0.5, -0.97, 1.88, 0.04, 0.06, -0.2, 1.06];
        let enc = DisplayEncoder::new(Transfer::Srgb, Gamut::PreserveHue, [0.2126, 0.7152, 0.0722]);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut out = vec![0u8; src.len()];
            let n = pool
                .install(|| encode_image_u8(&src, 3, &m, &enc, &mut out))
                .unwrap();
            (out, n)
        };
        assert_eq!(run(1), run(3));
        let mut out = vec![0u8; 5];
        assert!(encode_image_u8(&src, 3, &m, &enc, &mut out).is_err());
        assert!(encode_image_u8(&src, 3, &m[..6], &enc, &mut vec![0u8; src.len()]).is_err());
    }
}
