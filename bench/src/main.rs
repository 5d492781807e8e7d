//! `specgraph-bench [SECTION…]`: prints every benchmark figure the issues ask for, each with the
//! baseline it is compared to, measured in the same run (the machines are shared and noisy, so
//! a ratio is the figure that means something). Sections: `engine`, `evaluate` (regenerates the
//! colour evaluation and its docs; `evaluate --check` compares a fresh run with the docs) —
//! default: all (`evaluate` without `--check` is not part of `all`: it rewrites files).
//!
//! Run with `cargo run --release -p specgraph-bench -- [engine]`.

mod engine;
mod evaluate;
mod timing;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let all = args.is_empty() || args.iter().any(|a| a == "all");
    let want = |s: &str| all || args.iter().any(|a| a == s);
    let mut ran = false;
    if want("engine") {
        engine::run();
        ran = true;
    }
    if args.iter().any(|a| a == "evaluate") {
        evaluate::run(args.iter().any(|a| a == "--check"));
        ran = true;
    }
    if !ran {
        eprintln!("unknown section(s) {args:?}; sections: engine, evaluate [--check], all");
        std::process::exit(2);
    }
}
