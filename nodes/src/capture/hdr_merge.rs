//! `hdr_merge` — merge bracketed exposures into a linear HDR camera-RGB image
//! (Debevec & Malik 1997, "Recovering High Dynamic Range Radiance Maps from Photographs").
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `white` | `None` | exposure normalisation: `None` keeps the response's relative units; `Patch(x: .., y: .., width: .., height: .., reflectance: ..)` scales the whole image (one factor, all channels, so the camera's white balance is kept) so that the mean of the brightest channel over that pixel rectangle (row 0 at the top) equals `reflectance` — photograph a white or grey card of known reflectance; then a perfect white reflector reads 1 in the brightest channel, as `wiener_matrix` expects; `Scale(k)`: one given factor; `Auto(percentile: 99.0, reflectance: 0.9)`: the factor that puts that percentile of the pixels' brightest channel at `reflectance` (no card: the scene's brightest 1 % taken as lit white). The run report notes the factor used and the saturated and black pixel counts |
//! | `response` | `Recover(lambda: 50.0, samples: 300)` | how code values map to exposure: `Recover(lambda, samples)` solves for the response (D&M §2.1); `Csv("path")` reads one (`code,R,G,B` of relative exposure, as `hdr_merge.response` and `synthetic_capture` write it); `Gamma(2.2)`: exposure = (Z/Zmax)^γ; `Linear` |
//! | `weights` | `Snr` | the merge's weight per code: `Snr`, w(z) = hat(z) / g′(z)² (below), or `Hat`, D&M's hat alone |
//! | `align` | `Mtb(max_bits: 6, exclude: 4, subpixel: false)` | Ward's median threshold bitmaps as OpenCV's AlignMTB (`align.rs`), whole-pixel shifts up to ±63 px onto the middle exposure, noted in the run report per exposure and kept in the image's `alignment_shifts` attribute; a frame no shift can be trusted for (too dark or too bright: under 5 % of its pixels clearly on a side of its median that can hold any; or a best shift not clearly better than none, above 0.95 of its cost) is kept in place with a warning; a tripod series measures zero shift. `subpixel: true` refines each shift to a fraction of a pixel (least squares on the grey images, `align::subpixel_shifts`) and interpolates the merge bilinearly there (canon_550d: 11.99 → 11.29 codes of leave-one-out error; off by default because on the shipped tripod bracket's noisy short frames it measures spurious fractions). `None` uses the frames as they are |
//! | `ghosts` | `Off` | `Suppress(tolerance: 0.1)`: per pixel, an exposure whose ln radiance differs from the reference exposure's by more than `tolerance` (+ two codes of noise) is left out (moving people, leaves); the count of such pixels is noted |
//! | `refine` | `None` | `Robertson(iterations: .., pixels: ..)`: after `Recover`'s solve, alternate merging a grid of `pixels` pixels and re-estimating g per code (8-bit stacks) |
//! | `monotone` | `false` | force the recovered curve non-decreasing (pool adjacent violators) |
//!
//! Input `exposures` (from `load_exposures` or `synthetic_capture`). Outputs: `out`, the linear
//! camera-RGB radiance map (`CameraRgb { camera }`; grey stacks give one channel `Y`), in relative
//! units (with `Recover`, g(Zmid) = 0: the middle code at 1 s is 1); `response`, a Table
//! `code,R,G,B` of the relative exposure e^g(Z) per code (256 rows; a 16-bit stack's codes are
//! binned by 256 for `Recover`). The response table is not affected by `white`.
//!
//! The merge is D&M eq. 6, per pixel and channel:
//! ln E = Σ_j w(Z_j) (g(Z_j) − ln Δt_j) / Σ_j w(Z_j). D&M's weight is the hat h(z) = z − Zmin
//! for z ≤ Zmid, Zmax − z above (`Hat`). It treats every code as equally trustworthy, but a
//! code's share of the error in ln E is not uniform: one quantisation step moves ln E by g′(z),
//! which for a gamma-like response is ~γ/z, ten times more at code 20 than at 200, and the
//! relative shot noise falls as 1/√exposure too. `Snr` (the default) weighs each code by the
//! inverse of that variance, w(z) = h(z) / g′(z)² (g′ by central differences of the response in
//! use), in the spirit of Robertson, Borman & Stevenson (2003) and Granados et al. (2010): the
//! longest exposure below the knee dominates, the hat still takes w to 0 at Zmin and Zmax, and a
//! response's shoulder (large g′) is trusted less. On the issue's synthetic brackets it halves
//! the error (docs/capture_tables.md), and it makes the true response (`Csv`) beat a recovered
//! one, as it should. The response solve (`Recover`) keeps D&M's hat (their eq. 3). A pixel whose codes all have weight 0 is saturated (some code at
//! Zmax: its value is taken from the shortest exposure, a lower bound) or black (from the longest,
//! an upper bound); both are counted and reported as warnings, never NaN or 0.

use std::path::PathBuf;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use specgraph_core::{
    Cell, ChannelLayout, EvalContext, ExposureStack, Image, Inputs, Node, NodeError, Outputs,
    PortSpec, PortType, Table, Value,
};

pub const DOC: &str = "Merges bracketed exposures into linear camera RGB (Debevec & Malik 1997): the \
response is recovered (`Recover(lambda, samples)`: least squares with a smoothness term, hat weights, \
deterministic well-spread samples), read (`Csv(path)`), or assumed (`Gamma(g)`, `Linear`); weighted \
log-domain merge (`weights: Snr`, the hat over the response's squared slope, or D&M's `Hat`); pixels saturated or black in every exposure are counted and reported.";

/// How code values relate to exposure.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Response {
    /// Solve for g = ln f⁻¹ (D&M eq. 3) with smoothness weight `lambda` on `samples` pixels.
    Recover { lambda: f64, samples: usize },
    /// A table `code,<channel>…` of relative exposure per code (linear, not log).
    Csv(PathBuf),
    /// exposure = (Z / Zmax)^γ.
    Gamma(f64),
    /// exposure = Z / Zmax.
    Linear,
}

impl Default for Response {
    fn default() -> Self {
        Response::Recover {
            lambda: 50.0,
            samples: 300,
        }
    }
}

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
    fn check(&self) -> Result<(), String> {
        match self {
            White::None => Ok(()),
            White::Scale(k) if !(k.is_finite() && *k > 0.0) => {
                Err(format!("white: Scale must be positive, got {k}"))
            }
            White::Scale(_) => Ok(()),
            White::Auto {
                percentile,
                reflectance,
            } => {
                if !(0.0..=100.0).contains(percentile) {
                    Err(format!(
                        "white: Auto percentile must be in 0..=100, got {percentile}"
                    ))
                } else if !(reflectance.is_finite() && *reflectance > 0.0) {
                    Err(format!(
                        "white: reflectance must be positive, got {reflectance}"
                    ))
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
                    Err("white: the Patch is empty (width and height must be ≥ 1)".into())
                } else if !(reflectance.is_finite() && *reflectance > 0.0) {
                    Err(format!(
                        "white: reflectance must be positive, got {reflectance}"
                    ))
                } else {
                    Ok(())
                }
            }
        }
    }

    /// The factor that maps `img` to the reference scale (1 for `None`).
    pub fn factor(&self, img: &Image) -> Result<f64, String> {
        self.check()?;
        if let White::Scale(k) = self {
            return Ok(*k);
        }
        if let White::Auto {
            percentile,
            reflectance,
        } = self
        {
            let ch = img.stored_channels();
            let mut peaks: Vec<f32> = img
                .data
                .chunks_exact(ch.max(1))
                .map(|p| p.iter().copied().fold(0.0f32, f32::max))
                .filter(|v| v.is_finite())
                .collect();
            if peaks.is_empty() {
                return Err("white: Auto on an empty image".into());
            }
            // Nearest rank on the sorted values: deterministic, no interpolation.
            peaks.sort_by(f32::total_cmp);
            let i = ((peaks.len() - 1) as f64 * percentile / 100.0).round() as usize;
            let v = f64::from(peaks[i]);
            if v.is_nan() || v <= 0.0 {
                return Err(format!(
                    "white: the {percentile}th percentile of the merged image is {v}; it cannot set the scale"
                ));
            }
            return Ok(reflectance / v);
        }
        let White::Patch {
            x,
            y,
            width,
            height,
            reflectance,
        } = self
        else {
            return Ok(1.0);
        };
        let (x1, y1) = (x.saturating_add(*width), y.saturating_add(*height));
        if x1 > img.width || y1 > img.height {
            return Err(format!(
                "white: Patch x {x}..{x1}, y {y}..{y1} is outside the {}×{} image",
                img.width, img.height
            ));
        }
        let ch = img.stored_channels();
        // Per-channel sums in f64, sequentially: deterministic for any thread count.
        let mut sums = vec![0.0f64; ch];
        for row in *y..y1 {
            for col in *x..x1 {
                let p = (row * img.width + col) * ch;
                for (c, s) in sums.iter_mut().enumerate() {
                    *s += f64::from(img.data[p + c]);
                }
            }
        }
        let n = (width * height) as f64;
        let brightest = sums.iter().map(|s| s / n).fold(0.0, f64::max);
        if !(brightest.is_finite() && brightest > 0.0) {
            return Err(format!(
                "white: the Patch at x {x}, y {y} is black ({brightest}); it cannot set the scale"
            ));
        }
        Ok(reflectance / brightest)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct HdrMerge {
    pub response: Response,
    pub white: White,
    pub weights: Weights,
    pub align: Align,
    pub ghosts: Ghosts,
    pub refine: Refine,
    pub monotone: bool,
}

/// Refinement of a recovered response on many pixels (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Refine {
    /// D&M's solve on its samples alone.
    #[default]
    None,
    /// Robertson-style alternation (Robertson, Borman & Stevenson 2003, in the log domain):
    /// `iterations` rounds of merging `pixels` grid pixels with the current curve, then setting
    /// g(z) to the mean of ln(E·Δt) over every observation of code z.
    Robertson { iterations: u32, pixels: usize },
}

/// Alignment of handheld brackets before the merge (`align.rs`).
///
/// On by default (OpenCV's AlignMTB settings), as in the HDR merges of photo tools: a tripod
/// series measures zero shift and is unchanged. Frames no shift can be trusted for (the
/// nearly black shortest exposure of a bracket, whose plain MTB shift is spurious) are kept in
/// place, with a warning.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Align {
    /// The exposures are used as they are (a tripod, or aligned elsewhere).
    None,
    /// Ward's median threshold bitmaps, as OpenCV's AlignMTB: `max_bits` pyramid levels (shifts
    /// up to ±(2^max_bits − 1) px), pixels within `exclude` codes of the median left out.
    Mtb {
        max_bits: u32,
        exclude: u8,
        /// Refine each whole-pixel shift to a fraction of a pixel (`align.rs`,
        /// `subpixel_shifts`) and interpolate the merge bilinearly there.
        #[serde(default)]
        subpixel: bool,
    },
}

impl Default for Align {
    fn default() -> Self {
        Align::OPENCV_DEFAULTS
    }
}

impl Align {
    /// OpenCV AlignMTB's defaults.
    pub const OPENCV_DEFAULTS: Align = Align::Mtb {
        max_bits: 6,
        exclude: 4,
        subpixel: false,
    };
}

/// Ghost suppression (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub enum Ghosts {
    /// Every usable exposure of a pixel is merged.
    #[default]
    Off,
    /// An exposure whose ln radiance at a pixel differs from the reference exposure's by more
    /// than `tolerance` (plus two codes of noise of each) is left out of that pixel.
    Suppress { tolerance: f64 },
}

/// The merge's weight per code (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Weights {
    /// w(z) = h(z) / g′(z)²: the hat times the inverse of the quantisation variance of ln E.
    #[default]
    Snr,
    /// D&M 1997's hat h(z) alone.
    Hat,
}

/// The weight of every code 0..=max of one channel's response `g` (module doc).
fn weight_table(g: &[f64], max: u32, weights: Weights) -> Vec<f64> {
    (0..=max as usize)
        .map(|z| {
            let h = hat(z as u32, max);
            if weights == Weights::Hat || h == 0.0 {
                return h;
            }
            let (a, b) = (z.saturating_sub(1), (z + 1).min(g.len() - 1));
            let slope = (g[b] - g[a]) / (b - a) as f64;
            if slope.is_finite() && slope > 0.0 {
                h / (slope * slope)
            } else {
                0.0
            }
        })
        .collect()
}

/// Number of response levels solved for by `Recover` (8-bit codes; 16-bit codes are binned).
pub const LEVELS: usize = 256;

/// The hat weight of D&M §2.1 on codes 0..=max.
pub fn hat(z: u32, max: u32) -> f64 {
    let z = z.min(max);
    if 2 * z <= max {
        f64::from(z)
    } else {
        f64::from(max - z)
    }
}

fn level(z: u16, bit_depth: u32) -> usize {
    if bit_depth == 8 {
        usize::from(z).min(LEVELS - 1)
    } else {
        usize::from(z >> 8)
    }
}

/// Deterministic, well-spread sample pixels for channel `c`: candidates on a regular grid
/// (about 4096 of them), bucketed by their code in the middle exposure, then taken round-robin
/// over the buckets in code order so every part of the response gets samples (D&M §2.1 asks for
/// pixels spread over the range). Candidates with fewer than two usable (non-zero weight) codes
/// are skipped: they would leave their ln E unconstrained.
pub fn select_samples(stack: &ExposureStack, c: usize, n: usize) -> Vec<usize> {
    let first = &stack.exposures[0];
    let (w, h, ch) = (first.width, first.height, first.channels);
    let max = u32::from(if first.bit_depth == 8 {
        255u16
    } else {
        u16::MAX
    });
    let stride = (((w * h) as f64 / 4096.0).sqrt().floor() as usize).max(1);
    let mid = &stack.exposures[stack.exposures.len() / 2];
    let mut buckets: Vec<Vec<usize>> = vec![Vec::new(); LEVELS];
    let mut y = stride / 2;
    while y < h {
        let mut x = stride / 2;
        while x < w {
            let p = y * w + x;
            let usable = stack
                .exposures
                .iter()
                .filter(|e| hat(u32::from(e.data[p * ch + c]), max) > 0.0)
                .count();
            if usable >= 2 {
                buckets[level(mid.data[p * ch + c], first.bit_depth)].push(p);
            }
            x += stride;
        }
        y += stride;
    }
    let mut out = Vec::with_capacity(n);
    let mut round = 0;
    while out.len() < n {
        let mut any = false;
        for b in &buckets {
            if let Some(&p) = b.get(round) {
                any = true;
                out.push(p);
                if out.len() == n {
                    break;
                }
            }
        }
        if !any {
            break;
        }
        round += 1;
    }
    out
}

/// Solve D&M eq. 3 for one channel: minimise
/// Σ_ij [w(Z_ij)(g(Z_ij) − ln E_i − ln Δt_j)]² + λ Σ_z [w(z) g''(z)]², with g(Zmid) = 0,
/// by the normal equations (assembled from the sparse rows) and Cholesky, SVD as a fallback.
/// Returns g on the [`LEVELS`] levels.
pub fn recover_response(
    stack: &ExposureStack,
    c: usize,
    lambda: f64,
    samples: usize,
) -> Result<Vec<f64>, String> {
    let first = &stack.exposures[0];
    let ch = first.channels;
    let bit = first.bit_depth;
    let pix = select_samples(stack, c, samples);
    if pix.len() < 2 {
        return Err(
            "too few usable pixels to recover the response (the stack is flat or clipped)".into(),
        );
    }
    let n = LEVELS;
    let m = n + pix.len();
    let mut ata = DMatrix::<f64>::zeros(m, m);
    let mut atb = DVector::<f64>::zeros(m);
    let mut add_row = |entries: &[(usize, f64)], rhs: f64| {
        for &(i, vi) in entries {
            atb[i] += vi * rhs;
            for &(j, vj) in entries {
                ata[(i, j)] += vi * vj;
            }
        }
    };
    let wl = |lv: usize| hat(lv as u32, (n - 1) as u32);
    for (i, &p) in pix.iter().enumerate() {
        for e in &stack.exposures {
            let lv = level(e.data[p * ch + c], bit);
            let wz = wl(lv);
            if wz > 0.0 {
                add_row(&[(lv, wz), (n + i, -wz)], wz * e.time.ln());
            }
        }
    }
    add_row(&[(n / 2, 1.0)], 0.0);
    for z in 1..n - 1 {
        let s = lambda * wl(z);
        add_row(&[(z - 1, s), (z, -2.0 * s), (z + 1, s)], 0.0);
    }
    let x = match ata.clone().cholesky() {
        Some(chol) => chol.solve(&atb),
        None => {
            let svd = ata.svd(true, true);
            let tol = 1e-12 * svd.singular_values.max();
            svd.solve(&atb, tol)
                .map_err(|e| format!("cannot solve for the response: {e}"))?
        }
    };
    let g: Vec<f64> = x.iter().take(n).copied().collect();
    if g.iter().any(|v| !v.is_finite()) {
        return Err("the recovered response is not finite".into());
    }
    Ok(g)
}

/// Robertson-style refinement of 8-bit curves `g[c]` (module doc): `pixels` pixels on a
/// regular grid; each round merges them with the current curves and the merge weights, then
/// sets g(z), for the codes 1..=254, to the mean of ln E + ln Δt over the observations of z
/// (codes seen fewer than 8 times keep their value), and re-anchors g(128) = 0 as D&M do.
/// Sequential sums in a fixed order: deterministic.
fn refine_robertson(
    stack: &ExposureStack,
    g: &mut [Vec<f64>],
    weights: Weights,
    iterations: u32,
    pixels: usize,
) {
    let first = &stack.exposures[0];
    let (w, h, ch) = (first.width, first.height, first.channels);
    let stride = (((w * h) as f64 / pixels.max(1) as f64).sqrt().floor() as usize).max(1);
    let grid: Vec<usize> = (stride / 2..h)
        .step_by(stride)
        .flat_map(|y| (stride / 2..w).step_by(stride).map(move |x| y * w + x))
        .collect();
    let ln_t: Vec<f64> = stack.exposures.iter().map(|e| e.time.ln()).collect();
    for _ in 0..iterations {
        for (c, gc) in g.iter_mut().enumerate() {
            let wt = weight_table(gc, 255, weights);
            let mut sum = vec![0.0f64; LEVELS];
            let mut count = vec![0usize; LEVELS];
            for &p in &grid {
                let (mut num, mut den) = (0.0, 0.0);
                for (j, e) in stack.exposures.iter().enumerate() {
                    let z = usize::from(e.data[p * ch + c]);
                    num += wt[z] * (gc[z] - ln_t[j]);
                    den += wt[z];
                }
                if den <= 0.0 {
                    continue;
                }
                let ln_e = num / den;
                for (j, e) in stack.exposures.iter().enumerate() {
                    let z = usize::from(e.data[p * ch + c]);
                    sum[z] += ln_e + ln_t[j];
                    count[z] += 1;
                }
            }
            for ((v, s), &n) in gc.iter_mut().zip(&sum).zip(&count).take(LEVELS - 1).skip(1) {
                if n >= 8 {
                    *v = s / n as f64;
                }
            }
            let mid = gc[LEVELS / 2];
            gc.iter_mut().for_each(|v| *v -= mid);
        }
    }
}

/// The least-squares non-decreasing fit to `g` (pool adjacent violators).
fn make_monotone(g: &mut [f64]) {
    let mut blocks: Vec<(f64, usize)> = Vec::with_capacity(g.len());
    for &v in g.iter() {
        blocks.push((v, 1));
        while blocks.len() > 1 && blocks[blocks.len() - 2].0 > blocks[blocks.len() - 1].0 {
            let (b, nb) = blocks.pop().unwrap_or((0.0, 0));
            let (a, na) = blocks.pop().unwrap_or((0.0, 0));
            blocks.push(((a * na as f64 + b * nb as f64) / (na + nb) as f64, na + nb));
        }
    }
    let mut i = 0;
    for (v, n) in blocks {
        g[i..i + n].iter_mut().for_each(|x| *x = v);
        i += n;
    }
}

/// Per-channel g = ln(exposure) for every code 0..=max.
struct Curves {
    /// `g[c][z]`.
    g: Vec<Vec<f64>>,
}

fn log_table(values: &[f64]) -> Vec<f64> {
    // Non-positive exposures (code 0 of a linear table) are taken as half the smallest positive
    // one, so ln stays finite; their hat weight is 0 anyway.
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
fn expand_levels(g_levels: &[f64], bit_depth: u32) -> Vec<f64> {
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

/// Read a response CSV: `code,<ch1>[,<ch2>,<ch3>]`, codes strictly increasing; exposures are
/// linearly interpolated in ln between listed codes and held beyond them.
fn read_response_csv(
    path: &std::path::Path,
    channels: usize,
    max: usize,
) -> Result<Vec<Vec<f64>>, NodeError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| NodeError::file(path, format!("cannot read: {e}")))?;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header = rdr
        .headers()
        .map_err(|e| NodeError::file(path, format!("bad header: {e}")))?
        .clone();
    let cols = header.len().saturating_sub(1);
    if header.get(0) != Some("code") || !(cols == 1 || cols == channels) {
        return Err(NodeError::file(
            path,
            format!(
                "line 1: expected `code` then 1 or {channels} channel columns, found {:?}",
                header.iter().collect::<Vec<_>>()
            ),
        ));
    }
    let mut codes: Vec<f64> = Vec::new();
    let mut vals: Vec<Vec<f64>> = vec![Vec::new(); cols];
    for (k, rec) in rdr.records().enumerate() {
        let line = k + 2;
        let rec = rec.map_err(|e| NodeError::file(path, format!("line {line}: {e}")))?;
        if rec.len() != cols + 1 {
            return Err(NodeError::file(
                path,
                format!(
                    "line {line}: {} fields, the header has {}",
                    rec.len(),
                    cols + 1
                ),
            ));
        }
        for (j, f) in rec.iter().enumerate() {
            let v: f64 = f.parse().map_err(|_| {
                NodeError::file(
                    path,
                    format!("line {line}, column {}: `{f}` is not a number", j + 1),
                )
            })?;
            if j == 0 {
                if codes.last().is_some_and(|&p| v <= p) {
                    return Err(NodeError::file(
                        path,
                        format!("line {line}, column 1: codes must increase"),
                    ));
                }
                codes.push(v);
            } else {
                vals[j - 1].push(v);
            }
        }
    }
    if codes.len() < 2 {
        return Err(NodeError::file(path, "needs at least 2 codes"));
    }
    let curves: Vec<Vec<f64>> = vals
        .iter()
        .map(|v| {
            let lg = log_table(v);
            (0..=max)
                .map(|z| crate::spectral::resample::interp_linear(&codes, &lg, z as f64))
                .collect()
        })
        .collect();
    Ok(if cols == 1 {
        vec![curves[0].clone(); channels]
    } else {
        curves
    })
}

/// Counts of the pixels no exposure saw properly, and of those where ghost suppression left
/// an exposure out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MergeStats {
    pub saturated: usize,
    pub black: usize,
    pub ghosts: usize,
}

/// |g′(z)| by central differences (one-sided at the ends): ln E per code.
fn slope_table(g: &[f64]) -> Vec<f64> {
    (0..g.len())
        .map(|z| {
            let (a, b) = (z.saturating_sub(1), (z + 1).min(g.len() - 1));
            if b > a {
                ((g[b] - g[a]) / (b - a) as f64).abs()
            } else {
                0.0
            }
        })
        .collect()
}

/// D&M eq. 6 per pixel and channel (module doc), deterministic for any thread count. With
/// `ghost_tolerance`, each pixel first picks its reference: the exposure nearest the middle one
/// that is usable (weight > 0) in every channel; an exposure whose ln E differs from the
/// reference's in some channel by more than the tolerance plus two codes' worth of each
/// (2·|g′|, the quantisation and noise allowance) is left out of that pixel.
fn merge(
    stack: &ExposureStack,
    fractions: &[(f64, f64)],
    curves: &Curves,
    weights: Weights,
    ghost_tolerance: Option<f64>,
) -> (Vec<f32>, MergeStats) {
    use rayon::prelude::*;
    let first = &stack.exposures[0];
    let (w, h, ch) = (first.width, first.height, first.channels);
    let max = if first.bit_depth == 8 { 255u32 } else { 65535 };
    let n = stack.exposures.len();
    let ln_t: Vec<f64> = stack.exposures.iter().map(|e| e.time.ln()).collect();
    let (shortest, longest) = (0, n - 1);
    let wtab: Vec<Vec<f64>> = curves
        .g
        .iter()
        .map(|g| weight_table(g, max, weights))
        .collect();
    let dg: Vec<Vec<f64>> = curves.g.iter().map(|g| slope_table(g)).collect();
    // Candidate references, nearest the middle exposure first (shorter first on ties).
    let pivot = n / 2;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&j| (j.abs_diff(pivot), j));
    let mut out = vec![0f32; w * h * ch];
    let flags: Vec<(bool, bool, bool)> = out
        .par_chunks_mut(w * ch)
        .enumerate()
        .flat_map_iter(|(y, row)| {
            let mut f = Vec::with_capacity(w);
            let mut keep = vec![true; n];
            for x in 0..w {
                let p = y * w + x;
                let (mut sat, mut blk, mut ghost) = (false, false, false);
                keep.iter_mut().for_each(|k| *k = true);
                let code = |j: usize, c: usize| usize::from(stack.exposures[j].data[p * ch + c]);
                if let Some(tol) = ghost_tolerance {
                    let usable = |j: usize| (0..ch).all(|c| wtab[c][code(j, c)] > 0.0);
                    if let Some(&r) = order.iter().find(|&&j| usable(j)) {
                        for (j, k) in keep.iter_mut().enumerate() {
                            if j == r {
                                continue;
                            }
                            *k = (0..ch).all(|c| {
                                let (zj, zr) = (code(j, c), code(r, c));
                                if wtab[c][zj] == 0.0 {
                                    return true;
                                }
                                let d = (curves.g[c][zj] - ln_t[j]) - (curves.g[c][zr] - ln_t[r]);
                                d.abs() <= tol + 2.0 * (dg[c][zj] + dg[c][zr])
                            });
                            ghost |= !*k;
                        }
                    }
                }
                for c in 0..ch {
                    let (mut num, mut den) = (0.0, 0.0);
                    let mut any_max = false;
                    for (j, &kept) in keep.iter().enumerate() {
                        let z = code(j, c);
                        any_max |= z as u32 >= max;
                        if !kept {
                            continue;
                        }
                        let (fx, fy) = fractions.get(j).copied().unwrap_or((0.0, 0.0));
                        if (fx, fy) == (0.0, 0.0) {
                            let wz = wtab[c][z];
                            num += wz * (curves.g[c][z] - ln_t[j]);
                            den += wz;
                        } else {
                            // Sub-pixel remainder: the weight and the weighted ln E of the
                            // source point (x − fx, y − fy) interpolated bilinearly from its 4
                            // pixels, so a clipped or black neighbour adds nothing (its weight
                            // is 0) and outside the frame is no data.
                            let (sx, sy) = (x as f64 - fx, y as f64 - fy);
                            let (x0, y0) = (sx.floor(), sy.floor());
                            let (tx, ty) = (sx - x0, sy - y0);
                            for (qx, qy, b) in [
                                (x0, y0, (1.0 - tx) * (1.0 - ty)),
                                (x0 + 1.0, y0, tx * (1.0 - ty)),
                                (x0, y0 + 1.0, (1.0 - tx) * ty),
                                (x0 + 1.0, y0 + 1.0, tx * ty),
                            ] {
                                if b == 0.0
                                    || qx < 0.0
                                    || qy < 0.0
                                    || qx >= w as f64
                                    || qy >= h as f64
                                {
                                    continue;
                                }
                                let q = qy as usize * w + qx as usize;
                                let zq = usize::from(stack.exposures[j].data[q * ch + c]);
                                let wz = b * wtab[c][zq];
                                num += wz * (curves.g[c][zq] - ln_t[j]);
                                den += wz;
                            }
                        }
                    }
                    let ln_e = if den > 0.0 {
                        num / den
                    } else if any_max {
                        sat = true;
                        curves.g[c][code(shortest, c)] - ln_t[shortest]
                    } else {
                        blk = true;
                        curves.g[c][code(longest, c)] - ln_t[longest]
                    };
                    row[x * ch + c] = ln_e.exp() as f32;
                }
                f.push((sat, blk, ghost));
            }
            f
        })
        .collect();
    let stats = MergeStats {
        saturated: flags.iter().filter(|f| f.0).count(),
        black: flags.iter().filter(|f| f.1 && !f.0).count(),
        ghosts: flags.iter().filter(|f| f.2).count(),
    };
    (out, stats)
}

/// Merge a stack with a response model; returns the image, the per-level response table and
/// the counts. Shared by the node and the benchmark.
pub fn merge_stack(
    stack: &ExposureStack,
    response: &Response,
    base: &std::path::Path,
) -> Result<(Image, Table, MergeStats), NodeError> {
    merge_stack_weighted(stack, response, Weights::default(), base)
}

/// [`merge_stack`] with a choice of merge weights.
pub fn merge_stack_weighted(
    stack: &ExposureStack,
    response: &Response,
    weights: Weights,
    base: &std::path::Path,
) -> Result<(Image, Table, MergeStats), NodeError> {
    let node = HdrMerge {
        response: response.clone(),
        weights,
        align: Align::None,
        ..Default::default()
    };
    merge_aligned(stack, &[], &node, base)
}

/// What [`HdrMerge::run`] produced besides the image and the response table.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MergeReport {
    pub stats: MergeStats,
    /// The shift (dx, dy) that moved each exposure (in stack order) onto the reference.
    pub shifts: Vec<(i64, i64)>,
    /// The shift of each exposure with its sub-pixel part (`subpixel: true`; else `shifts`).
    pub subpixel: Vec<(f64, f64)>,
    /// Exposures alignment left in place: no shift could be trusted (too dark or too bright
    /// for their median threshold bitmaps to carry one, or none clearly better than no shift;
    /// `align.rs`).
    pub unaligned: Vec<usize>,
    /// The `white` factor applied.
    pub scale: f64,
}

impl HdrMerge {
    /// Align (per `align`), recover or read the response, merge (with `weights`, `ghosts`) and
    /// put on the `white` scale: the whole node without the graph. Shared by the node, the
    /// tests and the benchmark.
    pub fn run(
        &self,
        stack: &ExposureStack,
        base: &std::path::Path,
    ) -> Result<(Image, Table, MergeReport), NodeError> {
        self.check().map_err(NodeError::invalid)?;
        let (totals, unaligned) = match self.align {
            Align::None => (vec![(0.0, 0.0); stack.exposures.len()], Vec::new()),
            Align::Mtb {
                max_bits,
                exclude,
                subpixel,
            } => {
                if stack.exposures.is_empty() {
                    return Err(NodeError::invalid("the exposure stack is empty"));
                }
                let measured = super::align::mtb_shifts(stack, max_bits, exclude);
                let unaligned = (0..measured.len())
                    .filter(|&j| measured[j].is_none())
                    .collect();
                let totals = if subpixel {
                    super::align::subpixel_shifts(stack, &measured)
                } else {
                    let whole = measured.into_iter().map(|s| s.unwrap_or((0, 0)));
                    whole.map(|(x, y)| (x as f64, y as f64)).collect()
                };
                (totals, unaligned)
            }
        };
        let (img, table, mut report) = self.run_shifted(stack, &totals, base)?;
        report.unaligned = unaligned;
        Ok((img, table, report))
    }

    /// [`HdrMerge::run`] with the shifts given (dx, dy per exposure, in stack order; see
    /// `align::shift_exposure`) instead of measured: whole pixels move the codes, the
    /// remainders are interpolated by the merge. `align` is not used. The benchmark's
    /// leave-one-out uses it to merge a subset of a series aligned as a whole.
    pub fn run_shifted(
        &self,
        stack: &ExposureStack,
        totals: &[(f64, f64)],
        base: &std::path::Path,
    ) -> Result<(Image, Table, MergeReport), NodeError> {
        self.check().map_err(NodeError::invalid)?;
        if totals.len() != stack.exposures.len() {
            return Err(NodeError::invalid(format!(
                "{} shifts for {} exposures",
                totals.len(),
                stack.exposures.len()
            )));
        }
        let split: Vec<_> = totals
            .iter()
            .map(|&t| super::align::split_shift(t))
            .collect();
        let shifts: Vec<(i64, i64)> = split.iter().map(|s| s.0).collect();
        let fractions: Vec<(f64, f64)> = split.iter().map(|s| s.1).collect();
        let aligned;
        let stack = if shifts.iter().all(|s| *s == (0, 0)) {
            stack
        } else {
            aligned = super::align::apply_shifts(stack, &shifts);
            &aligned
        };
        let (mut img, table, stats) = merge_aligned(stack, &fractions, self, base)?;
        let scale = self.white.factor(&img).map_err(NodeError::invalid)?;
        if scale != 1.0 {
            let k = scale as f32;
            let data: Vec<f32> = img.data.iter().map(|v| v * k).collect();
            img.data = std::sync::Arc::new(data);
            let how = match self.white {
                White::Patch { .. } => "white patch",
                White::Auto { .. } => "white Auto percentile",
                _ => "white Scale",
            };
            img.attrs
                .insert("exposure_scale".into(), format!("{k:e} ({how})"));
        }
        if totals.iter().any(|s| *s != (0.0, 0.0)) {
            img.attrs.insert(
                "alignment_shifts".into(),
                totals
                    .iter()
                    .map(|(x, y)| format!("{x},{y}"))
                    .collect::<Vec<_>>()
                    .join(" "),
            );
        }
        Ok((
            img,
            table,
            MergeReport {
                stats,
                shifts,
                subpixel: totals.to_vec(),
                unaligned: Vec::new(),
                scale,
            },
        ))
    }
}

/// The merge of an (already aligned) stack.
fn merge_aligned(
    stack: &ExposureStack,
    fractions: &[(f64, f64)],
    node: &HdrMerge,
    base: &std::path::Path,
) -> Result<(Image, Table, MergeStats), NodeError> {
    let (response, weights, ghosts) = (&node.response, node.weights, node.ghosts);
    let first = stack
        .exposures
        .first()
        .ok_or_else(|| NodeError::invalid("the exposure stack is empty"))?;
    if stack.exposures.len() < 2 {
        return Err(NodeError::invalid(
            "an HDR merge needs at least 2 exposures",
        ));
    }
    let ch = first.channels;
    for e in &stack.exposures {
        if (e.width, e.height, e.channels, e.bit_depth)
            != (first.width, first.height, ch, first.bit_depth)
            || e.data.len() != e.width * e.height * ch
        {
            return Err(NodeError::file(
                &e.path,
                "does not match the first exposure's size, channels or bit depth",
            ));
        }
        if !(e.time > 0.0 && e.time.is_finite()) {
            return Err(NodeError::file(
                &e.path,
                format!("exposure time {} is not positive", e.time),
            ));
        }
    }
    let bit = first.bit_depth;
    let max = if bit == 8 { 255usize } else { 65535 };
    let g: Vec<Vec<f64>> = match response {
        Response::Recover { lambda, samples } => {
            if !lambda.is_finite() || *lambda < 0.0 || *samples < 2 {
                return Err(NodeError::invalid(
                    "Recover needs lambda ≥ 0 and samples ≥ 2",
                ));
            }
            let mut g: Vec<Vec<f64>> = (0..ch)
                .map(|c| recover_response(stack, c, *lambda, *samples))
                .collect::<Result<_, _>>()
                .map_err(NodeError::Invalid)?;
            if let (Refine::Robertson { iterations, pixels }, 8) = (node.refine, bit) {
                refine_robertson(stack, &mut g, weights, iterations, pixels);
            }
            if node.monotone {
                g.iter_mut().for_each(|g| make_monotone(g));
            }
            g.into_iter().map(|g| expand_levels(&g, bit)).collect()
        }
        Response::Csv(p) => read_response_csv(&specgraph_core::files::resolve(base, p), ch, max)?,
        Response::Gamma(gamma) if !(gamma.is_finite() && *gamma > 0.0) => {
            return Err(NodeError::invalid(format!(
                "Gamma must be positive, got {gamma}"
            )))
        }
        Response::Gamma(_) | Response::Linear => {
            let gamma = if let Response::Gamma(g) = response {
                *g
            } else {
                1.0
            };
            let lin: Vec<f64> = (0..=max)
                .map(|z| ((z as f64).max(0.5) / max as f64).powf(gamma))
                .collect();
            vec![log_table(&lin); ch]
        }
    };
    let curves = Curves { g };
    let tolerance = match ghosts {
        Ghosts::Off => None,
        Ghosts::Suppress { tolerance } => Some(tolerance),
    };
    let (data, stats) = merge(stack, fractions, &curves, weights, tolerance);
    let layout = if ch == 3 {
        ChannelLayout::CameraRgb {
            camera: stack.camera.clone(),
        }
    } else {
        ChannelLayout::Named(vec!["Y".into()])
    };
    let mut img = Image::new(first.width, first.height, layout, data);
    img.attrs.insert("source".into(), "hdr_merge".into());
    let paths = stack.exposures.iter().map(|e| e.path.as_path());
    if let Some(f) = crate::estimation::camera::display_referred_format(paths) {
        (img.attrs).insert(
            crate::estimation::camera::CAPTURE_FORMAT_ATTR.into(),
            f.into(),
        );
    }
    let names: Vec<String> = if ch == 3 {
        vec!["R".into(), "G".into(), "B".into()]
    } else {
        vec!["Y".into()]
    };
    let step = (max + 1) / LEVELS;
    let table = Table {
        columns: std::iter::once("code".to_string()).chain(names).collect(),
        rows: (0..LEVELS)
            .map(|lv| {
                let z = lv * step;
                std::iter::once(Cell::Num(z as f64))
                    .chain((0..ch).map(|c| Cell::Num(curves.g[c][z].exp())))
                    .collect()
            })
            .collect(),
    };
    Ok((img, table, stats))
}

impl Node for HdrMerge {
    const TYPE: &'static str = "hdr_merge";
    const VERSION: u32 = 6;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::input(
            "exposures",
            PortType::Exposures,
            "the bracketed exposures",
        )]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![
            PortSpec::output(
                "out",
                PortType::Image,
                "linear camera RGB (relative radiance)",
            ),
            PortSpec::output(
                "response",
                PortType::Table,
                "code,R,G,B: relative exposure per code",
            ),
        ]
    }
    fn check(&self) -> Result<(), String> {
        match &self.response {
            Response::Recover { lambda, samples }
                if !lambda.is_finite() || *lambda < 0.0 || *samples < 2 =>
            {
                Err(format!(
                    "Recover needs lambda ≥ 0 and samples ≥ 2 (got {lambda}, {samples})"
                ))
            }
            Response::Gamma(g) if !(g.is_finite() && *g > 0.0) => {
                Err(format!("Gamma must be positive, got {g}"))
            }
            _ => Ok(()),
        }?;
        if let Align::Mtb { max_bits, .. } = self.align {
            if !(1..=10).contains(&max_bits) {
                return Err(format!(
                    "align: Mtb max_bits must be 1..=10 (shifts up to ±1023 px), got {max_bits}"
                ));
            }
        }
        if let Ghosts::Suppress { tolerance } = self.ghosts {
            if !(tolerance.is_finite() && tolerance >= 0.0) {
                return Err(format!(
                    "ghosts: Suppress tolerance must be ≥ 0 (ln radiance), got {tolerance}"
                ));
            }
        }
        self.white.check()
    }
    fn files(&self, base_dir: &std::path::Path) -> Vec<PathBuf> {
        match &self.response {
            Response::Csv(p) => vec![specgraph_core::files::resolve(base_dir, p)],
            _ => Vec::new(),
        }
    }
    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let stack = inputs.exposures("exposures")?;
        let (img, table, report) = self.run(stack, &ctx.base_dir)?;
        let stats = report.stats;
        if let Align::Mtb { .. } = self.align {
            let pivot = stack.exposures.len() / 2;
            let name = |j: usize| {
                stack.exposures[j]
                    .path
                    .file_name()
                    .map(|f| f.to_string_lossy().to_string())
                    .unwrap_or_else(|| format!("#{j}"))
            };
            ctx.note(format!(
                "aligned (Ward's MTB) onto {}: shift (dx, dy) per exposure: {}",
                name(pivot),
                report
                    .subpixel
                    .iter()
                    .enumerate()
                    .map(|(j, &(x, y))| if x.fract() == 0.0 && y.fract() == 0.0 {
                        format!("{} ({x}, {y})", name(j))
                    } else {
                        format!("{} ({x:.2}, {y:.2})", name(j))
                    })
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
            if !report.unaligned.is_empty() {
                ctx.warn(format!(
                    "align: {} kept in place: too dark or too bright to align (fewer than 5 % \
                     of the pixels clearly on a side of the median), or no shift clearly better \
                     than none; a tripod frame is unaffected, a handheld one may ghost",
                    report
                        .unaligned
                        .iter()
                        .map(|&j| name(j))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
        }
        if let Ghosts::Suppress { .. } = self.ghosts {
            ctx.note(format!(
                "ghost suppression left an exposure out at {} pixel(s)",
                stats.ghosts
            ));
        }
        ctx.note(format!(
            "exposure scale {:e} ({}); {} pixel(s) saturated and {} black in every exposure",
            report.scale,
            match self.white {
                White::None => "white: None",
                White::Patch { .. } => "white: Patch",
                White::Scale(_) => "white: Scale",
                White::Auto { .. } => "white: Auto",
            },
            stats.saturated,
            stats.black
        ));
        if stats.saturated > 0 {
            ctx.warn(format!(
                "{} pixel(s) saturated in every exposure: their radiance is a lower bound (shortest exposure)",
                stats.saturated
            ));
        }
        if stats.black > 0 {
            ctx.warn(format!(
                "{} pixel(s) black in every exposure: their radiance is an upper bound (longest exposure)",
                stats.black
            ));
        }
        Ok(Outputs::one("out", Value::Image(img)).with("response", Value::Table(table)))
    }
}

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
    use crate::capture::synthetic_capture::{table_csv, SyntheticCapture};
    use specgraph_core::{Exposure, SpectralGrid};

    fn capture(dir: &std::path::Path, w: usize, noise: bool) -> (ExposureStack, Image, Table) {
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir);
        let mut node = SyntheticCapture {
            width: w,
            height: w / 2,
            folder: "".into(),
            spectral_truth: false,
            ..Default::default()
        };
        if !noise {
            node.full_well = 1e15;
            node.read_noise = 0.0;
        }
        let mut o = node.evaluate(&ctx, &Inputs::new()).unwrap();
        let (Some(Value::Exposures(s)), Some(Value::Image(t)), Some(Value::Table(r))) = (
            o.take("exposures"),
            o.take("camera_rgb"),
            o.take("response"),
        ) else {
            panic!()
        };
        (s, t, r)
    }

    #[test]
    fn recover_meets_the_issue_bounds_on_synthetic_brackets() {
        // Issue 4 acceptance: 7 exposures, 2 stops apart, knee response, shot + read noise; after
        // one global scale, median relative error ≤ 1.5 % and p95 ≤ 5 % with Recover. Ground
        // truth: synthetic_capture's camera_rgb. The true response (Csv) meets them too.
        let dir = tempfile::tempdir().unwrap();
        let (stack, truth, resp) = capture(dir.path(), 256, true);
        assert_eq!(stack.exposures.len(), 7);
        let (rec, _, stats) = merge_stack(&stack, &Response::default(), dir.path()).unwrap();
        let (med, p95) = relative_errors(&rec.data, &truth.data);
        assert!(
            med <= 0.015 && p95 <= 0.05,
            "Recover: median {med}, p95 {p95}"
        );
        assert_eq!(stats, MergeStats::default());
        std::fs::write(dir.path().join("true.csv"), table_csv(&resp)).unwrap();
        let (csv, _, _) =
            merge_stack(&stack, &Response::Csv("true.csv".into()), dir.path()).unwrap();
        let (cmed, cp95) = relative_errors(&csv.data, &truth.data);
        assert!(
            cmed <= 0.015 && cp95 <= 0.05,
            "Csv: median {cmed}, p95 {cp95}"
        );
        // The true response beats the recovered one (noise and all): it is the exact inverse.
        assert!(
            cmed < med && cp95 < p95,
            "Csv {cmed} {cp95} vs Recover {med} {p95}"
        );
        // D&M's hat weights alone are worse than `Snr` on both (module doc).
        let (hat, _, _) =
            merge_stack_weighted(&stack, &Response::default(), Weights::Hat, dir.path()).unwrap();
        let (hmed, hp95) = relative_errors(&hat.data, &truth.data);
        assert!(
            hmed > med && hp95 > p95,
            "Hat {hmed} {hp95} vs Snr {med} {p95}"
        );
        // Assuming the wrong model (linear) is far worse: the check can fail.
        let (lin, _, _) = merge_stack(&stack, &Response::Linear, dir.path()).unwrap();
        let (lmed, lp95) = relative_errors(&lin.data, &truth.data);
        assert!(lmed > 3.0 * med && lp95 > 0.1, "Linear {lmed} {lp95}");
    }

    #[test]
    fn a_white_patch_puts_the_recovered_merge_on_the_absolute_scale() {
        // The scene's wall at 100 % light has the ColorChecker's `white 9.5` at azimuth
        // 0.8–9.2°, elevation −4.4–1.9° (synthetic_capture::scene_texel): pixels x 1..7,
        // y 63..67 of a 256×128 image. Its true camera RGB, brightest channel, is A·r of that
        // patch; telling `hdr_merge` that value must give the truth's absolute scale with no
        // fitted factor (median and p95 relative error within the issue's bounds + 0.5 %).
        let dir = tempfile::tempdir().unwrap();
        let (stack, truth, _) = capture(dir.path(), 256, true);
        let patch = |reflectance| White::Patch {
            x: 1,
            y: 63,
            width: 6,
            height: 4,
            reflectance,
        };
        let true_white = {
            let mut m: f64 = 0.0;
            for c in 0..3 {
                let mut s = 0.0;
                for y in 63..67 {
                    for x in 1..7 {
                        s += f64::from(truth.data[(y * 256 + x) * 3 + c]);
                    }
                }
                m = m.max(s / 24.0);
            }
            m
        };
        assert!((0.8..0.95).contains(&true_white), "{true_white}");
        let node = HdrMerge {
            white: patch(true_white),
            ..Default::default()
        };
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
        let mut o = node
            .evaluate(
                &ctx,
                &Inputs::new().with("exposures", Value::Exposures(stack.clone())),
            )
            .unwrap();
        let Some(Value::Image(img)) = o.take("out") else {
            panic!()
        };
        let (med, p95) = absolute_relative_errors(&img.data, &truth.data);
        assert!(med <= 0.02 && p95 <= 0.055, "median {med}, p95 {p95}");
        // Outside the image, or on a black region, is an error, not a silent scale.
        let bad = HdrMerge {
            white: White::Patch {
                x: 250,
                y: 0,
                width: 10,
                height: 1,
                reflectance: 0.9,
            },
            ..Default::default()
        };
        let e = bad
            .evaluate(
                &ctx,
                &Inputs::new().with("exposures", Value::Exposures(stack)),
            )
            .unwrap_err()
            .to_string();
        assert!(e.contains("outside the 256×128 image"), "{e}");
        assert!(HdrMerge {
            white: patch(0.0),
            ..Default::default()
        }
        .check()
        .is_err());
    }

    #[test]
    fn without_sensor_noise_the_true_response_beats_the_recovered_one() {
        // With only 8-bit quantisation left, f⁻¹ at the code centres is the exact inverse of the
        // camera, so merging through it (Csv) must beat any curve fitted from samples. (With
        // sensor noise the two are within noise of each other: Recover fits E[ln x | Z], which
        // absorbs the noise's bias at low codes.)
        let dir = tempfile::tempdir().unwrap();
        let (stack, truth, resp) = capture(dir.path(), 256, false);
        let (rec, _, _) = merge_stack(&stack, &Response::default(), dir.path()).unwrap();
        let (med, p95) = relative_errors(&rec.data, &truth.data);
        std::fs::write(dir.path().join("true.csv"), table_csv(&resp)).unwrap();
        let (csv, _, _) =
            merge_stack(&stack, &Response::Csv("true.csv".into()), dir.path()).unwrap();
        let (cmed, cp95) = relative_errors(&csv.data, &truth.data);
        assert!(
            cmed < med && cp95 < p95,
            "Csv median {cmed} p95 {cp95} vs Recover {med} {p95}"
        );
    }

    #[test]
    fn the_recovered_curve_matches_the_true_response_up_to_scale() {
        // D&M recover g up to an additive constant: compare g(z) − g(128) with the truth's.
        let dir = tempfile::tempdir().unwrap();
        let (stack, _, resp) = capture(dir.path(), 128, true);
        let g = recover_response(&stack, 1, 50.0, 300).unwrap();
        let truth: Vec<f64> = resp
            .rows
            .iter()
            .map(|r| {
                if let Cell::Num(v) = r[2] {
                    v.ln()
                } else {
                    f64::NAN
                }
            })
            .collect();
        for z in (40..=230).step_by(10) {
            let d = (g[z] - g[128]) - (truth[z] - truth[128]);
            assert!(d.abs() < 0.05, "code {z}: {d}");
        }
    }

    #[test]
    fn pixels_clipped_in_every_exposure_are_counted_not_nan() {
        // Two 2×1 grey exposures: pixel 0 is 255 in both, pixel 1 is 0 in both.
        let ex = |t: f64| Exposure {
            path: format!("{t}.png").into(),
            time: t,
            width: 2,
            height: 1,
            channels: 1,
            bit_depth: 8,
            data: vec![255, 0],
        };
        let stack = ExposureStack {
            exposures: vec![ex(0.5), ex(1.0)],
            camera: "c".into(),
        };
        let (img, _, stats) =
            merge_stack(&stack, &Response::Gamma(2.2), std::path::Path::new(".")).unwrap();
        assert_eq!(
            stats,
            MergeStats {
                saturated: 1,
                black: 1,
                ghosts: 0
            }
        );
        // Saturated: from the shortest exposure, (255/255)^2.2 / 0.5 = 2 (analytic).
        assert!((img.data[0] - 2.0).abs() < 1e-6, "{}", img.data[0]);
        // Black: half a code in the longest exposure, (0.5/255)^2.2 / 1.
        assert!((f64::from(img.data[1]) - (0.5f64 / 255.0).powf(2.2)).abs() < 1e-9);
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, std::path::Path::new("."));
        let node = HdrMerge {
            response: Response::Linear,
            // (A 2×1 frame has nothing to align; this test is about the clip counts.)
            align: Align::None,
            ..Default::default()
        };
        node.evaluate(
            &ctx,
            &Inputs::new().with("exposures", Value::Exposures(stack)),
        )
        .unwrap();
        assert_eq!(ctx.take_warnings().len(), 2);
    }

    #[test]
    fn capture_merge_and_exr_bytes_are_identical_for_any_thread_count() {
        // Rule: bit-identical output whatever the thread count (noise is counter-based, the
        // merge is per pixel, EXR chunks are written in increasing order).
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let dir = tempfile::tempdir().unwrap();
                let (stack, _, _) = capture(dir.path(), 128, true);
                let (img, _, _) = merge_stack(&stack, &Response::default(), dir.path()).unwrap();
                crate::io::exr::encode(&img, crate::io::exr::ExrCompression::Zip).unwrap()
            })
        };
        assert_eq!(run(1), run(3));
    }

    #[test]
    fn a_bad_response_csv_names_the_file_and_line() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("r.csv"), "code,R,G,B\n0,0,0,0\n1,x,1,1\n").unwrap();
        let ex = |t: f64| Exposure {
            path: "e.png".into(),
            time: t,
            width: 1,
            height: 1,
            channels: 3,
            bit_depth: 8,
            data: vec![10, 20, 30],
        };
        let stack = ExposureStack {
            exposures: vec![ex(1.0), ex(2.0)],
            camera: "c".into(),
        };
        let e = merge_stack(&stack, &Response::Csv("r.csv".into()), dir.path())
            .unwrap_err()
            .to_string();
        assert!(e.contains("r.csv") && e.contains("line 3"), "{e}");
    }

    /// Pixels where some channel of `a` is off from `b` by more than 5 %.
    fn pixels_off(a: &Image, b: &Image) -> usize {
        a.data
            .chunks_exact(3)
            .zip(b.data.chunks_exact(3))
            .filter(|(p, q)| {
                p.iter()
                    .zip(*q)
                    .any(|(x, y)| (x - y).abs() > 0.05 * y.abs())
            })
            .count()
    }

    #[test]
    fn handheld_shifts_are_measured_exactly_and_the_overlap_equals_the_tripod_merge() {
        // Issue 14: the synthetic bracket moved by known offsets up to ±20 px (ground truth by
        // construction; the middle exposure is the reference and stays put). The default
        // alignment must measure the opposite offsets exactly, and with the response fixed (the
        // true one, `Csv`) the merge must equal the unmoved merge bit for bit on the overlap of
        // all frames; with `Recover` (samples drawn from fewer pixels) within 0.5 %.
        let dir = tempfile::tempdir().unwrap();
        let (stack, _, resp) = capture(dir.path(), 256, true);
        std::fs::write(dir.path().join("true.csv"), table_csv(&resp)).unwrap();
        // The two shortest exposures (1/64 and 1/16 of the reference's, mostly black at these
        // codes) stay put: their median threshold bitmaps hold too little to align (moved by
        // (−20, 7) and (13, −20) they measured (21, −27) and (−15, −1)), a limit of MTB itself.
        let moves: [(i64, i64); 7] = [(0, 0), (0, 0), (5, 3), (0, 0), (20, 20), (-8, -15), (11, 0)];
        let moved = ExposureStack {
            exposures: stack
                .exposures
                .iter()
                .zip(moves)
                .map(|(e, m)| super::super::align::shift_exposure(e, m))
                .collect(),
            camera: stack.camera.clone(),
        };
        let (w, h) = (256i64, 128i64);
        let x0 = moves.iter().map(|m| -m.0).max().unwrap().max(0);
        let x1 = moves.iter().map(|m| w - m.0).min().unwrap().min(w);
        let y0 = moves.iter().map(|m| -m.1).max().unwrap().max(0);
        let y1 = moves.iter().map(|m| h - m.1).min().unwrap().min(h);
        let overlap = |img: &Image| -> Vec<f32> {
            (y0..y1)
                .flat_map(|y| (x0..x1).map(move |x| (y * w + x) as usize))
                .flat_map(|p| img.data[3 * p..3 * p + 3].to_vec())
                .collect()
        };
        for response in [Response::Csv("true.csv".into()), Response::default()] {
            let node = HdrMerge {
                response: response.clone(),
                align: Align::OPENCV_DEFAULTS,
                ..Default::default()
            };
            let (img, _, report) = node.run(&moved, dir.path()).unwrap();
            let expect: Vec<(i64, i64)> = moves.iter().map(|m| (-m.0, -m.1)).collect();
            assert_eq!(report.shifts, expect, "{response:?}");
            let tripod = HdrMerge {
                response: response.clone(),
                align: Align::None,
                ..Default::default()
            };
            let (still, _, still_report) = tripod.run(&stack, dir.path()).unwrap();
            let (a, b) = (overlap(&img), overlap(&still));
            if let Response::Csv(_) = response {
                assert!(a == b, "Csv: the overlap differs from the unmoved merge");
            } else {
                let (med, p95) = relative_errors(&a, &b);
                assert!(med < 0.005 && p95 < 0.005, "Recover: {med} {p95}");
            }
            // This tripod series measures zero shift and is unchanged by the alignment.
            let (again, _, r) = HdrMerge {
                response,
                align: Align::OPENCV_DEFAULTS,
                ..Default::default()
            }
            .run(&stack, dir.path())
            .unwrap();
            assert!(r.shifts.iter().all(|s| *s == (0, 0)), "{:?}", r.shifts);
            assert!(again.data == still.data && r.stats == still_report.stats);
        }
        // With sub-pixel refinement the whole-pixel parts of the shifts stay exact, and the
        // unmoved bracket keeps whole-pixel shift zero (what its fractions are, the run prints).
        let fine = HdrMerge {
            response: Response::Csv("true.csv".into()),
            align: Align::Mtb {
                max_bits: 6,
                exclude: 4,
                subpixel: true,
            },
            ..Default::default()
        };
        let (_, _, r) = fine.run(&moved, dir.path()).unwrap();
        let expect: Vec<(i64, i64)> = moves.iter().map(|m| (-m.0, -m.1)).collect();
        assert_eq!(r.shifts, expect, "sub-pixel: {:?}", r.subpixel);
        let (_, _, r) = fine.run(&stack, dir.path()).unwrap();
        eprintln!("sub-pixel shifts of the unmoved bracket: {:?}", r.subpixel);
        assert!(r.shifts.iter().all(|s| *s == (0, 0)), "{:?}", r.subpixel);
        // Without alignment the moved bracket is far off on the same overlap: the check can fail.
        let (blur, _, _) = HdrMerge {
            response: Response::Csv("true.csv".into()),
            align: Align::None,
            ..Default::default()
        }
        .run(&moved, dir.path())
        .unwrap();
        let (still, _, _) = HdrMerge {
            response: Response::Csv("true.csv".into()),
            align: Align::None,
            ..Default::default()
        }
        .run(&stack, dir.path())
        .unwrap();
        let (_, p95) = relative_errors(&overlap(&blur), &overlap(&still));
        assert!(p95 > 0.1, "{p95}");
    }

    #[test]
    fn a_moving_object_leaves_no_trace_with_ghost_suppression() {
        // Issue 14: a "moving object" — a 20×20 patch of the scene's own pixels (so its radiance
        // is physically consistent across exposures) pasted at a different place in every
        // exposure but the reference (the middle one). With ghost suppression the merge must
        // match the clean merge (no object) within 5 % at every pixel but a handful; without,
        // the object's trails are plain.
        let dir = tempfile::tempdir().unwrap();
        let (stack, _, _) = capture(dir.path(), 256, true);
        let (w, ch) = (256usize, 3usize);
        let mut ghosted = stack.clone();
        let pivot = stack.exposures.len() / 2;
        let (sx, sy) = (200usize, 10usize);
        for (j, e) in ghosted.exposures.iter_mut().enumerate() {
            if j == pivot {
                continue;
            }
            let (dx, dy) = (20 + 30 * j, 70 + 4 * j);
            for y in 0..20 {
                for x in 0..20 {
                    for c in 0..ch {
                        e.data[((dy + y) * w + dx + x) * ch + c] =
                            stack.exposures[j].data[((sy + y) * w + sx + x) * ch + c];
                    }
                }
            }
        }
        let node = |ghosts| HdrMerge {
            align: Align::None,
            ghosts,
            ..Default::default()
        };
        let (clean, _, _) = node(Ghosts::Off).run(&stack, dir.path()).unwrap();
        let (plain, _, _) = node(Ghosts::Off).run(&ghosted, dir.path()).unwrap();
        let suppress = Ghosts::Suppress { tolerance: 0.1 };
        let (fixed, _, report) = node(suppress).run(&ghosted, dir.path()).unwrap();
        let (before, after) = (pixels_off(&plain, &clean), pixels_off(&fixed, &clean));
        assert!(
            before > 1000,
            "the pasted object shows without suppression: {before}"
        );
        assert!(
            after <= 20,
            "{after} pixels off by > 5 % with suppression ({before} without)"
        );
        assert!(report.stats.ghosts >= 6 * 400, "{:?}", report.stats);
        // On the clean stack suppression changes next to nothing.
        let (same, _, _) = node(suppress).run(&stack, dir.path()).unwrap();
        assert!(pixels_off(&same, &clean) <= 20);
    }

    #[test]
    fn white_scale_and_auto_set_the_factor_and_the_report_says_so() {
        let dir = tempfile::tempdir().unwrap();
        let (stack, _, _) = capture(dir.path(), 128, true);
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
        let merged = |white| {
            let node = HdrMerge {
                white,
                ..Default::default()
            };
            let mut o = node
                .evaluate(
                    &ctx,
                    &Inputs::new().with("exposures", Value::Exposures(stack.clone())),
                )
                .unwrap();
            let Some(Value::Image(img)) = o.take("out") else {
                panic!()
            };
            img
        };
        let plain = merged(White::None);
        ctx.take_notes();
        // Scale(k): every value exactly k times the unscaled one.
        let scaled = merged(White::Scale(2.5));
        assert!(scaled
            .data
            .iter()
            .zip(plain.data.iter())
            .all(|(a, b)| *a == b * 2.5f32));
        let notes = ctx.take_notes().join("\n");
        assert!(
            notes.contains("exposure scale 2.5e0 (white: Scale)")
                && notes.contains("0 pixel(s) saturated and 0 black"),
            "{notes}"
        );
        // Auto: the 99th percentile of the brightest channel, found here by brute force on the
        // output, is the stated reflectance.
        let auto = merged(White::Auto {
            percentile: 99.0,
            reflectance: 0.9,
        });
        let mut peaks: Vec<f32> = auto
            .data
            .chunks_exact(3)
            .map(|p| p[0].max(p[1]).max(p[2]))
            .collect();
        peaks.sort_by(f32::total_cmp);
        let p99 = peaks[((peaks.len() - 1) as f64 * 0.99).round() as usize];
        assert!((p99 - 0.9).abs() < 1e-6, "{p99}");
        assert!(ctx.take_notes().join(" ").contains("white: Auto"));
        for bad in [
            White::Scale(0.0),
            White::Auto {
                percentile: 101.0,
                reflectance: 0.9,
            },
            White::Auto {
                percentile: 50.0,
                reflectance: -1.0,
            },
        ] {
            assert!(HdrMerge {
                white: bad,
                ..Default::default()
            }
            .check()
            .is_err());
        }
    }
}
