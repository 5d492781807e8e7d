//! End-to-end tests of the capture side (issue 4) through the real `specgraph` binary:
//! `graphs/hdr.ron` and `graphs/estimate.ron` on their shipped data, the glob's files in the
//! cache key, and bad brackets as clear errors naming the file.
//!
//! `graphs/data/hdr.exr` (estimate.ron's input) is, byte for byte, what `graphs/hdr.ron` writes;
//! regenerate it with `SPECGRAPH_BLESS=1 cargo test --release -p specgraph-cli --test capture`.

mod common;

use std::path::{Path, PathBuf};

use common::*;
use specgraph_core::{ChannelLayout, SpectralGrid};
use specgraph_formats::exr;
use specgraph_spectra::estimation::camera::CameraSpec;
use specgraph_spectra::estimation::wiener::system_matrix;
use specgraph_spectra::spectral::illuminants::IlluminantSpec;

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

/// A scratch project: `graphs/` with the capture graphs and their data.
fn capture_project() -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    let g = d.path().join("graphs");
    copy_dir(&repo().join("graphs/data"), &g.join("data"));
    for f in ["hdr.ron", "estimate.ron"] {
        std::fs::copy(repo().join("graphs").join(f), g.join(f)).unwrap();
    }
    d
}

#[test]
fn hdr_ron_recovers_the_radiance_on_the_absolute_scale_and_writes_the_response() {
    let p = capture_project();
    let (r, st) = run_with_stats(p.path(), "graphs/hdr.ron", &[]);
    r.ok();
    for id in ["exposures", "merge", "write", "response"] {
        assert_eq!(status_of(&st, id), "computed", "{st:?}");
    }
    let g = p.path().join("graphs");
    let hdr = exr::read(&g.join("out/hdr.exr")).unwrap();
    let truth = exr::read(&g.join("data/bracket/camera_rgb.exr")).unwrap();
    assert_eq!((hdr.width, hdr.height), (truth.width, truth.height));
    // Issue 4's bounds are for errors after one fitted scale; with `white: Patch(..)` on the
    // chart's white there is no fitted scale at all, so allow 0.5 % more. Truth: the
    // synthetic_capture camera RGB the bracket was made from.
    let (med, p95) =
        specgraph_nodes::capture::maths::metrics::absolute_relative_errors(&hdr.data, &truth.data);
    assert!(med <= 0.02 && p95 <= 0.055, "median {med}, p95 {p95}");

    // The response table through write_table: 256 codes, increasing relative exposure, and
    // equal to the true curve (data/bracket/response.csv) up to the D&M scale, at mid codes.
    let text = std::fs::read_to_string(g.join("out/hdr_response.csv")).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(text.starts_with("code,R,G,B\n"), "{}", &text[..40]);
    assert_eq!(rows.len(), 256);
    let truth_rows: Vec<Vec<f64>> = std::fs::read_to_string(g.join("data/bracket/response.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    for z in (40..=230).step_by(10) {
        for c in 1..=3 {
            let d = (rows[z][c] / rows[128][c]).ln() - (truth_rows[z][c] / truth_rows[128][c]).ln();
            assert!(d.abs() < 0.06, "code {z} channel {c}: ln ratio off by {d}");
        }
    }

    // estimate.ron's input is exactly this output (the shipped file is blessed from it).
    let out = std::fs::read(g.join("out/hdr.exr")).unwrap();
    let shipped = repo().join("graphs/data/hdr.exr");
    if std::env::var_os("SPECGRAPH_BLESS").is_some() {
        std::fs::write(&shipped, &out).unwrap();
    }
    assert!(
        out == std::fs::read(&shipped).unwrap(),
        "graphs/data/hdr.exr differs from what graphs/hdr.ron writes (re-bless?)"
    );
}

#[test]
fn estimate_ron_writes_spectra_that_reimage_to_the_input_rgb() {
    let p = capture_project();
    specgraph(p.path(), &["run", "graphs/estimate.ron", "--no-cache"]).ok();
    let g = p.path().join("graphs");
    let est = exr::read(&g.join("out/estimate.exr")).unwrap();
    let grid = SpectralGrid::DEFAULT;
    assert_eq!(est.layout, ChannelLayout::Spectral(grid));
    // Analytic check: at high SNR the Wiener estimate reproduces its data, A r̂ ≈ c
    // (A W → I as σ → 0), so re-imaging the spectra through the camera gives the input RGB.
    let input = exr::read(&g.join("data/hdr.exr")).unwrap();
    let s = CameraSpec::parse("builtin:nikon_d5100")
        .unwrap()
        .sensitivity("", &grid, Path::new("."))
        .unwrap();
    let e = IlluminantSpec::parse("D65")
        .unwrap()
        .spd(&grid, Path::new("."))
        .unwrap();
    let a = system_matrix(&s, Some(&e)).unwrap();
    let l = grid.len();
    let mut worst: f64 = 0.0;
    for px in 0..est.pixels() {
        let r = &est.data[px * l..(px + 1) * l];
        for c in 0..3 {
            let re: f64 = (0..l).map(|k| a[c * l + k] * f64::from(r[k])).sum();
            let orig = f64::from(input.data[px * 3 + c]);
            worst = worst.max((re - orig).abs() / orig.max(0.05));
        }
    }
    assert!(
        worst < 0.01,
        "re-imaged spectra differ from the input by {worst}"
    );
    // The chart's white patch (x 0..3, y 31..34 of 128×64) is estimated as a ~0.9 reflector
    // (ColorChecker white 9.5 is 0.85–0.91 from 450 to 700 nm, Ohta's data).
    let mut mean = 0.0;
    for y in 31..34 {
        for x in 0..3 {
            let px = y * 128 + x;
            let i550 = ((550.0 - grid.start) / grid.step) as usize;
            mean += f64::from(est.data[px * l + i550]) / 9.0;
        }
    }
    assert!((0.8..1.0).contains(&mean), "white patch at 550 nm: {mean}");
}

#[test]
fn editing_one_globbed_exposure_recomputes_the_stack() {
    let p = capture_project();
    let (r, _) = run_with_stats(p.path(), "graphs/hdr.ron", &[]);
    r.ok();
    let (r, st) = run_with_stats(p.path(), "graphs/hdr.ron", &[]);
    r.ok();
    assert_eq!(status_of(&st, "exposures"), "cached", "{st:?}");
    // Replace one matched file with other (valid, same-size) content.
    let b = p.path().join("graphs/data/bracket");
    std::fs::copy(b.join("exposure_04.png"), b.join("exposure_03.png")).unwrap();
    let (r, st) = run_with_stats(p.path(), "graphs/hdr.ron", &[]);
    r.ok();
    assert_eq!(status_of(&st, "exposures"), "computed", "{st:?}");
    assert_eq!(status_of(&st, "merge"), "computed", "{st:?}");
}

fn png(path: &Path, w: u32, h: u32, sixteen: bool, v: u8) {
    if sixteen {
        image::ImageBuffer::<image::Rgb<u16>, _>::from_pixel(
            w,
            h,
            image::Rgb([u16::from(v) * 257; 3]),
        )
        .save(path)
        .unwrap();
    } else {
        image::RgbImage::from_pixel(w, h, image::Rgb([v; 3]))
            .save(path)
            .unwrap();
    }
}

fn bracket_graph(dir: &Path, files: &[&str], times: &[f64]) -> PathBuf {
    let g = dir.join("bracket.ron");
    let paths: Vec<String> = files.iter().map(|f| format!("{f:?}")).collect();
    let times: Vec<String> = times.iter().map(|t| format!("{t:?}")).collect();
    std::fs::write(
        &g,
        format!(
            r#"(nodes: [
    (id: "exposures", type: "load_exposures", params: (paths: [{}], times: [{}])),
    (id: "merge", type: "hdr_merge", params: (response: Gamma(2.2)), inputs: {{"exposures": "exposures"}}),
    (id: "write", type: "write_image", params: (path: "out/hdr.exr"), inputs: {{"image": "merge"}}),
])"#,
            paths.join(", "),
            times.join(", ")
        ),
    )
    .unwrap();
    g
}

#[test]
fn bad_brackets_through_the_cli_are_clear_errors_naming_the_file() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    png(&dir.join("a.png"), 8, 4, false, 40);
    png(&dir.join("b.png"), 8, 4, false, 120);
    png(&dir.join("small.png"), 6, 4, false, 120);
    png(&dir.join("deep.png"), 8, 4, true, 120);
    let full = std::fs::read(dir.join("b.png")).unwrap();
    std::fs::write(dir.join("cut.png"), &full[..full.len() / 2]).unwrap();
    let cases: &[(&[&str], &[f64], &str, &str)] = &[
        (
            &["a.png", "small.png"],
            &[0.01, 0.04],
            "small.png",
            "one size",
        ),
        (&["a.png"], &[0.01], "a.png", "at least 2"),
        (
            &["a.png", "b.png"],
            &[0.02, 0.02],
            "b.png",
            "same exposure time",
        ),
        (&["a.png", "cut.png"], &[0.01, 0.04], "cut.png", "decode"),
        (&["a.png", "deep.png"], &[0.01, 0.04], "deep.png", "16-bit"),
    ];
    for (files, times, file, why) in cases {
        let g = bracket_graph(dir, files, times);
        let r = specgraph(dir, &["run", g.to_str().unwrap(), "--no-cache"]);
        assert_ne!(r.code, 0, "{files:?} should fail");
        assert!(
            r.stderr.contains(file) && r.stderr.contains(why),
            "{files:?}: stderr does not name {file} / {why}:\n{}",
            r.stderr
        );
        assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
        assert!(!dir.join("out/hdr.exr").exists(), "no output on error");
    }
    // The same graph with a good bracket runs: the failures above are the files' fault.
    let g = bracket_graph(dir, &["a.png", "b.png"], &[0.01, 0.04]);
    specgraph(dir, &["run", g.to_str().unwrap(), "--no-cache"]).ok();
    assert!(dir.join("out/hdr.exr").exists());
}
