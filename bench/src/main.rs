//! `specgraph-bench [SECTION…]`: prints every benchmark figure the issues ask for, each with the
//! baseline it is compared to, measured in the same run (the machines are shared and noisy, so
//! a ratio is the figure that means something).
//!
//! Sections: `engine`, `cache-put` (issue 21: put time against the entries in the cache),
//! `relight-cli` (issue 21: relight ÷ cached run and the bytes it writes, this build and
//! SPECGRAPH_BENCH_BASELINE_EXE's), `colour`, `capture` (rewrites docs/capture_tables.md), `trace`
//! (= `trace-peer` + `trace-adaptive` + `trace-scaling`; the peer needs python3 and installs
//! Mitsuba 3 and embreex into bench/.venv; `trace-peer [--rounds N] [--max-busy PCT]
//! [--idle-timeout S] [--threads N] [--quick]`: paired rounds gated on an idle machine),
//! `relight`, `view` (the viewer's frame time in headless
//! Chromium), `plugin`, `exr` (EXR write speed against OpenImageIO, installed into bench/.venv);
//! default: all of these. `denoise [--quick]` (issue 26: noisy, clamped and denoised against a
//! 4096-spp reference, relit; needs SPECGRAPH_OIDN_LIB for the denoised column) is not in
//! `all`. `cluster` (issue 12: remote cache, sharded render) is not in `all`: it starts many
//! processes and needs an S3 server for one figure; `cluster-shards` is its sharded render
//! alone, which needs no S3 server. `evaluate` regenerates the colour evaluation and its docs,
//! `evaluate --check` compares a fresh run with the docs; it is not
//! part of `all` because it rewrites files. `python` (issue 13) builds the Python package into
//! target/pyvenv and measures it; not part of `all` either.
//!
//! Run with `cargo run --release -p specgraph-bench -- [SECTION…]`.

mod cache_put;
mod capture;
mod cluster;
mod colour;
mod engine;
mod evaluate;
mod exr;
mod plugin;
mod python;
mod relight;
mod timing;
mod trace;
mod view;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // A flag's value (`--rounds 8`) is not a section.
    let sections: Vec<&String> = args
        .iter()
        .enumerate()
        .filter(|(i, a)| {
            let is_value = *i > 0 && trace::VALUE_FLAGS.contains(&args[i - 1].as_str());
            !a.starts_with("--") && !is_value
        })
        .map(|(_, a)| a)
        .collect();
    let all = sections.is_empty() || sections.iter().any(|a| *a == "all");
    let want = |s: &str| all || sections.iter().any(|a| *a == s);
    let mut ran = false;
    if want("engine") {
        engine::run();
        ran = true;
    }
    if want("colour") {
        colour::run();
        ran = true;
    }
    if want("exr") {
        exr::run();
        ran = true;
    }
    if want("capture") {
        capture::run();
        ran = true;
    }
    // Hidden: only the real-photograph leave-one-out of `capture` (writes nothing).
    if sections.iter().any(|a| *a == "capture-real") {
        capture::run_real();
        ran = true;
    }
    if want("trace") || want("trace-peer") {
        trace::run_peer(&args);
        ran = true;
    }
    if want("trace") || want("trace-adaptive") {
        trace::run_adaptive();
        ran = true;
    }
    if want("trace") || want("trace-scaling") {
        trace::run_scaling();
        ran = true;
    }
    // Issue 25: render time through each BVH preset's tree, paired and idle-gated (~5 min).
    if sections.iter().any(|a| *a == "trace-bvh-quality") {
        trace::run_bvh_quality(&args);
        ran = true;
    }
    // Issue 26: noisy, clamped and denoised renders against a 4096-spp reference (idle-gated,
    // tens of minutes): only when asked for.
    if sections.iter().any(|a| *a == "denoise") {
        trace::run_denoise(&args);
        ran = true;
    }
    if want("relight") {
        relight::run();
        ran = true;
    }
    // Issue 21: the CLI relight against the fully cached run, and the bytes it writes to the
    // cache (also part of `relight`), beside an older binary's when
    // SPECGRAPH_BENCH_BASELINE_EXE names one.
    if sections.iter().any(|a| *a == "relight-cli") {
        relight::run_cli();
        ran = true;
    }
    if want("cache-put") {
        cache_put::run();
        ran = true;
    }
    if want("view") {
        view::run();
        ran = true;
    }
    if want("plugin") {
        plugin::run();
        ran = true;
    }
    // Needs python3 and builds the package into target/pyvenv: only when asked for.
    if sections.iter().any(|a| *a == "python") {
        python::run();
        ran = true;
    }
    // Not in `all`: it starts many processes and, for the S3 figure, needs an S3 server.
    if sections.iter().any(|a| *a == "cluster") {
        cluster::run();
        ran = true;
    }
    // The sharded-render figure of `cluster` alone: local disk caches, no S3 server.
    if sections.iter().any(|a| *a == "cluster-shards") {
        cluster::run_shards();
        ran = true;
    }
    if sections.iter().any(|a| *a == "evaluate") {
        evaluate::run(args.iter().any(|a| a == "--check"));
        ran = true;
    }
    // Hidden: the child process of `relight` that measures the pipeline's peak memory alone.
    if sections.iter().any(|a| *a == "relight-memory") {
        relight::memory();
        ran = true;
    }
    if !ran {
        eprintln!(
            "unknown section(s) {args:?}; sections: engine, cache-put, relight-cli, colour, exr, capture, trace \
             (= trace-peer + trace-adaptive + trace-scaling), trace-bvh-quality, denoise [--quick], relight, view, plugin, all; \
             cluster, cluster-shards; \
             evaluate [--check]; python"
        );
        std::process::exit(2);
    }
}
