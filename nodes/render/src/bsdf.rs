//! The N-band BSDFs, in a local shading frame where the normal is +Z and wo.z > 0.
//!
//! Every material is a reflector (the tracer has no transmission). Each returns
//! f(wo, wi)·cos θi and the solid-angle pdf its sampler would draw wi with, so the integrator can
//! weight light samples and BSDF samples with the power heuristic (Veach 1997, §9.2).
//!
//! GGX (Trowbridge–Reitz) with α = the scene's `roughness`:
//! D(h) = α² / (π ((α² − 1) cos²θh + 1)²), Λ(w) = (√(1 + α² tan²θ) − 1)/2,
//! height-correlated masking–shadowing G₂ = 1/(1 + Λ(wo) + Λ(wi)) (Heitz 2014), sampled by
//! visible normals (Heitz 2018), p(wi) = G₁(wo) D(h) / (4 cos θo).

use std::f32::consts::{FRAC_1_PI, PI, TAU};

use glam::Vec3;

use super::bands::Bands;

/// Below this α a lobe is treated as a perfect mirror (a delta distribution).
pub const DELTA_ALPHA: f32 = 1e-4;

/// An orthonormal frame around a unit normal (Duff et al. 2017, "Building an Orthonormal Basis,
/// Revisited").
#[derive(Clone, Copy)]
pub struct Frame {
    pub s: Vec3,
    pub t: Vec3,
    pub n: Vec3,
}

impl Frame {
    #[inline]
    pub fn new(n: Vec3) -> Self {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        Frame {
            s: Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
            t: Vec3::new(b, sign + n.y * n.y * a, -n.y),
            n,
        }
    }
    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }
    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

/// Malley's method: cosine-weighted hemisphere, p = cos θ / π.
#[inline]
pub fn cosine_hemisphere(u: [f32; 2]) -> Vec3 {
    let r = u[0].sqrt();
    let phi = TAU * u[1];
    let (s, c) = phi.sin_cos();
    Vec3::new(r * c, r * s, (1.0 - u[0]).max(0.0).sqrt())
}

/// Unpolarised Fresnel reflectance of a dielectric interface entered from the outside with
/// relative index η (Born & Wolf; pbrt-v4 eq. 9.6).
#[inline]
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    0.5 * (rs * rs + rp * rp)
}

/// Schlick's approximation per band, F = F0 + (1 − F0)(1 − cos)^5.
#[inline]
fn schlick<const C: usize>(f0: Bands<C>, cos: f32, n: usize) -> Bands<C> {
    let m = (1.0 - cos.clamp(0.0, 1.0)).powi(5);
    f0 + (Bands::flat(1.0, n) + f0.scale(-1.0)).scale(m)
}

#[inline]
fn ggx_d(h: Vec3, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let c2 = h.z * h.z;
    let d = (a2 - 1.0) * c2 + 1.0;
    a2 / (PI * d * d)
}

#[inline]
fn ggx_lambda(w: Vec3, alpha: f32) -> f32 {
    let c2 = w.z * w.z;
    if c2 <= 0.0 {
        return f32::INFINITY;
    }
    let tan2 = (1.0 - c2).max(0.0) / c2;
    0.5 * ((1.0 + alpha * alpha * tan2).sqrt() - 1.0)
}

#[inline]
fn ggx_g1(w: Vec3, alpha: f32) -> f32 {
    1.0 / (1.0 + ggx_lambda(w, alpha))
}

#[inline]
fn ggx_g2(wo: Vec3, wi: Vec3, alpha: f32) -> f32 {
    1.0 / (1.0 + ggx_lambda(wo, alpha) + ggx_lambda(wi, alpha))
}

/// A visible normal for wo (Heitz 2018, "Sampling the GGX Distribution of Visible Normals").
#[inline]
fn ggx_sample_vndf(wo: Vec3, alpha: f32, u: [f32; 2]) -> Vec3 {
    let vh = Vec3::new(alpha * wo.x, alpha * wo.y, wo.z).normalize();
    let lensq = vh.x * vh.x + vh.y * vh.y;
    let t1 = if lensq > 0.0 {
        Vec3::new(-vh.y, vh.x, 0.0) / lensq.sqrt()
    } else {
        Vec3::X
    };
    let t2 = vh.cross(t1);
    let r = u[0].sqrt();
    let phi = TAU * u[1];
    let p1 = r * phi.cos();
    let s = 0.5 * (1.0 + vh.z);
    let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * phi.sin();
    let nh = t1 * p1 + t2 * p2 + vh * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
    Vec3::new(alpha * nh.x, alpha * nh.y, nh.z.max(1e-6)).normalize()
}

/// p(wi) of reflecting wo about a visible normal: G₁(wo) D(h) / (4 cos θo).
#[inline]
fn ggx_pdf(wo: Vec3, h: Vec3, alpha: f32) -> f32 {
    ggx_g1(wo, alpha) * ggx_d(h, alpha) / (4.0 * wo.z)
}

#[inline]
fn reflect(wo: Vec3, h: Vec3) -> Vec3 {
    h * (2.0 * wo.dot(h)) - wo
}

/// An N-band BSDF with its reflectances resolved to band values.
#[derive(Clone, Copy, Debug)]
pub enum Bsdf<const C: usize> {
    Diffuse {
        rho: Bands<C>,
    },
    /// Lambertian base ρ under a clear dielectric GGX coat of index η.
    ///
    /// f = f_coat + (1 − F(θi))(1 − F(θo)) ρ/π, with f_coat = D G₂ F(wo·h) / (4 cos θo cos θi).
    /// Light reaching the base has passed the coat once each way, so the base is weighted by
    /// the two Fresnel transmittances. It creates no energy (directional albedo ≤ 1 for ρ = 1,
    /// checked by quadrature for α ∈ [0, 1] and θo up to 86° in the tests) but, unlike a full layered
    /// model, drops the light the coat reflects back down onto the base (so it is slightly dark
    /// at ρ → 1, like Ashikhmin–Shirley's coupling).
    GlossyPaint {
        rho: Bands<C>,
        /// Mean of ρ over the N bands, for lobe selection.
        rho_mean: f32,
        alpha: f32,
        eta: f32,
    },
    /// GGX conductor: f = D G₂ F_schlick(wo·h; F0) / (4 cos θo cos θi).
    Metal {
        f0: Bands<C>,
        alpha: f32,
    },
    /// The seed paper's F = f·(k + f_back(mirror)): a delta mirror of weight f plus a flat
    /// term f·k that the integrator adds like emission.
    PaperGloss {
        f: Bands<C>,
        k: f32,
    },
}

pub struct BsdfSample<const C: usize> {
    pub wi: Vec3,
    /// f·cos θi / pdf.
    pub weight: Bands<C>,
    pub pdf: f32,
    pub delta: bool,
    /// The GGX roughness of the lobe drawn (1 for a diffuse lobe, 0 for a delta): whether path
    /// regularisation counts the vertex as rough (`firefly`).
    pub roughness: f32,
}

impl<const C: usize> Bsdf<C> {
    /// True when no light sample can ever hit a lobe (all lobes are deltas): skip NEE.
    pub fn is_delta(&self) -> bool {
        match *self {
            Bsdf::Metal { alpha, .. } => alpha < DELTA_ALPHA,
            Bsdf::PaperGloss { .. } => true,
            _ => false,
        }
    }

    /// The flat term the surface adds on its own (paper_gloss's f·k).
    pub fn emitted(&self) -> Option<Bands<C>> {
        match *self {
            Bsdf::PaperGloss { f, k } if k > 0.0 => Some(f.scale(k)),
            _ => None,
        }
    }

    /// The first-hit albedo a denoiser is guided by: the surface's reflectance in bands, its
    /// colour without the light. Diffuse ρ; glossy paint its base ρ (the coat is colourless);
    /// metal its Schlick reflectance at the viewing angle (a mirror's exact weight); the
    /// paper's model its f.
    pub fn albedo(&self, wo: Vec3, n: usize) -> Bands<C> {
        match *self {
            Bsdf::Diffuse { rho } | Bsdf::GlossyPaint { rho, .. } => rho,
            Bsdf::Metal { f0, .. } => schlick(f0, wo.z, n),
            Bsdf::PaperGloss { f, .. } => f,
        }
    }

    /// This BSDF with its GGX roughness raised to `min_alpha` (path regularisation,
    /// Kaplanyan & Dachsbacher 2013; `firefly`), or `None` if it is already that rough or has
    /// no GGX lobe (diffuse; the paper's model, whose mirror has no roughness to raise).
    pub fn regularised(&self, min_alpha: f32) -> Option<Bsdf<C>> {
        match *self {
            Bsdf::GlossyPaint {
                rho,
                rho_mean,
                alpha,
                eta,
            } if alpha < min_alpha => Some(Bsdf::GlossyPaint {
                rho,
                rho_mean,
                alpha: min_alpha,
                eta,
            }),
            Bsdf::Metal { f0, alpha } if alpha < min_alpha => Some(Bsdf::Metal {
                f0,
                alpha: min_alpha,
            }),
            _ => None,
        }
    }

    /// Probability of sampling the coat lobe of glossy paint: in proportion to the lobes'
    /// rough albedos, kept in [0.1, 0.9] so neither lobe is starved.
    #[inline]
    fn coat_probability(wo: Vec3, rho_mean: f32, eta: f32) -> f32 {
        let fo = fresnel_dielectric(wo.z, eta);
        let base = (1.0 - fo) * rho_mean;
        (fo / (fo + base).max(1e-6)).clamp(0.1, 0.9)
    }

    /// f(wo, wi)·cos θi and the pdf of sampling wi, for the non-delta lobes.
    pub fn eval(&self, wo: Vec3, wi: Vec3, n: usize) -> (Bands<C>, f32) {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return (Bands::ZERO, 0.0);
        }
        match *self {
            Bsdf::Diffuse { rho } => (rho.scale(FRAC_1_PI * wi.z), wi.z * FRAC_1_PI),
            Bsdf::GlossyPaint {
                rho,
                rho_mean,
                alpha,
                eta,
            } => {
                let pc = Self::coat_probability(wo, rho_mean, eta);
                let t =
                    (1.0 - fresnel_dielectric(wi.z, eta)) * (1.0 - fresnel_dielectric(wo.z, eta));
                let mut f = rho.scale(t * FRAC_1_PI * wi.z);
                let mut pdf = (1.0 - pc) * wi.z * FRAC_1_PI;
                if alpha >= DELTA_ALPHA {
                    let h = (wo + wi).normalize();
                    let spec = ggx_d(h, alpha)
                        * ggx_g2(wo, wi, alpha)
                        * fresnel_dielectric(wo.dot(h), eta)
                        / (4.0 * wo.z);
                    f += Bands::flat(spec, n);
                    pdf += pc * ggx_pdf(wo, h, alpha);
                }
                (f, pdf)
            }
            Bsdf::Metal { f0, alpha } => {
                if alpha < DELTA_ALPHA {
                    return (Bands::ZERO, 0.0);
                }
                let h = (wo + wi).normalize();
                let s = ggx_d(h, alpha) * ggx_g2(wo, wi, alpha) / (4.0 * wo.z);
                (schlick(f0, wo.dot(h), n).scale(s), ggx_pdf(wo, h, alpha))
            }
            Bsdf::PaperGloss { .. } => (Bands::ZERO, 0.0),
        }
    }

    /// Draw wi; `u_lobe` picks a lobe, `u` the direction within it.
    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: [f32; 2], n: usize) -> Option<BsdfSample<C>> {
        if wo.z <= 0.0 {
            return None;
        }
        let mirror = Vec3::new(-wo.x, -wo.y, wo.z);
        match *self {
            Bsdf::Diffuse { rho } => {
                let wi = cosine_hemisphere(u);
                (wi.z > 0.0).then_some(BsdfSample {
                    wi,
                    weight: rho,
                    pdf: wi.z * FRAC_1_PI,
                    delta: false,
                    roughness: 1.0,
                })
            }
            Bsdf::GlossyPaint {
                rho_mean,
                alpha,
                eta,
                ..
            } => {
                let pc = Self::coat_probability(wo, rho_mean, eta);
                if alpha < DELTA_ALPHA && u_lobe < pc {
                    let fo = fresnel_dielectric(wo.z, eta);
                    return Some(BsdfSample {
                        wi: mirror,
                        weight: Bands::flat(fo / pc, n),
                        pdf: pc,
                        delta: true,
                        roughness: 0.0,
                    });
                }
                let (wi, roughness) = if u_lobe < pc {
                    (reflect(wo, ggx_sample_vndf(wo, alpha, u)), alpha)
                } else {
                    (cosine_hemisphere(u), 1.0)
                };
                let (f, pdf) = self.eval(wo, wi, n);
                (pdf > 0.0).then(|| BsdfSample {
                    wi,
                    weight: f.scale(1.0 / pdf),
                    pdf,
                    delta: false,
                    roughness,
                })
            }
            Bsdf::Metal { f0, alpha } => {
                if alpha < DELTA_ALPHA {
                    return Some(BsdfSample {
                        wi: mirror,
                        weight: schlick(f0, wo.z, n),
                        pdf: 1.0,
                        delta: true,
                        roughness: 0.0,
                    });
                }
                let h = ggx_sample_vndf(wo, alpha, u);
                let wi = reflect(wo, h);
                if wi.z <= 0.0 {
                    return None;
                }
                // f cos/pdf = F · G₂/G₁(wo): D and the cosines cancel.
                let w = ggx_g2(wo, wi, alpha) / ggx_g1(wo, alpha);
                Some(BsdfSample {
                    wi,
                    weight: schlick(f0, wo.dot(h), n).scale(w),
                    pdf: ggx_pdf(wo, h, alpha),
                    delta: false,
                    roughness: alpha,
                })
            }
            Bsdf::PaperGloss { f, .. } => Some(BsdfSample {
                wi: mirror,
                weight: f,
                pdf: 1.0,
                delta: true,
                roughness: 0.0,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(theta: f32, phi: f32) -> Vec3 {
        Vec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    }

    /// ∫ over the hemisphere by a midpoint rule in (θ, φ): an independent integrator.
    fn quadrature(mut g: impl FnMut(Vec3) -> f32) -> f64 {
        let (nt, np) = (256, 512);
        let mut s = 0.0f64;
        for i in 0..nt {
            let th = (i as f32 + 0.5) / nt as f32 * PI / 2.0;
            for j in 0..np {
                let ph = (j as f32 + 0.5) / np as f32 * TAU;
                s += g(dir(th, ph)) as f64 * th.sin() as f64;
            }
        }
        s * (PI as f64 / 2.0 / nt as f64) * (TAU as f64 / np as f64)
    }

    #[test]
    fn fresnel_matches_published_values() {
        // Normal incidence on glass η = 1.5: ((η−1)/(η+1))² = 0.04; Brewster's angle
        // atan(1.5) = 56.31° has zero p-reflectance, so F = rs²/2 = 0.0740 (Hecht, Optics §4.6).
        assert!((fresnel_dielectric(1.0, 1.5) - 0.04).abs() < 1e-6);
        let b = 1.5f32.atan();
        assert!((fresnel_dielectric(b.cos(), 1.5) - 0.0740).abs() < 5e-4);
        assert!((fresnel_dielectric(0.0, 1.5) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn pdfs_integrate_to_one_and_sampling_matches_eval() {
        let mats: [Bsdf<4>; 3] = [
            Bsdf::Diffuse {
                rho: Bands::flat(0.5, 3),
            },
            Bsdf::GlossyPaint {
                rho: Bands::flat(0.7, 3),
                rho_mean: 0.7,
                alpha: 0.3,
                eta: 1.5,
            },
            Bsdf::Metal {
                f0: Bands::flat(0.9, 3),
                alpha: 0.4,
            },
        ];
        let wo = dir(0.6, 0.3);
        for m in mats {
            // ∫ p(wi) dwi over the upper hemisphere ≤ 1: the rest is what the sampler sends
            // below the horizon (for the α = 0.4 metal at 34°, about 14% of reflected visible
            // normals). The quadrature is the independent reference.
            let total = quadrature(|wi| m.eval(wo, wi, 3).1);
            assert!(total <= 1.0 + 2e-3 && total > 0.8, "{m:?}: ∫pdf = {total}");
            // MC albedo via the sampler equals quadrature of f·cos.
            let albedo_q = quadrature(|wi| m.eval(wo, wi, 3).0 .0[0]);
            let k = 256;
            let mut acc = 0.0f64;
            for i in 0..k {
                for j in 0..k {
                    let u = [(i as f32 + 0.5) / k as f32, (j as f32 + 0.5) / k as f32];
                    let lobe = ((i * 7 + j * 13) % 101) as f32 / 101.0;
                    if let Some(s) = m.sample(wo, lobe, u, 3) {
                        let (f, pdf) = m.eval(wo, s.wi, 3);
                        assert!((s.pdf - pdf).abs() <= 1e-3 * pdf.max(1.0), "{m:?}");
                        assert!(
                            (s.weight.0[0] - f.0[0] / pdf).abs() < 1e-3 * (1.0 + s.weight.0[0])
                        );
                        acc += s.weight.0[0] as f64;
                    }
                }
            }
            let albedo_mc = acc / (k * k) as f64;
            assert!(
                (albedo_mc - albedo_q).abs() < 0.01,
                "{m:?}: sampled {albedo_mc} vs quadrature {albedo_q}"
            );
        }
    }

    #[test]
    fn glossy_paint_never_reflects_more_than_it_receives() {
        // Directional albedo ∫ f cos dwi ≤ 1 for a white base at every viewing angle and
        // roughness (quadrature); at normal view with a smooth coat it is exactly
        // F(0) + (1 − F(0))·∫(1 − F(θi)) cos/π = 0.04 + 0.96·(1 − F̄) — checked below.
        for alpha in [0.0, 0.05, 0.2, 0.5, 1.0] {
            for theta in [0.0f32, 0.5, 1.0, 1.3, 1.5] {
                let m: Bsdf<4> = Bsdf::GlossyPaint {
                    rho: Bands::flat(1.0, 3),
                    rho_mean: 1.0,
                    alpha,
                    eta: 1.5,
                };
                let wo = dir(theta, 0.0);
                let mut a = quadrature(|wi| m.eval(wo, wi, 3).0 .0[0]);
                if alpha < DELTA_ALPHA {
                    a += fresnel_dielectric(wo.z, 1.5) as f64;
                }
                assert!(a <= 1.0 + 1e-3, "α {alpha}, θ {theta}: albedo {a}");
            }
        }
        // F̄ = 2∫F(μ)μ dμ for η = 1.5 is 0.0918 (hemispherical reflectance of glass; Walter
        // et al. 2007, and d'Eon's tables give 0.092).
        let fbar = quadrature(|wi| fresnel_dielectric(wi.z, 1.5) * wi.z) / PI as f64;
        assert!((fbar - 0.0918).abs() < 1e-3, "{fbar}");
    }
}
