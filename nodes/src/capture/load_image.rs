//! `load_image` — read an image file: OpenEXR (any layout, including Fichet et al. 2021
//! spectral EXRs and specgraph N-band EXRs), or an 8/16-bit PNG, JPEG or TIFF.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `path` | `"image.exr"` | the file, relative to the graph's folder |
//! | `camera` | `""` | label RGB data as this camera's linear RGB (`CameraRgb`); empty = keep what the file says |
//! | `orientation` | `Apply` | PNG/JPEG/TIFF: `Apply` turns the pixels as the EXIF/TIFF `Orientation` tag says (all 8 values, as OpenCV's `imread` does) and records the tag in the image's `exif_orientation` attribute; `Ignore` keeps the stored pixel order |
//!
//! Layout of the output:
//! - EXR with spectral channels (`T.…nm` or `S0.…nm`): `Spectral(grid)` of the file's
//!   wavelengths; when that grid differs from the graph's, each pixel is resampled onto the
//!   graph's grid (linear interpolation, end values repeated outside the file's range, as CIE 015
//!   does for tables) so downstream linear maps line up.
//! - EXR written by specgraph: the layout recorded in its `specgraph.layout` header attribute
//!   (N-band images get back their virtual camera), and its `specgraph.*` attrs.
//! - Other EXRs with R, G, B: `CameraRgb { camera: "unknown" }` (or `camera`).
//! - PNG/JPEG/TIFF: codes divided by the largest code (255 or 65535); `CameraRgb { camera }` when
//!   `camera` is set, else `DisplayRgb { space: "sRGB", encoded: true }` (1-channel files: `Mask`).
//!
//! Errors name the file: missing, truncated, garbage, or a header whose size exceeds the limits
//! (checked before the pixels are allocated).

use std::path::PathBuf;
use std::sync::Arc;

use serde::{Deserialize, Serialize};
use specgraph_core::{
    ChannelLayout, EvalContext, Image, Inputs, Node, NodeError, Outputs, PortSpec, PortType,
    SpectralGrid, Value,
};

use specgraph_capture::raster;

use super::adapt::raster_error;
use crate::io::exr as exr_io;
use crate::spectral::resample::interp_linear;

pub const DOC: &str =
    "Reads an image: OpenEXR (spectral Fichet et al. 2021 layout, specgraph N-band \
and RGB files) or 8/16-bit PNG/JPEG/TIFF. Spectral images are resampled onto the graph's grid \
when their wavelengths differ. `camera` labels RGB data as that camera's linear RGB.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LoadImage {
    pub path: PathBuf,
    pub camera: String,
    pub orientation: raster::Orientation,
}

impl Default for LoadImage {
    fn default() -> Self {
        LoadImage {
            path: "image.exr".into(),
            camera: String::new(),
            orientation: raster::Orientation::Apply,
        }
    }
}

/// A spectral image on `from` resampled pixel by pixel onto `to`.
pub fn resample_spectral_image(img: &Image, from: &SpectralGrid, to: &SpectralGrid) -> Image {
    use rayon::prelude::*;
    let wl_from = from.wavelengths();
    let wl_to = to.wavelengths();
    let (lf, lt) = (wl_from.len(), wl_to.len());
    let mut out = vec![0f32; img.pixels() * lt];
    out.par_chunks_mut(lt)
        .zip(img.data.par_chunks(lf))
        .for_each(|(o, s)| {
            let s64: Vec<f64> = s.iter().map(|&v| f64::from(v)).collect();
            for (v, &w) in o.iter_mut().zip(&wl_to) {
                *v = interp_linear(&wl_from, &s64, w) as f32;
            }
        });
    Image {
        width: img.width,
        height: img.height,
        layout: ChannelLayout::Spectral(*to),
        data: Arc::new(out),
        pending: None,
        attrs: img.attrs.clone(),
    }
}

impl Node for LoadImage {
    const TYPE: &'static str = "load_image";
    const VERSION: u32 = 2;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        Vec::new()
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output("out", PortType::Image, "the image")]
    }
    fn check(&self) -> Result<(), String> {
        if self.path.as_os_str().is_empty() {
            return Err("`path` is empty".into());
        }
        Ok(())
    }
    fn files(&self, base_dir: &std::path::Path) -> Vec<PathBuf> {
        vec![specgraph_core::files::resolve(base_dir, &self.path)]
    }

    fn evaluate(&self, ctx: &EvalContext, _inputs: &Inputs) -> Result<Outputs, NodeError> {
        let path = ctx.resolve(&self.path);
        let is_exr = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
        let mut img = if is_exr {
            exr_io::read(&path)?
        } else {
            let (codes, tag) =
                raster::read_codes_oriented(&path, self.orientation).map_err(raster_error)?;
            let max = f32::from(codes.max_code());
            let layout = match codes.channels {
                1 => ChannelLayout::Mask,
                _ => ChannelLayout::DisplayRgb {
                    space: "sRGB".into(),
                    encoded: true,
                },
            };
            let data = codes.data.iter().map(|&c| f32::from(c) / max).collect();
            let mut img = Image::new(codes.width, codes.height, layout, data);
            if tag != 1 {
                img.attrs.insert("exif_orientation".into(), tag.to_string());
            }
            img
        };
        if !self.camera.is_empty() && img.stored_channels() == 3 {
            if let ChannelLayout::CameraRgb { .. } | ChannelLayout::DisplayRgb { .. } = img.layout {
                img.layout = ChannelLayout::CameraRgb {
                    camera: self.camera.clone(),
                };
            }
        }
        if let ChannelLayout::Spectral(g) = img.layout {
            if g != ctx.grid {
                ctx.warn(format!(
                    "{}: spectral channels on {g} resampled onto the graph's grid {}",
                    path.display(),
                    ctx.grid
                ));
                img = resample_spectral_image(&img, &g, &ctx.grid);
            }
        }
        Ok(Outputs::one("out", Value::Image(img)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_10nm_spectral_exr_is_resampled_onto_the_5nm_graph_grid() {
        // Analytic: a spectrum linear in λ is reproduced exactly by linear interpolation.
        let dir = tempfile::tempdir().unwrap();
        let g10 = SpectralGrid::new(380.0, 780.0, 10.0).unwrap();
        let data: Vec<f32> = (0..2)
            .flat_map(|p| {
                g10.wavelengths()
                    .into_iter()
                    .map(move |w| (w as f32 - 380.0) / 400.0 + p as f32)
            })
            .collect();
        let img = Image::new(2, 1, ChannelLayout::Spectral(g10), data);
        exr_io::write(&dir.path().join("s.exr"), &img, exr_io::ExrCompression::Zip).unwrap();
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
        let node = LoadImage {
            path: "s.exr".into(),
            ..Default::default()
        };
        let mut out = node.evaluate(&ctx, &Inputs::new()).unwrap();
        let Some(Value::Image(back)) = out.take("out") else {
            panic!()
        };
        assert_eq!(back.layout, ChannelLayout::Spectral(SpectralGrid::DEFAULT));
        for (i, w) in SpectralGrid::DEFAULT.wavelengths().iter().enumerate() {
            let expect = (*w as f32 - 380.0) / 400.0 + 1.0;
            assert!((back.data[81 + i] - expect).abs() < 1e-6);
        }
        assert_eq!(ctx.take_warnings().len(), 1);
    }

    #[test]
    fn missing_and_garbage_files_are_errors_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("junk.png"),
            b"\x89PNG\r\n\x1a\nthis is not a png",
        )
        .unwrap();
        std::fs::write(dir.path().join("junk.exr"), b"v/1\x01garbage").unwrap();
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
        for name in ["junk.png", "junk.exr", "absent.png"] {
            let node = LoadImage {
                path: name.into(),
                ..Default::default()
            };
            let e = node.evaluate(&ctx, &Inputs::new()).unwrap_err().to_string();
            assert!(e.contains(name), "{e}");
        }
    }

    /// `jpeg` with an EXIF APP1 segment holding only `Orientation = tag`, right after SOI
    /// (EXIF 2.3 §4.5.4: big-endian TIFF header, one IFD0 entry 0x0112 SHORT).
    fn with_orientation(jpeg: &[u8], tag: u16) -> Vec<u8> {
        let mut app1 = vec![0xFF, 0xE1, 0, 34];
        app1.extend_from_slice(b"Exif\0\0MM\0\x2A\0\0\0\x08");
        app1.extend_from_slice(&[0, 1, 0x01, 0x12, 0, 3, 0, 0, 0, 1]);
        app1.extend_from_slice(&tag.to_be_bytes());
        app1.extend_from_slice(&[0, 0, 0, 0, 0, 0]);
        assert_eq!(app1.len(), 36);
        let mut out = jpeg[..2].to_vec();
        out.extend_from_slice(&app1);
        out.extend_from_slice(&jpeg[2..]);
        out
    }

    #[test]
    fn each_exif_orientation_loads_as_opencv_and_viewers_show_it() {
        // A 48×32 JPEG of six 16×16 blocks of distinct colours (JPEG keeps flat blocks close).
        // Each of the 8 tags must load as the image crate's own `apply_orientation` shows the
        // stored pixels (an independent implementation of the same EXIF table OpenCV's imread
        // applies), pixel for pixel, and the displayed top-left block must be the stored one the
        // EXIF spec names for that tag (hand-written from EXIF 2.3 §4.6.4 Table 9).
        let colours: [[u8; 3]; 6] = [
            [230, 20, 20],
            [20, 230, 20],
            [20, 20, 230],
            [230, 230, 20],
            [20, 230, 230],
            [230, 20, 230],
        ];
        let img = image::RgbImage::from_fn(48, 32, |x, y| {
            image::Rgb(colours[(y / 16 * 3 + x / 16) as usize])
        });
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 95)
            .encode_image(&img)
            .unwrap();
        let stored = image::load_from_memory(&jpeg).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
        // Stored block (column, row) shown at the top-left, per tag.
        let top_left = [
            (0, 0),
            (2, 0),
            (2, 1),
            (0, 1),
            (0, 0),
            (0, 1),
            (2, 1),
            (2, 0),
        ];
        for tag in 1u16..=8 {
            let name = format!("o{tag}.jpg");
            std::fs::write(dir.path().join(&name), with_orientation(&jpeg, tag)).unwrap();
            let node = LoadImage {
                path: name.clone().into(),
                ..Default::default()
            };
            let mut out = node.evaluate(&ctx, &Inputs::new()).unwrap();
            let Some(Value::Image(got)) = out.take("out") else {
                panic!()
            };
            let mut expect = stored.clone();
            expect.apply_orientation(image::metadata::Orientation::from_exif(tag as u8).unwrap());
            let expect = expect.to_rgb8();
            assert_eq!(
                (got.width as u32, got.height as u32),
                expect.dimensions(),
                "tag {tag}"
            );
            let codes: Vec<u8> = got.data.iter().map(|v| (v * 255.0).round() as u8).collect();
            assert_eq!(codes, expect.as_raw().as_slice(), "tag {tag}");
            let (bx, by) = top_left[usize::from(tag - 1)];
            let c = colours[by * 3 + bx];
            for (k, &ck) in c.iter().enumerate() {
                assert!(
                    codes[3 * (8 * got.width + 8) + k].abs_diff(ck) < 12,
                    "tag {tag}"
                );
            }
            let recorded = got.attrs.get("exif_orientation").cloned();
            assert_eq!(recorded, (tag != 1).then(|| tag.to_string()), "tag {tag}");
            // `Ignore` keeps the stored order.
            let raw = LoadImage {
                path: name.into(),
                orientation: raster::Orientation::Ignore,
                ..Default::default()
            };
            let mut out = raw.evaluate(&ctx, &Inputs::new()).unwrap();
            let Some(Value::Image(raw)) = out.take("out") else {
                panic!()
            };
            let codes: Vec<u8> = raw.data.iter().map(|v| (v * 255.0).round() as u8).collect();
            assert_eq!(codes, stored.to_rgb8().as_raw().as_slice(), "tag {tag}");
        }
        // load_exposures turns them the same way (one shared reader).
        let stack = crate::capture::load_exposures::LoadExposures {
            paths: vec!["o6.jpg".into(), "o8.jpg".into()],
            times: vec![1.0, 2.0],
            ..Default::default()
        };
        let mut out = stack.evaluate(&ctx, &Inputs::new()).unwrap();
        let Some(Value::Exposures(s)) = out.take("out") else {
            panic!()
        };
        assert_eq!((s.exposures[0].width, s.exposures[0].height), (32, 48));
        assert!(ctx.take_notes().iter().any(|n| n.contains("o6.jpg (6)")));
    }
}
