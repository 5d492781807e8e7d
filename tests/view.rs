//! `specgraph view` (issue 11): the page relights a rendered N-band EXR in a real browser
//! (Debian's headless Chromium through chromedriver) and its canvas equals `specgraph relight`
//! within ±1 code for D65, A, F11 and daylight:3000 chosen through the UI, served and as a
//! self-contained --html file; the probe's XYZ equals the graph's own `to_xyz` output; in A/B
//! mode the ΔE00 heat map's value (the shader's CIEDE2000) and the probe's ΔE00 (plan.ts's)
//! equal `delta_e_ciede2000` of relight's XYZ under both illuminants; the u′v′ diagram plots
//! the probed pixel and the white at u′v′ of relight's XYZ as the illuminant changes; bad input
//! is refused before anything is served; the server answers only its own routes and stops on
//! SIGINT.
//!
//! The browser part needs /usr/bin/chromium and /usr/bin/chromedriver (`.ci/setup-viewer.sh`
//! installs them). Without them it skips LOUDLY on a developer machine and fails with CI=true.
//! WebDriver is spoken directly (W3C JSON over HTTP/1.1 on loopback, a few commands): see
//! `tests/webdriver.rs` (shared with the benchmark's `view` section).

mod common;
mod view_common;
mod webdriver;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use common::specgraph;
use specgraph_core::Image;
use specgraph_nodes::display::relight::{relight_plan, RelightOptions};
use specgraph_spectra::colour::difference::delta_e_ciede2000;
use specgraph_spectra::colour::lab::xyz_to_lab;
use specgraph_spectra::colour::xyz::uv_prime;
use view_common::{project, start_viewer};
use webdriver::{http, Driver};

/// The browser is there, or the test must skip loudly (never under CI=true).
fn browser_available() -> bool {
    let ok = Path::new("/usr/bin/chromium").exists() && Path::new("/usr/bin/chromedriver").exists();
    if !ok {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true but /usr/bin/chromium or /usr/bin/chromedriver is missing: .ci/setup-viewer.sh installs them"
        );
        eprintln!(
            "\n!!!!!!!!!! SKIPPED: the browser test of `specgraph view` needs Debian's chromium and \
             chromium-driver (run `bash .ci/setup-viewer.sh` or `apt-get install chromium chromium-driver`) !!!!!!!!!!\n"
        );
    }
    ok
}

/// `specgraph relight FILE --illuminant SPEC` as RGB8 codes.
fn relight_codes(dir: &Path, spec: &str) -> (u32, u32, Vec<u8>) {
    let out = format!("relit_{}.png", spec.replace(':', "_"));
    specgraph(
        dir,
        &[
            "relight",
            "out/render.exr",
            "--illuminant",
            spec,
            "-o",
            &out,
        ],
    )
    .ok();
    let img = image::open(dir.join(&out)).unwrap().into_rgb8();
    (img.width(), img.height(), img.into_raw())
}

/// Select `spec` through the UI: its option in the illuminant list, or for daylight:T the
/// "daylight" entry and the CCT slider moved with the keyboard (Home = 2500 K, → = +100 K).
fn select(d: &mut Driver, spec: &str) {
    match spec.split_once(':') {
        Some((kind, t)) => {
            let t: u32 = t.parse().unwrap();
            d.click(&format!(
                "//select[@id='illuminant']/option[@value='{kind}']"
            ));
            let steps = "\u{E011}".to_string() + &"\u{E014}".repeat(((t - 2500) / 100) as usize);
            d.keys("//input[@id='cct']", &steps);
        }
        None => d.click(&format!(
            "//select[@id='illuminant']/option[text()='{spec}']"
        )),
    }
    let st = d.js("return window.specgraph.state()");
    assert_eq!(st["illuminant"], spec, "the UI selected {st}");
}

/// Every canvas pixel within ±1 code of relight's PNG; returns (exact share, worst).
fn compare(d: &mut Driver, dir: &Path, spec: &str) -> (f64, i32) {
    let (w, h, want) = relight_codes(dir, spec);
    let (cw, ch, got) = d.canvas();
    assert_eq!((cw, ch), (w as usize, h as usize), "{spec}: canvas size");
    assert_eq!(got.len(), want.len());
    let mut worst = 0;
    let mut exact = 0;
    for (a, b) in got.iter().zip(&want) {
        let e = (*a as i32 - *b as i32).abs();
        worst = worst.max(e);
        exact += usize::from(e == 0);
    }
    assert!(
        worst <= 1,
        "{spec}: a canvas code is {worst} away from `specgraph relight`"
    );
    // Not a blank canvas matching a blank PNG: the picture has colour.
    let distinct: std::collections::BTreeSet<&[u8]> = want.chunks(3).collect();
    assert!(distinct.len() > 20, "{spec}: {} colours", distinct.len());
    (exact as f64 / got.len() as f64, worst)
}

/// Relight's XYZ of pixel (x, y) under `spec`, and the illuminant's white: the XYZ map of
/// `relight_plan` (what `specgraph relight` composes) applied in f64 to the stored bands and
/// the constant 1 of an affine W_v.
fn relight_xyz(image: &Image, spec: &str, x: usize, y: usize) -> ([f64; 3], [f64; 3]) {
    let opts = RelightOptions {
        illuminant: spec.into(),
        ..Default::default()
    };
    let plan = relight_plan(image, &opts, Path::new(".")).unwrap();
    let n = plan.channels;
    let px = &image.data[(y * image.width + x) * n..][..n];
    let mut xyz = [0.0; 3];
    for (r, out) in xyz.iter_mut().enumerate() {
        for k in 0..plan.cols {
            let b = px.get(k).map_or(1.0, |&v| f64::from(v));
            *out += plan.xyz[r * plan.cols + k] * b;
        }
    }
    (xyz, plan.white)
}

fn f64s(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn shots() -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("view-screenshots");
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn the_page_relights_like_specgraph_relight_served_and_self_contained() {
    if !browser_available() {
        return;
    }
    let p = project();
    let dir = p.path();
    // An illuminant table given at start-up, offered under its stem.
    std::fs::write(
        dir.join("lamp.csv"),
        "wavelength_nm,lamp\n380,20\n480,60\n560,100\n680,140\n780,150\n",
    )
    .unwrap();
    let (viewer, url) = start_viewer(
        dir,
        &["out/render.exr", "--no-open", "--illuminant", "lamp.csv"],
    );
    let mut viewer = webdriver::KillOnDrop(viewer);
    assert!(url.starts_with("http://127.0.0.1:"), "{url}");
    let profile = tempfile::tempdir().unwrap();
    let t0 = Instant::now();
    let mut d = Driver::start(profile.path());
    d.goto(&url);
    println!(
        "browser started, page ready: {:.1} s",
        t0.elapsed().as_secs_f64()
    );

    // Opening state: D65, sRGB, exposure 0, 1:1, fully visible in 1400 × 1000.
    let st = d.js("return window.specgraph.state()");
    assert_eq!(
        (
            st["illuminant"].as_str(),
            st["profile"].as_str(),
            st["exposure"].as_f64()
        ),
        (Some("D65"), Some("srgb"), Some(0.0)),
        "{st}"
    );
    let r = d.js("const r = document.getElementById('view').getBoundingClientRect(); \
                  return [r.left, r.top, r.right, r.bottom, r.width, r.height, innerWidth, innerHeight]");
    let r: Vec<f64> = r
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!((r[4], r[5]), (96.0, 64.0), "one image pixel per CSS pixel");
    assert!(
        r[0] >= 0.0 && r[1] >= 0.0 && r[2] <= r[6] && r[3] <= r[7],
        "{r:?}"
    );
    assert_eq!((r[6], r[7]), (1400.0, 1000.0));
    let (share, _) = compare(&mut d, dir, "D65");
    println!("served D65: {:.1} % of codes exact", share * 100.0);
    d.screenshot(&shots().join("view_D65.png"));

    for spec in ["A", "F11", "daylight:3000", "D65"] {
        select(&mut d, spec);
        let (share, worst) = compare(&mut d, dir, spec);
        println!("served {spec}: {:.1} % exact, worst {worst}", share * 100.0);
        d.screenshot(&shots().join(format!("view_{}.png", spec.replace(':', "_"))));
    }
    // The start-up file, chosen by name in the list, relights as `relight --illuminant csv:…`.
    select(&mut d, "lamp");
    let (share, worst) = compare(&mut d, dir, "csv:lamp.csv");
    println!(
        "served lamp.csv: {:.1} % exact, worst {worst}",
        share * 100.0
    );
    select(&mut d, "D65");

    // The probe under A vs the graph's own to_xyz under A (out/xyz_A.exr).
    select(&mut d, "A");
    let xyz = specgraph_formats::exr::read(&dir.join("out/xyz_A.exr")).unwrap();
    let xyz = xyz.materialize();
    for (x, y) in [(48usize, 32usize), (10, 50), (80, 5)] {
        let pr = d.js(&format!("return window.specgraph.probe({x}, {y})"));
        for c in 0..3 {
            let got = pr["xyz"][c].as_f64().unwrap();
            let want = f64::from(xyz.data[(y * 96 + x) * 3 + c]);
            assert!(
                (got - want).abs() <= 1e-3 * want.abs().max(1e-3),
                "probe ({x}, {y}) XYZ[{c}] = {got}, to_xyz gave {want}"
            );
        }
    }
    d.click("//canvas[@id='view']");
    let text = d.js("return document.getElementById('probe').textContent");
    assert!(text.as_str().unwrap().contains("XYZ"), "{text}");
    println!(
        "served: four illuminants and the probe: {:.1} s",
        t0.elapsed().as_secs_f64()
    );

    // A/B through the UI: A = A, B = D65, shown as the ΔE00 heat map. The expectation is
    // Rust's `delta_e_ciede2000` of CIELAB of relight's XYZ, each side against its own white.
    let render = specgraph_formats::exr::read(&dir.join("out/render.exr")).unwrap();
    d.click("//input[@id='ab']");
    d.click("//select[@id='illuminantB']/option[text()='D65']");
    d.click("//select[@id='abmode']/option[@value='deltae']");
    let st = d.js("return window.specgraph.state()");
    assert_eq!(
        (
            st["illuminant"].as_str(),
            st["illuminantB"].as_str(),
            st["ab"].as_bool(),
            st["mode"].as_str()
        ),
        (Some("A"), Some("D65"), Some(true), Some("deltae")),
        "{st}"
    );
    let de_max = st["deMax"].as_f64().unwrap();
    let scale: Vec<u8> = f64s(&d.js("return window.specgraph.heatScale()"))
        .into_iter()
        .map(|v| v as u8)
        .collect();
    let (_, _, heat) = d.canvas();
    let mut largest = 0.0f64;
    for (x, y) in [(48usize, 32usize), (10, 50), (80, 5), (30, 20), (70, 45)] {
        let (xa, wa) = relight_xyz(&render, "A", x, y);
        let (xb, wb) = relight_xyz(&render, "D65", x, y);
        let want = delta_e_ciede2000(xyz_to_lab(xa, wa), xyz_to_lab(xb, wb));
        largest = largest.max(want);
        // The shader's value (its f32 CIEDE2000 on f32 XYZ maps): to 1e-3 relative.
        let map = d
            .js(&format!("return window.specgraph.deltaEMap({x}, {y})"))
            .as_f64()
            .unwrap();
        assert!(
            (map - want).abs() <= 1e-3 * want.max(1.0),
            "heat map ΔE00 at ({x}, {y}) = {map}, Rust's delta_e_ciede2000 = {want}"
        );
        // The probe's (plan.ts, f64 on the same bands): to 1e-9.
        let pr = d.js(&format!("return window.specgraph.probe({x}, {y})"));
        let page = pr["delta_e"].as_f64().unwrap();
        assert!(
            (page - want).abs() <= 1e-9 * want.max(1.0),
            "probe ΔE00 at ({x}, {y}) = {page}, Rust's = {want}"
        );
        // And the heat map shows it: the canvas pixel is the scale's entry for Rust's value
        // (or a neighbour, where the f32 value rounds to the next entry).
        let k = ((want / de_max) * 255.0).round().clamp(0.0, 255.0) as usize;
        let got = &heat[(y * 96 + x) * 3..][..3];
        assert!(
            (k.saturating_sub(1)..=(k + 1).min(255)).any(|j| &scale[j * 4..j * 4 + 3] == got),
            "heat map pixel ({x}, {y}) is {got:?}; ΔE00 {want} is scale entry {k}: {:?}",
            &scale[k * 4..k * 4 + 3]
        );
        println!("ΔE00 A vs D65 at ({x}, {y}): Rust {want:.6}, shader {map:.6}, probe {page:.6}");
    }
    assert!(largest > 1.0, "A vs D65 should differ visibly: {largest}");
    d.screenshot(&shots().join("view_AB_deltaE.png"));
    // The top of the page (controls, probe, image, diagram, legend): the README's picture.
    image::open(shots().join("view_AB_deltaE.png"))
        .unwrap()
        .crop_imm(0, 0, 1400, 400)
        .save(shots().join("view_AB_deltaE_top.png"))
        .unwrap();
    d.click("//select[@id='abmode']/option[@value='wipe']");
    d.screenshot(&shots().join("view_AB_wipe.png"));
    d.click("//input[@id='ab']");

    // The u′v′ diagram: the probed pixel (the canvas click above) and the illuminant's white,
    // as plotted, against u′v′ of relight's XYZ; the point moves as the illuminant changes.
    let st = d.js("return window.specgraph.state()");
    let (px, py) = (
        st["probe"][0].as_u64().unwrap() as usize,
        st["probe"][1].as_u64().unwrap() as usize,
    );
    let g = d.js("return window.specgraph.diagram()");
    assert_eq!(g["locus"], 321, "380–700 nm at 1 nm: {g}");
    let mut plotted: Vec<Vec<f64>> = Vec::new();
    for spec in ["A", "D65", "F11", "daylight:3000"] {
        select(&mut d, spec);
        let g = d.js("return window.specgraph.diagram()");
        let (xyz, white) = relight_xyz(&render, spec, px, py);
        for (what, got, want) in [
            ("probe", &g["probe"], uv_prime(xyz)),
            ("white", &g["white"], uv_prime(white)),
        ] {
            let got = f64s(got);
            assert!(
                (got[0] - want.0).abs() < 1e-9 && (got[1] - want.1).abs() < 1e-9,
                "{spec}: the plotted {what} is at u′v′ {got:?}, relight's XYZ gives {want:?}"
            );
        }
        assert!(g["probe_b"].is_null(), "no B point with A/B off: {g}");
        println!(
            "u′v′ at ({px}, {py}) under {spec}: {:?}, white {:?}",
            g["probe"], g["white"]
        );
        plotted.push(f64s(&g["probe"]));
    }
    for (i, a) in plotted.iter().enumerate() {
        for b in &plotted[i + 1..] {
            assert!(
                (a[0] - b[0]).hypot(a[1] - b[1]) > 1e-3,
                "the point did not move: {plotted:?}"
            );
        }
    }
    d.screenshot(&shots().join("view_uv_daylight_3000.png"));
    println!("served: A/B and u′v′: {:.1} s", t0.elapsed().as_secs_f64());

    // The served surface: only its own routes; nothing from the disk.
    let host = url.trim_start_matches("http://").trim_end_matches('/');
    for bad in [
        "/../../etc/passwd",
        "/out/render.exr",
        "/paper.ron",
        "/src/main.ts",
    ] {
        assert_eq!(http(host, "GET", bad, None).0, 404, "{bad}");
    }
    assert_eq!(http(host, "POST", "/", None).0, 405);
    let (s, bands) = http(host, "GET", "/api/bands", None);
    assert_eq!((s, bands.len()), (200, 96 * 64 * 6 * 4));
    // Save-PNG's route is relight itself: the same bytes as the command.
    let (s, png) = http(
        host,
        "GET",
        "/api/png?illuminant=F11&display=srgb&exposure=0",
        None,
    );
    assert_eq!(s, 200);
    relight_codes(dir, "F11");
    assert_eq!(png, std::fs::read(dir.join("relit_F11.png")).unwrap());
    let (s, plan) = http(host, "GET", "/api/plan?illuminant=blackbody%3A3210", None);
    assert_eq!(s, 200, "{}", String::from_utf8_lossy(&plan));

    // Frame time (also printed by `cargo run --release -p specgraph-bench -- view`).
    let t = d.js("return window.specgraph.bench(20)");
    println!("frame times to drawn (ms, 96×64×6): {t}");

    // SIGINT stops the server cleanly.
    Command::new("kill")
        .args(["-INT", &viewer.0.id().to_string()])
        .status()
        .unwrap();
    let status = viewer.0.wait().unwrap();
    assert!(status.success(), "the viewer exits 0 on Ctrl-C: {status:?}");

    // The self-contained page, opened from disk (bands as halves: ±1 code still).
    specgraph(dir, &["view", "out/render.exr", "--html", "page.html"]).ok();
    let page = std::fs::read_to_string(dir.join("page.html")).unwrap();
    assert!(
        !page.contains("src=\"/") && !page.contains("src=\"http"),
        "no external loads"
    );
    d.goto(&format!("file://{}", dir.join("page.html").display()));
    for spec in ["D65", "A", "F11", "daylight:3000"] {
        if spec != "D65" {
            select(&mut d, spec);
        }
        let (share, worst) = compare(&mut d, dir, spec);
        println!("--html {spec}: {:.1} % exact, worst {worst}", share * 100.0);
    }
    d.screenshot(&shots().join("view_html_daylight_3000.png"));
    println!("--html: {:.1} s in all", t0.elapsed().as_secs_f64());
    println!("screenshots in {}", shots().display());
}

#[test]
fn bad_input_is_refused_before_anything_is_served() {
    let p = project();
    let dir = p.path();
    let exr = std::fs::read(dir.join("out/render.exr")).unwrap();
    std::fs::write(dir.join("truncated.exr"), &exr[..exr.len() / 2]).unwrap();
    // Bands without the reconstruction matrix, and an image over the limit (4097 wide).
    let good = specgraph_formats::exr::read(&dir.join("out/render.exr")).unwrap();
    let mut bare = good.clone();
    bare.attrs.clear();
    specgraph_nodes::io::exr::write(
        &dir.join("bare.exr"),
        &bare,
        specgraph_formats::exr::ExrCompression::Zip,
    )
    .unwrap();
    let mut wide = specgraph_core::Image::new(4097, 1, good.layout.clone(), vec![0.1; 4097 * 6]);
    wide.attrs = good.attrs.clone();
    specgraph_nodes::io::exr::write(
        &dir.join("wide.exr"),
        &wide,
        specgraph_formats::exr::ExrCompression::Zip,
    )
    .unwrap();
    let busy = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = busy.local_addr().unwrap().port().to_string();
    for (args, says) in [
        (vec!["truncated.exr"], "truncated.exr"),
        (vec!["out/plain.exr"], "no specgraph relighting metadata"),
        (vec!["bare.exr"], "reconstruction"),
        (vec!["wide.exr"], "larger than the viewer takes"),
        (vec!["missing.exr"], "missing.exr"),
        (vec!["out/render.exr", "--port", &port], "in use"),
        (vec!["out/render.exr", "--html", "page.txt"], ".html"),
    ] {
        let mut a = vec!["view"];
        a.extend(&args);
        a.push("--no-open");
        let r = specgraph(dir, &a);
        assert_eq!(r.code, 2, "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains(says), "{args:?}: {}", r.stderr);
        assert!(
            !r.stdout.contains("serving"),
            "{args:?} served: {}",
            r.stdout
        );
    }
    assert!(!dir.join("page.txt").exists());
    drop(busy);
}
