//! The README's "Your own photos" recipe (`graphs/own_photos.ron`) on JPEG brackets this test
//! makes from a known scene through the display-referred sRGB model: `synthetic_capture`
//! photographs its environment (a D65 sky, walls of ColorChecker patches) with
//! `camera: "builtin:srgb"` — what a camera's white-balanced JPEG engine delivers — the PNGs are
//! re-encoded as JPEG (quality 95, as a camera would), and the recipe runs unchanged except for
//! the exposure times (the test's JPEGs carry no EXIF) and a small render.
//!
//! Expectations, each from the scene's construction: the chart's `white 9.5` patch is a
//! spectrally flat reflector under D65, so the estimated environment's XYZ there is neutral
//! relative to the D65 white (|a*|, |b*| < 2, the issue's figure); the same brackets through a
//! raw sensor model (the Canon 5D Mark II) are warned about and read off-neutral; the render's
//! EXR names `nband_trace` as its source with the chain of node types before it; the render
//! relights.

mod common;

use std::path::Path;

use common::{repo, specgraph};
use specgraph_core::ChannelLayout;
use specgraph_formats::exr;
use specgraph_spectra::colour::lab::xyz_to_lab;

const CAPTURE: &str = r#"(
    grid: (start: 380, end: 780, step: 5),
    nodes: [
        (id: "capture", type: "synthetic_capture",
         params: (camera: "builtin:srgb", width: 128, height: 64, folder: "shots",
                  spectral_truth: false)),
    ],
)"#;

/// synthetic_capture's default exposure times, shortest first (= file name order).
const TIMES: &str = "[0.001953125, 0.0078125, 0.03125, 0.125, 0.5, 2.0, 8.0]";

/// Photograph the scene and re-encode the brackets as JPEGs in `photos/`.
fn photos(dir: &Path) {
    std::fs::write(dir.join("capture.ron"), CAPTURE).unwrap();
    specgraph(dir, &["run", "capture.ron", "--no-cache"]).ok();
    std::fs::create_dir_all(dir.join("photos")).unwrap();
    for k in 1..=7 {
        let png = image::open(dir.join(format!("shots/exposure_{k:02}.png")))
            .unwrap()
            .into_rgb8();
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 95)
            .encode_image(&png)
            .unwrap();
        std::fs::write(dir.join(format!("photos/exposure_{k:02}.jpg")), jpeg).unwrap();
    }
}

/// a*, b* of the estimated environment at the chart's `white 9.5` patch (wall 1, pixels
/// x 0..3, y 31..34 of the 128×64 scene, as graphs/hdr.ron), its XYZ scaled to Y = 90 % of the
/// white's (the patch's reflectance; the merge's scale is relative) so a* and b* weigh a cast
/// as they would on that patch.
fn white_patch_ab(dir: &Path) -> [f64; 2] {
    let img = exr::read(&dir.join("out/own_photos_environment_xyz.exr")).unwrap();
    let ChannelLayout::Xyz { white, .. } = img.layout.clone() else {
        panic!("the environment EXR is not XYZ: {:?}", img.layout)
    };
    let mut sum = [0.0f64; 3];
    for y in 31..34 {
        for x in 0..3 {
            let p = (y * img.width + x) * 3;
            for (s, v) in sum.iter_mut().zip(&img.data[p..p + 3]) {
                *s += f64::from(*v);
            }
        }
    }
    assert!(sum[1] > 0.0, "the white patch is black: {sum:?}");
    let k = 0.9 * white[1] / sum[1];
    let lab = xyz_to_lab(sum.map(|v| v * k), white);
    [lab[1], lab[2]]
}

fn run_recipe(dir: &Path, extra: &[&str]) -> common::Run {
    let times = format!("exposures.times={TIMES}");
    let mut args = vec![
        "run",
        "own_photos.ron",
        "--no-cache",
        "--set",
        times.as_str(),
        "--set",
        "trace.width=40",
        "--set",
        "trace.height=30",
        "--set",
        "trace.spp=4",
    ];
    args.extend_from_slice(extra);
    specgraph(dir, &args)
}

#[test]
fn own_jpeg_photos_give_a_neutral_environment_and_a_relightable_render() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    photos(dir);
    std::fs::copy(
        repo().join("graphs/own_photos.ron"),
        dir.join("own_photos.ron"),
    )
    .unwrap();
    let r = run_recipe(dir, &[]);
    r.ok();
    assert!(
        !r.stderr.contains("display-referred"),
        "no capture-model warning for the sRGB model: {}",
        r.stderr
    );
    let [a, b] = white_patch_ab(dir);
    eprintln!("own photos, builtin:srgb: white patch a* = {a:.3}, b* = {b:.3}");
    assert!(a.abs() < 2.0 && b.abs() < 2.0, "a* {a}, b* {b}");

    // Provenance (issue 15): the render names its producer and the image chain before it.
    let bands = exr::read(&dir.join("out/own_photos_bands.exr")).unwrap();
    assert_eq!(
        bands.attrs.get("source").map(String::as_str),
        Some("nband_trace")
    );
    assert_eq!(
        bands.attrs.get("source_chain").map(String::as_str),
        Some("hdr_merge > wiener_estimate > band_project > nband_trace")
    );

    // The tone-mapped preview of the merge is a viewable picture (auto exposure: mid codes).
    let preview = image::open(dir.join("out/own_photos_hdr.png"))
        .unwrap()
        .into_rgb8();
    assert_eq!(preview.dimensions(), (128, 64));
    let mean = preview
        .pixels()
        .map(|p| p.0.iter().map(|&v| f64::from(v)).sum::<f64>())
        .sum::<f64>()
        / (3.0 * 128.0 * 64.0);
    assert!((40.0..215.0).contains(&mean), "preview mean code {mean}");

    // … and the render relights with no graph.
    specgraph(
        dir,
        &[
            "relight",
            "out/own_photos_bands.exr",
            "--illuminant",
            "A",
            "-o",
            "relit.png",
        ],
    )
    .ok();
    let relit = image::open(dir.join("relit.png")).unwrap().into_rgb8();
    assert_eq!(relit.dimensions(), (40, 30));

    // The same JPEGs through a raw sensor model: warned about, and the white is off-neutral.
    let raw = run_recipe(
        dir,
        &[
            "--set",
            "camera.camera=\"builtin:canon_5d_mark_ii\"",
            "--set",
            "exposures.camera=\"camera\"",
        ],
    );
    raw.ok();
    assert!(
        raw.stderr.contains("display-referred") && raw.stderr.contains("builtin:srgb"),
        "{}",
        raw.stderr
    );
    let [ra, rb] = white_patch_ab(dir);
    eprintln!("own photos, builtin:canon_5d_mark_ii: white patch a* = {ra:.3}, b* = {rb:.3}");
    assert!(
        ra.hypot(rb) > a.hypot(b),
        "the raw model should be further from neutral: {ra} {rb} vs {a} {b}"
    );
}
