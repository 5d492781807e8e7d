//! Step B figures (issue 6, "must show"):
//! - the relight kernel, in process: a 1920×1080 N = 6 band render → 8-bit sRGB through the
//!   whole composed Step B map (W_v, × E(λ), CMFs, XYZ → RGB: one 3×6 matrix) fused with gamut
//!   clipping, the sRGB curve and quantisation, as a ratio to `memcpy` of the N-band image's
//!   bytes (1920·1080·6·4 B) measured in the same run; also with an affine (mean-centred) Wiener
//!   matrix (3×7 on 7 stored channels);
//! - issue 3's encode: a 1920×1080 XYZ image → 8-bit sRGB, as a ratio to `memcpy` of its bytes;
//! - peak memory (VmHWM) of the paper pipeline's fast path with a 4096×2048 environment
//!   (synthetic capture → HDR merge → Wiener estimate → band project → N-band trace → Step B →
//!   PNG, through the engine), beside the size of one 81-band image of that environment. Run in
//!   a child process (`relight-memory`) so the figure is that pipeline's alone.
//!
//! The machine is shared: besides wall time (median), every figure is also given in CPU time
//! (the sum over the process's threads of their on-CPU time, `/proc/self/task/*/schedstat`),
//! which preemption by other processes does not inflate.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use specgraph_core::{EvalContext, Image, Inputs, Node, Value};
use specgraph_nodes::display::relight::{relight_image, RelightOptions};
use specgraph_spectra::display::deferred::{encode_u8, DisplayEncoding};
use specgraph_spectra::display::encode::{encode_image_u8, DisplayEncoder, Gamut};
use specgraph_spectra::display::profile::DisplayProfile;

/// On-CPU nanoseconds of every thread of this process so far.
fn cpu_ns() -> u64 {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return 0;
    };
    dir.filter_map(|e| e.ok())
        .filter_map(|e| std::fs::read_to_string(e.path().join("schedstat")).ok())
        .filter_map(|s| {
            s.split_whitespace()
                .next()
                .and_then(|v| v.parse::<u64>().ok())
        })
        .sum()
}

/// `render` relit under `illuminant` (Step B composed, the display deferred) and its display
/// encoding: what the relight kernel `encode_u8` takes.
pub fn relit(render: &Image, illuminant: &str) -> (Image, DisplayEncoding) {
    let (deferred, _) = relight_image(
        render,
        &RelightOptions {
            illuminant: illuminant.into(),
            ..Default::default()
        },
        Path::new("."),
    )
    .expect("Step B composes");
    let enc = DisplayEncoding::of(&deferred)
        .expect("attr parses")
        .expect("deferred display");
    (deferred, enc)
}

/// (median wall ms, median CPU ms) of `reps` runs after one warm-up.
fn measure(reps: usize, mut f: impl FnMut()) -> (f64, f64) {
    f();
    let mut wall = Vec::new();
    let mut cpu = Vec::new();
    for _ in 0..reps.max(1) {
        let c0 = cpu_ns();
        let t = Instant::now();
        f();
        wall.push(t.elapsed().as_secs_f64() * 1e3);
        cpu.push((cpu_ns().saturating_sub(c0)) as f64 / 1e6);
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    };
    (med(&mut wall), med(&mut cpu))
}

fn memcpy_ms(src: &[f32], reps: usize) -> (f64, f64) {
    let mut dst = vec![0f32; src.len()];
    measure(reps, || {
        dst.copy_from_slice(src);
        std::hint::black_box(&dst);
    })
}

fn node<N: Node>(n: &N, ctx: &EvalContext, inputs: Inputs) -> Value {
    n.evaluate(ctx, &inputs)
        .ok()
        .and_then(|mut o| o.map.remove("out").or_else(|| o.map.into_values().next()))
        .expect("node evaluates")
}

/// A 1920×1080 render in the 6 Gaussian bands of the paper's default virtual camera, its pixels
/// mixtures of ColorChecker patches (band values of the patches, mixed linearly), carrying the
/// reconstruction matrix as an EXR written by `write_image` would.
pub fn band_render(width: usize, height: usize, centred: bool) -> Image {
    use specgraph_nodes::estimation::{
        band_project::BandProject, sensitivity::SensitivityNode, wiener::Prior,
        wiener_matrix::WienerMatrixNode,
    };
    use specgraph_nodes::spectral::spectra::Spectra;
    let grid = specgraph_core::SpectralGrid::DEFAULT;
    let ctx = EvalContext::standalone(grid, Path::new("."));
    let sens = node(
        &SensitivityNode {
            camera: "gaussian:6:420-680:60".into(),
        },
        &ctx,
        Inputs::new(),
    );
    let training = node(
        &Spectra {
            source: "builtin:ces99".into(),
            ..Default::default()
        },
        &ctx,
        Inputs::new(),
    );
    let w = node(
        &WienerMatrixNode {
            prior: Prior::Training { centred },
            ..Default::default()
        },
        &ctx,
        Inputs::new()
            .with("sensitivity", sens.clone())
            .with("training", training),
    );
    let patches = node(
        &Spectra {
            source: "builtin:colorchecker_n_ohta".into(),
            ..Default::default()
        },
        &ctx,
        Inputs::new(),
    );
    let bands = node(
        &BandProject {},
        &ctx,
        Inputs::new()
            .with("image", patches)
            .with("sensitivity", sens),
    );
    let Value::Samples(b) = bands else {
        panic!("band values of the patches")
    };
    let n = b.channels();
    let k = b.len();
    let mut data = vec![0f32; width * height * n];
    for (p, px) in data.chunks_exact_mut(n).enumerate() {
        let (x, y) = (p % width, p / width);
        let (a, c) = ((x * 7 + y * 3) % k, (x / 5 + y / 7) % k);
        let t = ((x + 2 * y) % 97) as f64 / 96.0;
        // Highlights above 1 exercise the clip path, as a glossy render does.
        let gain = if (x * 31 + y * 17) % 53 == 0 {
            2.5
        } else {
            1.0
        };
        let (ra, rc) = (b.row(a), b.row(c));
        for (ch, v) in px.iter_mut().enumerate().take(n) {
            *v = (gain * ((1.0 - t) * ra[ch] + t * rc[ch])) as f32;
        }
    }
    let mut img = Image::new(width, height, b.layout.clone(), data);
    if let Value::LinearMap(w) = w {
        img.attrs.insert(
            "reconstruction".into(),
            serde_json::to_string(&w).expect("matrix serialises"),
        );
    }
    img
}

pub fn run() {
    println!("== relight (Step B) ==");
    println!(
        "threads: {}, load average: {}",
        rayon::current_num_threads(),
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    let (w, h) = (1920usize, 1080usize);
    let reps = 15;
    for centred in [false, true] {
        let render = band_render(w, h, centred);
        let (deferred, enc) = relit(&render, "A");
        let pending = deferred.pending.as_ref().expect("one pending map");
        let stored = deferred.stored_channels();
        let (kw, kc) = measure(reps, || {
            std::hint::black_box(encode_u8(&deferred, &enc).expect("kernel runs"));
        });
        let (mw, mc) = memcpy_ms(&render.data, reps);
        println!(
            "relight kernel {w}x{h}, N = 6 ({}: {}x{} map on {stored} stored channels) -> sRGB u8: \
             {kw:.2} ms wall, {kc:.2} ms CPU; memcpy of the N-band image ({:.1} MB): {mw:.2} ms wall, \
             {mc:.2} ms CPU; ratio {:.2} wall, {:.2} CPU (must be <= 2.0)",
            if centred { "affine Wiener" } else { "linear Wiener" },
            pending.rows(),
            pending.cols(),
            render.byte_size() as f64 / 1e6,
            kw / mw,
            kc / mc,
        );
    }

    // Issue 3's figure: XYZ → sRGB u8 of a 1920×1080 XYZ image.
    let px = w * h;
    let xyz: Vec<f32> = (0..px * 3)
        .map(|i| ((i * 2654435761usize) % 1000) as f32 / 1000.0)
        .collect();
    let profile = DisplayProfile::builtin("srgb").expect("srgb is built in");
    let m: Vec<f32> = profile
        .xyz_to_rgb
        .iter()
        .flatten()
        .map(|&v| v as f32)
        .collect();
    let encoder = DisplayEncoder::new(profile.transfer.clone(), Gamut::Clip, profile.luminance());
    let mut out = vec![0u8; px * 3];
    let (ew, ec) = measure(reps, || {
        std::hint::black_box(encode_image_u8(&xyz, 3, &m, &encoder, &mut out).expect("encodes"));
    });
    let (mw, mc) = memcpy_ms(&xyz, reps);
    println!(
        "encode {w}x{h} XYZ f32 -> sRGB u8: {ew:.2} ms wall, {ec:.2} ms CPU; memcpy of the same \
         {:.1} MB: {mw:.2} ms wall, {mc:.2} ms CPU; ratio {:.2} wall, {:.2} CPU",
        (px * 12) as f64 / 1e6,
        ew / mw,
        ec / mc
    );

    cli_relight();

    match std::env::current_exe() {
        Ok(exe) => match Command::new(exe).arg("relight-memory").output() {
            Ok(o) => print!("{}", String::from_utf8_lossy(&o.stdout)),
            Err(e) => println!("peak memory: cannot start the child process: {e}"),
        },
        Err(e) => println!("peak memory: {e}"),
    }
}

/// Issue 6's CLI figure: `specgraph run graphs/paper.ron --set illuminant.spec=…` after a first
/// run, against the fully cached run (nothing changed), both as new processes on the disk cache
/// of the first. Each relight uses an illuminant not seen before (daylight at 3000 K, 3001 K, …)
/// so that Step B really runs; its stats must show every Step A node `cached`.
fn cli_relight() {
    let exe = super::timing::repo().join("target/release/specgraph");
    cli_relight_rounds(&[(exe.as_path(), " (this build)")], 15);
}

/// Issue 21's section `relight-cli`: the CLI relight figure in 21 paired rounds for this build
/// and, when SPECGRAPH_BENCH_BASELINE_EXE names one, an older binary, the two alternating
/// within every round.
pub fn run_cli() {
    println!("== relight-cli (issue 21) ==");
    let exe = super::timing::repo().join("target/release/specgraph");
    let before = std::env::var_os("SPECGRAPH_BENCH_BASELINE_EXE").map(std::path::PathBuf::from);
    let mut builds = vec![(exe.as_path(), " (this build)")];
    match &before {
        Some(b) => builds.push((b.as_path(), " (SPECGRAPH_BENCH_BASELINE_EXE)")),
        None => println!("(set SPECGRAPH_BENCH_BASELINE_EXE to an older specgraph for its figure)"),
    }
    cli_relight_rounds(&builds, 21);
}

/// Bytes of every file under `dir` (a cache folder, whatever its layout).
fn tree_bytes(dir: &Path) -> u64 {
    let mut total = 0;
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        match e.metadata() {
            Ok(m) if m.is_dir() => total += tree_bytes(&p),
            Ok(m) => total += m.len(),
            Err(_) => {}
        }
    }
    total
}

/// Step A of graphs/paper.ron: every one must be `cached` in a relight.
const STEP_A: [&str; 14] = [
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

/// One build's project (graph copy and its cache) and its figures.
struct RelightProbe<'a> {
    exe: &'a Path,
    label: &'a str,
    dir: tempfile::TempDir,
    first_ms: f64,
    cached: Vec<f64>,
    relit: Vec<f64>,
    ratios: Vec<f64>,
    written: Vec<f64>,
    step_a_cached: bool,
}

impl RelightProbe<'_> {
    /// `specgraph run graphs/paper.ron EXTRA` in the project: wall ms, success.
    fn run(&self, extra: &[String]) -> (f64, bool) {
        let t = Instant::now();
        let ok = Command::new(self.exe)
            .current_dir(self.dir.path())
            .args(["run", "graphs/paper.ron"])
            .args(extra)
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
        (t.elapsed().as_secs_f64() * 1e3, ok)
    }

    /// One paired round: the fully cached run, then a relight to an unseen illuminant.
    fn round(&mut self, kelvin: usize, i: usize) {
        let cache = self.dir.path().join("graphs/.specgraph-cache");
        let (c, _) = self.run(&[]);
        self.cached.push(c);
        let stats = self.dir.path().join(format!("relight_{i}.json"));
        let before = tree_bytes(&cache);
        let (ms, ok) = self.run(&[
            "--set".into(),
            format!("illuminant.spec=\"daylight:{kelvin}\""),
            "--stats-json".into(),
            stats.display().to_string(),
        ]);
        self.written
            .push(tree_bytes(&cache).saturating_sub(before) as f64);
        self.relit.push(ms);
        self.ratios.push(ms / c);
        let text = std::fs::read_to_string(&stats).unwrap_or_default();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
        let nodes = v["nodes"].as_array().cloned().unwrap_or_default();
        self.step_a_cached &= ok
            && STEP_A.iter().all(|id| {
                nodes
                    .iter()
                    .any(|n| n["id"] == *id && n["status"] == "cached")
            });
    }
}

/// The CLI relight figure for each of `builds` (binary, label), in `reps` paired rounds (a
/// fully cached run, then a relight) with the builds alternating inside every round, so that
/// each sees the same load: per build, the medians, the median of the rounds' ratios, and the
/// bytes each relight added to the cache beside the 6-band render's.
pub fn cli_relight_rounds(builds: &[(&Path, &str)], reps: usize) {
    let mut probes = Vec::new();
    for &(exe, label) in builds {
        if !exe.is_file() {
            println!(
                "(build {} for the CLI relight figure: cargo build --release)",
                exe.display()
            );
            continue;
        }
        let dir = tempfile::tempdir().expect("temp dir");
        std::fs::create_dir_all(dir.path().join("graphs")).expect("temp graphs folder");
        if let Err(e) = std::fs::copy(
            super::timing::repo().join("graphs/paper.ron"),
            dir.path().join("graphs/paper.ron"),
        ) {
            println!("CLI relight: cannot copy graphs/paper.ron: {e}");
            return;
        }
        let mut p = RelightProbe {
            exe,
            label,
            dir,
            first_ms: 0.0,
            cached: Vec::new(),
            relit: Vec::new(),
            ratios: Vec::new(),
            written: Vec::new(),
            step_a_cached: true,
        };
        let (first, ok) = p.run(&[]);
        if !ok {
            println!("CLI relight{label}: the first run of graphs/paper.ron failed");
            continue;
        }
        p.first_ms = first;
        probes.push(p);
    }
    for i in 0..reps {
        for p in &mut probes {
            p.round(3000 + i, i);
        }
    }
    let med = |v: &[f64]| {
        let mut v = v.to_vec();
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    };
    let image = (640 * 360 * 6 * 4) as f64;
    for p in &probes {
        let (c, r, ratio, bytes) = (
            med(&p.cached),
            med(&p.relit),
            med(&p.ratios),
            med(&p.written),
        );
        let mut sorted = p.ratios.clone();
        sorted.sort_by(|a, b| a.total_cmp(b));
        let (q1, q3) = (sorted[sorted.len() / 4], sorted[3 * sorted.len() / 4]);
        println!(
            "CLI relight of graphs/paper.ron{} (640x360, new process each, median of {reps} \
             paired rounds, builds alternating): first run {:.1} s; fully cached run {c:.1} ms; \
             --set illuminant.spec=daylight:<new K> {r:.1} ms; ratio {ratio:.2} (quartiles \
             {q1:.2}–{q3:.2}; goal <= 1.2); bytes the relight wrote to the cache {bytes:.0} = \
             {:.2} % of the 6-band image ({:.1} MB; goal < 1 %); every Step A node cached in \
             all {reps} relights: {}",
            p.label,
            p.first_ms / 1e3,
            100.0 * bytes / image,
            image / 1e6,
            p.step_a_cached,
        );
    }
}

fn vm_hwm_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

/// `graphs/paper.ron` as shipped, with a 4096×2048 environment (the white patch of `merge`
/// scaled with it) and a small render, through the engine in this (child) process, with no
/// cache; prints the peak RSS beside one 81-band image of the environment.
pub fn memory() {
    use specgraph_core::exec::{Engine, Quiet, RunOptions};
    use specgraph_core::graph::Override;
    let (ew, eh) = (4096usize, 2048usize);
    let tmp = tempfile::tempdir().expect("temp dir");
    std::fs::create_dir_all(tmp.path().join("graphs")).expect("temp graphs folder");
    let gpath = tmp.path().join("graphs/paper.ron");
    if let Err(e) = std::fs::copy(super::timing::repo().join("graphs/paper.ron"), &gpath) {
        println!("peak memory: cannot copy graphs/paper.ron: {e}");
        return;
    }
    // The chart's white patch at 512×256 is (3, 127) 8×6 (paper.ron); ×8 at 4096×2048.
    let overrides: Vec<Override> = [
        format!("capture.width={ew}"),
        format!("capture.height={eh}"),
        "merge.white=Patch(x: 24, y: 1016, width: 64, height: 48, reflectance: 0.8866)".into(),
        "trace.width=320".into(),
        "trace.height=180".into(),
        "trace.spp=4".into(),
        "illuminant.spec=\"A\"".into(),
    ]
    .iter()
    .map(|s| Override::parse(s).expect("override parses"))
    .collect();
    let reg = specgraph_nodes::builtin_registry();
    let g = match specgraph_core::graph::load_file(&gpath, &reg, &overrides) {
        Ok(g) => g,
        Err(e) => {
            println!("peak memory: graphs/paper.ron does not load: {e:?}");
            return;
        }
    };
    let t = Instant::now();
    let report = Engine::new(None).run(&g, &RunOptions::default(), &Quiet);
    let secs = t.elapsed().as_secs_f64();
    let hwm = vm_hwm_kb() as f64 * 1024.0;
    let one81 = (ew * eh * 81 * 4) as f64;
    match report {
        Ok(r) => {
            let failed: Vec<_> = r
                .nodes
                .iter()
                .filter(|n| !matches!(n.status.word(), "computed" | "cached"))
                .map(|n| n.id.clone())
                .collect();
            println!(
                "peak memory (VmHWM) of graphs/paper.ron, {ew}x{eh} environment -> 320x180 render -> \
                 Step B -> PNG ({secs:.1} s{}): {:.2} GB; one 81-band image of the environment: {:.2} GB; \
                 ratio {:.2} (must be < 1)",
                if failed.is_empty() {
                    String::new()
                } else {
                    format!(", FAILED: {failed:?}")
                },
                hwm / 1e9,
                one81 / 1e9,
                hwm / one81
            );
        }
        Err(e) => println!("peak memory: the pipeline failed: {e:?}"),
    }
}
