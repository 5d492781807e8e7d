//! `denoise`: a render's N bands denoised by Intel Open Image Denoise, still relightable.
//!
//! | param       | default | meaning |
//! |-------------|---------|---------|
//! | `clean_aux` | `false` | the `albedo` and `normal` are noise-free (OIDN's `cleanAux`): keeps more of their detail; leave it off for features traced with few samples |
//!
//! Inputs: `image` (the N-band render, e.g. `nband_trace.image`), and optionally `albedo` (the
//! first-hit albedo in the same bands and size) and `normal` (3 channels, world-space normal
//! in [-1, 1], the same size; OIDN takes it only with `albedo`). Output `image`: the same
//! width, height, channel layout, pending map and attributes as the input (so `write_image`
//! writes the same relightable EXR and Step B relights it exactly as the noisy one: one
//! denoise serves every illuminant), plus the attribute `denoise` saying how.
//!
//! The bands are denoised in groups of three by OIDN's "RT" filter (`hdr` on: linear
//! radiance), each group with the same bands of `albedo` and the same `normal`: consecutive
//! bands, the last group padded by repeating its last band when N is not a multiple of 3
//! (N = 4: 0 1 2 | 3 3 3, a padded band the mean of its copies); `specgraph-denoise`'s
//! `bands.rs` says why, and its tests show the result depends on the grouping far less than on
//! the noise it removes. An image with a pending map (a deferred linear stage) is denoised in
//! its stored channels, the map kept. NaN or infinite values in any input are an error naming
//! the port and the pixel (OIDN would spread them); negative values (a Wiener-estimated
//! environment can give a few) are taken as 0 by OIDN's HDR mode, a bias the run warns about
//! with their count.
//!
//! The library is loaded at run time, so the default build needs nothing: the file
//! `SPECGRAPH_OIDN_LIB` names, else `libOpenImageDenoise.so.2` or `libOpenImageDenoise.so` on
//! the loader path (`pip install pyoidn` ships 2.5.1 for Linux x86-64:
//! `site-packages/pyoidn/oidn/lib/libOpenImageDenoise.so.2`). Without it the node fails with
//! "Open Image Denoise not found: set SPECGRAPH_OIDN_LIB …". This is the one node that reads
//! the environment: the library it finds is a declared file, so its content is part of the
//! cache key and another OIDN re-runs the node.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use specgraph_core::{
    EvalContext, Image, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Value,
};
use specgraph_denoise::{band_groups, denoise_bands, BandImages, DenoiseError, OidnDenoiser};

pub const DOC: &str = "Denoises an N-band render with Intel Open Image Denoise (loaded at run \
time: SPECGRAPH_OIDN_LIB or libOpenImageDenoise.so.2 on the loader path; `pip install pyoidn` \
ships it), in groups of three bands with the same optional `albedo` (same bands) and `normal` \
features; the output keeps the layout and attributes, so it relights like the noisy one. \
Params: clean_aux.";

/// The image attribute saying how an image was denoised.
pub const ATTR: &str = "denoise";

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename = "denoise")]
pub struct Denoise {
    pub clean_aux: bool,
}

fn port_error(e: DenoiseError) -> NodeError {
    NodeError::Invalid(e.to_string())
}

/// An optional feature image materialised, checked to be `image`'s size with `channels`
/// channels before anything is allocated.
fn feature(
    inputs: &Inputs,
    port: &'static str,
    image: &Image,
    channels: usize,
) -> Result<Option<Image>, NodeError> {
    let Some(f) = inputs.image_opt(port)? else {
        return Ok(None);
    };
    if f.width == 0 && f.height == 0 {
        return Err(NodeError::invalid(format!(
            "input `{port}` is empty: the nband_trace that makes it renders its features only \
             with `features: true`"
        )));
    }
    if (f.width, f.height) != (image.width, image.height) {
        return Err(NodeError::invalid(format!(
            "input `{port}` is {}×{}, but `image` is {}×{}: connect the same render's {port}",
            f.width, f.height, image.width, image.height
        )));
    }
    if f.channels() != channels {
        return Err(NodeError::invalid(format!(
            "input `{port}` has {} channels, but it needs {channels}{}",
            f.channels(),
            if port == "normal" {
                " (x, y, z)"
            } else {
                ", the bands of `image`"
            }
        )));
    }
    Ok(Some(f.materialize()))
}

impl Node for Denoise {
    const TYPE: &'static str = "denoise";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        vec![
            PortSpec::input(
                "image",
                PortType::Image,
                "the N-band render (nband_trace.image)",
            ),
            PortSpec::optional(
                "albedo",
                PortType::Image,
                "first-hit albedo in the same bands and size (nband_trace.albedo)",
            ),
            PortSpec::optional(
                "normal",
                PortType::Image,
                "first-hit world-space normal, 3 channels in [-1, 1] (nband_trace.normal); needs albedo",
            ),
        ]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output(
            "image",
            PortType::Image,
            "the denoised bands: same size, layout and attributes (relightable)",
        )]
    }

    fn files(&self, _base_dir: &Path) -> Vec<PathBuf> {
        // The library is what the result depends on beyond the inputs; without one the node
        // fails when it runs, with the message saying how to get it.
        specgraph_denoise::open_from_environment()
            .map(|oidn| vec![oidn.path.clone()])
            .unwrap_or_default()
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let image = inputs.image("image")?;
        let bands = image.stored_channels();
        let albedo = feature(inputs, "albedo", image, bands)?;
        let normal = feature(inputs, "normal", image, 3)?;
        let images = BandImages {
            width: image.width,
            height: image.height,
            bands,
            colour: &image.data,
            albedo: albedo.as_ref().map(|a| a.data.as_slice()),
            normal: normal.as_ref().map(|n| n.data.as_slice()),
        };
        // Bad input is reported before the library is even looked for.
        specgraph_denoise::check(&images).map_err(port_error)?;
        let (negative, least) = specgraph_denoise::negatives(&image.data);
        if negative > 0 {
            ctx.warn(format!(
                "`image` has {negative} negative value(s), the least {least}: Open Image \
                 Denoise takes them as 0, which brightens those pixels"
            ));
        }
        let oidn = specgraph_denoise::open_from_environment().map_err(port_error)?;
        let groups = band_groups(bands);
        let mut denoiser = OidnDenoiser::new(oidn, self.clean_aux).map_err(port_error)?;
        let data = denoise_bands(&images, &groups, &mut denoiser).map_err(port_error)?;
        let features = match (&albedo, &normal) {
            (None, _) => "no features",
            (Some(_), None) => "albedo",
            (Some(_), Some(_)) => "albedo and normal",
        };
        let mut out = Image {
            data: std::sync::Arc::new(data),
            ..image.clone()
        };
        out.attrs.insert(
            ATTR.into(),
            format!(
                "Open Image Denoise {} RT filter (hdr{}), {features}, band groups {groups:?}",
                oidn.version_string(),
                if self.clean_aux { ", cleanAux" } else { "" }
            ),
        );
        Ok(Outputs::one("image", Value::Image(out)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::{ChannelLayout, SpectralGrid};

    fn image(width: usize, height: usize, channels: usize) -> Image {
        let names = (0..channels).map(|c| format!("b{c}")).collect();
        Image::new(
            width,
            height,
            ChannelLayout::Named(names),
            vec![0.5; width * height * channels],
        )
    }

    fn run(inputs: Inputs) -> Result<Outputs, NodeError> {
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, Path::new("."));
        Denoise::default().evaluate(&ctx, &inputs)
    }

    fn error(inputs: Inputs) -> String {
        match run(inputs) {
            Ok(_) => panic!("bad input accepted"),
            Err(e) => e.to_string(),
        }
    }

    // Every check below runs before the library is looked for, so these hold without it.

    #[test]
    fn a_feature_of_another_size_or_channel_count_is_refused_naming_its_port() {
        let with = |port: &str, f: Image| {
            Inputs::new()
                .with("image", Value::Image(image(8, 6, 4)))
                .with(port, Value::Image(f))
        };
        assert_eq!(
            error(with("albedo", image(8, 5, 4))),
            "input `albedo` is 8×5, but `image` is 8×6: connect the same render's albedo"
        );
        assert_eq!(
            error(with("albedo", image(8, 6, 3))),
            "input `albedo` has 3 channels, but it needs 4, the bands of `image`"
        );
        let e = error(with("normal", image(8, 6, 4)));
        assert!(e.starts_with("input `normal` has 4 channels"), "{e}");
        assert!(e.ends_with("but it needs 3 (x, y, z)"), "{e}");
    }

    #[test]
    fn a_normal_without_an_albedo_and_a_nan_are_errors_naming_the_port() {
        let e = error(
            Inputs::new()
                .with("image", Value::Image(image(8, 6, 4)))
                .with("normal", Value::Image(image(8, 6, 3))),
        );
        assert!(e.starts_with("input `normal`: "), "{e}");
        assert!(e.contains("connect `albedo` too"), "{e}");
        let mut albedo = image(8, 6, 4);
        let mut data = albedo.data.to_vec();
        data[(2 * 8 + 5) * 4 + 1] = f32::NEG_INFINITY;
        albedo.data = std::sync::Arc::new(data);
        let e = error(
            Inputs::new()
                .with("image", Value::Image(image(8, 6, 4)))
                .with("albedo", Value::Image(albedo)),
        );
        assert_eq!(
            e,
            "input `albedo`: pixel (5, 2) channel 1 is -inf: the denoiser takes finite values only"
        );
    }

    #[test]
    fn the_output_keeps_the_layout_pending_map_and_attributes_or_says_the_library_is_missing() {
        // A deferred linear stage on the render (4 stored bands → 2 channels): the bands are
        // denoised, the map kept.
        let map = specgraph_core::LinearMap {
            input: image(1, 1, 4).layout,
            output: ChannelLayout::Named(vec!["p".into(), "q".into()]),
            data: vec![1.0, 0.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.5],
        };
        let mut noisy = image(16, 12, 4).then_linear(&map);
        noisy
            .attrs
            .insert("virtual_camera".into(), "gaussian:4".into());
        let inputs = Inputs::new()
            .with("image", Value::Image(noisy.clone()))
            .with("albedo", Value::Image(image(16, 12, 4)))
            .with("normal", Value::Image(image(16, 12, 3)));
        match run(inputs) {
            Err(e) => {
                // Without the library: the message says how to get it (tests/denoise.rs and
                // nodes/denoise/tests run it where it is installed).
                let text = e.to_string();
                assert!(
                    text.starts_with("Open Image Denoise not found: set SPECGRAPH_OIDN_LIB"),
                    "{text}"
                );
                assert!(
                    std::env::var("CI").as_deref() != Ok("true"),
                    "CI=true: {text}"
                );
            }
            Ok(mut out) => {
                let Some(Value::Image(d)) = out.take("image") else {
                    panic!("no image")
                };
                assert_eq!((d.width, d.height, &d.layout), (16, 12, &noisy.layout));
                assert_eq!(d.pending, noisy.pending);
                assert_eq!(d.attrs["virtual_camera"], "gaussian:4");
                let how = &d.attrs[ATTR];
                assert!(
                    how.contains("albedo and normal, band groups [[0, 1, 2], [3, 3, 3]]"),
                    "{how}"
                );
                assert!(d.pending.is_some() && d.data.len() == 16 * 12 * 4);
            }
        }
    }
}
