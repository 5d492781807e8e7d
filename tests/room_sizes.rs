//! Issue 22's sizes, checked on every run: one concept per file shows in its length.
//!
//! - A node file (every `.rs` of the node adapters, `nodes/src/<stage>/`, but the folders'
//!   `mod.rs` and the crate's `lib.rs`) is params, ports, check and evaluate over the maths it
//!   imports: at most [`NODE_LINES`] lines without its `#[cfg(test)]` module.
//!
//! (No source file over 800 lines, the other half of the rule, is `tests/architecture.rs`'s.)
//!
//! The expectation is the issue's own rule; the measure is plain line counting of the files in
//! git's index (so a generated or ignored file never counts), with a file's test module found
//! as the `#[cfg(test)]` line that opens the file's last top-level `mod … {`.

use std::path::{Path, PathBuf};
use std::process::Command;

const NODE_LINES: usize = 300;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the CLI crate is one folder below the workspace")
        .to_path_buf()
}

/// The tracked `.rs` files (paths relative to the repository).
fn rust_files() -> Vec<PathBuf> {
    let out = Command::new("git")
        .args(["ls-files", "-z", "--", "*.rs"])
        .current_dir(repo())
        .output()
        .expect("git runs");
    assert!(out.status.success(), "git ls-files failed");
    out.stdout
        .split(|b| *b == 0)
        .filter(|p| !p.is_empty())
        .map(|p| PathBuf::from(String::from_utf8_lossy(p).into_owned()))
        .filter(|p| repo().join(p).is_file())
        .collect()
}

/// Lines of `text` before its top-level `#[cfg(test)]` module (all of them if it has none).
fn lines_without_tests(text: &str) -> usize {
    let lines: Vec<&str> = text.lines().collect();
    let test_mod = lines.windows(2).position(|w| {
        w[0].trim_end() == "#[cfg(test)]"
            && (w[1].starts_with("mod ") || w[1].starts_with("pub mod "))
            && w[1].trim_end().ends_with('{')
    });
    test_mod.unwrap_or(lines.len())
}

fn is_node_file(p: &Path) -> bool {
    let s = p.to_string_lossy();
    s.starts_with("nodes/src/")
        && p.components().count() == 4
        && !matches!(
            p.file_name().and_then(|n| n.to_str()),
            Some("mod.rs" | "lib.rs")
        )
}

#[test]
fn node_files_stay_within_their_size() {
    let mut problems = Vec::new();
    let files = rust_files();
    assert!(files.len() > 100, "found only {} .rs files", files.len());
    let mut nodes = 0;
    for p in &files {
        let text = std::fs::read_to_string(repo().join(p)).unwrap_or_default();
        if is_node_file(p) {
            nodes += 1;
            let n = lines_without_tests(&text);
            if n > NODE_LINES {
                problems.push(format!(
                    "{}: node file of {n} lines without its tests (at most {NODE_LINES})",
                    p.display()
                ));
            }
        }
    }
    assert!(nodes > 20, "found only {nodes} node files under nodes/src/");
    assert!(
        problems.is_empty(),
        "{} file(s) too long:\n{}",
        problems.len(),
        problems.join("\n")
    );
}

#[test]
fn the_counter_stops_at_the_test_module() {
    let text = "use a;\n\nfn f() {}\n\n#[cfg(test)]\nmod tests {\n    use super::*;\n}\n";
    assert_eq!(lines_without_tests(text), 4);
    assert_eq!(lines_without_tests("fn f() {}\n"), 1);
    // An attribute on something else is not the test module.
    assert_eq!(lines_without_tests("#[cfg(test)]\nuse b;\nfn g() {}\n"), 3);
    assert!(is_node_file(Path::new("nodes/src/colour/to_xyz.rs")));
    assert!(!is_node_file(Path::new("nodes/src/colour/mod.rs")));
    assert!(!is_node_file(Path::new("nodes/spectra/src/colour/xyz.rs")));
}
