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
//! Params: the table in `DOC` below (`specgraph nodes nband_trace` prints it).
//!
//! Firefly control (`specgraph_render::firefly`): off by default (the image as without it); on,
//! the `nband_trace.firefly` attribute and the run report say what it did.
//!
//! Adaptive sampling is deterministic (a pixel's stop depends only on its own samples); a time
//! budget is not, but its image is bit for bit that of a budget-free render with `spp` = the
//! passes completed × 8 (capped by `spp`); the `nband_trace.passes` attribute says which.
//!
//! Inputs: `env` (Image, N-band equirectangular, Mitsuba's `envmap` mapping, row 0 = +Y),
//! `materials` (Samples with N channels; optional if no material names a sample), `guide`
//! (optional Image of `env`'s width and height, any channel count: the environment is
//! importance-sampled by its channel sum instead of `env`'s).
//!
//! Common random numbers: renders of one scene in different band sets given the same `seed`,
//! `guide` and `crn: true` take the same sampling decisions (`specgraph_render::integrator`).
//! Outputs: `image` (N-band Image with `env`'s channel layout and attributes), `mask`
//! (coverage of objects per pixel, 0..1), `spp` (samples each pixel took), and a denoiser's
//! features, averaged over each pixel's samples like `image`: `albedo` (`env`'s layout: the
//! first hit's reflectance — diffuse ρ, glossy paint's base ρ, metal's Schlick reflectance at
//! the viewing angle, the paper model's f — and 1 in every band on the background) and
//! `normal` (X, Y, Z: the first hit's world-space shading normal, facing the camera; 0 on the
//! background).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use specgraph_core::{EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Shard};
use specgraph_render::accel::BvhLayout;
use specgraph_render::firefly::FireflyControl;
use specgraph_render::integrator::render_tile_rows;
use specgraph_render::scene::SceneSource;
use specgraph_render::settings::{RenderSettings, Strategy, DEFAULT_MIN_SPP};
use specgraph_render::shards;
use specgraph_render::standard_scene::standard_scene;

use super::assemble::assemble_shards;
use super::outputs::{render_outputs, RenderParams};
use super::prepare::{load_scene, node_error, prepare, scene_files, set_guide};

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
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clamp_indirect: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub regularise: Option<f64>,
    /// Fill the denoiser's features `albedo` and `normal` (else they are 0×0, so a render
    /// nobody denoises does not store two more images in the cache).
    pub features: bool,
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
            clamp_indirect: None,
            regularise: None,
            features: false,
        }
    }
}

impl NBandTrace {
    /// The render these params ask for.
    fn settings(&self) -> RenderSettings {
        RenderSettings {
            width: self.width,
            height: self.height,
            spp: self.spp,
            max_depth: self.max_depth,
            seed: self.seed,
            strategy: self.strategy,
            noise_threshold: self.noise_threshold,
            min_spp: self.min_spp,
            time_budget_s: self.time_budget_s,
            firefly: FireflyControl {
                clamp_indirect: self.clamp_indirect.map(|c| c as f32),
                regularise: self.regularise.map(|r| r as f32),
            },
        }
    }
}

impl Node for NBandTrace {
    const TYPE: &'static str = "nband_trace";
    const VERSION: u32 = 3;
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
| clamp_indirect | None | biased: each path's indirect light scaled to this band-mean, colour kept |
| regularise | None | biased: near-specular roughness raised to this after a rough vertex (Kaplanyan & Dachsbacher 2013) |
| features | false | fill the `albedo` and `normal` outputs (a denoiser's features); else they are 0×0 |

inputs: env (N-band equirectangular Image, Mitsuba envmap mapping), materials (N-band Samples, optional), \
guide (optional Image of env's size: sample the environment by its channel sum; with crn, renders \
in different band sets given one guide and seed share their sampling decisions)
outputs: image (N-band, env's layout), mask (object coverage), spp (samples per pixel); with \
features: true, albedo (first-hit reflectance in env's bands; 1 on the background) and normal \
(first-hit world-space shading normal X, Y, Z; 0 on the background), else 0×0";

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
            PortSpec::output("albedo", PortType::Image, "first-hit albedo in bands"),
            PortSpec::output("normal", PortType::Image, "first-hit shading normal"),
        ]
    }

    fn check(&self) -> Result<(), String> {
        self.settings().check().map_err(|e| e.to_string())?;
        if let SceneSource::Inline(d) = &self.scene {
            d.check().map_err(|e| format!("scene: {e}"))?;
        }
        Ok(())
    }

    fn files(&self, base_dir: &std::path::Path) -> Vec<PathBuf> {
        scene_files(&self.scene, base_dir)
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let all: Vec<u32> = (0..self.tile_rows()).collect();
        self.render_tiles(ctx, inputs, &all)
    }

    // Sharding: shard I/N is tile rows I, I+N, I+2N, … (`specgraph_render::shards` says why),
    // put back in place by `assemble`. A render with a time budget is not shardable: its pass
    // count depends on the clock.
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
        assemble_shards(
            self.width,
            self.height,
            parts,
            self.clamp_indirect,
            self.regularise,
        )
    }
}

impl NBandTrace {
    /// How many tile rows the image has: the most shards it splits into.
    fn tile_rows(&self) -> u32 {
        shards::tile_rows(self.height)
    }

    /// Shard I/N's tile rows: I, I+N, I+2N, … (see `max_shards`).
    fn shard_rows(&self, shard: Shard) -> Result<Vec<u32>, NodeError> {
        shards::shard_tile_rows(self.height, shard.index, shard.count).map_err(node_error)
    }

    /// Render tile rows `tile_rows` into the outputs, their pixel rows one after the other.
    fn render_tiles(
        &self,
        ctx: &EvalContext,
        inputs: &Inputs,
        tile_rows: &[u32],
    ) -> Result<Outputs, NodeError> {
        let settings = self.settings();
        settings.check().map_err(node_error)?;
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
            set_guide(&mut scene, g, env, desc.environment.scale)?;
        }
        scene.crn = self.crn;
        ctx.check_cancel()?;
        let rendered = render_tile_rows(&scene, settings, tile_rows, &|| ctx.cancelled())
            .ok_or(NodeError::Cancelled)?;
        let params = RenderParams {
            width: self.width,
            spp: self.spp,
            max_depth: self.max_depth,
            crn: self.crn,
            clamp_indirect: self.clamp_indirect,
            regularise: self.regularise,
            features: self.features,
        };
        let (out, note) = render_outputs(rendered, env, &params);
        if let Some(n) = note {
            ctx.note(n);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    //! The adapter's own behaviour: params, checks and error messages, sharding, the guide
    //! input, and that its image is the render crate's. The physics (white furnace, known
    //! texels, estimators, determinism, CRN) is tested beside the maths, in
    //! `nodes/render/tests/`.

    use std::path::Path;

    use specgraph_core::node::params_from_ron;
    use specgraph_core::{ChannelLayout, Image, SampleSet, SpectralGrid, Value};
    use specgraph_render::integrator::render;
    use specgraph_render::prepare::{EnvironmentData, NamedSamples};

    use super::*;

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
            (
                "(clamp_indirect: Some(0))",
                "clamp_indirect must be a finite",
            ),
            (
                "(clamp_indirect: Some(1e300))",
                "clamp_indirect must be a finite",
            ),
            (
                "(regularise: Some(2))",
                "regularise must be a GGX roughness",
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
    fn shards_assemble_to_the_whole_render_bit_for_bit() {
        // The reference is the unsharded render of the same node: its encoded bytes, for a
        // fixed-spp render and an adaptive one (whose spp map and mean_spp differ per shard).
        let env = env_image(3, 16, 8, |x, y, b| 0.2 + 0.1 * ((x + 2 * y + b) % 5) as f32);
        let scene = sphere_scene("Diffuse(reflectance: Flat(0.5))", "");
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, Path::new("."));
        let inputs = Inputs::new().with("env", Value::Image(env));
        let enc = |o: &Outputs, port: &str| specgraph_core::cache::encode(&o.map[port]).unwrap();
        // With the firefly controls: a diffuse ball beside a chrome one, so there is indirect
        // light to clamp and a mirror to roughen after the diffuse ball's bounce.
        let pair = format!(
            "scene: ({SPHERE_CAMERA}, materials: {{\"m\": Diffuse(reflectance: Flat(0.5)), \
             \"chrome\": Metal(reflectance: Flat(0.9), roughness: 0)}}, objects: [\
             (shape: IcoSphere(radius: 0.5, subdivisions: 3), material: \"m\", \
              transform: (translate: (-0.5, 0, 0))), \
             (shape: IcoSphere(radius: 0.5, subdivisions: 3), material: \"chrome\", \
              transform: (translate: (0.5, 0, 0)))])"
        );
        for (extra, scene) in [
            ("spp: 4", &scene),
            ("spp: 32, noise_threshold: 0.05, min_spp: 8", &scene),
            (
                "spp: 8, clamp_indirect: Some(0.1), regularise: Some(0.2), features: true",
                &pair,
            ),
        ] {
            let t = node(&format!(
                "(width: 20, height: 50, max_depth: 3, {extra}, {scene})"
            ));
            let whole = t.evaluate(&ctx, &inputs).unwrap();
            if t.clamp_indirect.is_some() {
                let Value::Image(img) = &whole.map["image"] else {
                    panic!("no image")
                };
                let tally = super::super::firefly_report::tally(&img.attrs).unwrap();
                assert!(tally.clamped > 0 && tally.regularised > 0, "{tally:?}");
            }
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
                for port in ["image", "mask", "spp", "albedo", "normal"] {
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

    #[test]
    fn the_image_is_the_render_crates_with_envs_layout_and_attributes() {
        // Round trip: the node's outputs against `specgraph_render` called directly on the
        // same scene, environment and reflectances; the node only wraps them.
        let mut env = env_image(3, 16, 8, |x, y, b| 0.2 + 0.1 * ((x + 2 * y + b) % 5) as f32);
        env.attrs.insert("source".into(), "test".into());
        let mats = samples(3, &[("grey", vec![0.3, 0.5, 0.7])]);
        let t = node(&format!(
            "(width: 12, height: 10, spp: 4, max_depth: 3, {})",
            sphere_scene("Diffuse(reflectance: Sample(\"grey\"))", "")
        ));
        let (img, mask) = run(&t, env.clone(), Some(mats.clone())).unwrap();
        let SceneSource::Inline(desc) = &t.scene else {
            panic!("inline scene")
        };
        let desc = desc.clone().with_defaults();
        let scene = specgraph_render::prepare::prepare(
            &desc,
            &|p: &str| Path::new(".").join(p),
            EnvironmentData {
                width: 16,
                height: 8,
                bands: 3,
                data: &env.data,
            },
            Some(&NamedSamples {
                names: &mats.names,
                values: &mats.data,
                bands: 3,
            }),
            12,
            10,
            BvhLayout::Cwbvh,
        )
        .unwrap();
        let direct = render(&scene, t.settings(), &|| false).unwrap();
        assert_eq!(img.data.as_slice(), direct.image.as_slice());
        assert_eq!(mask.data.as_slice(), direct.mask.as_slice());
        assert_eq!(img.layout, env.layout);
        assert_eq!(img.attrs["source"], "test");
        assert_eq!(img.attrs["nband_trace.spp"], "4");
        assert_eq!(img.attrs["nband_trace.mean_spp"], "4.000");
        // No firefly control, no firefly attributes.
        assert!(!img.attrs.contains_key("nband_trace.firefly"));
        // The features are the render crate's too, albedo in env's layout.
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, Path::new("."));
        let inputs = Inputs::new()
            .with("env", Value::Image(env.clone()))
            .with("materials", Value::Samples(mats.clone()));
        // Not asked for, they are 0×0 (nothing more to store in the cache).
        let out = t.evaluate(&ctx, &inputs).unwrap();
        for port in ["albedo", "normal"] {
            let Value::Image(f) = &out.map[port] else {
                panic!("no {port}")
            };
            assert_eq!((f.width, f.height, f.data.len()), (0, 0, 0), "{port}");
        }
        let with_features = NBandTrace {
            features: true,
            ..t.clone()
        };
        let out = with_features.evaluate(&ctx, &inputs).unwrap();
        let (Value::Image(albedo), Value::Image(normal)) = (&out.map["albedo"], &out.map["normal"])
        else {
            panic!("no features")
        };
        assert_eq!(albedo.data.as_slice(), direct.albedo.as_slice());
        assert_eq!(albedo.layout, env.layout);
        assert_eq!(normal.data.as_slice(), direct.normal.as_slice());
        assert_eq!(normal.layout.channel_names(), ["X", "Y", "Z"]);
        // With a control on, the run report gets what it did, as the attribute says.
        let clamped = NBandTrace {
            clamp_indirect: Some(0.01),
            ..t.clone()
        };
        let out = clamped.evaluate(&ctx, &inputs).unwrap();
        let Value::Image(img) = &out.map["image"] else {
            panic!("no image")
        };
        let notes = ctx.take_notes();
        assert_eq!(notes, [img.attrs["nband_trace.firefly"].clone()]);
        assert!(notes[0].starts_with("clamp_indirect 0.01: "), "{notes:?}");
    }

    #[test]
    fn a_guide_of_the_wrong_size_is_an_error_naming_the_input() {
        let env = env_image(3, 32, 16, |_, _, _| 1.0);
        let t = node(&format!(
            "(width: 8, height: 8, spp: 1, {})",
            sphere_scene("Diffuse(reflectance: Flat(0.5))", "")
        ));
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, Path::new("."));
        let small = env_image(1, 8, 4, |_, _, _| 1.0);
        let inputs = Inputs::new()
            .with("env", Value::Image(env))
            .with("guide", Value::Image(small));
        let e = t.evaluate(&ctx, &inputs).unwrap_err().to_string();
        assert!(e.contains("input `guide` is 8×4"), "{e}");
    }
}
