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
//! `max_depth` counts surface bounces (pbrt's convention): 1 is direct lighting only.
//! Mitsuba 3's `max_depth` counts path segments, so ours = Mitsuba's − 1.

use glam::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::accel::SceneGeometry;
use super::bands::Bands;
use super::bsdf::{Bsdf, Frame};
use super::camera::PinholeCamera;
use super::environment::EnvironmentMap;
use super::sampler::PixelSampler;

/// Which estimators light the scene: MIS of both (the default) or one alone, for the
/// convergence tests that show the three agree.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Strategy {
    #[default]
    Mis,
    /// Only BSDF-sampled rays that escape see the environment.
    BsdfOnly,
    /// Only environment samples light non-delta surfaces.
    LightOnly,
}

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

#[derive(Clone, Copy, Debug)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub max_depth: u32,
    pub seed: u64,
    pub strategy: Strategy,
}

/// The rendered N-band image (`height × width × n`) and its object coverage mask.
pub struct Rendered {
    pub image: Vec<f32>,
    pub mask: Vec<f32>,
}

/// Tile side in pixels; a shard of `nband_trace` is a run of whole tile rows.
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

    /// One path from the camera: (radiance, did the camera ray hit an object).
    fn li(&self, mut o: Vec3, mut d: Vec3, sampler: &mut PixelSampler) -> (Bands<C>, bool) {
        let n = self.scene.n;
        let env = &self.scene.environment;
        let strategy = self.settings.strategy;
        let mut l = Bands::<C>::ZERO;
        let mut beta = Bands::<C>::flat(1.0, n);
        let mut prev_pdf = 0.0f32;
        let mut prev_delta = true;
        let mut hit_object = false;
        for bounce in 0..=self.settings.max_depth {
            let Some(hit) = self.scene.geometry.intersect(o, d) else {
                if bounce == 0 {
                    l += env.background::<C>(d);
                    break;
                }
                let w = match strategy {
                    _ if prev_delta => 1.0,
                    Strategy::BsdfOnly => 1.0,
                    Strategy::LightOnly => 0.0,
                    Strategy::Mis => power_heuristic(prev_pdf, env.pdf(d)),
                };
                if w > 0.0 {
                    l += beta * env.radiance::<C>(d).scale(w);
                }
                break;
            };
            if bounce == 0 {
                hit_object = true;
            }
            let bsdf = &self.bsdfs[hit.material as usize];
            if let Some(e) = bsdf.emitted() {
                l += beta * e;
            }
            if bounce == self.settings.max_depth {
                break;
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

            let u_light = sampler.get2d();
            let u_lobe = sampler.get1d();
            let u_bsdf = sampler.get2d();
            let u_rr = sampler.get1d();

            if !bsdf.is_delta() {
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
                                    l += beta * f * s.radiance.scale(w / s.pdf);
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
                                l += beta * f.scale(k);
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
        (l, hit_object)
    }

    fn render_tile(&self, x0: u32, y0: u32, out: &mut [f32], mask: &mut [f32]) {
        let n = self.scene.n;
        let s = self.settings;
        let x1 = (x0 + TILE).min(s.width);
        let y1 = (y0 + TILE).min(s.height);
        let tw = (x1 - x0) as usize;
        let inv = 1.0 / s.spp as f32;
        for y in y0..y1 {
            for x in x0..x1 {
                let pixel = y as u64 * s.width as u64 + x as u64;
                let mut acc = Bands::<C>::ZERO;
                let mut hits = 0u32;
                for i in 0..s.spp {
                    let mut sampler = PixelSampler::new(s.seed, pixel, i);
                    let j = sampler.get2d();
                    let (o, d) = self.scene.camera.ray(x as f32 + j[0], y as f32 + j[1]);
                    let (l, hit) = self.li(o, d, &mut sampler);
                    if l.is_finite() {
                        acc += l;
                    }
                    hits += hit as u32;
                }
                let k = (y - y0) as usize * tw + (x - x0) as usize;
                for (c, v) in out[k * n..(k + 1) * n].iter_mut().enumerate() {
                    *v = acc.0[c] * inv;
                }
                mask[k] = hits as f32 * inv;
            }
        }
    }
}

/// Render at band capacity C (`n ≤ C`). Deterministic for any rayon pool: every pixel's value
/// depends only on its own samples, and tiles are assembled in a fixed order.
fn render_with<const C: usize>(
    scene: &PreparedScene,
    settings: RenderSettings,
    rows: std::ops::Range<u32>,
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
    // Only rows `rows` of the image (a shard), widened to whole tile rows.
    let end = rows
        .end
        .div_ceil(TILE)
        .saturating_mul(TILE)
        .min(settings.height);
    let rows = (rows.start / TILE * TILE).min(end)..end;
    let (w, h, n) = (settings.width as usize, rows.len(), scene.n);
    let tiles: Vec<(u32, u32)> = rows
        .clone()
        .step_by(TILE as usize)
        .flat_map(|y| {
            (0..settings.width)
                .step_by(TILE as usize)
                .map(move |x| (x, y))
        })
        .collect();
    // A progress bar over tiles on an interactive terminal only; it never affects the pixels.
    let progress = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        indicatif::ProgressBar::new(tiles.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let results: Vec<Option<(Vec<f32>, Vec<f32>)>> = tiles
        .par_iter()
        .map(|&(x0, y0)| {
            if cancelled() {
                return None;
            }
            progress.inc(1);
            let tw = (x0 + TILE).min(settings.width) - x0;
            let th = (y0 + TILE).min(settings.height) - y0;
            let mut out = vec![0.0f32; (tw * th) as usize * n];
            let mut mask = vec![0.0f32; (tw * th) as usize];
            tracer.render_tile(x0, y0, &mut out, &mut mask);
            Some((out, mask))
        })
        .collect();
    progress.finish_and_clear();
    let mut image = vec![0.0f32; w * h * n];
    let mut mask = vec![0.0f32; w * h];
    for (&(x0, y0), r) in tiles.iter().zip(results) {
        let (tile, tmask) = r?;
        let tw = ((x0 + TILE).min(settings.width) - x0) as usize;
        for (row, (src, msrc)) in tile
            .chunks_exact(tw * n)
            .zip(tmask.chunks_exact(tw))
            .enumerate()
        {
            let y = (y0 - rows.start) as usize + row;
            let start = y * w + x0 as usize;
            image[start * n..(start + tw) * n].copy_from_slice(src);
            mask[start..start + tw].copy_from_slice(msrc);
        }
    }
    Some(Rendered { image, mask })
}

/// Render `scene` (N = `scene.n` bands, 1..=128). Returns `None` if `cancelled` fired.
pub fn render(
    scene: &PreparedScene,
    settings: RenderSettings,
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Option<Rendered> {
    render_rows(scene, settings, 0..settings.height, cancelled)
}

/// Render only the tile rows that cover image rows `rows` (a shard): those rows of the whole
/// image's render, bit for bit, because every pixel depends only on its own samples.
pub fn render_rows(
    scene: &PreparedScene,
    settings: RenderSettings,
    rows: std::ops::Range<u32>,
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Option<Rendered> {
    match scene.n {
        0..=4 => render_with::<4>(scene, settings, rows, cancelled),
        5..=8 => render_with::<8>(scene, settings, rows, cancelled),
        9..=16 => render_with::<16>(scene, settings, rows, cancelled),
        17..=32 => render_with::<32>(scene, settings, rows, cancelled),
        33..=64 => render_with::<64>(scene, settings, rows, cancelled),
        _ => render_with::<128>(scene, settings, rows, cancelled),
    }
}
