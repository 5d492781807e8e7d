use super::step_b::step_b;
use super::*;
use crate::io::write_image::RECONSTRUCTION_ATTR;
use specgraph_core::{ChannelLayout, Image, LinearMap};
use specgraph_core::{SampleSet, SpectralGrid};
use specgraph_spectra::colour::xyz::TristimulusWeights;
use specgraph_spectra::display::deferred::encode_u8;
use specgraph_spectra::display::deferred::DisplayEncoding;
use specgraph_spectra::display::profile::{DisplayProfile, Transfer};
use specgraph_spectra::estimation::camera::CameraSpec;
use specgraph_spectra::estimation::wiener::{solve, Noise, Prior};
use specgraph_spectra::spectral::illuminants::IlluminantSpec;
use std::path::Path;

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
    let tw = TristimulusWeights::for_illuminant(Observer::CIE1931_2, &illum, Path::new("."), how)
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
    let (deferred, _) = relight_image(&img, &RelightOptions::default(), Path::new(".")).unwrap();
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
        specgraph_formats::exr::encode(&rgb, specgraph_formats::exr::ExrCompression::Zip).unwrap();
    std::fs::write(&plain, &bytes).unwrap();
    let e = relight_file(&plain, &out, &RelightOptions::default(), dir.path()).unwrap_err();
    assert!(matches!(e, RelightError::Input { .. }), "{e}");
    assert!(e.to_string().contains("plain.exr"), "{e}");
    // Bands without the reconstruction matrix.
    let (mut img, _) = render(4, 3, false);
    img.attrs.clear();
    let bare = dir.path().join("bare.exr");
    bytes =
        specgraph_formats::exr::encode(&img, specgraph_formats::exr::ExrCompression::Zip).unwrap();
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
