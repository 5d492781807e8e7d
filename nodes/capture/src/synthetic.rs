//! A synthetic camera, for brackets with a known truth: a response with a knee, seeded shot
//! and read noise that depend only on (seed, shot, pixel, channel), and the layout of the test
//! scene (which material each pixel of an equirectangular image shows). The scene's spectra
//! and the camera's sensitivity are the caller's (`synthetic_capture` in specgraph-nodes).

/// The camera response of the synthetic camera: exposure x (1 = full well) → normalised code
/// value v in 0..1. A power law v = x^(1/γ) (a display-referred camera) with a soft shoulder
/// above `knee`: v' = k + (1 − k) tanh((v − k)/(1 − k)), continuous with slope 1 at the knee.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KneeResponse {
    pub gamma: f64,
    pub knee: f64,
}

impl KneeResponse {
    pub fn forward(&self, x: f64) -> f64 {
        let v = x.max(0.0).powf(1.0 / self.gamma);
        let k = self.knee;
        if v <= k {
            v
        } else {
            k + (1.0 - k) * ((v - k) / (1.0 - k)).tanh()
        }
    }
    /// x = f⁻¹(v) for v in 0..1 (v → 1 is the asymptote of the shoulder).
    pub fn inverse(&self, v: f64) -> f64 {
        let k = self.knee;
        let u = if v <= k {
            v.max(0.0)
        } else {
            let t = ((v - k) / (1.0 - k)).min(1.0 - 1e-12);
            k + (1.0 - k) * t.atanh()
        };
        u.powf(self.gamma)
    }
    /// The code an exposure produces (8-bit).
    pub fn code(&self, x: f64) -> u16 {
        (self.forward(x).clamp(0.0, 1.0) * 255.0).round() as u16
    }
    /// The relative exposure each 8-bit code stands for: f⁻¹ at the code's centre; code 255
    /// (the shoulder's clipped top) at 254.75/255, inside its quantisation bin.
    pub fn code_table(&self) -> Vec<f64> {
        (0..256)
            .map(|z| {
                let v = if z == 255 {
                    254.75 / 255.0
                } else {
                    z as f64 / 255.0
                };
                self.inverse(v)
            })
            .collect()
    }
}

/// A counter-based random number: splitmix64 of the key. Noise depends only on (seed, shot,
/// pixel, channel), so it is the same for any thread count.
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A standard normal deviate for `key` (Box–Muller on two counter-based uniforms).
pub fn gaussian(key: u64) -> f64 {
    let a = splitmix64(key);
    let b = splitmix64(a ^ 0x5851_F42D_4C95_7F2D);
    let u1 = ((a >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    let u2 = (b >> 11) as f64 / (1u64 << 53) as f64;
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// The synthetic sensor: its response and noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensor {
    pub response: KneeResponse,
    /// Shot noise: σ = √(x / full_well) for the exposure x (x = 1 fills the sensor).
    pub full_well: f64,
    /// Read noise σ, in the same units.
    pub read_noise: f64,
    /// Noise seed.
    pub seed: u64,
}

impl Sensor {
    /// The 8-bit codes of shot number `shot` of `time` seconds of the interleaved RGB
    /// radiance `camera_rgb` (`width` pixels a row): x = rgb·t plus shot and read noise,
    /// v = f(x), Z = round(255 v). Rows in parallel; the same codes for any thread count.
    pub fn shoot(&self, camera_rgb: &[f32], width: usize, time: f64, shot: u64) -> Vec<u16> {
        use rayon::prelude::*;
        let w = width;
        let resp = self.response;
        let mut codes = vec![0u16; camera_rgb.len()];
        codes
            .par_chunks_mut(w * 3)
            .enumerate()
            .for_each(|(y, row)| {
                for x in 0..w {
                    let p = y * w + x;
                    for c in 0..3 {
                        let mean = f64::from(camera_rgb[p * 3 + c]) * time;
                        let key = self.seed.wrapping_mul(0x100_0000_01B3)
                            ^ (shot << 56)
                            ^ ((p as u64) << 2)
                            ^ c as u64;
                        let sd = (mean.max(0.0) / self.full_well
                            + self.read_noise * self.read_noise)
                            .sqrt();
                        let xn = (mean + sd * gaussian(key)).max(0.0);
                        row[x * 3 + c] = resp.code(xn);
                    }
                }
            });
        codes
    }
}

/// Which base material a pixel of the test scene shows, and its scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Texel {
    /// 0..24 the ColorChecker patches (N. Ohta's order), [`SKY`], [`SUN`].
    pub material: usize,
    pub scale: f64,
}

/// The sky's material.
pub const SKY: usize = 24;
/// The sun's material (flat).
pub const SUN: usize = 25;
/// Number of materials.
pub const MATERIALS: usize = 26;
const NEUTRAL5: usize = 21;
const DARK_SKIN: usize = 0;
const BORDER: usize = 22; // neutral 3.5

/// The test scene's texel at pixel (x, y) of a `w × h` equirectangular image (row 0 the
/// zenith): a sky brighter towards the horizon, a sun disc of 2.5° radius at azimuth 30°,
/// elevation 40°; four walls between −5° and 25° elevation, each a 6×4 grid of the 24
/// ColorChecker patches with grey borders, lit at 100 %, 70 %, 45 % and 25 %; a checkered
/// ground of `neutral 5` and `dark skin` fading to 50 % at the horizon.
pub fn scene_texel(x: usize, y: usize, w: usize, h: usize) -> Texel {
    use std::f64::consts::PI;
    let az = (x as f64 + 0.5) / w as f64 * 360.0;
    let el = 90.0 - (y as f64 + 0.5) / h as f64 * 180.0;
    // Walls: four azimuth ranges of 60°, elevation −5°..25°.
    let walls = [(0.0, 1.0), (90.0, 0.7), (180.0, 0.45), (270.0, 0.25)];
    if (-5.0..25.0).contains(&el) {
        for (a0, light) in walls {
            if (a0..a0 + 60.0).contains(&az) {
                let u = (az - a0) / 60.0 * 6.0; // 6 columns
                let v = (25.0 - el) / 30.0 * 4.0; // 4 rows, top first
                let (col, row) = (u.floor() as usize, v.floor() as usize);
                let (fu, fv) = (u.fract(), v.fract());
                let border = !(0.08..0.92).contains(&fu) || !(0.08..0.92).contains(&fv);
                let material = if border {
                    BORDER
                } else {
                    row.min(3) * 6 + col.min(5)
                };
                return Texel {
                    material,
                    scale: light,
                };
            }
        }
    }
    if el < 0.0 {
        // Checkered ground, darker towards the horizon (more distant, grazing).
        let cells = (az / 10.0).floor() as i64 + ((-el) / 10.0).floor() as i64;
        let material = if cells % 2 == 0 { NEUTRAL5 } else { DARK_SKIN };
        let scale = 0.5 + 0.5 * ((-el) / 90.0);
        return Texel { material, scale };
    }
    // The sun: great-circle distance to (30°, 40°) below 2.5°.
    let (sa, se) = (30f64.to_radians(), 40f64.to_radians());
    let (pa, pe) = (az.to_radians(), el.to_radians());
    let cosd = se.sin() * pe.sin() + se.cos() * pe.cos() * (pa - sa).cos();
    if cosd.clamp(-1.0, 1.0).acos() < 2.5 * PI / 180.0 {
        return Texel {
            material: SUN,
            scale: 1.0,
        };
    }
    Texel {
        material: SKY,
        scale: 0.6 + 0.9 * (1.0 - el.to_radians().sin()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_knee_response_inverts_and_is_continuous_at_the_knee() {
        let r = KneeResponse {
            gamma: 2.2,
            knee: 0.8,
        };
        for x in [1e-6, 0.01, 0.3, 0.6, 0.9, 1.5] {
            assert!(
                (r.inverse(r.forward(x)) - x).abs() < 1e-9 * (1.0 + x),
                "{x}"
            );
        }
        let xk = 0.8f64.powf(2.2);
        assert!((r.forward(xk * (1.0 + 1e-9)) - r.forward(xk * (1.0 - 1e-9))).abs() < 1e-8);
        assert_eq!(r.code(0.0), 0);
        assert_eq!(r.code(100.0), 255);
    }

    #[test]
    fn the_noise_is_standard_normal() {
        // Analytic: mean 0, variance 1; the empirical moments of 20 000 counter-based deviates.
        let n = 20000;
        let g: Vec<f64> = (0..n).map(|k| gaussian(k as u64 * 7919)).collect();
        let mean = g.iter().sum::<f64>() / n as f64;
        let var = g.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64;
        assert!(
            mean.abs() < 0.03 && (var - 1.0).abs() < 0.04,
            "{mean} {var}"
        );
    }

    #[test]
    fn a_noiseless_shot_is_the_response_of_the_exposure() {
        let sensor = Sensor {
            response: KneeResponse {
                gamma: 2.2,
                knee: 0.8,
            },
            full_well: 1e15,
            read_noise: 0.0,
            seed: 1,
        };
        let rgb = [0.1f32, 0.2, 0.4, 0.0, 1.0, 3.0];
        let codes = sensor.shoot(&rgb, 2, 0.5, 0);
        let expect: Vec<u16> = rgb
            .iter()
            .map(|&v| sensor.response.code(f64::from(v) * 0.5))
            .collect();
        // Noise of σ = √(x / 10^15) moves no code here.
        assert_eq!(codes, expect);
        assert_eq!(sensor.shoot(&rgb, 2, 0.5, 0), codes);
    }

    #[test]
    fn the_scene_has_its_walls_sun_sky_and_ground_where_the_doc_says() {
        // 360×180: one pixel per degree. Azimuth 0.5°, elevation 20.5° (row 69) is the first
        // wall's top-left patch (dark skin, full light) or its border; the sun at (30°, 40°)
        // is row 49, column 29; the zenith is sky; the nadir is ground.
        let t = scene_texel(5, 69, 360, 180);
        assert_eq!((t.material, t.scale), (0, 1.0));
        assert_eq!(scene_texel(29, 49, 360, 180).material, SUN);
        assert_eq!(scene_texel(200, 0, 360, 180).material, SKY);
        let g = scene_texel(5, 179, 360, 180);
        assert!(g.material == 21 || g.material == 0);
        assert_eq!(scene_texel(95, 69, 360, 180).scale, 0.7);
    }
}
