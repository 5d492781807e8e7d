//! The shipped `graphs/paper.ron` end to end (issue 6), at a toy size: a change of illuminant
//! re-runs Step B only, every Step A node coming from the disk cache of the first run; the
//! relightable EXR relit by `specgraph relight` with no graph gives the graph's own PNG bytes;
//! `--sweep` writes one picture per illuminant and a contact sheet, and writes the
//! illuminant-independent EXR once.

mod common;

use std::path::Path;

use common::{repo, specgraph, status_of, statuses};

/// The shipped graph at toy size (with common::PAPER_SMALL_CAPTURE).
const TOY: &[&str] = &[
    "--set",
    "trace.width=48",
    "--set",
    "trace.height=27",
    "--set",
    "trace.spp=4",
    // The display's white level as `specgraph relight --y-white` is given it below.
    "--set",
    "display.y_white=120",
];

fn project() -> tempfile::TempDir {
    let d = tempfile::tempdir().expect("temp dir");
    std::fs::create_dir_all(d.path().join("graphs")).unwrap();
    std::fs::copy(
        repo().join("graphs/paper.ron"),
        d.path().join("graphs/paper.ron"),
    )
    .unwrap();
    d
}

fn run(dir: &Path, extra: &[&str]) -> common::Run {
    let mut args = vec!["run", "graphs/paper.ron"];
    args.extend_from_slice(TOY);
    args.extend_from_slice(common::PAPER_SMALL_CAPTURE);
    args.extend_from_slice(extra);
    specgraph(dir, &args)
}

/// Step A: everything the render depends on (none of it depends on `illuminant`).
const STEP_A: &[&str] = &[
    "capture",
    "merge",
    "camera",
    "capture_light",
    "training",
    "capture_wiener",
    "background",
    "virtual",
    "virtual_wiener",
    "env",
    "chart",
    "paint",
    "trace",
    "bands",
];
/// Step B and the plot: everything downstream of `illuminant`.
const STEP_B: &[&str] = &[
    "illuminant",
    "relit",
    "xyz",
    "display",
    "output",
    "paint_measured",
    "paint_rendered",
    "plot",
];

#[test]
fn a_new_illuminant_reruns_only_step_b_and_relight_gives_the_same_bytes() {
    let d = project();
    let p = d.path();
    run(p, &[]).ok();
    for f in [
        "out/paper.png",
        "out/paper_bands.exr",
        "out/paper_chromaticity.png",
    ] {
        assert!(p.join(f).is_file(), "{f} written");
    }
    let img = image::open(p.join("out/paper.png")).unwrap().into_rgb8();
    assert_eq!(img.dimensions(), (48, 27));
    let d65 = std::fs::read(p.join("out/paper.png")).unwrap();

    // A new process: only the disk cache of the first run is shared.
    run(
        p,
        &["--set", "illuminant.spec=\"A\"", "--stats-json", "a.json"],
    )
    .ok();
    let st = statuses(&p.join("a.json"));
    for id in STEP_A {
        assert_eq!(status_of(&st, id), "cached", "Step A node `{id}`");
    }
    for id in STEP_B {
        assert_eq!(status_of(&st, id), "computed", "Step B node `{id}`");
    }
    let under_a = std::fs::read(p.join("out/paper.png")).unwrap();
    assert_ne!(
        under_a, d65,
        "tungsten and daylight give different pictures"
    );

    // The relightable EXR alone, no graph: the same nodes and matrices → the same bytes.
    specgraph(
        p,
        &[
            "relight",
            "out/paper_bands.exr",
            "--illuminant",
            "A",
            "--y-white",
            "120",
            "-o",
            "relit.png",
        ],
    )
    .ok();
    assert_eq!(std::fs::read(p.join("relit.png")).unwrap(), under_a);
}

#[test]
fn an_illuminant_sweep_writes_one_picture_per_value_and_a_contact_sheet() {
    let d = project();
    let p = d.path();
    let r = run(p, &["--sweep", "illuminant.spec=daylight:4000,A,F11"]);
    r.ok();
    for tag in ["daylight-4000", "A", "F11"] {
        for stem in ["paper", "paper_chromaticity"] {
            let f = p.join(format!("out/{stem}_{tag}.png"));
            assert!(f.is_file(), "{} written", f.display());
        }
    }
    for sheet in ["out/paper_sweep.png", "out/paper_chromaticity_sweep.png"] {
        let img = image::open(p.join(sheet)).unwrap();
        // Three tiles in a near-square grid: 2 columns, 2 rows (contact_sheet's layout).
        assert!(
            img.width() >= 2 * 48 && img.height() >= 2 * 27,
            "{sheet}: {}×{}",
            img.width(),
            img.height()
        );
    }
    // The EXR does not depend on the illuminant: written once, under its own name.
    assert!(p.join("out/paper_bands.exr").is_file());
    assert!(!p.join("out/paper_bands_A.exr").exists());
    // Three pictures that differ.
    let a = std::fs::read(p.join("out/paper_A.png")).unwrap();
    let f = std::fs::read(p.join("out/paper_F11.png")).unwrap();
    assert_ne!(a, f);
}

/// A sweep value is any RON value (issue 22): two lists of gamuts for the u′v′ plot of
/// `gamut.ron`, each its own picture; the table, not downstream of the plot, is written once.
/// The expectation is a round trip: each swept picture is the file a plain run with that
/// value `--set` writes.
#[test]
fn a_sweep_over_ron_lists_writes_what_each_value_set_alone_writes() {
    let d = common::project_with("gamut.ron");
    let p = d.path();
    let sweep = r#"plot.profiles=["srgb"], ["srgb", "rec2020"]"#;
    specgraph(p, &["run", "graphs/gamut.ron", "--sweep", sweep]).ok();
    let swept: Vec<Vec<u8>> = ["srgb", "srgb-rec2020"]
        .iter()
        .map(|t| std::fs::read(p.join(format!("out/gamut_uv_{t}.png"))).unwrap())
        .collect();
    assert_ne!(swept[0], swept[1]);
    assert!(p.join("out/gamut_uv_sweep.png").is_file());
    assert!(p.join("out/gamut_ces99.csv").is_file());
    assert!(!p.join("out/gamut_ces99_srgb.csv").exists());
    let set = r#"plot.profiles=["srgb", "rec2020"]"#;
    specgraph(p, &["run", "graphs/gamut.ron", "--no-cache", "--set", set]).ok();
    assert_eq!(std::fs::read(p.join("out/gamut_uv.png")).unwrap(), swept[1]);
    // Two values that would write the same files are refused before anything runs.
    let r = specgraph(
        p,
        &[
            "run",
            "graphs/gamut.ron",
            "--sweep",
            r#"plot.title="a b","a-b""#,
        ],
    );
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("would write the same files"),
        "{}",
        r.stderr
    );
}
