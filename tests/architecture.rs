//! Issue 22's architecture rules, checked on every `cargo test --workspace`:
//!
//! 1. **No import circle between files or folders** of any workspace crate. Every `.rs` reachable
//!    from a crate root (`src/lib.rs`, `src/main.rs`, `src/bin/*.rs`) through `mod` declarations
//!    (`#[path]` included) is mapped to its module path, and each file's references to other
//!    modules of the same crate are collected: `use crate::a::B`, `use super::x`, `use self::x`,
//!    `use child::x` (a module the file declares), and the same paths in expressions and types
//!    (`crate::a::f()`, `super::B`, `alias::C` through a name a `use` brought in). Comments,
//!    strings and every item under `#[cfg(test)]` (the `mod tests { … }` blocks, `mod tests;`
//!    files) are ignored. A file *depends on* the file that defines what a path names; a path
//!    through a re-export (`pub use x::Y` in a hub) is followed to the file that defines `Y`.
//!    Rule for hubs: a file's `mod x;` declarations and its `pub use` / `pub(crate) use` items
//!    are *not* dependencies of that file (they only forward names), so a `mod.rs` or `lib.rs`
//!    that only declares and re-exports its children never forms a circle with them; a private
//!    `use`, or a path in code, is a dependency. Importing a module itself (`use crate::cache;`)
//!    is only a name: the paths through it (`cache::Key`) are the dependencies.
//!    - A **file circle** is a strongly connected set of ≥ 2 files (A uses B and B uses A, or
//!      longer).
//!    - A **folder circle** is the same between sibling modules, at least one of them a folder:
//!      a dependency of `a/x.rs` on `b/y/z.rs` is one of sibling `a/` on sibling `b/`
//!      (the children of their common ancestor); a dependency between a module and one of its
//!      ancestors is not one between siblings.
//!
//!    The failure message lists each circle as the file or folder paths in it, with one cycle
//!    through them. The circles in `nodes/` that another branch is fixing are tolerated only
//!    through [`KNOWN_CIRCLES_BEING_FIXED`]; every listed circle must still exist exactly as
//!    listed (a circle found inside a listed one is tolerated), so the list can only shrink.
//! 2. **The maths crates never depend on `specgraph-core`** (nor on `specgraph-nodes`), directly
//!    or through other crates: the maths crates are the workspace packages whose manifest lies
//!    under `nodes/` but which are not `specgraph-nodes`, and `specgraph-types` (`core/types`).
//!    Read from `cargo metadata`'s resolve graph, so transitive dependencies count.
//! 3. **No source file over 800 lines** (`.rs` anywhere in the workspace, tests included),
//!    but those of [`LONG_FILES_BEING_SPLIT`], which must each still be over, so that list too
//!    can only shrink.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

#[path = "architecture/circles.rs"]
mod circles;
#[path = "architecture/maths.rs"]
mod maths;
#[path = "architecture/modules.rs"]
mod modules;
#[path = "architecture/source.rs"]
mod source;

use circles::{crate_roots, target_circles, Circle};
use maths::maths_violations;
use modules::module_tree;

/// The circles in `nodes/` today, being removed by the restructure of `nodes/` (issue 22).
/// Each entry is one circle as reported: its members, sorted, joined by ` <-> `; a folder ends
/// in `/`. Remove an entry when its circle is gone (the test says so); never add one.
const KNOWN_CIRCLES_BEING_FIXED: &[&str] = &[];

/// Where circles are tolerated, through [`KNOWN_CIRCLES_BEING_FIXED`] only.
const BEING_RESTRUCTURED: &str = "nodes/";

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .expect("the workspace root exists")
}

fn cargo_metadata(root: &Path, no_deps: bool) -> serde_json::Value {
    let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    cmd.current_dir(root)
        .args(["metadata", "--format-version", "1"]);
    if no_deps {
        cmd.arg("--no-deps");
    }
    let out = cmd.output().expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "cargo metadata failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("cargo metadata prints JSON")
}

fn workspace_circles(root: &Path) -> Vec<Circle> {
    let meta = cargo_metadata(root, true);
    let read = |p: &Path| std::fs::read_to_string(root.join(p)).ok();
    let mut found = BTreeSet::new();
    for pkg in meta["packages"].as_array().expect("packages") {
        let manifest = PathBuf::from(pkg["manifest_path"].as_str().expect("manifest_path"));
        let dir = manifest
            .parent()
            .unwrap()
            .strip_prefix(root)
            .expect("a member inside the workspace")
            .to_path_buf();
        for r in crate_roots(&dir.join("src"), root) {
            found.extend(target_circles(&module_tree(&r, &read)));
        }
    }
    found.into_iter().collect()
}

#[test]
fn no_import_circles() {
    let found = workspace_circles(&workspace_root());
    let mut problems = Vec::new();
    let covered = |c: &Circle| {
        let members: BTreeSet<&str> = c.key.split(" <-> ").collect();
        KNOWN_CIRCLES_BEING_FIXED.iter().any(|k| {
            let known: BTreeSet<&str> = k.split(" <-> ").collect();
            members.is_subset(&known)
        })
    };
    for c in &found {
        let tolerated = c
            .key
            .split(" <-> ")
            .all(|m| m.starts_with(BEING_RESTRUCTURED))
            && covered(c);
        if !tolerated {
            problems.push(format!(
                "import circle: {}\n    through: {}",
                c.key, c.cycle
            ));
        }
    }
    for k in KNOWN_CIRCLES_BEING_FIXED {
        if !found.iter().any(|c| c.key == *k) {
            problems.push(format!(
                "KNOWN_CIRCLES_BEING_FIXED lists a circle that no longer exists as listed; \
                 remove or shrink the entry: {k}"
            ));
        }
    }
    assert!(
        problems.is_empty(),
        "{} problem(s):\n{}\n",
        problems.len(),
        problems.join("\n")
    );
}

#[test]
fn maths_crates_do_not_depend_on_core() {
    let root = workspace_root();
    let violations = maths_violations(&cargo_metadata(&root, false), &root);
    assert!(violations.is_empty(), "{}", violations.join("\n"));
}

fn in_memory(files: &[(&str, &str)]) -> Vec<Circle> {
    let map: BTreeMap<PathBuf, String> = files
        .iter()
        .map(|(p, s)| (PathBuf::from(p), s.to_string()))
        .collect();
    let read = |p: &Path| map.get(p).cloned();
    target_circles(&module_tree(Path::new("toy/src/lib.rs"), &read))
}

fn keys(c: &[Circle]) -> Vec<&str> {
    c.iter().map(|c| c.key.as_str()).collect()
}

#[test]
fn finds_a_file_circle_and_a_folder_circle() {
    let found = in_memory(&[
        ("toy/src/lib.rs", "pub mod a;\npub mod b;\npub mod c;\npub use a::Alpha;\n"),
        ("toy/src/a.rs", "use crate::b::Beta;\npub struct Alpha(Beta);\n"),
        // Through the root's re-export, in an expression, past a comment and a string.
        ("toy/src/b.rs", "// use crate::c::Gamma;\npub struct Beta;\nfn f() { let _ = \"crate::c::x\"; let _ = crate::Alpha::new(); }\n"),
        ("toy/src/c/mod.rs", "mod x;\nmod y;\npub use x::X;\n"),
        ("toy/src/c/x.rs", "pub struct X(super::y::Y);\n"),
        ("toy/src/c/y.rs", "use crate::d::D;\npub struct Y;\n"),
        // `c/` uses `d/`, one way only: not a circle.
        ("toy/src/d/mod.rs", "pub mod e;\n"),
    ]);
    assert_eq!(keys(&found), ["toy/src/a.rs <-> toy/src/b.rs"]);
    assert_eq!(
        found[0].cycle,
        "toy/src/a.rs -> toy/src/b.rs -> toy/src/a.rs"
    );

    let found = in_memory(&[
        ("toy/src/lib.rs", "mod p;\nmod q;\n"),
        ("toy/src/p/mod.rs", "pub mod one;\npub mod two;\n"),
        (
            "toy/src/p/one.rs",
            "use crate::q::three::T;\npub struct O;\n",
        ),
        ("toy/src/p/two.rs", "pub struct W;\n"),
        ("toy/src/q/mod.rs", "pub mod three;\npub mod four;\n"),
        (
            "toy/src/q/three.rs",
            "pub struct T;\n#[cfg(test)]\nmod tests { use crate::p::two::W; }\n",
        ),
        (
            "toy/src/q/four.rs",
            "use super::super::p::two;\nfn f() -> two::W { two::W }\n",
        ),
    ]);
    assert_eq!(keys(&found), ["toy/src/p/ <-> toy/src/q/"], "{found:?}");
}

#[test]
fn a_hub_that_only_reexports_is_not_a_circle() {
    let found = in_memory(&[
        ("toy/src/lib.rs", "pub mod graph;\npub use graph::{load::load, Graph};\n"),
        ("toy/src/graph/mod.rs", "mod load;\nmod model;\npub use model::Graph;\npub(crate) use self::load::*;\n"),
        ("toy/src/graph/model.rs", "pub struct Graph;\n"),
        ("toy/src/graph/load.rs", "use super::Graph;\nuse crate::graph;\npub fn load() -> Graph { let _ = graph::Graph; Graph }\n"),
    ]);
    assert!(found.is_empty(), "{found:?}");
    // A hub whose own code uses its child, which uses the hub: a circle.
    let found = in_memory(&[
        ("toy/src/lib.rs", "pub mod exec;\n"),
        (
            "toy/src/exec/mod.rs",
            "mod report;\npub struct Engine;\nfn f() { report::summary(); }\n",
        ),
        (
            "toy/src/exec/report.rs",
            "use super::Engine;\npub fn summary() {}\n",
        ),
    ]);
    assert_eq!(
        keys(&found),
        ["toy/src/exec/mod.rs <-> toy/src/exec/report.rs"]
    );
}

#[test]
fn maths_crates_that_reach_core_are_reported() {
    let root = Path::new("/ws");
    let meta = serde_json::json!({
        "workspace_members": ["core", "nodes", "spectra", "types"],
        "packages": [
            {"id": "core", "name": "specgraph-core", "manifest_path": "/ws/core/Cargo.toml", "dependencies": []},
            {"id": "nodes", "name": "specgraph-nodes", "manifest_path": "/ws/nodes/Cargo.toml", "dependencies": []},
            {"id": "spectra", "name": "specgraph-spectra", "manifest_path": "/ws/nodes/spectra/Cargo.toml",
             "dependencies": [{"name": "specgraph-types"}]},
            {"id": "types", "name": "specgraph-types", "manifest_path": "/ws/core/types/Cargo.toml",
             "dependencies": [{"name": "specgraph-core"}]}
        ],
        "resolve": {"nodes": [
            {"id": "core", "deps": []},
            {"id": "nodes", "deps": [{"pkg": "core"}, {"pkg": "spectra"}]},
            {"id": "spectra", "deps": [{"pkg": "types"}]},
            {"id": "types", "deps": [{"pkg": "core"}]}
        ]}
    });
    let v = maths_violations(&meta, root);
    assert_eq!(
        v,
        [
            "maths crate specgraph-spectra depends on specgraph-core: specgraph-spectra -> specgraph-types -> specgraph-core",
            "maths crate specgraph-types lists specgraph-core as a dependency",
            "maths crate specgraph-types depends on specgraph-core: specgraph-types -> specgraph-core",
        ]
    );
    // No maths crate yet: nothing to check.
    let meta = serde_json::json!({"workspace_members": ["core"], "packages": [
        {"id": "core", "name": "specgraph-core", "manifest_path": "/ws/core/Cargo.toml", "dependencies": []}],
        "resolve": {"nodes": [{"id": "core", "deps": []}]}});
    assert!(maths_violations(&meta, root).is_empty());
}

/// The source files over [`MAX_LINES`] today, in the parts being restructured on other branches
/// (issue 22). Remove an entry when its file is split (the test says so); never add one.
const LONG_FILES_BEING_SPLIT: &[&str] = &[];

/// Issue 22: no source file over ~800 lines (test files count too).
const MAX_LINES: usize = 800;

/// Every `.rs` file of the workspace (not `target/`, not hidden folders), relative to `root`.
fn rust_files(root: &Path, dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(root.join(dir)) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let rel = dir.join(&name);
        if e.path().is_dir() {
            let skip = name.starts_with('.') || (dir.as_os_str().is_empty() && name == "target");
            if !skip {
                rust_files(root, &rel, out);
            }
        } else if name.ends_with(".rs") {
            out.push(rel);
        }
    }
}

#[test]
fn no_source_file_is_over_800_lines() {
    let root = workspace_root();
    let mut files = Vec::new();
    rust_files(&root, Path::new(""), &mut files);
    let mut long: Vec<(String, usize)> = files
        .iter()
        .filter_map(|f| {
            let n = std::fs::read_to_string(root.join(f)).ok()?.lines().count();
            (n > MAX_LINES).then(|| (circles::slash(f), n))
        })
        .collect();
    long.sort();
    let mut problems: Vec<String> = long
        .iter()
        .filter(|(f, _)| !LONG_FILES_BEING_SPLIT.contains(&f.as_str()))
        .map(|(f, n)| {
            format!("{f}: {n} lines (at most {MAX_LINES}: split it, one concept per file)")
        })
        .collect();
    for k in LONG_FILES_BEING_SPLIT {
        if !long.iter().any(|(f, _)| f == k) {
            problems.push(format!(
                "LONG_FILES_BEING_SPLIT lists {k}, which is no longer over {MAX_LINES} lines; remove it"
            ));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
