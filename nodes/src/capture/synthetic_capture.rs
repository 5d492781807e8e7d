//! `synthetic_capture` — a known scene photographed as a bracketed exposure stack, with its
//! ground truth: for tests, the demo, and for qualifying a camera pipeline.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `camera` | `"builtin:nikon_d5100"` | the camera sensitivity (a `sensitivity` spec) |
//! | `illuminant` | `"D65"` | the daylight E(λ) lighting the scene (an `illuminant` spec) |
//! | `width`, `height` | `512`, `256` | equirectangular size (2:1) |
//! | `times` | `[1/512, 1/128, 1/32, 1/8, 1/2, 2, 8]` | exposure times in seconds (7 shots, 2 stops apart) |
//! | `sun` | `200.0` | the sun disc's radiance as a multiple of E(λ) (its "reflectance") |
//! | `gamma`, `knee` | `2.2`, `0.8` | camera response: v = x^(1/γ), compressed above `knee` by a tanh shoulder, then 8-bit |
//! | `full_well` | `50000.0` | shot noise: σ = √(x / full_well) for the exposure x (x = 1 fills the sensor; 50 000 e⁻ is a DSLR pixel at base ISO) |
//! | `read_noise` | `0.0002` | read noise σ, in the same units (10 e⁻ of a 50 000 e⁻ well) |
//! | `seed` | `1` | noise seed (noise is a pure function of seed, shot, pixel and channel) |
//! | `folder` | `"synthetic"` | where to write the files, relative to the graph; `""` = write nothing |
//! | `spectral_truth` | `true` | also output/write the spectral reflectance and radiance images |
//!
//! The scene (a sky, a sun, four walls of ColorChecker patches, a ground; every pixel a scalar
//! times one reflectance spectrum) is described where it is made: its layout in
//! `specgraph_capture::synthetic`, its spectra in `specgraph_spectra::estimation::synthetic_scene`.
//!
//! Outputs: `exposures` (the ExposureStack, as `load_exposures` would read the PNGs),
//! `camera_rgb` (the true linear camera RGB: what `hdr_merge` should recover, up to scale),
//! `reflectance` (spectral f_back, `spectral_kind = reflective`), `radiance` (f_back·E as a
//! pending diagonal map on `reflectance`: no extra memory), `response` (the true response as a
//! Table `code,R,G,B` of relative exposure, the format `hdr_merge`'s `Csv` reads) and `files`.
//! Files in `folder`: `exposure_01.png`…, `exposures.csv` (`file,time_s`), `response.csv`,
//! `camera_rgb.exr` and `camera_rgb.pfm` (the truth, PFM for scripts), and with `spectral_truth`
//! `reflectance.exr` (Fichet `T.` channels) and `radiance.exr` (`S0.` channels). All are written
//! atomically (`synthetic_files.rs`). The camera's response and noise and the scene's layout are
//! specgraph-capture's `synthetic.rs`; the spectra, the camera model and the files are here.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use specgraph_capture::synthetic::{scene_texel, KneeResponse, Sensor, Texel};
use specgraph_core::{
    ChannelLayout, EvalContext, Exposure, ExposureStack, Image, Inputs, LinearMap, Node, NodeError,
    Outputs, PortSpec, PortType, Value,
};

use super::synthetic_files::{response_table, write_files, Written};
use specgraph_spectra::estimation::synthetic_scene::scene_spectra;

use crate::estimation::camera::CameraSpec;
use crate::estimation::wiener::system_matrix;
use crate::io::exr::SpectralKind;
use crate::spectral::illuminants::IlluminantSpec;

pub const DOC: &str = "A known equirectangular scene (sky + sun under daylight, walls of ColorChecker \
patches, a ground) photographed through a camera sensitivity and a response with a knee at a list of \
exposure times, with seeded shot + read noise: bracketed 8-bit PNGs with their times, and the ground \
truth (camera RGB, spectral reflectance and radiance EXRs, the true response).";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SyntheticCapture {
    pub camera: String,
    pub illuminant: String,
    pub width: usize,
    pub height: usize,
    pub times: Vec<f64>,
    pub sun: f64,
    pub gamma: f64,
    pub knee: f64,
    pub full_well: f64,
    pub read_noise: f64,
    pub seed: u64,
    pub folder: PathBuf,
    pub spectral_truth: bool,
}

impl Default for SyntheticCapture {
    fn default() -> Self {
        SyntheticCapture {
            camera: "builtin:nikon_d5100".into(),
            illuminant: "D65".into(),
            width: 512,
            height: 256,
            times: (0..7).map(|j| f64::powi(4.0, j) / 512.0).collect(),
            sun: 200.0,
            gamma: 2.2,
            knee: 0.8,
            full_well: 50000.0,
            read_noise: 0.0002,
            seed: 1,
            folder: "synthetic".into(),
            spectral_truth: true,
        }
    }
}

/// Largest synthetic image side.
const MAX_SIDE: usize = 1 << 14;

impl SyntheticCapture {
    fn response(&self) -> KneeResponse {
        KneeResponse {
            gamma: self.gamma,
            knee: self.knee,
        }
    }
}

impl Node for SyntheticCapture {
    const TYPE: &'static str = "synthetic_capture";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;
    const SINK: bool = true;
    fn writes_files(&self) -> bool {
        // Without a folder it writes nothing: its result does not depend on where the graph
        // is, so two machines share it (tests/cluster.rs).
        !self.folder.as_os_str().is_empty()
    }

    fn inputs() -> Vec<PortSpec> {
        Vec::new()
    }
    fn outputs() -> Vec<PortSpec> {
        vec![
            PortSpec::output(
                "exposures",
                PortType::Exposures,
                "the bracketed 8-bit exposures, sorted by time",
            ),
            PortSpec::output(
                "camera_rgb",
                PortType::Image,
                "true linear camera RGB (white reflector = 1)",
            ),
            PortSpec::output(
                "reflectance",
                PortType::Image,
                "true spectral f_back (empty 1×1 without spectral_truth)",
            ),
            PortSpec::output(
                "radiance",
                PortType::Image,
                "true spectral radiance f_back·E (pending map on reflectance)",
            ),
            PortSpec::output(
                "response",
                PortType::Table,
                "true response: code,R,G,B relative exposure",
            ),
            PortSpec::output("files", PortType::Files, "the files written"),
        ]
    }
    fn check(&self) -> Result<(), String> {
        CameraSpec::parse(&self.camera)?;
        IlluminantSpec::parse(&self.illuminant).map_err(|e| e.to_string())?;
        if self.width < 8 || self.height < 4 || self.width > MAX_SIDE || self.height > MAX_SIDE {
            return Err(format!(
                "size {}×{} must be between 8×4 and {MAX_SIDE}×{MAX_SIDE}",
                self.width, self.height
            ));
        }
        if self.times.len() < 2 || self.times.iter().any(|t| !(*t > 0.0 && t.is_finite())) {
            return Err("`times` needs at least 2 positive exposure times".into());
        }
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.gamma)
            || !(0.0..1.0).contains(&self.knee)
            || !positive(self.full_well)
            || !self.read_noise.is_finite()
            || self.read_noise < 0.0
            || !positive(self.sun)
        {
            return Err(
                "gamma, full_well and sun must be positive, knee in [0, 1), read_noise ≥ 0".into(),
            );
        }
        Ok(())
    }

    fn evaluate(&self, ctx: &EvalContext, _inputs: &Inputs) -> Result<Outputs, NodeError> {
        use rayon::prelude::*;
        self.check().map_err(NodeError::Invalid)?;
        let grid = ctx.grid;
        let l = grid.len();
        let sens = CameraSpec::parse(&self.camera)
            .and_then(|s| s.sensitivity(&self.camera, &grid, &ctx.base_dir))
            .map_err(NodeError::Invalid)?;
        if sens.channels() != 3 {
            return Err(NodeError::invalid("synthetic_capture needs an RGB camera"));
        }
        let e = IlluminantSpec::parse(&self.illuminant)
            .and_then(|s| s.spd(&grid, &ctx.base_dir))
            .map_err(NodeError::invalid)?;
        let a = system_matrix(&sens, Some(&e)).map_err(NodeError::invalid)?;
        let mats = scene_spectra(&grid, &e, self.sun).map_err(NodeError::Invalid)?;
        let mat_rgb: Vec<[f64; 3]> = mats
            .iter()
            .map(|r| [0, 1, 2].map(|c| (0..l).map(|k| a[c * l + k] * r[k]).sum()))
            .collect();
        let (w, h) = (self.width, self.height);
        let texels: Vec<Texel> = (0..w * h)
            .map(|p| scene_texel(p % w, p / w, w, h))
            .collect();

        let camera_rgb: Vec<f32> = texels
            .iter()
            .flat_map(|t| mat_rgb[t.material].map(|v| (v * t.scale) as f32))
            .collect();
        let mut truth = Image::new(w, h, sens.output.clone(), camera_rgb);
        truth
            .attrs
            .insert("source".into(), "synthetic_capture ground truth".into());

        // Bracketed shots: x = rgb·t (+ shot and read noise), v = f(x), Z = round(255 v).
        let sensor = Sensor {
            response: self.response(),
            full_well: self.full_well,
            read_noise: self.read_noise,
            seed: self.seed,
        };
        let mut order: Vec<usize> = (0..self.times.len()).collect();
        order.sort_by(|&i, &j| self.times[i].total_cmp(&self.times[j]));
        let camera_name = match &sens.output {
            ChannelLayout::CameraRgb { camera } => camera.clone(),
            other => other.describe(),
        };
        let folder = (!self.folder.as_os_str().is_empty()).then(|| ctx.resolve(&self.folder));
        let mut exposures = Vec::with_capacity(order.len());
        for (k, &j) in order.iter().enumerate() {
            ctx.check_cancel()?;
            let t = self.times[j];
            let codes = sensor.shoot(&truth.data, w, t, k as u64);
            let name = format!("exposure_{:02}.png", k + 1);
            let path = folder
                .as_ref()
                .map(|f| f.join(&name))
                .unwrap_or_else(|| PathBuf::from(&name));
            exposures.push(Exposure {
                path,
                time: t,
                width: w,
                height: h,
                channels: 3,
                bit_depth: 8,
                data: codes,
            });
        }

        let reflectance = if self.spectral_truth {
            let mut data = vec![0f32; w * h * l];
            data.par_chunks_mut(l)
                .zip(texels.par_iter())
                .for_each(|(px, t)| {
                    for (v, m) in px.iter_mut().zip(&mats[t.material]) {
                        *v = (m * t.scale) as f32;
                    }
                });
            let mut img = Image::new(w, h, ChannelLayout::Spectral(grid), data);
            SpectralKind::Reflective.mark(&mut img.attrs);
            img
        } else {
            Image::new(1, 1, ChannelLayout::Spectral(grid), vec![0.0; l])
        };
        let diag_e = LinearMap {
            input: ChannelLayout::Spectral(grid),
            output: ChannelLayout::Spectral(grid),
            data: (0..l * l)
                .map(|k| if k / l == k % l { e[k / l] } else { 0.0 })
                .collect(),
        };
        let mut radiance = reflectance.then_linear(&diag_e);
        SpectralKind::Emissive.mark(&mut radiance.attrs);
        let response = response_table(&sensor.response);

        let files = match &folder {
            Some(folder) => write_files(
                folder,
                &Written {
                    exposures: &exposures,
                    truth: &truth,
                    response: &response,
                    spectral: self.spectral_truth.then_some((&reflectance, &radiance)),
                },
            )?,
            None => Vec::new(),
        };
        Ok(Outputs::one(
            "exposures",
            Value::Exposures(ExposureStack {
                exposures,
                camera: camera_name,
            }),
        )
        .with("camera_rgb", Value::Image(truth))
        .with("reflectance", Value::Image(reflectance))
        .with("radiance", Value::Image(radiance))
        .with("response", Value::Table(response))
        .with("files", Value::Files(files)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::exr as exr_io;
    use specgraph_core::SpectralGrid;

    #[test]
    fn the_capture_is_deterministic_and_writes_its_truth() {
        let dir = tempfile::tempdir().unwrap();
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
        let node = SyntheticCapture {
            width: 64,
            height: 32,
            folder: "cap".into(),
            ..Default::default()
        };
        let mut a = node.evaluate(&ctx, &Inputs::new()).unwrap();
        let mut b = node.evaluate(&ctx, &Inputs::new()).unwrap();
        let (Some(Value::Exposures(ea)), Some(Value::Exposures(eb))) =
            (a.take("exposures"), b.take("exposures"))
        else {
            panic!()
        };
        assert_eq!(ea, eb);
        assert_eq!(ea.exposures.len(), 7);
        assert!(dir.path().join("cap/exposure_07.png").exists());
        assert!(dir.path().join("cap/reflectance.exr").exists());
        // The reflectance EXR reads back as the `reflectance` port (round trip).
        let Some(Value::Image(refl)) = a.take("reflectance") else {
            panic!()
        };
        let back = exr_io::read(&dir.path().join("cap/reflectance.exr")).unwrap();
        assert_eq!(back.data, refl.data);
        // The noise's statistics are specgraph-capture's (`synthetic.rs`).
        let Some(Value::Files(files)) = a.take("files") else {
            panic!()
        };
        assert_eq!(files.len(), 7 + 6);
    }
}
