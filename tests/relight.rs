//! `specgraph relight`: a rendered N-band EXR relit with no graph and no renderer gives the same
//! PNG bytes as the graph's own Step B; bad files and bad options are clear errors that leave
//! no output behind.

mod common;

use std::path::Path;

use common::specgraph;

/// The toy relighting graph's own nodes (common::toy_relight_graph): Step B under `illuminant`
/// writing `out/stepb.png`.
const STEP_B_PNG: &str = r#"        (id: "display", type: "display", inputs: {"colours": "xyz"}),
        (id: "output", type: "write_image", params: (path: "out/stepb.png"),
         inputs: {"image": "display"}),
"#;

fn project() -> tempfile::TempDir {
    let d = tempfile::tempdir().expect("temp dir");
    std::fs::write(
        d.path().join("paper.ron"),
        common::toy_relight_graph(40, 30, STEP_B_PNG),
    )
    .unwrap();
    // A small glossy sphere on a diffuse plate: the material named `red` is the ColorChecker
    // patch, projected to the 6 bands.
    std::fs::write(d.path().join("scene.ron"), SCENE).unwrap();
    d
}

const SCENE: &str = include_str!("relight_scene.ron");

fn run_graph(dir: &Path, illuminant: &str) {
    let set = format!("illuminant.spec=\"{illuminant}\"");
    specgraph(dir, &["run", "paper.ron", "--no-cache", "--set", &set]).ok();
}

#[test]
fn relighting_the_exr_gives_the_graphs_png_bytes() {
    let d = project();
    for illuminant in ["A", "daylight:3000", "F11"] {
        run_graph(d.path(), illuminant);
        let graph_png = std::fs::read(d.path().join("out/stepb.png")).unwrap();
        let r = specgraph(
            d.path(),
            &[
                "relight",
                "out/render.exr",
                "--illuminant",
                illuminant,
                "-o",
                "relit.png",
            ],
        );
        r.ok();
        let relit = std::fs::read(d.path().join("relit.png")).unwrap();
        // Round trip: the same nodes, the same matrices, the same kernel → the same bytes.
        assert_eq!(relit, graph_png, "{illuminant}");
        // And the picture is 40×30 RGB8 with more than a handful of colours.
        let img = image::load_from_memory(&relit).unwrap().into_rgb8();
        assert_eq!(img.dimensions(), (40, 30));
        let distinct: std::collections::BTreeSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        assert!(
            distinct.len() > 20,
            "{illuminant}: {} colours",
            distinct.len()
        );
    }
    // Different illuminants give different pictures (the relight is not a no-op).
    let a = specgraph(
        d.path(),
        &[
            "relight",
            "out/render.exr",
            "--illuminant",
            "A",
            "-o",
            "a.png",
        ],
    );
    a.ok();
    assert_ne!(
        std::fs::read(d.path().join("a.png")).unwrap(),
        std::fs::read(d.path().join("relit.png")).unwrap()
    );
}

#[test]
fn adapting_d65_to_the_srgb_white_changes_at_most_one_code() {
    // Issue 15: the D65 table's white is the sRGB white to 4 decimals of chromaticity, so any
    // von Kries-type CAT from it to the display white is the identity up to ~1e-4: the PNG equals
    // the unadapted one to 1 code (it used to be near black, a 1/100 scale). Under A, Bradford
    // must change the picture but keep its brightness (the CAT preserves Y of the white).
    let d = project();
    run_graph(d.path(), "D65");
    let relight = |illuminant: &str, adaptation: &str, out: &str| {
        specgraph(
            d.path(),
            &[
                "relight",
                "out/render.exr",
                "--illuminant",
                illuminant,
                "--adaptation",
                adaptation,
                "-o",
                out,
            ],
        )
        .ok();
        image::open(d.path().join(out)).unwrap().into_rgb8()
    };
    let plain = relight("D65", "None", "plain.png");
    let mean = |img: &image::RgbImage| {
        img.pixels()
            .map(|p| p.0.iter().map(|&c| c as f64).sum::<f64>())
            .sum::<f64>()
            / f64::from(3 * img.width() * img.height())
    };
    assert!(
        mean(&plain) > 20.0,
        "the test scene is not dark: {}",
        mean(&plain)
    );
    for cat in ["VonKries", "Bradford", "Cat02", "Cat16"] {
        let adapted = relight("D65", cat, &format!("{cat}.png"));
        let worst = plain
            .pixels()
            .zip(adapted.pixels())
            .flat_map(|(a, b)| (0..3).map(move |c| (a.0[c] as i32 - b.0[c] as i32).abs()))
            .max()
            .unwrap();
        assert!(worst <= 1, "{cat}: worst code difference {worst}");
    }
    let warm = relight("A", "None", "a_plain.png");
    let balanced = relight("A", "Bradford", "a_bradford.png");
    assert_ne!(warm, balanced);
    let (mw, mb) = (mean(&warm), mean(&balanced));
    assert!(
        (mb / mw - 1.0).abs() < 0.25,
        "Bradford under A: mean code {mb} vs {mw}"
    );
}

#[test]
fn bad_files_and_options_are_clear_errors_and_leave_no_output() {
    let d = project();
    run_graph(d.path(), "A");
    let exr = std::fs::read(d.path().join("out/render.exr")).unwrap();
    std::fs::write(d.path().join("truncated.exr"), &exr[..exr.len() / 2]).unwrap();
    let plain = specgraph_core::Image::new(
        2,
        2,
        specgraph_core::ChannelLayout::CameraRgb { camera: "x".into() },
        vec![0.25; 12],
    );
    let bytes = specgraph_formats::exr::encode(&plain, specgraph_formats::exr::ExrCompression::Zip)
        .unwrap();
    std::fs::write(d.path().join("plain.exr"), bytes).unwrap();
    // An existing output must survive every failed relight untouched.
    std::fs::write(d.path().join("keep.png"), b"previous").unwrap();

    let cases: &[(&[&str], &str)] = &[
        (
            &[
                "relight",
                "truncated.exr",
                "--illuminant",
                "A",
                "-o",
                "new.png",
            ],
            "truncated.exr",
        ),
        (
            &["relight", "plain.exr", "--illuminant", "A", "-o", "new.png"],
            "no specgraph",
        ),
        (
            &[
                "relight",
                "missing.exr",
                "--illuminant",
                "A",
                "-o",
                "new.png",
            ],
            "missing.exr",
        ),
        (
            &[
                "relight",
                "out/render.exr",
                "--illuminant",
                "D66",
                "-o",
                "new.png",
            ],
            "did you mean",
        ),
        (
            &[
                "relight",
                "out/render.exr",
                "--illuminant",
                "daylight:1000",
                "-o",
                "new.png",
            ],
            "outside",
        ),
        (
            &[
                "relight",
                "out/render.exr",
                "--illuminant",
                "A",
                "--display",
                "srgbb",
                "-o",
                "new.png",
            ],
            "unknown display profile",
        ),
        (
            &[
                "relight",
                "out/render.exr",
                "--illuminant",
                "A",
                "--gamut",
                "Squash",
                "-o",
                "new.png",
            ],
            "gamut",
        ),
        (
            &[
                "relight",
                "truncated.exr",
                "--illuminant",
                "A",
                "-o",
                "keep.png",
            ],
            "truncated.exr",
        ),
        (
            &[
                "relight",
                "out/render.exr",
                "--illuminant",
                "D66",
                "-o",
                "keep.png",
            ],
            "D66",
        ),
    ];
    for (args, needle) in cases {
        let r = specgraph(d.path(), args);
        assert_ne!(r.code, 0, "{args:?} succeeded");
        assert!(
            r.stderr.contains(needle),
            "{args:?}: stderr lacks `{needle}`:\n{}",
            r.stderr
        );
        assert!(!r.stderr.contains("panicked"), "{args:?}: {}", r.stderr);
        assert!(
            !d.path().join("new.png").exists(),
            "{args:?} left an output"
        );
    }
    assert_eq!(
        std::fs::read(d.path().join("keep.png")).unwrap(),
        b"previous"
    );
    // No temporary files left in the folder either.
    let leftovers: Vec<_> = std::fs::read_dir(d.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(".specgraph-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}
