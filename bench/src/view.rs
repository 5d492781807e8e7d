//! `specgraph view` frame time (issue 11, "must show"): a 1920×1080 × 6-band relightable EXR
//! served by the real `specgraph view` binary, opened in Debian's headless Chromium (software
//! WebGL, SwiftShader, on this machine: no GPU), and the time from a CCT-slider change to the
//! frame drawn (`gl.readPixels` of one pixel waits for the draw to finish), median of 10
//! changes — printed beside the CPU relight kernel (`encode_u8` of the same image and
//! illuminant, the work `specgraph relight` does per PNG) measured in the same run. (Timing to
//! the next animation frames instead was tried and dropped: Chromium runs them on the main
//! thread while its GPU process is still drawing, so it gave 0.16 s for a 12 s frame.)
//!
//! Needs /usr/bin/chromium + /usr/bin/chromedriver (`.ci/setup-viewer.sh`) and the `specgraph`
//! binary built (`cargo build --release -p specgraph-cli`); says so and skips otherwise.

#[path = "../../tests/webdriver.rs"]
mod webdriver;

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};

use specgraph_spectra::display::deferred::encode_u8;

use crate::relight::{band_render, relit};

/// Slider changes timed (each one a full software-rendered frame).
const FRAMES: usize = 10;

fn f64s(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
        .unwrap_or_default()
}

pub fn run() {
    let exe = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(|p| p.join("specgraph")));
    let Some(exe) = exe.filter(|e| e.exists()) else {
        println!("view: SKIPPED — build the viewer first: cargo build --release -p specgraph-cli");
        return;
    };
    if !Path::new("/usr/bin/chromedriver").exists() || !Path::new("/usr/bin/chromium").exists() {
        println!("view: SKIPPED — needs Debian's chromium and chromium-driver (bash .ci/setup-viewer.sh)");
        return;
    }
    let (w, h) = (1920usize, 1080usize);
    let dir = tempfile::tempdir().expect("temp dir");
    let render = band_render(w, h, false);
    let file = dir.path().join("render.exr");
    specgraph_nodes::io::exr::write(&file, &render, specgraph_formats::exr::ExrCompression::Zip)
        .expect("EXR written");

    // CPU: the relight kernel on the same image, daylight:3000 (the slider's first stop).
    let (deferred, enc) = relit(&render, "daylight:3000");
    let cpu = crate::timing::median_ms(9, || encode_u8(&deferred, &enc).expect("kernel runs"));

    let mut viewer = Command::new(&exe)
        .args(["view", "--no-open"])
        .arg(&file)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("specgraph view runs");
    let mut out = BufReader::new(viewer.stdout.take().expect("piped"));
    let viewer = webdriver::KillOnDrop(viewer);
    let mut line = String::new();
    out.read_line(&mut line).expect("the URL line");
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://"))
        .expect("a URL")
        .to_string();
    let profile = tempfile::tempdir().expect("temp dir");
    let drawn = {
        let mut d = webdriver::Driver::start(profile.path());
        d.goto(&url);
        // Warm-up (shader compile, uploads), timed for the record.
        let t = std::time::Instant::now();
        d.js("window.specgraph.bench(1); return 0");
        println!(
            "view: warm-up (first frame at {w}x{h}): {:.1} s",
            t.elapsed().as_secs_f64()
        );
        // One change per script call: a software-rendered 1080p frame takes seconds on a
        // loaded machine, and each call must stay within WebDriver's script timeout.
        let mut drawn = Vec::new();
        for i in 0..FRAMES {
            drawn.extend(f64s(
                &d.js(&format!("return window.specgraph.bench(1, {})", i + 1)),
            ));
        }
        drawn
    };
    drop(viewer);
    let median = |mut t: Vec<f64>| {
        t.sort_by(|a, b| a.total_cmp(b));
        (t.get(t.len() / 2).copied().unwrap_or(f64::NAN), t.len())
    };
    let (drawn, n) = median(drawn);
    println!(
        "view frame time {w}x{h}, N = 6, CCT slider change to the frame drawn, headless Chromium \
         (SwiftShader, software WebGL2): median {drawn:.1} ms over {n} changes (goal on a GPU: \
         16.7 ms); CPU relight kernel for the same image: {cpu:.1} ms; ratio browser/CPU {:.2}",
        drawn / cpu
    );
}
