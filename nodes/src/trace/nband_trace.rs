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
//! | `noise_threshold` | 0 (off)    | adaptive sampling: stop a pixel when the relative error of its mean at 95 % confidence is below this (e.g. 0.02); `spp` is then the most a pixel takes |
//! | `min_spp`   | 16               | adaptive sampling: samples before a pixel's error is first tested (≥ 2) |
//! | `time_budget_s` | 0 (none)     | stop after the last whole 8-spp pass that fits in this many seconds (a budgeted render does not shard) |
//! | `crn`       | false            | common random numbers: band-independent lobe choice, no Russian roulette |
//!
//! Adaptive sampling is deterministic: a pixel's stop depends only on its own samples, tested at
//! fixed sample counts (every multiple of 8 from `min_spp` on). A time budget is not: how many passes fit
//! depends on the machine and its load. What it guarantees: the image is exactly the image of a
//! budget-free render with `spp` = the passes completed × 8 (capped by `spp`), bit for bit, for
//! any thread count; the `nband_trace.passes` attribute says which.
//!
//! Inputs: `env` (Image, N-band equirectangular, Mitsuba's `envmap` mapping, row 0 = +Y),
//! `materials` (Samples with N channels; optional if no material names a sample), `guide`
//! (optional Image of `env`'s width and height, any channel count: the environment is
//! importance-sampled by its channel sum instead of `env`'s).
//!
//! Common random numbers: renders of one scene in different band sets (the evaluation's cases)
//! given the same `seed`, the same `guide` and `crn: true` take the same sampling decisions,
//! so their difference is the difference of what they carry, not two independent noises
//! (see `integrator.rs`). Without them the output is unchanged.
//! Outputs: `image` (N-band Image with `env`'s channel layout and attributes), `mask`
//! (coverage of objects per pixel, 0..1) and `spp` (samples each pixel took).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use specgraph_core::{
    ChannelLayout, EvalContext, Image, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Shard,
    Value,
};

use super::accel::BvhLayout;
use super::integrator::{render_tile_rows, RenderSettings, Strategy, DEFAULT_MIN_SPP, TILE};
use super::prepare::{load_scene, prepare};
use super::scene::SceneSource;
use super::standard::standard_scene;

/// Largest accepted image side and pixel count: checked before anything is allocated.
pub const MAX_SIDE: u32 = 16384;
pub const MAX_PIXELS: u64 = 1 << 26;
pub const MAX_SPP: u32 = 1 << 20;
pub const MAX_DEPTH: u32 = 1024;

#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(default, deny_unknown_fields, rename = "nband_trace")]
pub struct NBandTrace {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub max_depth: u32,
    pub seed: u64,
    pub scene: SceneSource,
    pub strategy: Strategy,
    pub bvh: BvhLayout,
    pub noise_threshold: f32,
    pub min_spp: u32,
    pub time_budget_s: f32,
    pub crn: bool,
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
            noise_threshold: 0.0,
            min_spp: DEFAULT_MIN_SPP,
            time_budget_s: 0.0,
            crn: false,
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
        if !(self.noise_threshold.is_finite() && self.noise_threshold >= 0.0) {
            return Err(format!(
                "noise_threshold must be a finite number ≥ 0 (0 = off), got {}",
                self.noise_threshold
            ));
        }
        if self.min_spp < 2 {
            return Err(format!(
                "min_spp must be ≥ 2 (a variance needs two samples), got {}",
                self.min_spp
            ));
        }
        if !(self.time_budget_s.is_finite() && self.time_budget_s >= 0.0) {
            return Err(format!(
                "time_budget_s must be a finite number of seconds ≥ 0 (0 = none), got {}",
                self.time_budget_s
            ));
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
    const VERSION: u32 = 2;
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
| noise_threshold | 0 (off) | adaptive: stop a pixel at this relative error (95 % confidence); spp = the most |
| min_spp | 16 | adaptive: samples before the first error test |
| time_budget_s | 0 (none) | stop after the last whole 8-spp pass that fits (not deterministic: the image is that of spp = passes × 8; not shardable) |
| crn | false | common random numbers: lobe choice independent of the bands, no Russian roulette |

inputs: env (N-band equirectangular Image, Mitsuba envmap mapping), materials (N-band Samples, optional), \
guide (optional Image of env's size: sample the environment by its channel sum; with crn, renders \
in different band sets given one guide and seed share their sampling decisions)
outputs: image (N-band, env's layout), mask (object coverage), spp (samples per pixel)";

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
            PortSpec::optional(
                "guide",
                PortType::Image,
                "environment sampling guide (env's width × height, any channels)",
            ),
        ]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![
            PortSpec::output("image", PortType::Image, "N-band reflectance image F"),
            PortSpec::output("mask", PortType::Image, "object coverage per pixel"),
            PortSpec::output("spp", PortType::Image, "samples each pixel took"),
        ]
    }

    fn check(&self) -> Result<(), String> {
        self.check_settings()?;
        if let SceneSource::Inline(d) = &self.scene {
            d.check().map_err(|e| format!("scene: {e}"))?;
        }
        Ok(())
    }

    fn files(&self, base_dir: &std::path::Path) -> Vec<PathBuf> {
        let meshes = |d: &super::scene::SceneDesc, dir: &std::path::Path| -> Vec<PathBuf> {
            d.objects
                .iter()
                .filter_map(|o| o.shape.file())
                .map(|p| specgraph_core::files::resolve(dir, std::path::Path::new(p)))
                .collect()
        };
        match &self.scene {
            // The scene file itself, and the meshes it names (relative to the scene file's own
            // folder). A scene file that cannot be read or parsed here lists only itself: the
            // evaluation then reports the error with the file's name.
            SceneSource::File(p) => {
                let mut out = vec![specgraph_core::files::resolve(
                    base_dir,
                    std::path::Path::new(p),
                )];
                if let Ok((desc, dir)) = load_scene(&self.scene, base_dir) {
                    out.extend(meshes(&desc, &dir));
                }
                out
            }
            SceneSource::Inline(d) => meshes(d, base_dir),
        }
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let all: Vec<u32> = (0..self.tile_rows()).collect();
        self.render_tiles(ctx, inputs, &all)
    }

    // Sharding (issue 12, balanced in issue 21): shard I/N is tile rows I, I+N, I+2N, … A
    // scene's cost is not spread evenly down the image (paper.ron: sky above, the plate and
    // the chrome sphere below), so contiguous runs of rows left one shard with most of the
    // work; interleaved rows give every shard a sample of every band of the image, and their
    // counts differ by at most one tile row. Every pixel depends only on its own samples, so
    // a shard's rows are the same bits as those rows of the whole render, and `assemble` puts
    // them back in place. A render with a time budget is not shardable: its pass count
    // depends on the clock.
    fn max_shards(&self) -> Option<usize> {
        (self.time_budget_s == 0.0).then(|| self.tile_rows() as usize)
    }

    fn evaluate_shard(
        &self,
        ctx: &EvalContext,
        inputs: &Inputs,
        shard: Shard,
    ) -> Result<Outputs, NodeError> {
        let rows = self.shard_rows(shard)?;
        self.render_tiles(ctx, inputs, &rows)
    }

    fn assemble(&self, parts: Vec<Outputs>) -> Result<Outputs, NodeError> {
        let count = parts.len();
        if count == 0 {
            return Err(NodeError::invalid("no shards to assemble"));
        }
        let (w, h) = (self.width as usize, self.height as usize);
        // Each shard's tile rows, in the order its image holds them, as (first, last) image
        // rows.
        let mut shard_rows = Vec::with_capacity(count);
        for index in 0..count {
            let rows = self.shard_rows(Shard { index, count })?;
            let spans: Vec<(usize, usize)> = rows
                .iter()
                .map(|&t| {
                    let y0 = (t * TILE) as usize;
                    (y0, (y0 + TILE as usize).min(h))
                })
                .collect();
            shard_rows.push(spans);
        }
        let mut out = Outputs::default();
        for port in ["image", "mask", "spp"] {
            let mut images = Vec::with_capacity(count);
            for (i, p) in parts.iter().enumerate() {
                match p.map.get(port) {
                    Some(Value::Image(img)) => images.push(img),
                    _ => {
                        return Err(NodeError::invalid(format!(
                            "shard {i}/{count} has no `{port}` image"
                        )))
                    }
                }
            }
            let first = images[0];
            let c = first.data.len() / (first.width * first.height).max(1);
            let fits = images.iter().zip(&shard_rows).all(|(img, spans)| {
                let rows: usize = spans.iter().map(|(a, b)| b - a).sum();
                img.width == w
                    && img.height == rows
                    && img.layout == first.layout
                    && img.data.len() == w * rows * c
            });
            if !fits || c == 0 {
                return Err(NodeError::invalid(format!(
                    "the shards' `{port}` images do not tile a {}×{} image",
                    self.width, self.height
                )));
            }
            let row = w * c;
            let mut data = vec![0.0f32; h * row];
            for (img, spans) in images.iter().zip(&shard_rows) {
                let mut at = 0;
                for &(y0, y1) in spans {
                    let len = (y1 - y0) * row;
                    data[y0 * row..y1 * row].copy_from_slice(&img.data[at..at + len]);
                    at += len;
                }
            }
            let mut whole = first.clone();
            whole.height = h;
            whole.data = std::sync::Arc::new(data);
            out.map.insert(port.into(), Value::Image(whole));
        }
        // The whole image's mean spp, as `render_tiles` writes it (an exact integer sum).
        if let (Some(Value::Image(spp)), Some(Value::Image(image))) =
            (out.map.get("spp").cloned(), out.map.get_mut("image"))
        {
            image
                .attrs
                .insert("nband_trace.mean_spp".into(), mean_spp(&spp.data));
        }
        Ok(out)
    }
}

impl NBandTrace {
    /// How many tile rows the image has: the most shards it splits into.
    fn tile_rows(&self) -> u32 {
        self.height.div_ceil(TILE)
    }

    /// Shard I/N's tile rows: I, I+N, I+2N, … (see `max_shards`).
    fn shard_rows(&self, shard: Shard) -> Result<Vec<u32>, NodeError> {
        let tile_rows = self.tile_rows() as usize;
        if shard.count == 0 || shard.index >= shard.count || shard.count > tile_rows {
            return Err(NodeError::invalid(format!(
                "shard {shard}: a {}-pixel-high image splits into 1..={tile_rows} shards",
                self.height
            )));
        }
        Ok((shard.index..tile_rows)
            .step_by(shard.count)
            .map(|t| t as u32)
            .collect())
    }

    /// Render tile rows `tile_rows` into `image`, `mask` and `spp` images holding their pixel
    /// rows one after the other.
    fn render_tiles(
        &self,
        ctx: &EvalContext,
        inputs: &Inputs,
        tile_rows: &[u32],
    ) -> Result<Outputs, NodeError> {
        self.check_settings().map_err(NodeError::invalid)?;
        let env = inputs.image("env")?;
        if env.width != 2 * env.height {
            ctx.warn(format!(
                "the `env` image is {}×{}, not 2:1: it is probably not an equirectangular \
                 panorama (docs/scene.md, environment mapping); it is used as one",
                env.width, env.height
            ));
        }
        let samples = inputs.samples_opt("materials")?;
        let guide = inputs.image_opt("guide")?;
        let (desc, mesh_dir) = load_scene(&self.scene, &ctx.base_dir)?;
        let desc = desc.with_defaults();
        let mut scene = prepare(
            &desc,
            &mesh_dir,
            env,
            samples,
            self.width,
            self.height,
            self.bvh,
        )?;
        if let Some(g) = guide {
            let g = g.materialize();
            let c = g.channels();
            if g.width != env.width
                || g.height != env.height
                || g.data.len() != g.width * g.height * c
                || c == 0
            {
                return Err(NodeError::invalid(format!(
                    "input `guide` is {}×{} with {} values in {c} channels; it must be a {}×{} image like `env`",
                    g.width, g.height, g.data.len(), env.width, env.height
                )));
            }
            if let Some(i) = g.data.iter().position(|v| !v.is_finite()) {
                return Err(NodeError::invalid(format!(
                    "input `guide` has a non-finite value at pixel {} channel {}",
                    i / c,
                    i % c
                )));
            }
            scene
                .environment
                .set_sampling_guide(&g.data, c, desc.environment.scale);
        }
        scene.crn = self.crn;
        ctx.check_cancel()?;
        let settings = RenderSettings {
            width: self.width,
            height: self.height,
            spp: self.spp,
            max_depth: self.max_depth,
            seed: self.seed,
            strategy: self.strategy,
            noise_threshold: self.noise_threshold,
            min_spp: self.min_spp,
            time_budget_s: self.time_budget_s,
        };
        let rendered = render_tile_rows(&scene, settings, tile_rows, &|| ctx.cancelled())
            .ok_or(NodeError::Cancelled)?;
        let w = self.width as usize;
        let h = rendered.mask.len() / w.max(1);
        let mut image = Image::new(w, h, env.logical_layout().clone(), rendered.image);
        image.attrs = env.attrs.clone();
        image
            .attrs
            .insert("nband_trace.spp".into(), self.spp.to_string());
        image
            .attrs
            .insert("nband_trace.max_depth".into(), self.max_depth.to_string());
        let spp: Vec<f32> = rendered.spp.iter().map(|&s| s as f32).collect();
        image
            .attrs
            .insert("nband_trace.mean_spp".into(), mean_spp(&spp));
        image
            .attrs
            .insert("nband_trace.passes".into(), rendered.passes.to_string());
        if self.crn {
            image.attrs.insert("nband_trace.crn".into(), "true".into());
        }
        let mask = Image::new(w, h, ChannelLayout::Mask, rendered.mask);
        let spp = Image::new(w, h, ChannelLayout::Named(vec!["spp".into()]), spp);
        Ok(Outputs::one("image", Value::Image(image))
            .with("mask", Value::Image(mask))
            .with("spp", Value::Image(spp)))
    }
}

/// The `nband_trace.mean_spp` attribute: the mean of a per-pixel spp map, to 3 decimals.
fn mean_spp(spp: &[f32]) -> String {
    let total: u64 = spp.iter().map(|&s| s as u64).sum();
    format!("{:.3}", total as f64 / spp.len().max(1) as f64)
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use glam::Vec3;
    use specgraph_core::node::params_from_ron;
    use specgraph_core::{SampleSet, SpectralGrid};

    use super::*;
    use crate::trace::bands::Bands;
    use crate::trace::bsdf::{Bsdf, DELTA_ALPHA};

    fn names(n: usize) -> ChannelLayout {
        ChannelLayout::Named((0..n).map(|b| format!("b{b}")).collect())
    }

    /// An N-band equirectangular image from a function of (column, row, band).
    fn env_image(n: usize, w: usize, h: usize, f: impl Fn(usize, usize, usize) -> f32) -> Image {
        let mut data = Vec::with_capacity(w * h * n);
        for y in 0..h {
            for x in 0..w {
                for b in 0..n {
                    data.push(f(x, y, b));
                }
            }
        }
        Image::new(w, h, names(n), data)
    }

    fn samples(n: usize, rows: &[(&str, Vec<f64>)]) -> SampleSet {
        SampleSet::new(
            names(n),
            rows.iter().map(|r| r.0.to_string()).collect(),
            rows.iter().flat_map(|r| r.1.clone()).collect(),
        )
    }

    fn node(params: &str) -> NBandTrace {
        match params_from_ron::<NBandTrace>(params) {
            Ok(n) => n,
            Err(e) => panic!("{params}\n{}:{} {}", e.line, e.col, e.message),
        }
    }

    #[test]
    fn a_positional_shape_says_which_form_is_expected() {
        // `Obj("x.obj")` for `Obj(path: "x.obj")`: ron alone says "Expected identifier".
        let e = params_from_ron::<NBandTrace>("(scene: (objects: [(shape: Obj(\"x.obj\"))]))")
            .unwrap_err();
        assert_eq!(
            e.help.as_deref(),
            Some("`Obj` is written with named fields: `Obj(path: …)`"),
            "{e:?}"
        );
        let e = params_from_ron::<NBandTrace>("(scene: (objects: [(shape: UvSphere(1, 8, 4))]))")
            .unwrap_err();
        assert_eq!(
            e.help.as_deref(),
            Some("`UvSphere` is written with named fields: `UvSphere(radius: …)`"),
            "{e:?}"
        );
        // The named form parses.
        node("(scene: (objects: [(shape: Obj(path: \"x.obj\"))]))");
    }

    fn run_in(
        dir: &Path,
        t: &NBandTrace,
        env: Image,
        mats: Option<SampleSet>,
    ) -> Result<(Image, Image), NodeError> {
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir);
        let mut inputs = Inputs::new().with("env", Value::Image(env));
        if let Some(m) = mats {
            inputs = inputs.with("materials", Value::Samples(m));
        }
        let mut out = t.evaluate(&ctx, &inputs)?;
        let Some(Value::Image(img)) = out.take("image") else {
            panic!("no image output")
        };
        let Some(Value::Image(mask)) = out.take("mask") else {
            panic!("no mask output")
        };
        Ok((img, mask))
    }

    fn run(
        t: &NBandTrace,
        env: Image,
        mats: Option<SampleSet>,
    ) -> Result<(Image, Image), NodeError> {
        run_in(Path::new("."), t, env, mats)
    }

    const SPHERE_CAMERA: &str = "camera: (look_from: (0, 0, 4), look_at: (0, 0, 0), vfov_deg: 30)";

    fn sphere_scene(material: &str, extra: &str) -> String {
        format!(
            "scene: ({SPHERE_CAMERA}, materials: {{\"m\": {material}}}, \
             objects: [(shape: IcoSphere(radius: 1, subdivisions: 5), material: \"m\")], {extra})"
        )
    }

    const RHO: [f64; 6] = [0.2, 0.5, 0.8, 0.95, 0.35, 0.65];

    #[test]
    fn white_furnace_diffuse_sphere_reflects_its_albedo() {
        // Analytic: under a uniform environment L = 1, a convex Lambertian object of albedo ρ
        // has outgoing radiance ∫ ρ/π cos dω = ρ in every direction (the white furnace test).
        let env = env_image(6, 16, 8, |_, _, _| 1.0);
        let mats = samples(6, &[("grey", RHO.to_vec())]);
        // BSDF sampling alone is a zero-variance estimator here: every path carries exactly ρ.
        let scene = sphere_scene("Diffuse(reflectance: Sample(\"grey\"))", "");
        for (strategy, spp, tol_pixel, tol_mean) in [
            ("BsdfOnly", 16, 2e-3, 1e-3),
            ("Mis", 256, 0.08, 0.01),
            ("LightOnly", 256, 0.12, 0.015),
        ] {
            let t = node(&format!(
                "(width: 16, height: 16, spp: {spp}, max_depth: 4, strategy: {strategy}, {scene})"
            ));
            let (img, mask) = run(&t, env.clone(), Some(mats.clone())).unwrap();
            let mut mean = [0.0f64; 6];
            let mut count = 0;
            for (p, m) in mask.data.iter().enumerate() {
                if *m < 1.0 {
                    continue;
                }
                count += 1;
                for b in 0..6 {
                    let v = img.data[p * 6 + b] as f64;
                    mean[b] += v;
                    assert!(
                        (v - RHO[b]).abs() < tol_pixel * RHO[b].max(0.5) * 2.0,
                        "{strategy}: pixel {p} band {b}: {v} vs ρ = {}",
                        RHO[b]
                    );
                }
            }
            assert!(count > 100, "the sphere should cover most of the image");
            for b in 0..6 {
                let m = mean[b] / count as f64;
                assert!(
                    (m - RHO[b]).abs() < tol_mean,
                    "{strategy}: band {b} mean {m} vs {}",
                    RHO[b]
                );
            }
        }
    }

    /// The model's directional albedo ∫ f cos dωi at cos θo = `mu`, by quadrature (an
    /// integrator independent of the path tracer's sampling, MIS and BVH).
    fn paint_albedo(alpha: f32, mu: f32) -> f64 {
        let m: Bsdf<4> = Bsdf::GlossyPaint {
            rho: Bands::flat(1.0, 3),
            rho_mean: 1.0,
            alpha,
            eta: 1.5,
        };
        let wo = Vec3::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
        let (nt, np) = (128, 256);
        let mut s = 0.0f64;
        for i in 0..nt {
            let th = (i as f32 + 0.5) / nt as f32 * std::f32::consts::FRAC_PI_2;
            for j in 0..np {
                let ph = (j as f32 + 0.5) / np as f32 * std::f32::consts::TAU;
                let wi = Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
                s += m.eval(wo, wi, 3).0 .0[0] as f64 * th.sin() as f64;
            }
        }
        let mut a =
            s * (std::f64::consts::FRAC_PI_2 / nt as f64) * (std::f64::consts::TAU / np as f64);
        if alpha < DELTA_ALPHA {
            a += crate::trace::bsdf::fresnel_dielectric(mu, 1.5) as f64;
        }
        a
    }

    #[test]
    fn white_furnace_glossy_paint_never_exceeds_one_and_matches_its_model() {
        // Under L = 1, each pixel of a convex object equals the BSDF's directional albedo at
        // that pixel's view angle. The reference is quadrature of the model (above) at the
        // pixel centre's cos θo, from an analytic ray–sphere intersection.
        let env = env_image(3, 16, 8, |_, _, _| 1.0);
        for alpha in [0.0f32, 0.3] {
            let scene = sphere_scene(
                &format!("GlossyPaint(reflectance: Flat(1.0), roughness: {alpha}, ior: 1.5)"),
                "",
            );
            let t = node(&format!(
                "(width: 16, height: 16, spp: 256, max_depth: 6, {scene})"
            ));
            let (img, mask) = run(&t, env.clone(), None).unwrap();
            let cam = crate::trace::camera::PinholeCamera::new(
                &crate::trace::scene::CameraDesc {
                    look_from: [0.0, 0.0, 4.0],
                    look_at: [0.0; 3],
                    up: [0.0, 1.0, 0.0],
                    vfov_deg: 30.0,
                },
                16,
                16,
            );
            let (mut sum_r, mut sum_e, mut count) = (0.0, 0.0, 0);
            for y in 0..16 {
                for x in 0..16 {
                    let p = y * 16 + x;
                    let (o, d) = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
                    // |o + t d| = 1: t² + 2 (o·d) t + |o|² − 1 = 0.
                    let b = o.dot(d);
                    let disc = b * b - (o.length_squared() - 1.0);
                    if mask.data[p] < 1.0 || disc <= 0.0 {
                        continue;
                    }
                    let hit = o + d * (-b - disc.sqrt());
                    let mu = -d.dot(hit.normalize());
                    if mu < 0.3 {
                        continue; // near the silhouette the pixel spans too many angles
                    }
                    let expect = paint_albedo(alpha, mu);
                    assert!(expect <= 1.0);
                    for c in 0..3 {
                        let v = img.data[p * 3 + c] as f64;
                        assert!(v <= 1.0 + 0.05, "α {alpha}: pixel {p} = {v} > 1");
                        assert!(
                            (v - expect).abs() < 0.06,
                            "α {alpha}: pixel {p}: {v} vs {expect}"
                        );
                        sum_r += v;
                        sum_e += expect;
                    }
                    count += 1;
                }
            }
            assert!(count > 80);
            let rel = (sum_r - sum_e).abs() / sum_e;
            assert!(
                rel < 0.01,
                "α {alpha}: mean {} vs model {}",
                sum_r / (3 * count) as f64,
                sum_e / (3 * count) as f64
            );
        }
    }

    /// A 9×9 environment whose texel (x, y) band b holds 0.25·(1 + x + 9y) + b: exactly
    /// representable, distinct everywhere, and with row 0 (the zenith) constant per band.
    fn labelled_env(n: usize) -> Image {
        env_image(n, 9, 9, |x, y, b| {
            if y == 0 {
                7.5 + b as f32
            } else {
                0.25 * (1 + x + 9 * y) as f32 + b as f32
            }
        })
    }

    #[test]
    fn mirror_reflects_a_known_environment_texel_exactly() {
        // A metal of reflectance 1 and roughness 0 is a perfect mirror (Schlick with F0 = 1
        // is exactly 1). Case 1: camera along −Z, mirror normal (1, 0, 1)/√2 (the plane's +Y
        // rotated 90° about X then 45° about Y), so r = d − 2(d·n)n = +X, which Mitsuba's
        // mapping puts at u = ¼, v = ½: texel (2.25 → 2, 4.5 → 4) of a 9×9 map.
        // Case 2: looking straight down at a horizontal mirror reflects the zenith, row 0.
        let env = labelled_env(4);
        let cases = [
            (
                "camera: (look_from: (0, 0, 0), look_at: (0, 0, -1), vfov_deg: 1)",
                "transform: (translate: (0, 0, -5), rotate_deg: (90, 45, 0))",
                2 + 9 * 4,
            ),
            (
                "camera: (look_from: (0, 5, 0), look_at: (0, 0, 0), up: (0, 0, -1), vfov_deg: 1)",
                "transform: ()",
                0,
            ),
        ];
        for (camera, transform, texel) in cases {
            let t = node(&format!(
                "(width: 4, height: 4, spp: 4, max_depth: 3, scene: ({camera}, \
                 materials: {{\"mirror\": Metal(reflectance: Flat(1.0), roughness: 0)}}, \
                 objects: [(shape: Plane(size: 4), material: \"mirror\", {transform})]))"
            ));
            let (img, mask) = run(&t, env.clone(), None).unwrap();
            assert!(mask.data.iter().all(|&m| m == 1.0));
            let expect = &env.data[texel * 4..texel * 4 + 4];
            for px in img.data.chunks_exact(4) {
                assert_eq!(px, expect, "texel {texel}");
            }
        }
    }

    #[test]
    fn paper_gloss_is_f_times_k_plus_the_mirrored_background() {
        // Seed paper eq. 3: F = f·(u + f_back) with u = k = 1, f_back the mirrored texel.
        let env = labelled_env(4);
        let f = [0.25, 0.5, 0.75, 1.0];
        let t = node(
            "(width: 4, height: 4, spp: 4, max_depth: 3, scene: (\
             camera: (look_from: (0, 0, 0), look_at: (0, 0, -1), vfov_deg: 1), \
             materials: {\"car\": PaperGloss(reflectance: Bands([0.25, 0.5, 0.75, 1.0]), k: 1)}, \
             objects: [(shape: Plane(size: 4), material: \"car\", \
                        transform: (translate: (0, 0, -5), rotate_deg: (90, 45, 0)))]))",
        );
        let (img, _) = run(&t, env.clone(), None).unwrap();
        let texel = 2 + 9 * 4;
        for px in img.data.chunks_exact(4) {
            for b in 0..4 {
                let expect = f[b] * (1.0 + env.data[texel * 4 + b]);
                assert!((px[b] - expect).abs() < 1e-5, "{} vs {expect}", px[b]);
            }
        }
    }

    #[test]
    fn flat_illumination_k_adds_the_papers_first_term() {
        // Directional light straight down on a Lambertian floor, black environment:
        // L = ρ/π · k · cos 0 exactly (a delta light has no sampling noise).
        let env = env_image(3, 8, 4, |_, _, _| 0.0);
        let t = node(
            "(width: 4, height: 4, spp: 2, max_depth: 2, scene: (\
             camera: (look_from: (0, 5, 0), look_at: (0, 0, 0), up: (0, 0, -1), vfov_deg: 10), \
             materials: {\"floor\": Diffuse(reflectance: Bands([0.2, 0.4, 0.6]))}, \
             objects: [(shape: Plane(size: 10), material: \"floor\")], \
             illumination: Some(Directional(direction: (0, -1, 0), k: 3.0))))",
        );
        let (img, _) = run(&t, env.clone(), None).unwrap();
        for px in img.data.chunks_exact(3) {
            for (b, rho) in [0.2f32, 0.4, 0.6].iter().enumerate() {
                let expect = rho / std::f32::consts::PI * 3.0;
                assert!((px[b] - expect).abs() < 1e-5, "{} vs {expect}", px[b]);
            }
        }
        // Ambient k lights reflected rays but the camera still sees the black background:
        // a diffuse sphere reads ρ·k (furnace argument), the background reads 0.
        let t = node(&format!(
            "(width: 16, height: 16, spp: 16, max_depth: 3, strategy: BsdfOnly, {})",
            sphere_scene(
                "Diffuse(reflectance: Flat(0.5))",
                "illumination: Some(Ambient(k: 2.0))"
            )
        ));
        let (img, mask) = run(&t, env, None).unwrap();
        for (p, m) in mask.data.iter().enumerate() {
            let v = img.data[p * 3];
            if *m == 0.0 {
                assert_eq!(v, 0.0);
            } else if *m == 1.0 {
                assert!((v - 1.0).abs() < 3e-3, "{v}");
            }
        }
    }

    /// A smooth, non-uniform sky: every strategy converges quickly, none is favoured.
    fn smooth_env(n: usize) -> Image {
        env_image(n, 32, 16, |x, y, b| {
            let th = std::f32::consts::PI * (y as f32 + 0.5) / 16.0;
            let ph = std::f32::consts::TAU * (x as f32 + 0.5) / 32.0;
            (0.6 + 0.5 * th.cos() + 0.3 * th.sin() * ph.sin()) * (1.0 + 0.2 * b as f32)
        })
    }

    #[test]
    fn env_sampling_and_bsdf_sampling_converge_to_the_mis_image() {
        // Unbiasedness of each estimator (Veach 1997): light-only, BSDF-only and their MIS
        // combination estimate the same integral, so the images agree in mean and per pixel
        // to within their Monte Carlo noise.
        let env = smooth_env(3);
        let scene = "scene: (camera: (look_from: (0, 0.5, 5), look_at: (0, 0, 0), vfov_deg: 40), \
             materials: {\"d\": Diffuse(reflectance: Flat(0.6)), \
                         \"g\": GlossyPaint(reflectance: Bands([0.7, 0.3, 0.1]), roughness: 0.25), \
                         \"m\": Metal(reflectance: Flat(0.9), roughness: 0.35)}, \
             objects: [(shape: IcoSphere(radius: 0.8, subdivisions: 4), material: \"d\", transform: (translate: (-1.2, 0, 0))), \
                       (shape: IcoSphere(radius: 0.8, subdivisions: 4), material: \"g\", transform: (translate: (0.6, 0, 0))), \
                       (shape: Plane(size: 6), material: \"m\", transform: (translate: (0, -0.8, 0)))])";
        let render = |strategy: &str, seed: u64| {
            let t = node(&format!(
                "(width: 24, height: 16, spp: 512, max_depth: 3, seed: {seed}, strategy: {strategy}, {scene})"
            ));
            run(&t, env.clone(), None).unwrap().0
        };
        let mis = render("Mis", 1);
        let mis2 = render("Mis", 2);
        let light = render("LightOnly", 3);
        let bsdf = render("BsdfOnly", 4);
        let mean =
            |img: &Image| img.data.iter().map(|&v| v as f64).sum::<f64>() / img.data.len() as f64;
        // The spread between two independent MIS renders measures the per-pixel noise scale.
        let noise = mis
            .data
            .iter()
            .zip(mis2.data.iter())
            .map(|(a, b)| ((a - b) as f64).powi(2))
            .sum::<f64>()
            / mis.data.len() as f64;
        let noise = (noise / 2.0).sqrt();
        for (name, img) in [("light-only", &light), ("bsdf-only", &bsdf)] {
            let (a, b) = (mean(img), mean(&mis));
            assert!((a - b).abs() / b < 0.005, "{name}: mean {a} vs MIS {b}");
            let mut rms = 0.0f64;
            for (p, (x, y)) in img.data.iter().zip(mis.data.iter()).enumerate() {
                let d = (*x - *y) as f64;
                rms += d * d;
                assert!(
                    d.abs() < 0.25 * y.max(0.5) as f64,
                    "{name}: value {p}: {x} vs MIS {y}"
                );
            }
            let rms = (rms / img.data.len() as f64).sqrt();
            // The one-strategy estimators are noisier than MIS, but not wildly: a bias would
            // show as an RMS difference far above the noise scale.
            assert!(
                rms < 8.0 * noise + 1e-3,
                "{name}: rms diff {rms} vs MIS noise {noise}"
            );
        }
    }

    #[test]
    fn image_is_bit_identical_for_one_and_two_threads() {
        // design.md §3.2: the same inputs give the same bits whatever the thread count.
        let env = crate::trace::standard::synthetic_environment(6, 64, 32);
        let mats = crate::trace::standard::synthetic_paint(6);
        let t = NBandTrace {
            width: 40,
            height: 30,
            spp: 8,
            scene: SceneSource::Inline(Box::new(crate::trace::standard::standard_scene_with(
                20_000,
                crate::trace::scene::Reflectance::Sample("paint".into()),
            ))),
            ..Default::default()
        };
        let in_pool = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| run(&t, env.clone(), Some(mats.clone())).unwrap())
        };
        let (a, am) = in_pool(1);
        let (b, bm) = in_pool(2);
        let bits = |i: &Image| i.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b));
        assert_eq!(bits(&am), bits(&bm));
        assert!(am.data.iter().any(|&m| m > 0.0), "the knot must be in view");
        assert_eq!(a.layout, env.layout);
    }

    /// The three outputs, with `threads` rayon threads.
    fn run_all(
        t: &NBandTrace,
        env: &Image,
        mats: Option<&SampleSet>,
        threads: usize,
    ) -> (Image, Image, Image) {
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, Path::new("."));
        let mut inputs = Inputs::new().with("env", Value::Image(env.clone()));
        if let Some(m) = mats {
            inputs = inputs.with("materials", Value::Samples(m.clone()));
        }
        let mut out = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| t.evaluate(&ctx, &inputs).unwrap());
        let mut take = |port: &str| match out.take(port) {
            Some(Value::Image(i)) => i,
            _ => panic!("no {port} output"),
        };
        (take("image"), take("mask"), take("spp"))
    }

    fn bits(i: &Image) -> Vec<u32> {
        i.data.iter().map(|v| v.to_bits()).collect()
    }

    fn small_standard(spp: u32, extra: impl FnOnce(&mut NBandTrace)) -> NBandTrace {
        let mut t = NBandTrace {
            width: 40,
            height: 30,
            spp,
            scene: SceneSource::Inline(Box::new(crate::trace::standard::standard_scene_with(
                20_000,
                crate::trace::scene::Reflectance::Sample("paint".into()),
            ))),
            ..Default::default()
        };
        extra(&mut t);
        t
    }

    #[test]
    fn adaptive_image_is_bit_identical_for_one_and_two_threads() {
        // design.md §3.2 with adaptive sampling on: each pixel's stop depends only on its own
        // samples, so the image and the spp map repeat bit for bit on any pool.
        let env = crate::trace::standard::synthetic_environment(6, 64, 32);
        let mats = crate::trace::standard::synthetic_paint(6);
        let t = small_standard(64, |t| t.noise_threshold = 0.05);
        let (a, am, asp) = run_all(&t, &env, Some(&mats), 1);
        let (b, bm, bsp) = run_all(&t, &env, Some(&mats), 2);
        assert_eq!(bits(&a), bits(&b));
        assert_eq!(bits(&am), bits(&bm));
        assert_eq!(bits(&asp), bits(&bsp));
        // And it is adaptive: some pixels stopped early, some took every sample.
        assert!(asp.data.iter().any(|&s| s < 64.0), "no pixel stopped early");
        assert!(asp.data.contains(&64.0), "every pixel stopped early");
        assert!(asp.data.iter().all(|&s| (16.0..=64.0).contains(&s)));
    }

    #[test]
    fn a_zero_variance_pixel_stops_at_min_spp() {
        // Analytic: in the white furnace, BSDF sampling of a Lambertian sphere returns exactly
        // ρ on every path, and a miss sees exactly L = 1: every pixel's sample variance is 0,
        // so every pixel stops at its first test, min_spp, with the exact value.
        let env = env_image(6, 16, 8, |_, _, _| 1.0);
        let mats = samples(6, &[("grey", RHO.to_vec())]);
        let scene = sphere_scene("Diffuse(reflectance: Sample(\"grey\"))", "");
        let t = node(&format!(
            "(width: 16, height: 16, spp: 256, max_depth: 4, strategy: BsdfOnly, \
             noise_threshold: 0.01, min_spp: 24, {scene})"
        ));
        let (img, mask, spp) = run_all(&t, &env, Some(&mats), 2);
        // Pixels wholly on the sphere or wholly on the sky; an edge pixel mixes ρ and 1, has a
        // real variance and keeps sampling.
        let mut pure = 0;
        for (p, m) in mask.data.iter().enumerate() {
            if *m == 1.0 || *m == 0.0 {
                pure += 1;
                assert_eq!(spp.data[p], 24.0, "pixel {p} (coverage {m})");
            }
            if *m == 1.0 {
                for (b, rho) in RHO.iter().enumerate() {
                    let v = img.data[p * 6 + b] as f64;
                    assert!((v - rho).abs() < 2e-3, "pixel {p} band {b}: {v}");
                }
            }
        }
        assert!(pure > 200, "{pure} pure pixels");
        assert!(
            spp.data.iter().any(|&s| s > 24.0),
            "edge pixels should sample on"
        );
        let mean: f64 = img.attrs["nband_trace.mean_spp"].parse().unwrap();
        assert!(mean > 24.0 && mean < 256.0, "{mean}");
    }

    #[test]
    fn a_budgeted_image_is_the_budget_free_image_of_its_passes() {
        // The time budget's guarantee: whatever the number of passes that fit, the image is
        // bit for bit the budget-free render at spp = passes × 8 (cut at `spp`).
        let env = crate::trace::standard::synthetic_environment(6, 64, 32);
        let mats = crate::trace::standard::synthetic_paint(6);
        // A budget no pass can exceed: all 3 passes of 24 spp.
        let big = small_standard(24, |t| t.time_budget_s = 1e6);
        let (a, am, asp) = run_all(&big, &env, Some(&mats), 2);
        assert_eq!(
            a.attrs.get("nband_trace.passes").map(String::as_str),
            Some("3")
        );
        let (u, um, _) = run_all(&small_standard(24, |_| ()), &env, Some(&mats), 1);
        assert_eq!(bits(&a), bits(&u));
        assert_eq!(bits(&am), bits(&um));
        assert!(asp.data.iter().all(|&s| s == 24.0));
        // A budget every pass exceeds: exactly one pass, the 8-spp image.
        let tiny = small_standard(24, |t| t.time_budget_s = 1e-9);
        let (b, _, bsp) = run_all(&tiny, &env, Some(&mats), 2);
        assert_eq!(
            b.attrs.get("nband_trace.passes").map(String::as_str),
            Some("1")
        );
        let (u8, _, _) = run_all(&small_standard(8, |_| ()), &env, Some(&mats), 1);
        assert_eq!(bits(&b), bits(&u8));
        assert!(bsp.data.iter().all(|&s| s == 8.0));
        // Adaptive with a budget: still the same bits on one and two threads.
        let both = small_standard(64, |t| {
            t.noise_threshold = 0.05;
            t.time_budget_s = 1e6;
        });
        let (c1, _, s1) = run_all(&both, &env, Some(&mats), 1);
        let (c2, _, s2) = run_all(&both, &env, Some(&mats), 2);
        assert_eq!(bits(&c1), bits(&c2));
        assert_eq!(bits(&s1), bits(&s2));
        // ... and equal to the same adaptive render without a budget (passes do not move stops).
        let (c0, _, s0) = run_all(
            &small_standard(64, |t| t.noise_threshold = 0.05),
            &env,
            Some(&mats),
            2,
        );
        assert_eq!(bits(&c1), bits(&c0));
        assert_eq!(bits(&s1), bits(&s0));
    }

    #[test]
    fn bad_adaptive_params_are_clear_errors() {
        for (params, want) in [
            (
                "(noise_threshold: -0.1)",
                "noise_threshold must be a finite number ≥ 0",
            ),
            ("(min_spp: 1)", "min_spp must be ≥ 2"),
            (
                "(time_budget_s: -1)",
                "time_budget_s must be a finite number of seconds ≥ 0",
            ),
        ] {
            let e = node(params).check().unwrap_err();
            assert!(e.contains(want), "{params}: {e}");
        }
    }

    #[test]
    fn bad_scenes_are_clear_errors() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::write(d.join("broken.obj"), "v 1 2\nf 1 2 3 4 5\nv x y z\n").unwrap();
        std::fs::write(d.join("nan.obj"), "v 0 0 0\nv 1 0 NaN\nv 0 1 0\nf 1 2 3\n").unwrap();
        std::fs::write(d.join("points.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\n").unwrap();
        std::fs::write(
            d.join("broken.ply"),
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n1\n",
        )
        .unwrap();
        std::fs::write(d.join("bad.ron"), "(camera: (look_from: (0, 0, 4), look_at: (0, 0, 0), vfov_deg: 30), objects: [(shape: Sphere)])").unwrap();
        let env = env_image(6, 8, 4, |_, _, _| 1.0);
        let mats = samples(6, &[("grey", RHO.to_vec())]);
        let with_shape = |shape: &str| {
            node(&format!(
                "(width: 8, height: 8, spp: 1, scene: ({SPHERE_CAMERA}, \
                 materials: {{\"m\": Diffuse(reflectance: Sample(\"grey\"))}}, \
                 objects: [(shape: {shape}, material: \"m\")]))"
            ))
        };
        let cases: Vec<(NBandTrace, &str)> = vec![
            (with_shape("Obj(path: \"missing.obj\")"), "missing.obj"),
            (
                with_shape("Obj(path: \"broken.obj\")"),
                "broken.obj: malformed OBJ",
            ),
            (
                with_shape("Obj(path: \"nan.obj\")"),
                "nan.obj: vertex 1 is not finite",
            ),
            (
                with_shape("Obj(path: \"points.obj\")"),
                "points.obj: the mesh has no triangles",
            ),
            (
                with_shape("Ply(path: \"broken.ply\")"),
                "broken.ply: malformed PLY",
            ),
            (with_shape("Ply(path: \"missing.ply\")"), "missing.ply"),
            (
                node(&format!(
                    "(width: 8, height: 8, spp: 1, {})",
                    sphere_scene("Diffuse(reflectance: Sample(\"nope\"))", "")
                )),
                "unknown sample `nope` (the `materials` input has: grey)",
            ),
            (node("(scene: \"absent.ron\")"), "absent.ron"),
            (node("(scene: \"bad.ron\")"), "bad.ron: 1:"),
        ];
        for (t, needle) in cases {
            let e = run_in(d, &t, env.clone(), Some(mats.clone()))
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "expected `{needle}` in `{e}`");
        }
        // Unknown material names are caught when the graph is loaded (check), before any run.
        let t = node(&format!(
            "(scene: ({SPHERE_CAMERA}, materials: {{\"m\": Diffuse(reflectance: Flat(0.5))}}, \
             objects: [(shape: Plane(size: 1), material: \"paint\")]))"
        ));
        let e = t.check().unwrap_err();
        assert!(
            e.contains("object 0: unknown material `paint` (the scene defines: m)"),
            "{e}"
        );
        // Sizes are refused before anything is allocated.
        for (w, h, needle) in [
            (0, 8, "empty"),
            (8, 0, "empty"),
            (20000, 8, "too large"),
            (16384, 16384, "too large"),
        ] {
            let t = NBandTrace {
                width: w,
                height: h,
                ..Default::default()
            };
            assert!(t.check().unwrap_err().contains(needle));
            let e = run(&t, env.clone(), Some(mats.clone()))
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "{w}×{h}: {e}");
        }
        // Band counts: environment vs materials, and the supported range.
        let t = node(&format!(
            "(width: 8, height: 8, spp: 1, {})",
            sphere_scene("Diffuse(reflectance: Sample(\"grey\"))", "")
        ));
        let e = run(&t, env_image(3, 8, 4, |_, _, _| 1.0), Some(mats.clone()))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`materials` has 6 bands") && e.contains("`env` has 3"),
            "{e}"
        );
        let e = run(&t, env_image(2, 8, 4, |_, _, _| 1.0), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("has 2 bands") && e.contains("3 to 128"), "{e}");
        let t = node(&format!(
            "(width: 8, height: 8, spp: 1, {})",
            sphere_scene("Diffuse(reflectance: Bands([0.5, 0.5]))", "")
        ));
        let e = run(&t, env.clone(), None).unwrap_err().to_string();
        assert!(
            e.contains("2 band values given, but the environment has 6 bands"),
            "{e}"
        );
        let nan_env = env_image(6, 8, 4, |x, _, _| if x == 3 { f32::NAN } else { 1.0 });
        let e = run(&t, nan_env, None).unwrap_err().to_string();
        assert!(e.contains("non-finite"), "{e}");
    }

    #[test]
    fn full_spectral_band_counts_render() {
        // N = L = 81 (the full-spectral reference) goes through the 128-lane path; with a
        // flat environment of 1 and BSDF sampling a Lambertian sphere reads ρ in every band.
        let n = 81;
        let env = env_image(n, 8, 4, |_, _, _| 1.0);
        let rho: Vec<f64> = (0..n).map(|b| 0.1 + 0.8 * b as f64 / 80.0).collect();
        let mats = samples(n, &[("ramp", rho.clone())]);
        let t = node(&format!(
            "(width: 8, height: 8, spp: 4, max_depth: 2, strategy: BsdfOnly, {})",
            sphere_scene("Diffuse(reflectance: Sample(\"ramp\"))", "")
        ));
        let (img, mask) = run(&t, env, Some(mats)).unwrap();
        assert_eq!(img.channels(), 81);
        let p = mask.data.iter().position(|&m| m == 1.0).unwrap();
        for (v, r) in img.data[p * n..(p + 1) * n].iter().zip(&rho) {
            assert!((*v as f64 - r).abs() < 2e-3, "{v} vs {r}");
        }
    }

    #[test]
    fn shards_assemble_to_the_whole_render_bit_for_bit() {
        // The reference is the unsharded render of the same node: its encoded bytes, for a
        // fixed-spp render and an adaptive one (whose spp map and mean_spp differ per shard).
        let env = env_image(3, 16, 8, |x, y, b| 0.2 + 0.1 * ((x + 2 * y + b) % 5) as f32);
        let scene = sphere_scene("Diffuse(reflectance: Flat(0.5))", "");
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, Path::new("."));
        let inputs = Inputs::new().with("env", Value::Image(env));
        let enc = |o: &Outputs, port: &str| specgraph_core::cache::encode(&o.map[port]).unwrap();
        for extra in ["spp: 4", "spp: 32, noise_threshold: 0.05, min_spp: 8"] {
            let t = node(&format!(
                "(width: 20, height: 50, max_depth: 3, {extra}, {scene})"
            ));
            let whole = t.evaluate(&ctx, &inputs).unwrap();
            // 50 rows are 4 tile rows (16, 16, 16, 2).
            assert_eq!(t.max_shards(), Some(4));
            let Value::Image(whole_image) = &whole.map["image"] else {
                panic!("no image")
            };
            let row_len = 20 * 3;
            for count in 1..=4 {
                let parts: Vec<Outputs> = (0..count)
                    .map(|index| {
                        t.evaluate_shard(&ctx, &inputs, Shard { index, count })
                            .unwrap()
                    })
                    .collect();
                // Shard I/N holds tile rows I, I+N, … (rows 16t..16t+16, the last tile row
                // 48..50), one after the other: those rows of the whole render.
                for (index, part) in parts.iter().enumerate() {
                    let Value::Image(img) = &part.map["image"] else {
                        panic!("no image")
                    };
                    let want: Vec<u32> = (index..4)
                        .step_by(count)
                        .flat_map(|t| 16 * t..(16 * t + 16).min(50))
                        .flat_map(|y| &whole_image.data[y * row_len..(y + 1) * row_len])
                        .map(|v| v.to_bits())
                        .collect();
                    assert_eq!(img.height * row_len, want.len(), "shard {index}/{count}");
                    assert!(
                        img.data.iter().map(|v| v.to_bits()).eq(want),
                        "{extra}: shard {index}/{count}'s rows"
                    );
                }
                let got = t.assemble(parts).unwrap();
                for port in ["image", "mask", "spp"] {
                    assert!(
                        enc(&got, port) == enc(&whole, port),
                        "{extra}: {count} shards, {port}"
                    );
                }
            }
            for (index, count) in [(0, 5), (3, 3), (0, 0)] {
                assert!(t
                    .evaluate_shard(&ctx, &inputs, Shard { index, count })
                    .is_err());
            }
        }
        // A time budget's pass count depends on the clock: not shardable.
        let budgeted = node(&format!(
            "(width: 20, height: 50, time_budget_s: 5, {scene})"
        ));
        assert_eq!(budgeted.max_shards(), None);
    }

    /// A knot of glossy paint over a diffuse floor (interreflections, so paths reach the
    /// bounces where Russian roulette acts) under a sky with a bright sun.
    fn crn_scene() -> String {
        "scene: (camera: (look_from: (0, 1.2, 3.5), look_at: (0, 0, 0), vfov_deg: 40), \
         materials: {\"paint\": GlossyPaint(reflectance: Sample(\"paint\"), roughness: 0.05, ior: 1.5), \
                     \"floor\": Diffuse(reflectance: Sample(\"floor\"))}, \
         objects: [(shape: TorusKnot(p: 2, q: 3, radius: 1, tube_radius: 0.3, segments: 120, sides: 12), material: \"paint\", transform: (scale: (0.6, 0.6, 0.6))), \
                   (shape: Plane(size: 6), material: \"floor\", transform: (translate: (0, -0.9, 0)))])"
            .to_string()
    }

    fn crn_env(n: usize, band: impl Fn(usize) -> f32) -> Image {
        env_image(n, 32, 16, |x, y, b| {
            let sun = if (x, y) == (5, 3) { 200.0 } else { 0.0 };
            (0.2 + 0.6 * (y < 8) as u8 as f32 + sun + 0.02 * x as f32) * band(b)
        })
    }

    #[test]
    fn crn_band_values_do_not_depend_on_the_other_bands() {
        // Under common random numbers a band's value is a function of that band's inputs alone:
        // render three equal bands (N = 3, the tracer's minimum) and the same three beside a
        // very different fourth band (N = 4), with the same guide and seed; band 0 must be
        // bit-identical. Without CRN it is not: the environment distribution (band sum), the
        // coat/base lobe choice (mean ρ) and Russian roulette (max β) all read the other band.
        let guide = crn_env(1, |_| 1.0);
        let one_env = crn_env(3, |_| 1.0);
        // Band 3: a sky of another shape (brighter to the west, no sun), so that the band sum
        // that the default sampling uses is not proportional to band 0.
        let base = crn_env(1, |_| 1.0);
        let two_env = env_image(4, 32, 16, |x, y, b| {
            if b < 3 {
                base.data[y * 32 + x]
            } else {
                0.1 + 0.2 * (31 - x) as f32
            }
        });
        let one = samples(3, &[("paint", vec![0.8; 3]), ("floor", vec![0.7; 3])]);
        let two = samples(
            4,
            &[
                ("paint", vec![0.8, 0.8, 0.8, 0.05]),
                ("floor", vec![0.7, 0.7, 0.7, 0.1]),
            ],
        );
        let band0 = |img: &Image| -> Vec<f32> {
            let c = img.channels();
            img.data
                .chunks_exact(c)
                .flat_map(|p| p[..3].to_vec())
                .collect()
        };
        let render = |crn: bool, env: Image, mats: SampleSet, guide: Option<Image>| {
            let t = node(&format!(
                "(width: 24, height: 16, spp: 8, max_depth: 6, crn: {crn}, {})",
                crn_scene()
            ));
            let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, Path::new("."));
            let mut inputs = Inputs::new()
                .with("env", Value::Image(env))
                .with("materials", Value::Samples(mats));
            if let Some(g) = guide {
                inputs = inputs.with("guide", Value::Image(g));
            }
            let mut out = t.evaluate(&ctx, &inputs).unwrap();
            let Some(Value::Image(img)) = out.take("image") else {
                panic!("no image")
            };
            img
        };
        let a = render(true, one_env.clone(), one.clone(), Some(guide.clone()));
        let b = render(true, two_env.clone(), two.clone(), Some(guide.clone()));
        assert_eq!(band0(&a), band0(&b), "CRN: bands 1-3 depend on band 4");
        let a = render(false, one_env, one, None);
        let b = render(false, two_env, two, None);
        let differ = band0(&a)
            .iter()
            .zip(band0(&b))
            .filter(|(x, y)| **x != *y)
            .count();
        assert!(differ > 10, "without CRN only {differ} pixels differ");
    }

    #[test]
    fn a_guide_equal_to_the_environment_changes_nothing() {
        // The guide replaces only the sampling distribution; built from the environment itself
        // it is the default distribution, so the render is bit-identical to one without it.
        let env = crn_env(3, |b| [1.0, 0.6, 0.3][b]);
        let mats = samples(
            3,
            &[
                ("paint", vec![0.8, 0.4, 0.1]),
                ("floor", vec![0.5, 0.5, 0.5]),
            ],
        );
        let t = node(&format!(
            "(width: 16, height: 12, spp: 4, max_depth: 4, {})",
            crn_scene()
        ));
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, Path::new("."));
        let base = Inputs::new()
            .with("env", Value::Image(env.clone()))
            .with("materials", Value::Samples(mats));
        let plain = t.evaluate(&ctx, &base).unwrap().take("image");
        let guided = t
            .evaluate(&ctx, &base.clone().with("guide", Value::Image(env)))
            .unwrap()
            .take("image");
        let (Some(Value::Image(p)), Some(Value::Image(g))) = (plain, guided) else {
            panic!("no image")
        };
        assert_eq!(p.data, g.data);
        // A guide of the wrong size is an error naming the input.
        let small = crn_env(1, |_| 1.0);
        let small = Image::new(8, 4, names(1), small.data[..32].to_vec());
        let e = t
            .evaluate(&ctx, &base.with("guide", Value::Image(small)))
            .unwrap_err()
            .to_string();
        assert!(e.contains("input `guide` is 8×4"), "{e}");
    }
}
