//! `specgraph-bench [SECTION…]`: prints every benchmark figure the issues ask for, each with the
//! baseline it is compared to, measured in the same run (the machines are shared and noisy, so
//! a ratio is the figure that means something). Sections: `engine`, `trace` (=
//! `trace-peer` + `trace-scaling`; needs python3 for the Mitsuba peer) (default: all).
//!
//! Run with `cargo run --release -p specgraph-bench -- [engine]`.

mod engine;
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
    if want("trace") || want("trace-peer") {
        trace::run_peer();
        ran = true;
    }
    if want("trace") || want("trace-scaling") {
        trace::run_scaling();
        ran = true;
    }
    if !ran {
        eprintln!(
            "unknown section(s) {args:?}; sections: engine, trace (= trace-peer + trace-scaling), all"
        );
        std::process::exit(2);
    }
}
