//! `load_image` — read an image file: OpenEXR (any layout, including Fichet et al. 2021
//! spectral EXRs and specgraph N-band EXRs), or an 8/16-bit PNG, JPEG or TIFF.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `path` | `"image.exr"` | the file, relative to the graph's folder |
//! | `camera` | `""` | label RGB data as this camera's linear RGB (`CameraRgb`); empty = keep what the file says |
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

use super::raster;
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
}

impl Default for LoadImage {
    fn default() -> Self {
        LoadImage {
            path: "image.exr".into(),
            camera: String::new(),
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
    const VERSION: u32 = 1;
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
    fn files(&self, _base_dir: &std::path::Path) -> Vec<PathBuf> {
        vec![self.path.clone()]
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
            let codes = raster::read_codes(&path)?;
            let max = f32::from(codes.max_code());
            let layout = match codes.channels {
                1 => ChannelLayout::Mask,
                _ => ChannelLayout::DisplayRgb {
                    space: "sRGB".into(),
                    encoded: true,
                },
            };
            let data = codes.data.iter().map(|&c| f32::from(c) / max).collect();
            Image::new(codes.width, codes.height, layout, data)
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
}
