//! Samples/s for N = 3, 6, 12, 81 bands and 10k, 100k, 1M triangles, as ratios to the N = 6,
//! 100k row; written to `docs/trace_scaling.md`.

use super::common::*;

/// One scaling row: the standard scene with ≈ `tris` triangles in `n` bands at w×h.
pub(super) struct ScalingRow {
    n: usize,
    kernel: NodeKernel,
    triangles: usize,
    wall_sps: f64,
    cpu_sps: f64,
    render_s: f64,
    build_s: f64,
}

pub(super) fn scaling_render(
    n: usize,
    tris: u64,
    w: u32,
    h: u32,
    spp: u32,
    kernel: NodeKernel,
) -> ScalingRow {
    let mut scene = standard_prepared(n, tris, w, h);
    // prepare() takes the tree from the process's BVH cache when an earlier row built it: time
    // the knot's build (the whole of the standard scene's geometry) uncached instead.
    let (_, build_s) = knot_geometry_uncached(tris, Default::default());
    scene.geometry.set_kernel(kernel);
    let settings = RenderSettings::uniform(w, h, spp, DEPTH, 0);
    let (t, c) = (Instant::now(), process_cpu_seconds());
    render(&scene, settings, &|| false).unwrap_or_else(|| panic!("render cancelled"));
    let render_s = t.elapsed().as_secs_f64();
    let cpu = match (c, process_cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => f64::NAN,
    };
    let samples = (w * h * spp) as f64;
    ScalingRow {
        n,
        kernel: scene.geometry.kernel(),
        triangles: scene.geometry.triangle_count(),
        wall_sps: samples / render_s,
        cpu_sps: samples / cpu,
        render_s,
        build_s,
    }
}

pub(super) fn table_row(r: &ScalingRow, base: &ScalingRow) -> String {
    format!(
        "| {} | {} | {:?} | {:.3e} | {:.3e} | {:.2} | {:.2} | {:.2} |",
        r.n,
        r.triangles,
        r.kernel,
        r.wall_sps,
        r.cpu_sps,
        r.cpu_sps / base.cpu_sps,
        r.render_s,
        r.build_s
    )
}

pub fn run_scaling() {
    println!("== trace: scaling (standard scene, glossy paint) ==");
    let (w, h, spp, depth) = (320u32, 240u32, 8u32, DEPTH);
    let best = NodeKernel::detect();
    let base = scaling_render(6, 100_000, w, h, spp, best);
    let mut rows = Vec::new();
    for n in [3, 6, 12, 81] {
        rows.push(scaling_render(n, 100_000, w, h, spp, best));
    }
    for tris in [10_000, 1_000_000] {
        rows.push(scaling_render(6, tris, w, h, spp, best));
    }
    // The node-test kernels side by side (the image is the same bits either way).
    rows.push(scaling_render(6, 100_000, w, h, spp, NodeKernel::Sse));
    let per_cpu = |n: usize| {
        rows.iter()
            .find(|r| r.n == n && r.kernel == best && r.triangles > 50_000 && r.triangles < 500_000)
            .map(|r| r.cpu_sps)
            .unwrap_or(f64::NAN)
    };
    println!(
        "N = 12 per sample (CPU s) ÷ N = 6: {:.2} (goal ≤ 1.20 slower, i.e. ratio of rates ≥ 0.83: {:.2})",
        per_cpu(6) / per_cpu(12),
        per_cpu(12) / per_cpu(6)
    );
    let header = "| N bands | triangles | node test | samples/s (wall) | samples per CPU s | ÷ (N = 6, 100k), per CPU s | render s | BVH build s |\n|---|---|---|---|---|---|---|---|";
    let body: Vec<String> = rows.iter().map(|r| table_row(r, &base)).collect();
    println!("{header}");
    for l in &body {
        println!("{l}");
    }
    let md = format!(
        "# Tracer scaling\n\n\
         Written by `cargo run --release -p specgraph-bench -- trace-scaling` (do not edit by hand).\n\n\
         The standard scene (a (2, 3) torus knot in glossy paint on the synthetic sky, \
         `nodes/render/src/standard_scene.rs`) at {w}×{h}, {spp} spp, max_depth {depth}, MIS, CWBVH, on this \
         machine's rayon pool ({} threads, shared with other work: compare ratios, not absolutes). \
         Samples/s = camera paths per second of the render alone (wall clock, and per CPU second of \
         the process, which the load of other work disturbs less); the BVH build is listed apart. \
         The N = 6, 100k row is rendered twice (first as the ratio's base) to show the noise; the last row is the same render with obvhs's SSE node test instead of the AVX2 one (same image bits).\n\n\
         {header}\n{}\n",
        rayon::current_num_threads(),
        body.join("\n")
    );
    crate::timing::update_readme("trace-scaling", &format!("{header}\n{}\n", body.join("\n")));
    let path: PathBuf = repo().join("docs/trace_scaling.md");
    match std::fs::write(&path, md) {
        Ok(()) => println!("written: {}", path.display()),
        Err(e) => println!("cannot write {}: {e}", path.display()),
    }
}
