//! Relighting a rendered N-band image file with no graph and no renderer — the seed paper's
//! "changing rendering illumination can be done without CG rendering software" — behind
//! `specgraph relight FILE.exr --illuminant SPEC [--display srgb] -o out.png`.
//!
//! **What a relightable file is.** An OpenEXR written by `write_image` whose header holds
//! - `specgraph.layout`: the channel layout; for N bands a `Bands(BandSet)` with the virtual
//!   camera (spec, band names, centres, the grid and the N×L sensitivity S_v);
//! - `specgraph.reconstruction`: the Wiener matrix W_v of that camera as a JSON `LinearMap`
//!   (bands → `Spectral(grid)`; an affine estimate is homogeneous, input
//!   `Named([bands…, "1"])`, the last input the constant 1 — `estimation::wiener`). The grid of
//!   the relit spectra is the map's output grid.
//!
//! A spectral EXR (Fichet et al. 2021 channels, e.g. a full-spectral N = L render, or a file
//! from another tool) needs no matrix: it is relit directly (`T.` reflective channels are
//! multiplied by E(λ); `S0.` emissive ones are already radiance).
//!
//! **Same bytes as the graph.** The relight runs the very nodes of the graph's Step B in the
//! same order — `wiener_estimate` → `illuminant_multiply` → `to_xyz` → `display` → the PNG
//! writer's fused kernel — so the matrices are composed in the same order and a PNG relit from
//! the EXR is byte-identical to the one the graph writes under the same illuminant (tested in
//! `tests/relight.rs`).

use std::path::{Path, PathBuf};

use specgraph_core::{
    ChannelLayout, EvalContext, FileRecord, Image, Inputs, LinearMap, Node, NodeError, Value,
};

use super::to_display::{Display, Encoding};
use crate::colour::illuminant_multiply::IlluminantMultiply;
use crate::colour::to_xyz::ToXyz;
use crate::estimation::wiener_estimate::WienerEstimate;
use crate::io::write_image::RECONSTRUCTION_ATTR;
use crate::spectral::illuminant::Illuminant;
use specgraph_formats::exr::SpectralKind;
use specgraph_formats::png::png_bytes;
use specgraph_spectra::colour::adaptation::Cat;
use specgraph_spectra::colour::observer::Observer;
use specgraph_spectra::colour::xyz::Integration;
use specgraph_spectra::display::deferred::DisplayEncoding;
use specgraph_spectra::display::encode::Gamut;

/// How to relight: the parameters of the Step B nodes (defaults = the nodes' defaults, so a
/// relight equals a graph using default `to_xyz` and `display` params).
#[derive(Clone, Debug)]
pub struct RelightOptions {
    /// An illuminant spec (`spectral::illuminants` grammar: `D65`, `A`, `daylight:3000`, …).
    pub illuminant: String,
    /// A display profile spec (`srgb`, `display_p3`, …, `primaries:<csv>`).
    pub display: String,
    /// Transfer override ("" = the profile's).
    pub transfer: String,
    pub observer: Observer,
    pub integration: Integration,
    pub gamut: Gamut,
    pub adaptation: Cat,
    /// The Y that maps to display white (`display`'s `y_white`; 100 = the perfect diffuser).
    pub y_white: f64,
    /// PNG bits: 0 (= 8 for the default U8 encoding), 8 or 16.
    pub bits: u32,
}

impl Default for RelightOptions {
    fn default() -> Self {
        let d = Display::default();
        RelightOptions {
            illuminant: "D65".into(),
            display: d.profile,
            transfer: d.transfer,
            observer: Observer::default(),
            integration: Integration::default(),
            gamut: d.gamut,
            adaptation: d.adaptation,
            y_white: d.y_white,
            bits: 0,
        }
    }
}

/// Why a relight failed. File errors name the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RelightError {
    #[error("{}: {message}", file.display())]
    Input { file: PathBuf, message: String },
    #[error("{0}")]
    Illuminant(String),
    #[error("{0}")]
    Display(String),
    #[error("{}: {message}", file.display())]
    Output { file: PathBuf, message: String },
    #[error("{0}")]
    Step(String),
}

/// What a relight did.
#[derive(Clone, Debug, PartialEq)]
pub struct RelightReport {
    pub width: usize,
    pub height: usize,
    /// Stored channels of the input (N bands, or L spectral samples).
    pub channels: usize,
    pub out_of_gamut: usize,
    pub warnings: Vec<String>,
    pub file: Option<FileRecord>,
}

/// The reconstruction the image needs: `Some(W_v)` for N bands, `None` for spectral input.
fn reconstruction(image: &Image) -> Result<Option<LinearMap>, String> {
    match image.logical_layout() {
        ChannelLayout::Spectral(_) => Ok(None),
        ChannelLayout::Bands(_) => {
            let json = image.attrs.get(RECONSTRUCTION_ATTR).ok_or_else(|| {
                "an N-band image without `specgraph.reconstruction` (the Wiener matrix of its \
                 virtual camera): write it with `write_image`'s `reconstruction` input"
                    .to_string()
            })?;
            let map: LinearMap = serde_json::from_str(json)
                .map_err(|e| format!("`specgraph.reconstruction` is not a LinearMap: {e}"))?;
            if !matches!(map.output, ChannelLayout::Spectral(_))
                || map.data.len() != map.rows() * map.cols()
            {
                return Err(
                    "`specgraph.reconstruction` does not map the bands to spectra".to_string(),
                );
            }
            Ok(Some(map))
        }
        other => Err(format!(
            "no specgraph relighting metadata: the file holds {} — expected N virtual bands \
             (`specgraph.layout` + `specgraph.reconstruction`) or spectral channels",
            other.describe()
        )),
    }
}

fn take(out: specgraph_core::Outputs, port: &str) -> Result<Value, RelightError> {
    let mut out = out;
    out.take(port)
        .ok_or_else(|| RelightError::Step(format!("no `{port}` output")))
}

/// Step B on an image in memory: the deferred display image (one pending 3×N map + the display
/// encoding) and the warnings the nodes raised. `base_dir` resolves `csv:`/`primaries:`/`lut:`
/// paths in the options.
pub fn relight_image(
    image: &Image,
    opts: &RelightOptions,
    base_dir: &Path,
) -> Result<(Image, Vec<String>), RelightError> {
    let (_, out, warnings) = step_b(image, opts, base_dir, false)?;
    Ok((out, warnings))
}

/// [`relight_image`]'s chain; with `keep_xyz` also the (deferred) XYZ image `to_xyz` gave.
fn step_b(
    image: &Image,
    opts: &RelightOptions,
    base_dir: &Path,
    keep_xyz: bool,
) -> Result<(Option<Image>, Image, Vec<String>), RelightError> {
    let recon = reconstruction(image).map_err(RelightError::Step)?;
    let grid = match (&recon, image.logical_layout()) {
        (Some(m), _) => match &m.output {
            ChannelLayout::Spectral(g) => *g,
            _ => return Err(RelightError::Step("reconstruction is not spectral".into())),
        },
        (None, ChannelLayout::Spectral(g)) => *g,
        _ => return Err(RelightError::Step("not a relightable image".into())),
    };
    let ctx = EvalContext::standalone(grid, base_dir);
    let step = |e: NodeError| RelightError::Step(e.to_string());

    let illum_node = Illuminant {
        spec: opts.illuminant.clone(),
        ..Default::default()
    };
    illum_node.check().map_err(RelightError::Illuminant)?;
    let illum = take(
        illum_node
            .evaluate(&ctx, &Inputs::new())
            .map_err(|e| RelightError::Illuminant(e.to_string()))?,
        "out",
    )?;
    let display = Display {
        profile: opts.display.clone(),
        transfer: opts.transfer.clone(),
        adaptation: opts.adaptation,
        gamut: opts.gamut,
        y_white: opts.y_white,
        encoding: Encoding::U8,
        observer: opts.observer,
    };
    display.check().map_err(RelightError::Display)?;

    let mut value = Value::Image(image.clone());
    if let Some(w) = recon {
        value = take(
            WienerEstimate {}
                .evaluate(
                    &ctx,
                    &Inputs::new()
                        .with("image", value)
                        .with("matrix", Value::LinearMap(w)),
                )
                .map_err(step)?,
            "out",
        )?;
    }
    if SpectralKind::of(&image.attrs) != SpectralKind::Emissive {
        value = take(
            IlluminantMultiply {}
                .evaluate(
                    &ctx,
                    &Inputs::new()
                        .with("image", value)
                        .with("illuminant", illum.clone()),
                )
                .map_err(step)?,
            "out",
        )?;
    }
    let xyz = take(
        ToXyz {
            observer: opts.observer,
            integration: opts.integration,
        }
        .evaluate(
            &ctx,
            &Inputs::new()
                .with("spectra", value)
                .with("illuminant", illum),
        )
        .map_err(step)?,
        "out",
    )?;
    let kept = match (&xyz, keep_xyz) {
        (Value::Image(i), true) => Some(i.clone()),
        _ => None,
    };
    let out = take(
        display
            .evaluate(&ctx, &Inputs::new().with("colours", xyz))
            .map_err(|e| RelightError::Display(e.to_string()))?,
        "out",
    )?;
    let Value::Image(out) = out else {
        return Err(RelightError::Step("display gave no image".into()));
    };
    Ok((kept, out, ctx.take_warnings()))
}

/// The whole per-pixel work of a relight as data, for a per-pixel evaluator that is not the
/// CPU kernel (`specgraph view`'s WebGL shader): the composed 3×C maps and the encoding.
///
/// The maps are the very pending maps [`relight_image`] composes (display ∘ CMF ∘ diag(E) ∘ W_v,
/// with the same adaptation, `y_white` and observer), taken from a ONE-pixel image with the
/// input's layout and metadata: a pending map never depends on the pixel values, so this costs
/// the matrix products only, whatever the image size.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RelightPlan {
    /// The illuminant spec this plan relights under.
    pub illuminant: String,
    /// Stored channels of the input (N bands, or L spectral samples).
    pub channels: usize,
    /// Columns of the maps: `channels`, + 1 for an affine (mean-centred) W_v whose last column
    /// multiplies the constant 1.
    pub cols: usize,
    /// Row-major 3 × `cols`, f32 as the kernel uses it: stored values → linear display RGB
    /// (before gamut handling; 1 = display white).
    pub rgb: Vec<f32>,
    /// Row-major 3 × `cols`: stored values → CIE XYZ (Y = 100 for the perfect diffuser).
    pub xyz: Vec<f64>,
    /// XYZ of the illuminant's white (Y = 100): CIELAB's reference white.
    pub white: [f64; 3],
    /// Gamut mode, luminance row, transfer (as the PNG writer gets them).
    pub encoding: DisplayEncoding,
    /// Per channel, the 8-bit decision thresholds t_1 … t_255 of the transfer curve: the code
    /// of a clamped linear value v is #{k : v ≥ t_k} (`encode::CodeTable`), so an evaluator
    /// that counts them gives the kernel's codes exactly.
    pub thresholds: [Vec<f32>; 3],
    pub warnings: Vec<String>,
}

/// The [`RelightPlan`] of `image` (any size; only its layout and attrs are read) under `opts`.
pub fn relight_plan(
    image: &Image,
    opts: &RelightOptions,
    base_dir: &Path,
) -> Result<RelightPlan, RelightError> {
    let channels = image.stored_channels();
    let mut one = Image::new(1, 1, image.layout.clone(), vec![0.0; channels]);
    one.attrs = image.attrs.clone();
    let (xyz, out, warnings) = step_b(&one, opts, base_dir, true)?;
    let xyz = xyz.ok_or_else(|| RelightError::Step("to_xyz gave no image".into()))?;
    let enc = DisplayEncoding::of(&out)
        .map_err(|e| RelightError::Step(e.to_string()))?
        .ok_or_else(|| RelightError::Step("display did not defer its encoding".into()))?;
    let map = |i: &Image| -> Result<Vec<f64>, RelightError> {
        let cols = i.stored_channels();
        match &i.pending {
            Some(p) if p.rows() == 3 && p.cols() == cols => Ok(p.data.clone()),
            None if cols == 3 => Ok((0..9).map(|k| f64::from(k / 3 == k % 3)).collect()),
            _ => Err(RelightError::Step(
                "the chain did not compose into one 3-row map".into(),
            )),
        }
    };
    let white = match xyz.logical_layout() {
        ChannelLayout::Xyz { white, .. } => *white,
        _ => return Err(RelightError::Step("to_xyz did not give XYZ".into())),
    };
    let encoder = enc.encoder();
    Ok(RelightPlan {
        illuminant: opts.illuminant.clone(),
        channels,
        cols: out.stored_channels(),
        rgb: map(&out)?.iter().map(|&v| v as f32).collect(),
        xyz: map(&xyz)?,
        white,
        thresholds: [0, 1, 2].map(|c| encoder.table(c).thresholds().to_vec()),
        encoding: enc,
        warnings,
    })
}

/// Relight `input` (an EXR) and write the PNG `output` atomically: on any error nothing is
/// written (an existing `output` is left as it was).
pub fn relight_file(
    input: &Path,
    output: &Path,
    opts: &RelightOptions,
    base_dir: &Path,
) -> Result<RelightReport, RelightError> {
    let out_err = |m: String| RelightError::Output {
        file: output.to_path_buf(),
        message: m,
    };
    match output.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("png") => {}
        _ => return Err(out_err("the output must be a `.png` file".into())),
    }
    if !matches!(opts.bits, 0 | 8 | 16) {
        return Err(out_err(format!(
            "PNG bits must be 8 or 16, not {}",
            opts.bits
        )));
    }
    let in_err = |m: String| RelightError::Input {
        file: input.to_path_buf(),
        message: m,
    };
    // `exr::read`'s message already names what is wrong; the file is `input`.
    let image = specgraph_formats::exr::read(input).map_err(|e| in_err(e.message))?;
    reconstruction(&image).map_err(in_err)?;
    let (deferred, warnings) = relight_image(&image, opts, base_dir)?;
    let enc = DisplayEncoding::of(&deferred)
        .map_err(|e| RelightError::Step(e.to_string()))?
        .ok_or_else(|| RelightError::Step("display did not defer its encoding".into()))?;
    let (bytes, oog) = png_bytes(&deferred, &enc, opts.bits).map_err(|e| out_err(e.to_string()))?;
    let record = crate::io::write_atomic(output, &bytes).map_err(|e| out_err(e.to_string()))?;
    Ok(RelightReport {
        width: image.width,
        height: image.height,
        channels: image.stored_channels(),
        out_of_gamut: oog,
        warnings,
        file: Some(record),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::{SampleSet, SpectralGrid};
    use specgraph_spectra::colour::xyz::TristimulusWeights;
    use specgraph_spectra::display::deferred::encode_u8;
    use specgraph_spectra::display::profile::{DisplayProfile, Transfer};
    use specgraph_spectra::estimation::camera::CameraSpec;
    use specgraph_spectra::estimation::wiener::{solve, Noise, Prior};
    use specgraph_spectra::spectral::illuminants::IlluminantSpec;

    /// A small N-band render: pixels = S_v · r for smooth positive spectra (some above 1, as
    /// highlights are), carrying the Wiener matrix of S_v.
    fn render(w: usize, h: usize, centred: bool) -> (Image, LinearMap) {
        let g = SpectralGrid::DEFAULT;
        let spec = "gaussian:6:420-680:60";
        let s = CameraSpec::parse(spec)
            .unwrap()
            .sensitivity(spec, &g, Path::new("."))
            .unwrap();
        let wl = g.wavelengths();
        let spectrum = |p: usize| -> Vec<f64> {
            let (a, b) = ((p % 7) as f64, (p % 11) as f64);
            wl.iter()
                .map(|l| {
                    (0.2 + 0.1 * a + 0.25 * ((l - 380.0) / (40.0 + 8.0 * b)).sin())
                        * if p.is_multiple_of(13) { 2.0 } else { 1.0 }
                })
                .collect()
        };
        let training: Vec<f64> = (0..40).flat_map(spectrum).collect();
        let names = (0..40).map(|i| format!("t{i}")).collect();
        let training = SampleSet::new(ChannelLayout::Spectral(g), names, training);
        let wm = solve(
            &s,
            None,
            &Prior::Training { centred },
            Some(&training),
            Noise::Snr(60.0),
        )
        .unwrap()
        .to_linear_map();
        let n = s.channels();
        let mut data = Vec::with_capacity(w * h * n);
        for p in 0..w * h {
            let r = spectrum(p * 3 + 1);
            for c in 0..n {
                data.push(s.row(c).iter().zip(&r).map(|(a, b)| a * b).sum::<f64>() as f32);
            }
        }
        let mut img = Image::new(w, h, s.output.clone(), data);
        img.attrs.insert(
            RECONSTRUCTION_ATTR.into(),
            serde_json::to_string(&wm).unwrap(),
        );
        (img, wm)
    }

    /// The step-by-step chain with every stage materialised, in f64: W_v b → 81-band
    /// reflectance, × E(λ), CMF sum, XYZ → linear sRGB, clip, the closed-form sRGB curve,
    /// round(255 ·). Independent of the composition, the deferred image and the code table.
    fn stepwise(img: &Image, wm: &LinearMap, spec: &str, how: Integration) -> Vec<u8> {
        let g = SpectralGrid::DEFAULT;
        let e = IlluminantSpec::parse(spec)
            .unwrap()
            .spd(&g, Path::new("."))
            .unwrap();
        let illum = specgraph_core::Illuminant {
            name: spec.into(),
            grid: g,
            values: e.clone(),
        };
        // CIE 015 weights for a *reflectance* (k E x̄): ×E then k x̄ on the radiance is the
        // same sum regrouped (exact on the Grid route).
        let tw =
            TristimulusWeights::for_illuminant(Observer::CIE1931_2, &illum, Path::new("."), how)
                .unwrap();
        let m = DisplayProfile::builtin("srgb").unwrap().xyz_to_rgb;
        let n = img.stored_channels();
        let hom = wm.cols() == n + 1;
        let mut out = Vec::new();
        for px in img.data.chunks_exact(n) {
            let mut b: Vec<f64> = px.iter().map(|&v| v as f64).collect();
            if hom {
                b.push(1.0);
            }
            let mut r = vec![0.0; 81];
            wm.apply(&b, &mut r);
            let xyz = tw.xyz(&r);
            for row in m {
                let lin: f64 = row.iter().zip(&xyz).map(|(a, x)| a * x).sum::<f64>() / 100.0;
                let code = (Transfer::Srgb.encode(0, lin.clamp(0.0, 1.0)) * 255.0).round();
                out.push(code as u8);
            }
        }
        out
    }

    #[test]
    fn the_composed_map_equals_the_materialised_chain_within_one_code() {
        for centred in [false, true] {
            let (img, wm) = render(24, 16, centred);
            for (spec, how) in [
                ("A", Integration::Grid),
                ("D65", Integration::Grid),
                ("F11", Integration::Grid),
                ("A", Integration::Fine),
            ] {
                let opts = RelightOptions {
                    illuminant: spec.into(),
                    integration: how,
                    ..Default::default()
                };
                let (deferred, _) = relight_image(&img, &opts, Path::new(".")).unwrap();
                // ONE pending map, 3 × N (or 3 × (N+1) affine), on the stored band pixels.
                let p = deferred.pending.as_ref().unwrap();
                assert_eq!((p.rows(), p.cols()), (3, 6 + usize::from(centred)));
                assert_eq!(deferred.stored_channels(), 6 + usize::from(centred));
                let enc = DisplayEncoding::of(&deferred).unwrap().unwrap();
                let (fused, _) = encode_u8(&deferred, &enc).unwrap();
                let want = stepwise(&img, &wm, spec, how);
                let worst = fused
                    .iter()
                    .zip(&want)
                    .map(|(a, b)| (*a as i32 - *b as i32).abs())
                    .max()
                    .unwrap();
                assert!(
                    worst <= 1,
                    "{spec} {how:?} centred={centred}: {worst} codes"
                );
                // Not a degenerate picture: the codes spread over the range.
                let distinct: std::collections::BTreeSet<u8> = fused.iter().copied().collect();
                assert!(distinct.len() > 50, "{}", distinct.len());
            }
        }
    }

    #[test]
    fn the_plan_evaluated_pixel_by_pixel_gives_the_kernels_codes_and_xyz() {
        // What the viewer's shader does, written plainly: M · b (+ the constant column), clip,
        // count the thresholds at or below. It must give the fused kernel's bytes exactly, and
        // the XYZ map the materialised `to_xyz` image's values.
        for centred in [false, true] {
            let (img, _) = render(24, 16, centred);
            for spec in ["D65", "A", "F11", "daylight:3000"] {
                let opts = RelightOptions {
                    illuminant: spec.into(),
                    ..Default::default()
                };
                let plan = relight_plan(&img, &opts, Path::new(".")).unwrap();
                assert_eq!(plan.channels, 6);
                assert_eq!(plan.cols, 6 + usize::from(centred));
                let (deferred, _) = relight_image(&img, &opts, Path::new(".")).unwrap();
                let enc = DisplayEncoding::of(&deferred).unwrap().unwrap();
                let (fused, _) = encode_u8(&deferred, &enc).unwrap();
                let (xyz_img, _, _) = step_b(&img, &opts, Path::new("."), true).unwrap();
                let xyz_img = xyz_img.unwrap().materialize();
                let mut codes = Vec::new();
                for (p, px) in img.data.chunks_exact(6).enumerate() {
                    let mut b = px.to_vec();
                    if centred {
                        b.push(1.0);
                    }
                    for r in 0..3 {
                        let row = &plan.rgb[r * plan.cols..(r + 1) * plan.cols];
                        let v = row.iter().zip(&b).fold(0.0f32, |acc, (m, x)| acc + m * x);
                        let v = if v >= 0.0 { v.min(1.0) } else { 0.0 };
                        codes.push(plan.thresholds[r].iter().filter(|&&t| v >= t).count() as u8);
                        let xr = &plan.xyz[r * plan.cols..(r + 1) * plan.cols];
                        let x: f64 = xr.iter().zip(&b).map(|(m, x)| m * f64::from(*x)).sum();
                        let want = f64::from(xyz_img.data[p * 3 + r]);
                        assert!((x - want).abs() <= 1e-4 * want.abs().max(1.0), "{x} {want}");
                    }
                }
                assert_eq!(codes, fused, "{spec} centred={centred}");
                assert!(
                    plan.white[1] > 99.9 && plan.white[1] < 100.1,
                    "{:?}",
                    plan.white
                );
            }
        }
    }

    #[test]
    fn relighting_is_identical_for_one_and_two_threads() {
        let (img, _) = render(64, 40, true);
        let (deferred, _) =
            relight_image(&img, &RelightOptions::default(), Path::new(".")).unwrap();
        let enc = DisplayEncoding::of(&deferred).unwrap().unwrap();
        let run = |t: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
                .install(|| encode_u8(&deferred, &enc).unwrap())
        };
        assert_eq!(run(1), run(2));
    }

    #[test]
    fn files_without_metadata_and_bad_options_are_errors_that_write_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out.png");
        // An EXR with plain RGB and no specgraph metadata.
        let rgb = Image::new(
            2,
            2,
            ChannelLayout::CameraRgb { camera: "x".into() },
            vec![0.5; 12],
        );
        let plain = dir.path().join("plain.exr");
        let mut bytes =
            specgraph_formats::exr::encode(&rgb, specgraph_formats::exr::ExrCompression::Zip)
                .unwrap();
        std::fs::write(&plain, &bytes).unwrap();
        let e = relight_file(&plain, &out, &RelightOptions::default(), dir.path()).unwrap_err();
        assert!(matches!(e, RelightError::Input { .. }), "{e}");
        assert!(e.to_string().contains("plain.exr"), "{e}");
        // Bands without the reconstruction matrix.
        let (mut img, _) = render(4, 3, false);
        img.attrs.clear();
        let bare = dir.path().join("bare.exr");
        bytes = specgraph_formats::exr::encode(&img, specgraph_formats::exr::ExrCompression::Zip)
            .unwrap();
        std::fs::write(&bare, &bytes).unwrap();
        let e = relight_file(&bare, &out, &RelightOptions::default(), dir.path()).unwrap_err();
        assert!(e.to_string().contains("reconstruction"), "{e}");
        // A good file with an unknown illuminant or display.
        let (img, _) = render(4, 3, false);
        let good = dir.path().join("good.exr");
        crate::io::exr::write(&good, &img, crate::io::exr::ExrCompression::Zip).unwrap();
        let bad_illum = RelightOptions {
            illuminant: "D66".into(),
            ..Default::default()
        };
        let e = relight_file(&good, &out, &bad_illum, dir.path()).unwrap_err();
        assert!(e.to_string().contains("did you mean"), "{e}");
        let bad_display = RelightOptions {
            display: "srgbb".into(),
            ..Default::default()
        };
        let e = relight_file(&good, &out, &bad_display, dir.path()).unwrap_err();
        assert!(matches!(e, RelightError::Display(_)), "{e}");
        assert!(!out.exists(), "no output on error");
        let r = relight_file(&good, &out, &RelightOptions::default(), dir.path()).unwrap();
        assert_eq!((r.width, r.height, r.channels), (4, 3, 6));
        assert!(out.exists());
    }
}
