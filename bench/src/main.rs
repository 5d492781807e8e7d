//! `specgraph-bench [SECTION…]`: prints every benchmark figure the issues ask for, each with the
//! baseline it is compared to, measured in the same run (the machines are shared and noisy, so
//! a ratio is the figure that means something). Sections: `engine`, `colour`, `capture`, `trace`, `relight`, `evaluate`, `plugin` (default: all).
//!
//! Run with `cargo run --release -p specgraph-bench -- [SECTION…]`.

mod capture;
mod colour;
mod engine;
mod evaluate;
mod plugin;
mod relight;
mod timing;
mod trace;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let all = args.is_empty() || args.iter().any(|a| a == "all");
    let want = |s: &str| all || args.iter().any(|a| a == s);
    let mut ran = false;
    if want("engine") {
        engine::run();
        ran = true;
    }
    if want("colour") {
        colour::run();
        ran = true;
    }
    if want("capture") {
        capture::run();
        ran = true;
    }
    if want("trace") {
        trace::run();
        ran = true;
    }
    if want("relight") {
        relight::run();
        ran = true;
    }
    if want("evaluate") {
        evaluate::run();
        ran = true;
    }
    if want("plugin") {
        plugin::run();
        ran = true;
    }
    if !ran {
        eprintln!("unknown section(s) {args:?}; sections: engine, colour, capture, trace, relight, evaluate, plugin, all");
        std::process::exit(2);
    }
}
