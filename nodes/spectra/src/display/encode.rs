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

// The block loops index several parallel arrays by pixel on purpose (structure of arrays, so
// the compiler vectorises them).
#![allow(clippy::needless_range_loop)]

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

/// Buckets of the 8-bit table, indexed by the **bit pattern** of the linear value: the f32
/// exponent and the top 8 mantissa bits, i.e. buckets of constant *relative* width 2⁻⁸ from
/// 2⁻³² to 1 (32 octaves × 256; everything below 2⁻³² is bucket 0, 1.0 the last). Display
/// curves are power laws, whose code density per relative step, 255 · v · encode′(v), is at most
/// 255/γ ≈ 116 codes per unit of ln v at white (sRGB: 112) and falls towards black, so a bucket
/// spans at most ≈ 0.45 code: every bucket holds at most one decision threshold and ONE
/// comparison finishes the lookup — exact, with no float → int conversion and no branch.
/// (A uniform table on linear v cannot do this: a pure γ curve is infinitely steep at 0.)
pub const BUCKETS: usize = 32 * 256 + 1;
/// First exponent/mantissa prefix of bucket 1: (127 − 32) · 256, i.e. the value 2⁻³².
const BUCKET_BIAS: u32 = (127 - 32) << 8;
/// Storage of the bucket table: a power of two ≥ [`BUCKETS`], so that an index masked with
/// `STORE - 1` is provably in bounds (no check in the pixel loop); the tail is never read.
/// 2¹⁶, so that an index kept as a `u16` (the kernel's per-block index arrays) is in bounds by
/// its type; only the first [`BUCKETS`] entries are ever touched, so the cache footprint is
/// that of the used part.
const STORE: usize = 1 << 16;

/// One channel's 8-bit quantiser: code(v) = #{k ∈ 1..=255 : v ≥ t_k}, t_k = EOTF((k − ½)/255),
/// which for a monotone curve equals round(255 · encode(v)) exactly: the table introduces no
/// error at all (its only job is to say where to start counting; tested against the closed-form
/// curve). Thresholds are rounded up to the next f32 so the f32 comparison is exact.
#[derive(Clone, Debug)]
pub struct CodeTable {
    /// t[k] for k = 1..=255; t[0] = −∞ (unused), t[256] = +∞ (sentinel: code never exceeds 255).
    thresholds: [f32; 257],
    /// Code at the start of each bucket.
    bucket: Box<[u8; STORE]>,
    /// The next threshold after each bucket's start code, t[bucket[i] + 1]: the kernel's one
    /// comparison reads it with the same index as `bucket`, so the two loads are independent
    /// instead of chained (`bucket`, then `thresholds` at the loaded code).
    next: Box<[f32; STORE]>,
    /// Every bucket holds at most one threshold (true for every power-law curve; a measured LUT
    /// steeper than ~116 codes per unit of ln v falls back to a short scan).
    single: bool,
}

/// 2⁻³², the start of bucket 1.
const TINY: f32 = 2.328_306_4e-10;

/// The bucket of a value already clamped to [0, 1]: clamping once more to [2⁻³², 1] (float
/// max, which also turns −0.0 positive) puts the bit prefix in range, so the index needs no
/// integer clamps. Values below 2⁻³² all land in bucket 0 = [0, 2⁻³²] as they should.
#[inline(always)]
fn bucket_of(v: f32) -> usize {
    // A compare-select, not f32::max: one `maxss`, where IEEE maxNum costs four instructions.
    // NaN, negatives and −0.0 all take TINY (bucket 0).
    let v = if v > TINY { v } else { TINY };
    let i = (v.to_bits() >> 15) - BUCKET_BIAS;
    i as usize & (STORE - 1)
}

/// v clamped to [0, 1] with NaN → 0, as two compare-selects (one `maxss` and one `minss`
/// each), where f32::max/min's IEEE maxNum/minNum cost several instructions apiece in the hot
/// loop. −0.0 passes through; it compares equal to 0.0 everywhere below.
#[inline(always)]
fn clamp01(v: f32) -> f32 {
    let v = if v >= 0.0 { v } else { 0.0 };
    if v >= 1.0 {
        1.0
    } else {
        v
    }
}

impl CodeTable {
    fn new(transfer: &Transfer, c: usize) -> CodeTable {
        let mut thresholds = [0.0f32; 257];
        thresholds[0] = f32::NEG_INFINITY;
        thresholds[256] = f32::INFINITY;
        for (k, th) in thresholds.iter_mut().enumerate().take(256).skip(1) {
            let t = transfer.decode(c, (k as f64 - 0.5) / 255.0).max(0.0);
            *th = f32_at_or_above(t);
        }
        // Monotone curves give increasing thresholds; enforce it so the scan terminates on a
        // pathological LUT too.
        for k in 2..256 {
            if thresholds[k] < thresholds[k - 1] {
                thresholds[k] = thresholds[k - 1];
            }
        }
        // #{k ∈ 1..=255 : v ≥ t_k} on the (now monotone) thresholds: a binary search, so the
        // table costs O(BUCKETS · log 256) to build — it is built on every encode call.
        let count = |v: f32| thresholds[1..256].partition_point(|&t| v >= t);
        let mut bucket = Box::new([0u8; STORE]);
        let mut single = true;
        for (i, e) in bucket.iter_mut().take(BUCKETS).enumerate() {
            let i = i as u32;
            // The values v ≥ 0 with bucket_of(v) = i: [lo, hi].
            let lo = if i == 0 {
                0.0
            } else {
                f32::from_bits((i + BUCKET_BIAS) << 15)
            };
            let hi = if i as usize == BUCKETS - 1 {
                1.0
            } else {
                f32::from_bits(((i + 1 + BUCKET_BIAS) << 15) - 1)
            };
            let (a, b) = (count(lo), count(hi));
            single &= b <= a + 1;
            *e = a as u8;
        }
        let mut next = vec![f32::INFINITY; STORE]
            .into_boxed_slice()
            .try_into()
            .unwrap_or_else(|_| unreachable!("the vector has STORE entries"));
        let next_ref: &mut Box<[f32; STORE]> = &mut next;
        for (n, &b) in next_ref.iter_mut().zip(bucket.iter()).take(BUCKETS) {
            *n = thresholds[usize::from(b) + 1];
        }
        CodeTable {
            thresholds,
            bucket,
            next,
            single,
        }
    }

    /// The decision thresholds t_1 … t_255 (code(v) = #{k : v ≥ t_k} for v clamped to
    /// [0, 1]): for evaluators outside this kernel, e.g. `specgraph view`'s shader.
    pub fn thresholds(&self) -> &[f32] {
        &self.thresholds[1..256]
    }

    /// Whether one comparison after the table lookup is always enough (see the field).
    pub fn is_single(&self) -> bool {
        self.single
    }

    /// 8-bit code of a linear value: clamped to [0, 1], NaN → 0.
    #[inline(always)]
    pub fn code(&self, v: f32) -> u8 {
        // NaN → 0; −0.0 compares as 0.0 and `bucket_of` sends it to bucket 0.
        let v = clamp01(v);
        let base = self.bucket[bucket_of(v)];
        let mut code = base as usize + (v >= self.thresholds[base as usize + 1]) as usize;
        if !self.single {
            while code < 255 && v >= self.thresholds[code + 1] {
                code += 1;
            }
        }
        code as u8
    }
}

/// Everything the kernel needs besides the matrix: the per-channel 8-bit tables, the transfer
/// for the 16-bit and float paths, the gamut mode and the luminance row.
#[derive(Clone, Debug)]
pub struct DisplayEncoder {
    pub transfer: Transfer,
    pub gamut: Gamut,
    pub luminance: [f32; 3],
    /// One table per channel; curves that do not depend on the channel share one table (the
    /// kernel's working set stays in L1).
    tables: Vec<CodeTable>,
    table_of: [usize; 3],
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
        let (tables, table_of) = if matches!(transfer, Transfer::Lut(_)) {
            (
                (0..3).map(|c| CodeTable::new(&transfer, c)).collect(),
                [0, 1, 2],
            )
        } else {
            (vec![CodeTable::new(&transfer, 0)], [0, 0, 0])
        };
        DisplayEncoder {
            transfer,
            gamut,
            luminance: luminance.map(|v| v as f32),
            tables,
            table_of,
        }
    }

    /// The 8-bit table of channel `c` (0, 1, 2).
    #[inline(always)]
    pub fn table(&self, c: usize) -> &CodeTable {
        &self.tables[self.table_of[c.min(2)]]
    }

    /// 8-bit code of a linear value (clamped to [0, 1]; NaN → 0).
    #[inline(always)]
    pub fn code_u8(&self, c: usize, v: f32) -> u8 {
        self.table(c).code(v)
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
const CHUNK: usize = 16384;

#[inline(always)]
fn linear_rgb_dyn(m: &[f32], p: &[f32], n: usize) -> [f32; 3] {
    let mut o = [0.0f32; 3];
    for (r, out) in o.iter_mut().enumerate() {
        let row = &m[r * n..(r + 1) * n];
        let mut acc = 0.0f32;
        for (a, b) in row.iter().zip(p) {
            acc += a * b;
        }
        *out = acc;
    }
    o
}

/// Whether a linear RGB is out of gamut (NaN counts): branch-free, the comparisons are false
/// for NaN.
#[inline(always)]
fn outside(rgb: [f32; 3]) -> bool {
    let (lo, hi) = (-(GAMUT_EPS as f32), 1.0 + GAMUT_EPS as f32);
    !((rgb[0] >= lo) & (rgb[0] <= hi) & (rgb[1] >= lo) & (rgb[1] <= hi))
        | !((rgb[2] >= lo) & (rgb[2] <= hi))
}

#[inline(always)]
fn gamut_f32(rgb: [f32; 3], enc: &DisplayEncoder) -> ([f32; 3], bool) {
    let out = outside(rgb);
    if enc.gamut == Gamut::Clip || !out {
        // Clipping is done by the quantisers themselves (`CodeTable::code`, `Transfer::encode`
        // clamp to [0, 1] and send NaN to 0), so the common path does no f64 work.
        return (rgb, out);
    }
    let m = map_gamut(rgb.map(f64::from), enc.luminance, enc.gamut);
    (m.map(|v| v as f32), out)
}

/// The 8-bit kernel for C stored channels known at compile time: the 3×C matrix lives in
/// registers, the pixel is a fixed-size array (no bounds checks), each channel is one table
/// lookup and one comparison. Accumulation order is k = 0..C, the same as [`linear_rgb_dyn`],
/// so every specialisation gives the same bits.
/// Pixels per block of the 8-bit kernel: the block's linear RGB is kept in small stack arrays
/// (structure of arrays, in registers / L1 — not an image-sized buffer) so that the gamut test,
/// the clamps and the table indices run 4 lanes at a time; only the table lookups are scalar.
const BLOCK: usize = 16;

#[inline(always)]
fn u8_chunk<const C: usize>(m: &[f32], s: &[f32], o: &mut [u8], enc: &DisplayEncoder) -> usize {
    // Column-major with a zero fourth lane: rgb = Σ_k col_k · p_k is then a 4-wide multiply-add
    // per stored channel (the compiler packs the lanes), and each lane still sums k = 0..C in
    // order, so the bits equal the row-by-row dot products of `linear_rgb_dyn`.
    let mut col = [[0.0f32; 4]; C];
    for (k, c) in col.iter_mut().enumerate() {
        for r in 0..3 {
            c[r] = m[r * C + k];
        }
    }
    let (t0, t1, t2) = (enc.table(0), enc.table(1), enc.table(2));
    let (b0, b1, b2) = (&*t0.bucket, &*t1.bucket, &*t2.bucket);
    let (h0, h1, h2) = (&*t0.next, &*t1.next, &*t2.next);
    let clip = enc.gamut == Gamut::Clip;
    let mut n = 0usize;
    let linear = |p: &[f32; C]| {
        let mut acc = [0.0f32; 4];
        for k in 0..C {
            let x = p[k];
            for r in 0..4 {
                acc[r] += col[k][r] * x;
            }
        }
        [acc[0], acc[1], acc[2]]
    };
    let mut blocks_o = o.chunks_exact_mut(3 * BLOCK);
    let mut blocks_s = s.chunks_exact(C * BLOCK);
    for (ob, sb) in (&mut blocks_o).zip(&mut blocks_s) {
        let mut rgb = [[0.0f32; BLOCK]; 3];
        for (p, sp) in sb.chunks_exact(C).enumerate() {
            if let Ok(px) = <&[f32; C]>::try_from(sp) {
                let v = linear(px);
                rgb[0][p] = v[0];
                rgb[1][p] = v[1];
                rgb[2][p] = v[2];
            }
        }
        let mut any = false;
        for p in 0..BLOCK {
            let out = outside([rgb[0][p], rgb[1][p], rgb[2][p]]);
            n += out as usize;
            any |= out;
        }
        if any && !clip {
            for p in 0..BLOCK {
                let v = [rgb[0][p], rgb[1][p], rgb[2][p]];
                if outside(v) {
                    let g = map_gamut(v.map(f64::from), enc.luminance, enc.gamut);
                    for c in 0..3 {
                        rgb[c][p] = g[c] as f32;
                    }
                }
            }
        }
        let mut idx = [[0u16; BLOCK]; 3];
        for c in 0..3 {
            for p in 0..BLOCK {
                let v = clamp01(rgb[c][p]);
                rgb[c][p] = v;
                idx[c][p] = bucket_of(v) as u16;
            }
        }
        for (p, op) in ob.chunks_exact_mut(3).enumerate() {
            let (i0, i1, i2) = (
                usize::from(idx[0][p]),
                usize::from(idx[1][p]),
                usize::from(idx[2][p]),
            );
            op[0] = b0[i0] + (rgb[0][p] >= h0[i0]) as u8;
            op[1] = b1[i1] + (rgb[1][p] >= h1[i1]) as u8;
            op[2] = b2[i2] + (rgb[2][p] >= h2[i2]) as u8;
        }
    }
    // The last partial block, pixel by pixel (same arithmetic).
    for (op, sp) in blocks_o
        .into_remainder()
        .chunks_exact_mut(3)
        .zip(blocks_s.remainder().chunks_exact(C))
    {
        let Ok(px) = <&[f32; C]>::try_from(sp) else {
            continue;
        };
        let mut rgb = linear(px);
        let out = outside(rgb);
        n += out as usize;
        if out && !clip {
            rgb = map_gamut(rgb.map(f64::from), enc.luminance, enc.gamut).map(|v| v as f32);
        }
        op[0] = single_code(b0, h0, rgb[0]);
        op[1] = single_code(b1, h1, rgb[1]);
        op[2] = single_code(b2, h2, rgb[2]);
    }
    n
}

/// [`CodeTable::code`] for a table whose buckets hold at most one threshold, on the table's
/// arrays hoisted out of the pixel loop.
#[inline(always)]
fn single_code(bucket: &[u8; STORE], next: &[f32; STORE], v: f32) -> u8 {
    let v = clamp01(v);
    let i = bucket_of(v);
    bucket[i] + (v >= next[i]) as u8
}

/// The 8-bit kernel at the channel count `c`: a specialisation for 1..=17 stored channels, the
/// generic loop beyond.
#[inline(always)]
fn u8_chunk_any(m: &[f32], s: &[f32], o: &mut [u8], c: usize, enc: &DisplayEncoder) -> usize {
    macro_rules! dispatch {
        ($($c:literal)*) => {
            match c {
                $($c => u8_chunk::<$c>(m, s, o, enc),)*
                _ => u8_chunk_dyn(m, s, o, c, enc),
            }
        };
    }
    dispatch!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17)
}

/// [`u8_chunk_any`] compiled for AVX2 (chosen at run time, so the binary still runs on any
/// x86-64): twice the lanes for the block loops. The bits are the same as the baseline build's:
/// Rust never contracts a·b + c into an FMA, and every lane sums k = 0..C in the same order.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn u8_chunk_avx2(
    m: &[f32],
    s: &[f32],
    o: &mut [u8],
    c: usize,
    enc: &DisplayEncoder,
) -> usize {
    u8_chunk_any(m, s, o, c, enc)
}

fn u8_chunk_dyn(m: &[f32], s: &[f32], o: &mut [u8], c: usize, enc: &DisplayEncoder) -> usize {
    let mut n = 0;
    for (op, sp) in o.chunks_exact_mut(3).zip(s.chunks_exact(c)) {
        let (rgb, out) = gamut_f32(linear_rgb_dyn(m, sp, c), enc);
        n += out as usize;
        op[0] = enc.code_u8(0, rgb[0]);
        op[1] = enc.code_u8(1, rgb[1]);
        op[2] = enc.code_u8(2, rgb[2]);
    }
    n
}

/// The fused Step B display kernel, 8-bit: `out[3p..3p+3] = quantise(transfer(gamut(M · src_p)))`
/// for every pixel p of `src` (interleaved, `channels` per pixel). `matrix` is row-major
/// 3 × channels and already holds everything linear (reconstruction, × E(λ), CMFs,
/// XYZ → RGB, adaptation, 1/Y_white: the image's whole pending map). Writes the codes directly,
/// no intermediate buffer. Returns the number of pixels whose linear RGB was out of gamut.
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
            if !enc.tables.iter().all(CodeTable::is_single) {
                return u8_chunk_dyn(matrix, s, o, channels, enc);
            }
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above).
                return unsafe { u8_chunk_avx2(matrix, s, o, channels, enc) };
            }
            u8_chunk_any(matrix, s, o, channels, enc)
        })
        .collect();
    Ok(counts.iter().sum())
}

/// The number of pixels whose linear RGB `M · src_p` is out of gamut (the `display` node's
/// `gamut` report for a deferred image): one read-only pass, integer counts per fixed chunk.
pub fn count_out_of_gamut(
    src: &[f32],
    channels: usize,
    matrix: &[f32],
) -> Result<usize, EncodeError> {
    check_shapes(
        src.len(),
        channels,
        matrix.len(),
        src.len() / channels.max(1) * 3,
    )?;
    // The common channel counts get a loop the compiler unrolls: on the relight path this
    // count is the one pass over the pixels before the sink's.
    let count: fn(&[f32], &[f32]) -> usize = match channels {
        3 => count_outside_n::<3>,
        6 => count_outside_n::<6>,
        8 => count_outside_n::<8>,
        _ => |s, m| {
            let n = m.len() / 3;
            s.chunks_exact(n)
                .filter(|p| outside(linear_rgb_dyn(m, p, n)))
                .count()
        },
    };
    let counts: Vec<usize> = src
        .par_chunks(CHUNK * channels)
        .map(|s| count(s, matrix))
        .collect();
    Ok(counts.iter().sum())
}

/// Out-of-gamut pixels of `N`-channel `src` under the 3×`N` `matrix`: the same sums, in the
/// same order, as [`linear_rgb_dyn`].
fn count_outside_n<const N: usize>(src: &[f32], matrix: &[f32]) -> usize {
    let mut rows = [[0f32; N]; 3];
    for (r, row) in rows.iter_mut().enumerate() {
        row.copy_from_slice(&matrix[r * N..(r + 1) * N]);
    }
    let (pixels, _) = src.as_chunks::<N>();
    pixels
        .iter()
        .filter(|p| {
            let rgb = rows.map(|row| {
                let mut acc = 0.0f32;
                for k in 0..N {
                    acc += row[k] * p[k];
                }
                acc
            });
            outside(rgb)
        })
        .count()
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
mod tests;
