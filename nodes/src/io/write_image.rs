//! `write_image` — write an image to an OpenEXR or PNG file (atomically).
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `path` | `"out/image.exr"` | output file, relative to the graph's folder; `.exr` or `.png` |
//! | `compression` | `Zip` | EXR only: `Zip`, `Piz` (both lossless) or `None` |
//! | `bits` | `0` | PNG only: 0 = automatic (a `display` image: its encoding's depth, U8 → 8; anything else: 16), or 8 / 16 |
//!
//! Inputs: `image`; optional `reconstruction` — the Wiener matrix W_v (LinearMap, bands →
//! spectra) recorded in the EXR header as `specgraph.reconstruction`, so the file can be
//! relit without the graph (`specgraph relight`; `display::relight`); optional `albedo` and
//! `normal` (Images of the same size, e.g. `nband_trace`'s denoiser features), EXR only,
//! stored as the layers `albedo.<channel>` and `normal.X/Y/Z` beside the image
//! (`specgraph_formats::exr::decode_layer` reads them; the relightable image is unchanged).
//!
//! EXR: f32 channels of any layout. Spectral images use the OpenEXR spectral layout of Fichet et
//! al. 2021 (`T.550,000000nm` for reflectances, `S0.…` for radiance, chosen by the image's
//! `spectral_kind` attr); N-band images carry their virtual camera (band names, centres, grid
//! and the N×L sensitivity S_v, in `specgraph.layout`) and the reconstruction matrix
//! (`specgraph.reconstruction`: a JSON `LinearMap` whose input layout is the bands, or — for an
//! affine estimate — `Named([bands…, "1"])`, the last input being the constant 1, see
//! `estimation::wiener`) as `specgraph.*` header attributes; see `io::exr`. A pending linear
//! map is applied once, while writing.
//!
//! PNG of a **display image** (the deferred output of `display`, see `display::deferred`): the
//! pending map (the whole Step B chain, 3×N on the N-band pixels), gamut handling, the display's
//! transfer curve and the quantisation run in one fused pass, writing 8-bit codes directly.
//! PNG of any other image: 1, 3 or 4 channels, values clamped to 0..1 and scaled to the code
//! range as they are — no transfer curve is applied.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use specgraph_core::{
    EvalContext, Image, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Value,
};

use super::exr::{self as exr_io, ExrCompression};
use specgraph_formats::png::{
    encode_png as png_encode, png_bytes, PngChannels, PngFilter, PngSamples,
};
use specgraph_spectra::display::deferred::DisplayEncoding;

pub const DOC: &str =
    "Writes an image to OpenEXR (f32; ZIP/PIZ/none; spectral images in the Fichet \
et al. 2021 layout, N-band images with their virtual camera in the header) or PNG (8/16-bit, \
values clamped to 0..1; a `display` image is encoded with its transfer curve in one fused pass). \
Optional `reconstruction` input: the Wiener matrix recorded in the EXR header for `specgraph \
relight`; optional `albedo` and `normal` inputs: EXR layers `albedo.*` and `normal.*` beside the \
image (a denoiser's features). Written atomically.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WriteImage {
    pub path: PathBuf,
    pub compression: ExrCompression,
    pub bits: u32,
}

impl Default for WriteImage {
    fn default() -> Self {
        WriteImage {
            path: "out/image.exr".into(),
            compression: ExrCompression::Zip,
            bits: 0,
        }
    }
}

/// The image attr (EXR header `specgraph.reconstruction`) holding the Wiener matrix W_v as a
/// JSON `LinearMap` (also set by `band_project` when given its `reconstruction` input).
pub const RECONSTRUCTION_ATTR: &str = "reconstruction";

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Exr,
    Png,
}

fn format_of(path: &Path) -> Result<Format, String> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .as_deref()
    {
        Some("exr") => Ok(Format::Exr),
        Some("png") => Ok(Format::Png),
        _ => Err(format!(
            "`{}`: write_image writes `.exr` or `.png` files",
            path.display()
        )),
    }
}

/// Encode an image as PNG bytes: a deferred display image through its display encoding (fused
/// kernel), any other image with values clamped to 0..1 at `bits` (0 = 16).
pub fn encode_png(image: &Image, bits: u32) -> Result<Vec<u8>, String> {
    if let Some(enc) = DisplayEncoding::of(image).map_err(|e| e.to_string())? {
        return png_bytes(image, &enc, bits)
            .map(|(b, _)| b)
            .map_err(|e| e.to_string());
    }
    let bits = if bits == 0 { 16 } else { bits };
    let img = image.materialize();
    let c = img.stored_channels();
    let channels = match (c, bits) {
        (1, 8 | 16) => PngChannels::Grey,
        (3, 8 | 16) => PngChannels::Rgb,
        (4, 8 | 16) => PngChannels::Rgba,
        (_, 8 | 16) => {
            return Err(format!(
                "PNG holds 1, 3 or 4 channels; this image has {c} ({}) — write it as .exr",
                img.layout.describe()
            ))
        }
        _ => return Err(format!("PNG bits must be 8 or 16, not {bits}")),
    };
    let (w, h) = (
        u32::try_from(img.width).map_err(|_| "image too wide for PNG")?,
        u32::try_from(img.height).map_err(|_| "image too tall for PNG")?,
    );
    let q = |v: f32, max: f32| -> f32 {
        let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
        (v * max).round()
    };
    let encoded = if bits == 8 {
        let samples: Vec<u8> = img.data.iter().map(|&v| q(v, 255.0) as u8).collect();
        png_encode(
            w,
            h,
            channels,
            PngSamples::Eight(&samples),
            PngFilter::Adaptive,
        )
    } else {
        let samples: Vec<u16> = img.data.iter().map(|&v| q(v, 65535.0) as u16).collect();
        png_encode(
            w,
            h,
            channels,
            PngSamples::Sixteen(&samples),
            PngFilter::Adaptive,
        )
    };
    encoded.map_err(|e| e.to_string())
}

impl Node for WriteImage {
    const TYPE: &'static str = "write_image";
    const VERSION: u32 = 2;
    const DOC: &'static str = DOC;
    const SINK: bool = true;

    fn inputs() -> Vec<PortSpec> {
        vec![
            PortSpec::input("image", PortType::Image, "the image to write"),
            PortSpec::optional(
                "reconstruction",
                PortType::LinearMap,
                "W_v (bands → spectra), recorded in the EXR header for `specgraph relight`",
            ),
            PortSpec::optional(
                "albedo",
                PortType::Image,
                "EXR layer `albedo.*` beside the image (nband_trace's albedo)",
            ),
            PortSpec::optional(
                "normal",
                PortType::Image,
                "EXR layer `normal.*` beside the image (nband_trace's normal)",
            ),
        ]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output("out", PortType::Files, "the written file")]
    }
    fn check(&self) -> Result<(), String> {
        let f = format_of(&self.path)?;
        if f == Format::Png && !matches!(self.bits, 0 | 8 | 16) {
            return Err(format!(
                "bits must be 0 (automatic), 8 or 16, not {}",
                self.bits
            ));
        }
        Ok(())
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let image = inputs.image("image")?;
        let path = ctx.resolve(&self.path);
        let format = format_of(&self.path).map_err(NodeError::Invalid)?;
        let with_matrix;
        let image = match inputs.linear_map_opt("reconstruction")? {
            Some(w) => {
                if format == Format::Png {
                    ctx.warn("`reconstruction` is only recorded in EXR files; ignored for a PNG");
                }
                let json = serde_json::to_string(w)
                    .map_err(|e| NodeError::invalid(format!("cannot serialise the matrix: {e}")))?;
                let mut i = image.clone();
                i.attrs.insert(RECONSTRUCTION_ATTR.into(), json);
                with_matrix = i;
                &with_matrix
            }
            None => image,
        };
        let mut layers = Vec::new();
        for name in ["albedo", "normal"] {
            if let Some(l) = inputs.image_opt(name)? {
                if l.width == 0 && l.height == 0 {
                    return Err(NodeError::invalid(format!(
                        "input `{name}` is empty: the nband_trace that makes it renders its \
                         features only with `features: true`"
                    )));
                }
                layers.push(exr_io::AuxLayer { name, image: l });
            }
        }
        if format == Format::Png && !layers.is_empty() {
            ctx.warn("`albedo` and `normal` are only written as EXR layers; ignored for a PNG");
        }
        let record = match format {
            Format::Exr if !layers.is_empty() => {
                exr_io::write_with_layers(&path, image, &layers, self.compression)?
            }
            Format::Exr => exr_io::write(&path, image, self.compression)?,
            Format::Png => {
                let bytes = encode_png(image, self.bits).map_err(|e| NodeError::file(&path, e))?;
                super::write_atomic(&path, &bytes)?
            }
        };
        Ok(Outputs::one("out", Value::Files(vec![record])))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::{ChannelLayout, LinearMap, SpectralGrid};

    #[test]
    fn png_16_bit_round_trips_codes_and_exr_applies_the_pending_map() {
        let dir = tempfile::tempdir().unwrap();
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
        let rgb = ChannelLayout::CameraRgb { camera: "t".into() };
        // Codes k/65535 survive a 16-bit PNG exactly (analytic: q(k/65535) = k).
        let data: Vec<f32> = (0..12).map(|k| (k * 5000) as f32 / 65535.0).collect();
        let img = Image::new(2, 2, rgb.clone(), data.clone());
        let node = WriteImage {
            path: "a/b.png".into(),
            ..Default::default()
        };
        let out = node
            .evaluate(
                &ctx,
                &Inputs::new().with("image", Value::Image(img.clone())),
            )
            .unwrap();
        let Some(Value::Files(f)) = out.map.get("out") else {
            panic!()
        };
        assert_eq!(
            f[0].bytes,
            std::fs::metadata(dir.path().join("a/b.png")).unwrap().len()
        );
        let back = image::open(dir.path().join("a/b.png"))
            .unwrap()
            .into_rgb16();
        let codes: Vec<u16> = back.into_raw();
        assert_eq!(
            codes,
            (0..12).map(|k| (k * 5000) as u16).collect::<Vec<_>>()
        );

        // A pending 3→1 map (sum of channels) is applied once by the EXR writer.
        let sum = LinearMap {
            input: rgb,
            output: ChannelLayout::Mask,
            data: vec![1.0, 1.0, 1.0],
        };
        let node = WriteImage {
            path: "s.exr".into(),
            ..Default::default()
        };
        node.evaluate(
            &ctx,
            &Inputs::new().with("image", Value::Image(img.then_linear(&sum))),
        )
        .unwrap();
        let back = exr_io::read(&dir.path().join("s.exr")).unwrap();
        assert_eq!(back.layout, ChannelLayout::Mask);
        for p in 0..4 {
            let expect = data[3 * p] + data[3 * p + 1] + data[3 * p + 2];
            assert!((back.data[p] - expect).abs() < 1e-6);
        }
    }

    #[test]
    fn albedo_and_normal_become_exr_layers_beside_an_unchanged_image() {
        // The image read back is the one written without layers, bit for bit; the layers are
        // the inputs, bit for bit.
        let dir = tempfile::tempdir().unwrap();
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
        let bands = ChannelLayout::Named(vec!["B1".into(), "B2".into(), "B3".into(), "B4".into()]);
        let img = Image::new(
            2,
            2,
            bands.clone(),
            (0..16).map(|v| v as f32 * 0.5).collect(),
        );
        let albedo = Image::new(2, 2, bands, (0..16).map(|v| v as f32 / 16.0).collect());
        let xyz = ChannelLayout::Named(vec!["X".into(), "Y".into(), "Z".into()]);
        let normal = Image::new(2, 2, xyz, (0..12).map(|v| v as f32 / 12.0).collect());
        let write = |path: &str, inputs: Inputs| {
            let node = WriteImage {
                path: path.into(),
                ..Default::default()
            };
            node.evaluate(&ctx, &inputs).unwrap();
            std::fs::read(dir.path().join(path)).unwrap()
        };
        let plain = write(
            "plain.exr",
            Inputs::new().with("image", Value::Image(img.clone())),
        );
        let layered = write(
            "layered.exr",
            Inputs::new()
                .with("image", Value::Image(img.clone()))
                .with("albedo", Value::Image(albedo.clone()))
                .with("normal", Value::Image(normal.clone())),
        );
        let (a, b) = (
            exr_io::decode(&layered).unwrap(),
            exr_io::decode(&plain).unwrap(),
        );
        assert_eq!((a.layout.clone(), a.attrs.clone()), (b.layout, b.attrs));
        assert_eq!(a.data, img.data);
        let al = exr_io::decode_layer(&layered, "albedo").unwrap().unwrap();
        assert_eq!((al.layout, al.data), (albedo.layout, albedo.data));
        let nl = exr_io::decode_layer(&layered, "normal").unwrap().unwrap();
        assert_eq!((nl.layout, nl.data), (normal.layout, normal.data));
    }

    #[test]
    fn unsupported_targets_are_refused_with_the_reason() {
        let e = WriteImage {
            path: "x.jpg".into(),
            ..Default::default()
        }
        .check()
        .unwrap_err();
        assert!(e.contains("x.jpg"), "{e}");
        let spectral = Image::new(
            1,
            1,
            ChannelLayout::Spectral(SpectralGrid::DEFAULT),
            vec![0.5; 81],
        );
        let e = encode_png(&spectral, 8).unwrap_err();
        assert!(e.contains("81"), "{e}");
    }
}
