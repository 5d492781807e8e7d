//! `nband_trace`: the N-band path tracer of Step A (seed paper, Fig. 3 (i)).
//!
//! Renders a scene lit by an N-band environment reflectance image f_back (the `env` input, e.g.
//! from `band_project`) and an optional flat light `w = [k, …, k]`, with N-band material
//! reflectances (the `materials` input, by sample name). The result is the paper's
//! illuminant-independent reflectance image F (eq. 3): multiply by any E(λ) afterwards.
//! With N = L and the identity virtual camera it is a full-spectral reference renderer.
//!
//! Unidirectional path tracing with environment importance sampling, BSDF sampling, MIS
//! (power heuristic) and Russian roulette after 3 bounces; obvhs CWBVH; a per-pixel
//! Owen-scrambled Sobol sampler, so the image is bit-identical for any thread count.
//!
//! | param       | default          | meaning |
//! |-------------|------------------|---------|
//! | `width`     | 320              | image width in pixels (1..=16384, width·height ≤ 2^26) |
//! | `height`    | 240              | image height in pixels |
//! | `spp`       | 64               | samples per pixel (1..=1048576) |
//! | `max_depth` | 8                | surface bounces (1 = direct light only; Mitsuba's `max_depth` − 1) |
//! | `seed`      | 0                | sampler seed |
//! | `scene`     | the standard scene | `"file.ron"` (relative to the graph) or an inline `(camera: …, materials: {…}, objects: […], …)`; see `trace/scene.rs` |
//! | `strategy`  | `Mis`            | debug: `Mis`, `BsdfOnly` or `LightOnly` |
//! | `bvh`       | `Cwbvh`          | `Cwbvh` or `Bvh2` (obvhs layouts) |
//!
//! Inputs: `env` (Image, N-band equirectangular, Mitsuba's `envmap` mapping, row 0 = +Y),
//! `materials` (Samples with N channels; optional if no material names a sample).
//! Outputs: `image` (N-band Image with `env`'s channel layout and attributes) and `mask`
//! (coverage of objects per pixel, 0..1).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use specgraph_core::{
    ChannelLayout, EvalContext, Image, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Value,
};

use super::accel::BvhLayout;
use super::integrator::{render, RenderSettings, Strategy};
use super::prepare::{load_scene, prepare};
use super::scene::SceneSource;
use super::standard::standard_scene;

/// Largest accepted image side and pixel count: checked before anything is allocated.
pub const MAX_SIDE: u32 = 16384;
pub const MAX_PIXELS: u64 = 1 << 26;
pub const MAX_SPP: u32 = 1 << 20;
pub const MAX_DEPTH: u32 = 1024;

#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct NBandTrace {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub max_depth: u32,
    pub seed: u64,
    pub scene: SceneSource,
    pub strategy: Strategy,
    pub bvh: BvhLayout,
}

impl Default for NBandTrace {
    fn default() -> Self {
        NBandTrace {
            width: 320,
            height: 240,
            spp: 64,
            max_depth: 8,
            seed: 0,
            scene: SceneSource::Inline(Box::new(standard_scene())),
            strategy: Strategy::Mis,
            bvh: BvhLayout::Cwbvh,
        }
    }
}

impl NBandTrace {
    fn check_settings(&self) -> Result<(), String> {
        if self.width == 0 || self.height == 0 {
            return Err(format!(
                "image size {}×{} is empty: width and height must be ≥ 1",
                self.width, self.height
            ));
        }
        if self.width > MAX_SIDE
            || self.height > MAX_SIDE
            || self.width as u64 * self.height as u64 > MAX_PIXELS
        {
            return Err(format!(
                "image size {}×{} is too large (at most {MAX_SIDE} per side and {MAX_PIXELS} pixels)",
                self.width, self.height
            ));
        }
        if self.spp == 0 || self.spp > MAX_SPP {
            return Err(format!("spp must be in 1..={MAX_SPP}, got {}", self.spp));
        }
        if self.max_depth == 0 || self.max_depth > MAX_DEPTH {
            return Err(format!(
                "max_depth must be in 1..={MAX_DEPTH}, got {}",
                self.max_depth
            ));
        }
        Ok(())
    }
}

impl Node for NBandTrace {
    const TYPE: &'static str = "nband_trace";
    const VERSION: u32 = 1;
    const DOC: &'static str = "N-band path tracer (Step A): renders the illuminant-independent \
reflectance image F = f·(k + f_back) of a scene lit by an N-band environment reflectance image.

| param | default | meaning |
|---|---|---|
| width | 320 | image width (1..=16384, width·height ≤ 2^26) |
| height | 240 | image height |
| spp | 64 | samples per pixel |
| max_depth | 8 | surface bounces (1 = direct only; Mitsuba max_depth − 1) |
| seed | 0 | sampler seed |
| scene | standard scene | \"file.ron\" (relative to the graph) or inline (camera: …, materials: {…}, objects: […], environment: (…), illumination: …) |
| strategy | Mis | debug: Mis, BsdfOnly, LightOnly |
| bvh | Cwbvh | Cwbvh or Bvh2 |

inputs: env (N-band equirectangular Image, Mitsuba envmap mapping), materials (N-band Samples, optional)
outputs: image (N-band, env's layout), mask (object coverage)";

    fn inputs() -> Vec<PortSpec> {
        vec![
            PortSpec::input(
                "env",
                PortType::Image,
                "N-band equirectangular environment reflectance f_back",
            ),
            PortSpec::optional(
                "materials",
                PortType::Samples,
                "N-band material reflectances, named by the scene's materials",
            ),
        ]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![
            PortSpec::output("image", PortType::Image, "N-band reflectance image F"),
            PortSpec::output("mask", PortType::Image, "object coverage per pixel"),
        ]
    }

    fn check(&self) -> Result<(), String> {
        self.check_settings()?;
        if let SceneSource::Inline(d) = &self.scene {
            d.check().map_err(|e| format!("scene: {e}"))?;
        }
        Ok(())
    }

    fn files(&self) -> Vec<PathBuf> {
        match &self.scene {
            // Meshes named inside a scene file are not listed: finding them needs the graph's
            // folder, which `files` is not given (see the report's gaps).
            SceneSource::File(p) => vec![PathBuf::from(p)],
            SceneSource::Inline(d) => d
                .objects
                .iter()
                .filter_map(|o| o.shape.file().map(PathBuf::from))
                .collect(),
        }
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        self.check_settings().map_err(NodeError::invalid)?;
        let env = inputs.image("env")?;
        let samples = inputs.samples_opt("materials")?;
        let (desc, mesh_dir) = load_scene(&self.scene, &ctx.base_dir)?;
        let scene = prepare(
            &desc,
            &mesh_dir,
            env,
            samples,
            self.width,
            self.height,
            self.bvh,
        )?;
        ctx.check_cancel()?;
        let settings = RenderSettings {
            width: self.width,
            height: self.height,
            spp: self.spp,
            max_depth: self.max_depth,
            seed: self.seed,
            strategy: self.strategy,
        };
        let rendered = render(&scene, settings, &|| ctx.cancelled()).ok_or(NodeError::Cancelled)?;
        let (w, h) = (self.width as usize, self.height as usize);
        let mut image = Image::new(w, h, env.logical_layout().clone(), rendered.image);
        image.attrs = env.attrs.clone();
        image
            .attrs
            .insert("nband_trace.spp".into(), self.spp.to_string());
        image
            .attrs
            .insert("nband_trace.max_depth".into(), self.max_depth.to_string());
        let mask = Image::new(w, h, ChannelLayout::Mask, rendered.mask);
        Ok(Outputs::one("image", Value::Image(image)).with("mask", Value::Image(mask)))
    }
}
