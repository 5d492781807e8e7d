//! The N-band equirectangular environment: the background reflectance image f_back of the seed
//! paper (it may exceed 1 where it shows light sources), with importance sampling.
//!
//! Mapping (Mitsuba 3 `envmap`, so the peer renderer sees the same sky from the same EXR): in
//! the environment's frame, a direction d = (sin θ sin φ, cos θ, −sin θ cos φ) sits at
//! u = φ/2π, v = θ/π, row 0 at the zenith (+Y). Radiance is piecewise constant per texel, the
//! same function the sampling distribution is built on, so MIS sees one consistent integrand.
//!
//! Sampling (pbrt-v4 `ImageInfiniteLight`): a piecewise-constant 2D distribution on
//! (Σ_bands L(u, v) + N·k_ambient) · sin θ(v), with the solid-angle density
//! p(ω) = p(u, v) / (2π² sin θ).

use std::f32::consts::{PI, TAU};

use glam::Vec3;

use super::bands::Bands;
use super::distribution::{Distribution2D, EnvironmentSampling};

pub struct EnvironmentMap {
    width: usize,
    height: usize,
    n: usize,
    /// `height × width × n`, already multiplied by the scene's environment scale.
    texels: Vec<f32>,
    distribution: Distribution2D,
    /// Rotation about +Y: world = R(angle) · env.
    cos_r: f32,
    sin_r: f32,
    /// Flat radiance added for reflected (not camera) rays: the `Ambient` illumination.
    pub ambient: f32,
}

pub struct EnvironmentSample<const C: usize> {
    pub wi: Vec3,
    pub radiance: Bands<C>,
    pub pdf: f32,
}

impl EnvironmentMap {
    /// `texels` is `height × width × n` reflectance values (already finite-checked).
    pub fn new(
        width: usize,
        height: usize,
        n: usize,
        texels: &[f32],
        scale: f32,
        rotation_deg: f32,
        ambient: f32,
    ) -> Self {
        let texels: Vec<f32> = texels.iter().map(|v| (v * scale).max(0.0)).collect();
        let func = sampling_function(width, height, n, &texels, ambient);
        let r = rotation_deg.to_radians();
        EnvironmentMap {
            width,
            height,
            n,
            distribution: Distribution2D::new(&func, width, height),
            texels,
            cos_r: r.cos(),
            sin_r: r.sin(),
            ambient,
        }
    }

    /// Common random numbers: sample directions by `guide` (`height × width × channels`, the
    /// same size as the environment, e.g. the reference's spectral environment) instead of by
    /// this environment's own band sum. Every render given the same guide then draws the same
    /// light directions with the same pdfs, whatever its bands hold; the estimate stays
    /// unbiased (the pdf is the guide's, and it is positive wherever the guide is), so only
    /// its variance changes. `scale` and `ambient` enter as in [`EnvironmentMap::new`], so a
    /// guide equal to the environment itself gives the default distribution bit for bit.
    pub fn set_sampling_guide(&mut self, guide: &[f32], channels: usize, scale: f32) {
        let g: Vec<f32> = guide.iter().map(|v| (v * scale).max(0.0)).collect();
        let func = sampling_function(self.width, self.height, channels, &g, self.ambient);
        let method = self.distribution.sampling();
        self.distribution = Distribution2D::with_sampling(&func, self.width, self.height, method);
    }

    /// Draw directions by `method` (the same density and pdf; see [`EnvironmentSampling`]). A
    /// guide set before or after is drawn the same way.
    pub fn set_sampling(&mut self, method: EnvironmentSampling) {
        self.distribution.set_sampling(method);
    }

    #[inline]
    fn to_local(&self, d: Vec3) -> Vec3 {
        // Inverse rotation about +Y.
        Vec3::new(
            self.cos_r * d.x - self.sin_r * d.z,
            d.y,
            self.sin_r * d.x + self.cos_r * d.z,
        )
    }

    #[inline]
    fn to_world(&self, d: Vec3) -> Vec3 {
        Vec3::new(
            self.cos_r * d.x + self.sin_r * d.z,
            d.y,
            -self.sin_r * d.x + self.cos_r * d.z,
        )
    }

    /// (u, v) ∈ [0, 1)² of a world direction.
    #[inline]
    pub fn uv(&self, d: Vec3) -> [f32; 2] {
        let l = self.to_local(d);
        let mut u = l.x.atan2(-l.z) / TAU;
        if u < 0.0 {
            u += 1.0;
        }
        let v = l.y.clamp(-1.0, 1.0).acos() / PI;
        [u.min(1.0 - f32::EPSILON), v.min(1.0 - f32::EPSILON)]
    }

    #[inline]
    fn texel_index(&self, uv: [f32; 2]) -> usize {
        let x = ((uv[0] * self.width as f32) as usize).min(self.width - 1);
        let y = ((uv[1] * self.height as f32) as usize).min(self.height - 1);
        y * self.width + x
    }

    /// f_back · scale along a world direction (what a camera ray that misses sees).
    #[inline]
    pub fn background<const C: usize>(&self, d: Vec3) -> Bands<C> {
        self.background_at(self.uv(d))
    }

    /// [`EnvironmentMap::background`] at (u, v) = `uv(d)`, for a caller that needs the (u, v) for
    /// the pdf as well (one `atan2` and `acos` per escaped ray instead of two).
    #[inline]
    pub fn background_at<const C: usize>(&self, uv: [f32; 2]) -> Bands<C> {
        let i = self.texel_index(uv);
        Bands::from_window(&self.texels, i * self.n, self.n)
    }

    /// Radiance arriving along a reflected ray: background plus the flat ambient k.
    #[inline]
    pub fn radiance<const C: usize>(&self, d: Vec3) -> Bands<C> {
        self.radiance_at(self.uv(d))
    }

    /// [`EnvironmentMap::radiance`] at (u, v) = `uv(d)`.
    #[inline]
    pub fn radiance_at<const C: usize>(&self, uv: [f32; 2]) -> Bands<C> {
        let b = self.background_at::<C>(uv);
        if self.ambient > 0.0 {
            b + Bands::flat(self.ambient, self.n)
        } else {
            b
        }
    }

    /// False when the environment is black everywhere: nothing to sample.
    pub fn can_sample(&self) -> bool {
        self.distribution.integral() > 0.0
    }

    /// The solid-angle density `sample` draws world direction `d` with.
    #[inline]
    pub fn pdf(&self, d: Vec3) -> f32 {
        self.pdf_at(d, self.uv(d))
    }

    /// [`EnvironmentMap::pdf`] of `d` with its (u, v) = `uv(d)` already computed.
    #[inline]
    pub fn pdf_at(&self, d: Vec3, uv: [f32; 2]) -> f32 {
        if !self.can_sample() {
            return 0.0;
        }
        let l = self.to_local(d);
        let sin_theta = (1.0 - l.y * l.y).max(0.0).sqrt();
        if sin_theta == 0.0 {
            return 0.0;
        }
        self.distribution.pdf(uv) / (2.0 * PI * PI * sin_theta)
    }

    pub fn sample<const C: usize>(&self, u: [f32; 2]) -> Option<EnvironmentSample<C>> {
        if !self.can_sample() {
            return None;
        }
        let (uv, pdf_uv) = self.distribution.sample(u);
        if pdf_uv == 0.0 {
            return None;
        }
        let (theta, phi) = (uv[1] * PI, uv[0] * TAU);
        let (st, ct) = theta.sin_cos();
        if st == 0.0 {
            return None;
        }
        let l = Vec3::new(st * phi.sin(), ct, -st * phi.cos());
        let wi = self.to_world(l);
        let i = self.texel_index(uv);
        let mut radiance = Bands::from_window(&self.texels, i * self.n, self.n);
        if self.ambient > 0.0 {
            radiance += Bands::flat(self.ambient, self.n);
        }
        Some(EnvironmentSample {
            wi,
            radiance,
            pdf: pdf_uv / (2.0 * PI * PI * st),
        })
    }
}

/// The function the directions are drawn by: (Σ_bands L(u, v) + n·k_ambient) · sin θ(v).
fn sampling_function(
    width: usize,
    height: usize,
    n: usize,
    texels: &[f32],
    ambient: f32,
) -> Vec<f32> {
    let mut func = vec![0.0f32; width * height];
    for y in 0..height {
        let sin_theta = (PI * (y as f32 + 0.5) / height as f32).sin();
        for x in 0..width {
            let t = &texels[(y * width + x) * n..(y * width + x + 1) * n];
            func[y * width + x] = (t.iter().sum::<f32>() + n as f32 * ambient) * sin_theta;
        }
    }
    func
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mapping_matches_mitsubas_envmap_convention() {
        // Hand-derived from u = atan2(x, −z)/2π, v = acos(y)/π: −Z is u = 0, +X is u = ¼,
        // +Z is u = ½, −X is u = ¾; +Y is v = 0 and the horizon v = ½.
        let e = EnvironmentMap::new(4, 2, 1, &[0.0; 8], 1.0, 0.0, 0.0);
        let cases = [
            (Vec3::NEG_Z, 0.0),
            (Vec3::X, 0.25),
            (Vec3::Z, 0.5),
            (Vec3::NEG_X, 0.75),
        ];
        for (d, u) in cases {
            let uv = e.uv(d);
            assert!(
                (uv[0] - u).abs() < 1e-6 && (uv[1] - 0.5).abs() < 1e-6,
                "{d}: {uv:?}"
            );
        }
        assert!(e.uv(Vec3::Y)[1] < 1e-6);
        // Rotating the environment by +90° about Y carries what was at −Z to −X... so the
        // world direction −X now reads the texel at u = 0.
        let r = EnvironmentMap::new(4, 2, 1, &[0.0; 8], 1.0, 90.0, 0.0);
        assert!(r.uv(Vec3::NEG_X)[0] < 1e-5 || r.uv(Vec3::NEG_X)[0] > 1.0 - 1e-5);
    }

    #[test]
    fn sampling_density_integrates_to_one_over_the_sphere_and_matches_pdf() {
        // ∫ p(ω) dω = 1 checked by a midpoint rule in (θ, φ) with dω = sin θ dθ dφ.
        let (w, h, n) = (8, 4, 2);
        let tex: Vec<f32> = (0..w * h * n).map(|i| 0.1 + (i % 7) as f32).collect();
        let e = EnvironmentMap::new(w, h, n, &tex, 1.0, 30.0, 0.0);
        let (nt, np) = (400, 800);
        let mut total = 0.0f64;
        for i in 0..nt {
            let th = (i as f64 + 0.5) / nt as f64 * std::f64::consts::PI;
            for j in 0..np {
                let ph = (j as f64 + 0.5) / np as f64 * std::f64::consts::TAU;
                let d = Vec3::new(
                    (th.sin() * ph.sin()) as f32,
                    th.cos() as f32,
                    (-th.sin() * ph.cos()) as f32,
                );
                total += e.pdf(d) as f64
                    * th.sin()
                    * (std::f64::consts::PI / nt as f64)
                    * (std::f64::consts::TAU / np as f64);
            }
        }
        assert!((total - 1.0).abs() < 2e-3, "{total}");
        let s = e.sample::<4>([0.37, 0.61]).unwrap();
        assert!((s.pdf - e.pdf(s.wi)).abs() / s.pdf < 1e-3);
        assert_eq!(s.radiance, e.radiance::<4>(s.wi));
    }
}
