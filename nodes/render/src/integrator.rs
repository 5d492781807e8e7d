//! The unidirectional path tracer (pbrt-v4 `PathIntegrator`, Veach 1997 ch. 9–10), carrying N
//! bands per path.
//!
//! L = Σ over path vertices of β·(NEE + emitted), with
//! - next-event estimation towards the environment (importance-sampled) and the flat
//!   directional light, shadow rays by `ray_traverse_miss`;
//! - BSDF sampling for the continuation; an escaped continuation ray adds β·L_env;
//! - the two environment estimates combined by the power heuristic
//!   w_a = p_a² / (p_a² + p_b²) (Veach eq. 9.13), delta lobes always weight 1;
//! - Russian roulette after 3 bounces with survival probability min(1, max_band β).
//!
//! Common random numbers (`PreparedScene::crn`, for comparing renders of one scene in different
//! band sets): every sampling decision must then be independent of the band values, so that
//! two renders with the same seed follow the same paths and differ only by what the paths
//! carry. The environment is sampled by a shared guide (`EnvironmentMap::set_sampling_guide`),
//! glossy paint picks its lobe with the fixed ρ̄ = `CRN_LOBE_RHO` instead of its own mean band
//! value, and Russian roulette is off (its survival probability is a band value); `max_depth`
//! bounds the path instead. All three keep the estimator unbiased.
//!
//! Firefly control (`firefly`, both off by default and both biased): the indirect clamp
//! gathers a path's light that two or more surfaces reflected — NEE at vertex ≥ 1, the flat
//! term of vertex ≥ 2, an escaped BSDF ray after vertex ≥ 1 (vertices counted from 0) — apart and scales it to the band-mean limit at the end of
//! the path; path regularisation shades near-specular vertices after a rough one with a raised
//! roughness. Off, every contribution is added to the path's radiance in its original order.
//! Each path also records the denoiser's features at its first hit (albedo, shading normal).
//!
//! `max_depth` counts surface bounces (pbrt's convention): 1 is direct lighting only.
//! Mitsuba 3's `max_depth` counts path segments, so ours = Mitsuba's − 1.

use super::accel::SceneGeometry;
use super::bands::Bands;
use super::bsdf::{Bsdf, Frame};
use super::camera::PinholeCamera;
use super::environment::EnvironmentMap;
use super::firefly::{clamp_band_mean, FireflyControl, FireflyStats};
pub use super::progress::remaining_seconds;
use super::progress::Progress;
use super::sampler::PixelSampler;
use super::settings::{RenderSettings, Strategy};
use glam::Vec3;
use rayon::prelude::*;

/// A material with its N band values, before it is fixed to a band capacity.
#[derive(Clone, Debug, PartialEq)]
pub enum MaterialBands {
    Diffuse { rho: Vec<f32> },
    GlossyPaint { rho: Vec<f32>, alpha: f32, eta: f32 },
    Metal { f0: Vec<f32>, alpha: f32 },
    PaperGloss { f: Vec<f32>, k: f32 },
}

/// The ρ̄ glossy paint chooses its lobe with under common random numbers: a band-independent
/// mid value (any value gives an unbiased estimator; this one splits coat and base evenly
/// where the coat's Fresnel reflectance is 0.5 × 0.5).
pub const CRN_LOBE_RHO: f32 = 0.5;

impl MaterialBands {
    fn to_bsdf<const C: usize>(&self, crn: bool) -> Bsdf<C> {
        match self {
            MaterialBands::Diffuse { rho } => Bsdf::Diffuse {
                rho: Bands::from_slice(rho),
            },
            MaterialBands::GlossyPaint { rho, alpha, eta } => Bsdf::GlossyPaint {
                rho: Bands::from_slice(rho),
                rho_mean: if crn {
                    CRN_LOBE_RHO
                } else {
                    rho.iter().sum::<f32>() / rho.len().max(1) as f32
                },
                alpha: *alpha,
                eta: *eta,
            },
            MaterialBands::Metal { f0, alpha } => Bsdf::Metal {
                f0: Bands::from_slice(f0),
                alpha: *alpha,
            },
            MaterialBands::PaperGloss { f, k } => Bsdf::PaperGloss {
                f: Bands::from_slice(f),
                k: *k,
            },
        }
    }
}

/// Everything a render needs, independent of the band capacity.
pub struct PreparedScene {
    pub geometry: SceneGeometry,
    pub camera: PinholeCamera,
    pub environment: EnvironmentMap,
    pub materials: Vec<MaterialBands>,
    /// Unit direction *towards* the light, and its flat irradiance k.
    pub directional: Option<(Vec3, f32)>,
    /// Bands per value.
    pub n: usize,
    /// Common random numbers: band-independent lobe choice and no Russian roulette (see the
    /// module doc). Off by default.
    pub crn: bool,
}

/// Adaptive sampling tests a pixel's error every this many samples (after `min_spp`), and a
/// time-budgeted render adds this many samples per pixel per pass: a fixed schedule, so which
/// samples a pixel takes never depends on the thread count or on when a pass ends.
pub const PASS_SPP: u32 = 8;

/// The rendered N-band image (`height × width × n`), its object coverage mask, the samples
/// each pixel took, the denoiser's features and what the firefly controls did.
pub struct Rendered {
    pub image: Vec<f32>,
    pub mask: Vec<f32>,
    /// Samples per pixel (`height × width`): `spp` everywhere unless adaptive or budgeted.
    pub spp: Vec<u32>,
    /// Whole passes rendered (1 without a time budget).
    pub passes: u32,
    /// First-hit albedo (`height × width × n`, [`Bsdf::albedo`]; [`BACKGROUND_ALBEDO`] where
    /// the camera ray escapes), averaged over the pixel's samples like `image`.
    pub albedo: Vec<f32>,
    /// First-hit world-space shading normal (`height × width × 3`, facing the camera; 0 where
    /// the camera ray escapes), averaged over the pixel's samples (so not unit length at an
    /// edge).
    pub normal: Vec<f32>,
    /// The firefly controls' tallies (all zero with both off).
    pub firefly: FireflyStats,
}

/// The albedo of a background pixel in every band: the pixel is the environment itself
/// (F = f_back, no surface in front), so the factor between it and its "irradiance" is 1 —
/// the one value under which image ÷ albedo is the light arriving everywhere.
pub const BACKGROUND_ALBEDO: f32 = 1.0;

/// One camera path's result.
struct PathSample<const C: usize> {
    l: Bands<C>,
    /// The camera ray hit an object.
    hit: bool,
    albedo: Bands<C>,
    normal: Vec3,
    /// The band-mean the indirect clamp removed.
    removed: f32,
    /// Vertices shaded regularised.
    regularised: u32,
}

/// The running error estimate of one pixel (Welford 1962 on the band mean of each sample).
///
/// The pixel's estimate is the mean of n samples Y_i; its standard error is s/√n with s² the
/// unbiased sample variance, and the half-width of the 95 % normal confidence interval relative
/// to the mean, 1.96·s/(√n·|Ȳ|), is what Arnold's and Cycles' adaptive samplers threshold. The
/// sample variance ignores the stratification of the Sobol points, so for smooth pixels it
/// overestimates the error: a conservative stop. A floor on |Ȳ| keeps black pixels from
/// sampling forever.
#[derive(Clone, Copy, Default)]
pub struct Convergence {
    n: u32,
    mean: f64,
    m2: f64,
}

/// |Ȳ| floor of the relative error: far below any lit pixel of a reflectance image.
const MEAN_FLOOR: f64 = 1e-3;

impl Convergence {
    #[inline]
    pub fn add(&mut self, y: f64) {
        self.n += 1;
        let d = y - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (y - self.mean);
    }

    /// 1.96·s/(√n·max(|Ȳ|, floor)); infinite below two samples.
    pub fn relative_error(&self) -> f64 {
        if self.n < 2 {
            return f64::INFINITY;
        }
        let var = self.m2 / (self.n - 1) as f64;
        1.96 * (var / self.n as f64).sqrt() / self.mean.abs().max(MEAN_FLOOR)
    }
}

/// Tile side in pixels; a shard of `nband_trace` is a set of whole tile rows.
pub const TILE: u32 = 16;

/// Relative ray-origin offset (× (1 + |p|∞)): far above f32 error at the hit point, far below
/// any feature of a scene a metre across.
const RAY_OFFSET: f32 = 1e-4;

#[inline]
fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 == 0.0 {
        0.0
    } else {
        a2 / (a2 + b2)
    }
}

struct Tracer<'a, const C: usize> {
    scene: &'a PreparedScene,
    bsdfs: Vec<Bsdf<C>>,
    settings: RenderSettings,
    eps: f32,
}

impl<const C: usize> Tracer<'_, C> {
    #[inline]
    fn offset(&self, p: Vec3, ng: Vec3, w: Vec3) -> Vec3 {
        // Push the origin off the surface along ±ng, by a margin proportional to the scene's
        // size so float error in the hit point cannot self-intersect (pbrt's ray offset, with a
        // conservative scene-wide bound instead of per-hit error bounds).
        let e = self.eps * (1.0 + p.abs().max_element());
        if w.dot(ng) >= 0.0 {
            p + ng * e
        } else {
            p - ng * e
        }
    }

    /// One path from the camera: its radiance, whether the camera ray hit an object, the
    /// first hit's albedo and shading normal, and what the firefly controls did to it.
    fn li(&self, mut o: Vec3, mut d: Vec3, sampler: &mut PixelSampler) -> PathSample<C> {
        let n = self.scene.n;
        let env = &self.scene.environment;
        let strategy = self.settings.strategy;
        let FireflyControl {
            clamp_indirect,
            regularise,
        } = self.settings.firefly;
        let mut l = Bands::<C>::ZERO;
        // With the clamp on, light that has met two or more surfaces gathers here (`firefly`);
        // with it off, everything goes straight into `l` in the order it always did.
        let mut l_indirect = Bands::<C>::ZERO;
        let clamping = clamp_indirect.is_some();
        let mut beta = Bands::<C>::flat(1.0, n);
        let mut prev_pdf = 0.0f32;
        let mut prev_delta = true;
        let mut out = PathSample {
            l: Bands::ZERO,
            hit: false,
            albedo: Bands::flat(BACKGROUND_ALBEDO, n),
            normal: Vec3::ZERO,
            removed: 0.0,
            regularised: 0,
        };
        // Whether the path has left a rough vertex: regularisation starts after one.
        let mut rough_seen = false;
        for bounce in 0..=self.settings.max_depth {
            let Some(hit) = self.scene.geometry.intersect(o, d) else {
                if bounce == 0 {
                    l += env.background::<C>(d);
                    break;
                }
                let uv = env.uv(d);
                let w = match strategy {
                    _ if prev_delta => 1.0,
                    Strategy::BsdfOnly => 1.0,
                    Strategy::LightOnly => 0.0,
                    Strategy::Mis => power_heuristic(prev_pdf, env.pdf_at(d, uv)),
                };
                if w > 0.0 {
                    let target = if clamping && bounce >= 2 {
                        &mut l_indirect
                    } else {
                        &mut l
                    };
                    *target += beta * env.radiance_at::<C>(uv).scale(w);
                }
                break;
            };
            let mut bsdf = &self.bsdfs[hit.material as usize];
            let roughened;
            if let (Some(min_alpha), true) = (regularise, rough_seen) {
                if let Some(r) = bsdf.regularised(min_alpha) {
                    roughened = r;
                    bsdf = &roughened;
                    out.regularised += 1;
                }
            }
            if let Some(e) = bsdf.emitted() {
                let target = if clamping && bounce >= 2 {
                    &mut l_indirect
                } else {
                    &mut l
                };
                *target += beta * e;
            }
            // Shade in the shading normal's frame unless it disagrees with the geometry about
            // which side the viewer is on (then the geometric normal is the safer frame).
            let wo_world = -d;
            let ns = if hit.ns.dot(wo_world) > 0.0 {
                hit.ns
            } else {
                hit.ng
            };
            let frame = Frame::new(ns);
            let wo = frame.to_local(wo_world);
            if bounce == 0 {
                out.hit = true;
                out.albedo = bsdf.albedo(wo, n);
                out.normal = ns;
            }
            if bounce == self.settings.max_depth {
                break;
            }

            let u_light = sampler.get2d();
            let u_lobe = sampler.get1d();
            let u_bsdf = sampler.get2d();
            let u_rr = sampler.get1d();

            if !bsdf.is_delta() {
                let target = if clamping && bounce >= 1 {
                    &mut l_indirect
                } else {
                    &mut l
                };
                if strategy != Strategy::BsdfOnly {
                    if let Some(s) = env.sample::<C>(u_light) {
                        if s.wi.dot(hit.ng) > 0.0 {
                            let (f, pdf_b) = bsdf.eval(wo, frame.to_local(s.wi), n);
                            if !f.is_black() {
                                let origin = self.offset(hit.p, hit.ng, s.wi);
                                if self.scene.geometry.unoccluded(origin, s.wi, f32::INFINITY) {
                                    let w = if strategy == Strategy::Mis {
                                        power_heuristic(s.pdf, pdf_b)
                                    } else {
                                        1.0
                                    };
                                    *target += beta * f * s.radiance.scale(w / s.pdf);
                                }
                            }
                        }
                    }
                }
                if let Some((to_light, k)) = self.scene.directional {
                    if to_light.dot(hit.ng) > 0.0 {
                        let (f, _) = bsdf.eval(wo, frame.to_local(to_light), n);
                        if !f.is_black() {
                            let origin = self.offset(hit.p, hit.ng, to_light);
                            if self
                                .scene
                                .geometry
                                .unoccluded(origin, to_light, f32::INFINITY)
                            {
                                *target += beta * f.scale(k);
                            }
                        }
                    }
                }
            }

            let Some(s) = bsdf.sample(wo, u_lobe, u_bsdf, n) else {
                break;
            };
            let wi = frame.to_world(s.wi);
            if wi.dot(hit.ng) <= 0.0 {
                break;
            }
            if let Some(min_alpha) = regularise {
                rough_seen |= s.roughness >= min_alpha;
            }
            beta *= s.weight;
            prev_pdf = s.pdf;
            prev_delta = s.delta;
            if bounce >= 3 && !self.scene.crn {
                let q = (1.0 - beta.max_value()).max(0.0);
                if u_rr < q {
                    break;
                }
                beta = beta.scale(1.0 / (1.0 - q));
            }
            if beta.is_black() {
                break;
            }
            o = self.offset(hit.p, hit.ng, wi);
            d = wi;
        }
        if let Some(limit) = clamp_indirect {
            let (kept, removed) = clamp_band_mean(l_indirect, n, limit);
            l += kept;
            out.removed = removed;
        }
        out.l = l;
        out
    }

    /// Samples `[from, to)` of every still-active pixel of one tile, accumulating into `tile`.
    /// A pixel's sums are added in sample order whatever the pass split, so a render cut into
    /// passes has the bits of the same render in one pass.
    fn render_tile(&self, tile: &mut TileState, from: u32, to: u32) -> (u64, u64) {
        let n = self.scene.n;
        let s = self.settings;
        let (x0, y0, tw) = (tile.x0, tile.y0, tile.w);
        let adaptive = s.noise_threshold > 0.0;
        let firefly = s.firefly.any();
        let (mut taken, mut skipped) = (0u64, 0u64);
        for k in 0..tile.taken.len() {
            if tile.taken[k] >= to || tile.done(k) {
                continue;
            }
            let (x, y) = (x0 + (k as u32 % tw), y0 + (k as u32 / tw));
            let pixel = y as u64 * s.width as u64 + x as u64;
            let mut acc = Bands::<C>::from_slice(&tile.sum[k * n..(k + 1) * n]);
            let mut albedo = Bands::<C>::from_slice(&tile.albedo[k * n..(k + 1) * n]);
            let mut normal = Vec3::from_slice(&tile.normal[k * 3..(k + 1) * 3]);
            let mut hits = tile.hits[k];
            let mut i = tile.taken[k].max(from);
            while i < to {
                let mut sampler = PixelSampler::new(s.seed, pixel, i);
                let j = sampler.get2d();
                let (o, d) = self.scene.camera.ray(x as f32 + j[0], y as f32 + j[1]);
                let path = self.li(o, d, &mut sampler);
                let l = path.l;
                let finite = l.is_finite();
                if finite {
                    acc += l;
                    if firefly {
                        let mean = l.sum() / n as f32 + path.removed;
                        tile.firefly.add_path(mean, path.removed, path.regularised);
                    }
                }
                albedo += path.albedo;
                normal += path.normal;
                hits += path.hit as u32;
                i += 1;
                if adaptive {
                    let c = &mut tile.convergence[k];
                    // A dropped (non-finite) sample counts as 0, as it does in the sum.
                    c.add(if finite {
                        l.sum() as f64 / n as f64
                    } else {
                        0.0
                    });
                    if i >= s.min_spp
                        && i.is_multiple_of(PASS_SPP)
                        && c.relative_error() < s.noise_threshold as f64
                    {
                        tile.converged[k] = true;
                        skipped += (s.spp - i) as u64;
                        break;
                    }
                }
            }
            taken += (i - tile.taken[k].max(from)) as u64;
            tile.taken[k] = i;
            tile.hits[k] = hits;
            tile.sum[k * n..(k + 1) * n].copy_from_slice(&acc.0[..n]);
            tile.albedo[k * n..(k + 1) * n].copy_from_slice(&albedo.0[..n]);
            tile.normal[k * 3..(k + 1) * 3].copy_from_slice(&normal.to_array());
        }
        (taken, skipped)
    }
}

/// One tile's running sums between passes.
struct TileState {
    x0: u32,
    y0: u32,
    /// The tile's first row in the rendered (possibly partial) image.
    out_y0: u32,
    w: u32,
    /// Per pixel: Σ L (n bands), camera-ray hits, samples taken, Σ first-hit albedo (n bands)
    /// and normal (3).
    sum: Vec<f32>,
    hits: Vec<u32>,
    taken: Vec<u32>,
    albedo: Vec<f32>,
    normal: Vec<f32>,
    /// The firefly controls' tallies over the tile's samples.
    firefly: FireflyStats,
    /// Adaptive sampling only (empty otherwise).
    convergence: Vec<Convergence>,
    converged: Vec<bool>,
}

impl TileState {
    #[inline]
    fn done(&self, k: usize) -> bool {
        self.converged.get(k).copied().unwrap_or(false)
    }
}

/// The tiles of tile rows `tile_rows` (in that order; each tile row left to right), TILE × TILE
/// clipped at the right and bottom edges: (x0, y0, the tile's first row in the output).
/// Tile rows past the image's height are left out.
fn tiles(width: u32, height: u32, tile_rows: &[u32]) -> Vec<(u32, u32, u32)> {
    let mut out = Vec::new();
    let mut out_y0 = 0u32;
    for &t in tile_rows {
        let y0 = t.saturating_mul(TILE);
        if y0 >= height {
            continue;
        }
        out.extend((0..width).step_by(TILE as usize).map(|x0| (x0, y0, out_y0)));
        out_y0 += (y0 + TILE).min(height) - y0;
    }
    out
}

/// Render at band capacity C (`n ≤ C`). Deterministic for any rayon pool: every pixel's value
/// depends only on its own samples, and tiles are assembled in a fixed order.
fn render_with<const C: usize>(
    scene: &PreparedScene,
    settings: RenderSettings,
    tile_rows: &[u32],
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Option<Rendered> {
    let tracer = Tracer::<C> {
        scene,
        bsdfs: scene
            .materials
            .iter()
            .map(|m| m.to_bsdf::<C>(scene.crn))
            .collect(),
        settings,
        eps: RAY_OFFSET,
    };
    // Only tile rows `tile_rows` of the image (a shard), laid one after the other.
    let tiles = tiles(settings.width, settings.height, tile_rows);
    let h: usize = tile_rows
        .iter()
        .map(|&t| {
            let y0 = t.saturating_mul(TILE).min(settings.height);
            ((y0 + TILE).min(settings.height) - y0) as usize
        })
        .sum();
    let (w, n) = (settings.width as usize, scene.n);
    let adaptive = settings.noise_threshold > 0.0;
    let mut states: Vec<TileState> = tiles
        .into_iter()
        .map(|(x0, y0, out_y0)| {
            let tw = (x0 + TILE).min(settings.width) - x0;
            let th = (y0 + TILE).min(settings.height) - y0;
            let px = (tw * th) as usize;
            TileState {
                x0,
                y0,
                out_y0,
                w: tw,
                sum: vec![0.0; px * n],
                hits: vec![0; px],
                taken: vec![0; px],
                albedo: vec![0.0; px * n],
                normal: vec![0.0; px * 3],
                firefly: FireflyStats::default(),
                convergence: if adaptive {
                    vec![Convergence::default(); px]
                } else {
                    Vec::new()
                },
                converged: if adaptive {
                    vec![false; px]
                } else {
                    Vec::new()
                },
            }
        })
        .collect();
    let progress = Progress::new(
        w as u64 * h as u64 * settings.spp as u64,
        settings.time_budget_s,
    );
    // Passes: one of all `spp` samples, or with a time budget PASS_SPP samples per pixel at a
    // time, stopping before the pass that would overrun the budget (its time estimated by the
    // last pass's). Each pass is a barrier, so a pixel's sample set is always a whole prefix.
    let step = if settings.time_budget_s > 0.0 {
        PASS_SPP
    } else {
        settings.spp
    };
    let start = std::time::Instant::now();
    let mut passes = 0u32;
    let mut from = 0u32;
    while from < settings.spp {
        let to = from.saturating_add(step).min(settings.spp);
        let pass_start = std::time::Instant::now();
        let ok = states
            .par_iter_mut()
            .map(|tile| {
                if cancelled() {
                    return false;
                }
                let (taken, skipped) = tracer.render_tile(tile, from, to);
                // Converged pixels will not take the rest of their samples.
                progress.skip(skipped);
                progress.inc(taken);
                true
            })
            .collect::<Vec<bool>>();
        if ok.iter().any(|&o| !o) {
            return None;
        }
        passes += 1;
        from = to;
        let all_done = adaptive && states.iter().all(|t| t.converged.iter().all(|&c| c));
        if all_done {
            break;
        }
        if settings.time_budget_s > 0.0 {
            let elapsed = start.elapsed().as_secs_f64();
            let last = pass_start.elapsed().as_secs_f64();
            if elapsed + last > settings.time_budget_s as f64 {
                break;
            }
        }
    }
    progress.bar.finish_and_clear();
    let mut image = vec![0.0f32; w * h * n];
    let mut mask = vec![0.0f32; w * h];
    let mut spp = vec![0u32; w * h];
    let mut albedo = vec![0.0f32; w * h * n];
    let mut normal = vec![0.0f32; w * h * 3];
    let mut firefly = FireflyStats::default();
    for tile in &states {
        firefly.merge(&tile.firefly);
        for k in 0..tile.taken.len() {
            let (x, y) = (
                (tile.x0 + k as u32 % tile.w) as usize,
                (tile.out_y0 + k as u32 / tile.w) as usize,
            );
            let p = y * w + x;
            let taken = tile.taken[k].max(1);
            let inv = 1.0 / taken as f32;
            for (d, &v) in image[p * n..(p + 1) * n]
                .iter_mut()
                .zip(&tile.sum[k * n..(k + 1) * n])
            {
                *d = v * inv;
            }
            for (d, &v) in albedo[p * n..(p + 1) * n]
                .iter_mut()
                .zip(&tile.albedo[k * n..(k + 1) * n])
            {
                *d = v * inv;
            }
            for (d, &v) in normal[p * 3..(p + 1) * 3]
                .iter_mut()
                .zip(&tile.normal[k * 3..(k + 1) * 3])
            {
                *d = v * inv;
            }
            mask[p] = tile.hits[k] as f32 * inv;
            spp[p] = tile.taken[k];
        }
    }
    Some(Rendered {
        image,
        mask,
        spp,
        passes,
        albedo,
        normal,
        firefly,
    })
}

/// Render `scene` (N = `scene.n` bands, 1..=128). Returns `None` if `cancelled` fired.
pub fn render(
    scene: &PreparedScene,
    settings: RenderSettings,
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Option<Rendered> {
    let all: Vec<u32> = (0..settings.height.div_ceil(TILE)).collect();
    render_tile_rows(scene, settings, &all, cancelled)
}

/// Render only tile rows `tile_rows` (tile row t = image rows 16t..16t+16; a shard), their
/// pixel rows laid one after the other in the order given: those rows of the whole image's
/// render, bit for bit, because every pixel depends only on its own samples (its sampler is
/// seeded by its place in the whole image; with a time budget the pass count depends on the
/// clock, so a budgeted render is not shardable).
pub fn render_tile_rows(
    scene: &PreparedScene,
    settings: RenderSettings,
    tile_rows: &[u32],
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Option<Rendered> {
    match scene.n {
        0..=4 => render_with::<4>(scene, settings, tile_rows, cancelled),
        5..=8 => render_with::<8>(scene, settings, tile_rows, cancelled),
        9..=16 => render_with::<16>(scene, settings, tile_rows, cancelled),
        17..=32 => render_with::<32>(scene, settings, tile_rows, cancelled),
        33..=64 => render_with::<64>(scene, settings, tile_rows, cancelled),
        _ => render_with::<128>(scene, settings, tile_rows, cancelled),
    }
}

#[cfg(test)]
mod adaptive_tests {
    use super::*;

    #[test]
    fn convergence_matches_the_two_pass_formula() {
        // Reference: mean and unbiased variance computed directly (two passes, f64), then
        // 1.96·s/(√n·|mean|).
        let ys = [0.31, 0.27, 0.45, 0.12, 0.38, 0.29, 0.33, 0.41, 0.05, 0.36];
        let mut c = Convergence::default();
        assert!(c.relative_error().is_infinite());
        for y in ys {
            c.add(y);
        }
        let n = ys.len() as f64;
        let mean = ys.iter().sum::<f64>() / n;
        let var = ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / (n - 1.0);
        let want = 1.96 * (var / n).sqrt() / mean;
        assert!(
            (c.relative_error() - want).abs() < 1e-12 * want,
            "{}",
            c.relative_error()
        );
        // Constant samples: no error at all.
        let mut z = Convergence::default();
        for _ in 0..4 {
            z.add(0.5);
        }
        assert_eq!(z.relative_error(), 0.0);
    }

    #[test]
    fn remaining_time_is_proportional_to_the_work_left() {
        assert_eq!(remaining_seconds(10.0, 25, 100), 30.0);
        assert_eq!(remaining_seconds(10.0, 100, 100), 0.0);
        assert!(remaining_seconds(1.0, 0, 100).is_infinite());
    }
}
