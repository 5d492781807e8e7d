//! End-to-end tests of the engine (issue: the engine): graphs run through the real CLI.
//! Each cache behaviour is asserted as a "which nodes re-ran" log, salsa-style.

mod common;

use std::path::Path;

use common::*;

fn run_stats(dir: &Path, extra: &[&str]) -> (Run, Vec<(String, String)>) {
    run_with_stats(dir, "graphs/colorimetry.ron", extra)
}

#[test]
fn second_run_is_all_cached_and_an_illuminant_change_reruns_only_its_dependents() {
    let p = project();
    let (r, st) = run_stats(p.path(), &[]);
    r.ok();
    assert_eq!(st.len(), 5, "{st:?}");
    assert!(st.iter().all(|(_, s)| s == "computed"), "{st:?}");
    let table = p.path().join("out/colorimetry.csv");
    let first = std::fs::read(&table).unwrap();
    assert!(String::from_utf8_lossy(&first).starts_with("name,X,Y,Z,x,y,L,a,b"));

    let (r, st) = run_stats(p.path(), &[]);
    r.ok();
    assert!(st.iter().all(|(_, s)| s == "cached"), "{st:?}");

    // The shell eats the quotes of `illuminant.spec="A"`; the loader takes the bare word `A`
    // as the string it was meant to be.
    for spelling in ["illuminant.spec=A", "illuminant.spec=\"A\""] {
        let (r, st) = run_stats(p.path(), &["--set", spelling]);
        r.ok();
        assert_eq!(status_of(&st, "spectra"), "cached", "{spelling}");
        if spelling.ends_with('A') {
            assert_eq!(status_of(&st, "illuminant"), "computed", "{st:?}");
            assert_eq!(status_of(&st, "xyz"), "computed");
            assert_eq!(status_of(&st, "table"), "computed");
            assert_eq!(status_of(&st, "plot"), "computed");
        }
    }
    let under_a = std::fs::read(&table).unwrap();
    assert_ne!(first, under_a, "the table under A differs from D65's");
}

#[test]
fn stats_json_has_exactly_the_documented_shape() {
    let p = project();
    let stats = p.path().join("s.json");
    specgraph(
        p.path(),
        &[
            "run",
            "graphs/colorimetry.ron",
            "--stats-json",
            stats.to_str().unwrap(),
        ],
    )
    .ok();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let obj = v.as_object().unwrap();
    let mut keys: Vec<_> = obj.keys().cloned().collect();
    keys.sort();
    assert_eq!(keys, ["nodes", "total_ms"]);
    assert!(v["total_ms"].is_f64());
    for n in v["nodes"].as_array().unwrap() {
        let mut k: Vec<_> = n.as_object().unwrap().keys().cloned().collect();
        k.sort();
        assert_eq!(k, ["bytes", "id", "ms", "status", "type"]);
        assert!(n["ms"].is_f64() && n["bytes"].is_u64() && n["id"].is_string());
    }
    let spectra = v["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n["id"] == "spectra")
        .unwrap();
    // 24 patches × 81 wavelengths × 8 bytes.
    assert_eq!(spectra["bytes"].as_u64(), Some(24 * 81 * 8));
}

/// A CSV re-saved with the same numbers (other formatting) makes `spectra` re-run, but its
/// output is identical, so its dependents stay cached: early cut-off.
#[test]
fn resaving_a_csv_with_the_same_numbers_cuts_off_downstream() {
    let p = project();
    let g = p.path().join("graphs/csv.ron");
    std::fs::write(
        &g,
        r#"(
    nodes: [
        (id: "spectra", type: "spectra", params: (source: "csv:patches.csv")),
        (id: "illuminant", type: "illuminant", params: (spec: "D65")),
        (id: "xyz", type: "to_xyz", inputs: {"spectra": "spectra", "illuminant": "illuminant"}),
        (id: "table", type: "write_table", params: (path: "t.csv"), inputs: {"colours": "xyz"}),
    ],
)"#,
    )
    .unwrap();
    let csv = p.path().join("graphs/patches.csv");
    std::fs::write(&csv, "wavelength_nm,grey,red\n380,0.50,0.1\n780,0.50,0.9\n").unwrap();
    let stats = p.path().join("s.json");
    let run = || {
        specgraph(
            p.path(),
            &[
                "run",
                "graphs/csv.ron",
                "--stats-json",
                stats.to_str().unwrap(),
            ],
        )
        .ok();
        statuses(&stats)
    };
    assert!(run().iter().all(|(_, s)| s == "computed"));
    std::fs::write(
        &csv,
        "wavelength_nm,grey,red\n380,0.5,0.10\n780,0.5,0.90\n\n",
    )
    .unwrap();
    let st = run();
    assert_eq!(status_of(&st, "spectra"), "computed", "{st:?}");
    assert_eq!(status_of(&st, "xyz"), "cached", "{st:?}");
    assert_eq!(status_of(&st, "table"), "cached", "{st:?}");
    // A real change propagates.
    std::fs::write(&csv, "wavelength_nm,grey,red\n380,0.5,0.2\n780,0.5,0.9\n").unwrap();
    let st = run();
    assert_eq!(status_of(&st, "xyz"), "computed", "{st:?}");
}

/// Independent reference: the CIE 015 summation at 5 nm computed here from the raw CSV text
/// (no specgraph code), X = k Σ S R x̄, k = 100 / Σ S ȳ, with the 1 nm CMFs sub-sampled at the
/// 5 nm points as CIE 015 prescribes.
fn reference_xyz(illuminant: &str) -> Vec<(String, [f64; 3])> {
    fn read(file: &str) -> (Vec<String>, Vec<Vec<f64>>) {
        let text = std::fs::read_to_string(repo().join("nodes/spectra/data").join(file)).unwrap();
        let mut lines = text.lines();
        let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
        let rows = lines
            .filter(|l| !l.trim().is_empty())
            .map(|l| {
                l.split(',')
                    .map(|f| f.trim().parse::<f64>().unwrap())
                    .collect()
            })
            .collect();
        (header, rows)
    }
    let at = |rows: &Vec<Vec<f64>>, nm: f64, col: usize| -> f64 {
        rows.iter().find(|r| (r[0] - nm).abs() < 1e-9).unwrap()[col]
    };
    let (ih, irows) = read("illuminants_cie_A_C_D_ID_300_780_5nm.csv");
    let icol = ih.iter().position(|h| h == illuminant).unwrap();
    let (_, cmf) = read("cmfs_cie1931_2deg_360_830_1nm.csv");
    let (rh, rrows) = read("reflectance_colorchecker_n_ohta_380_780_5nm.csv");
    let wl: Vec<f64> = (0..81).map(|i| 380.0 + 5.0 * i as f64).collect();
    let k = 100.0
        / wl.iter()
            .map(|&w| at(&irows, w, icol) * at(&cmf, w, 2))
            .sum::<f64>();
    (1..rh.len())
        .map(|j| {
            let xyz = [1, 2, 3].map(|c| {
                k * wl
                    .iter()
                    .map(|&w| at(&irows, w, icol) * at(&rrows, w, j) * at(&cmf, w, c))
                    .sum::<f64>()
            });
            (rh[j].clone(), xyz)
        })
        .collect()
}

#[test]
fn colorchecker_xyz_under_d65_and_a_match_an_independent_cie015_sum() {
    let p = project();
    for ill in ["D65", "A"] {
        let set = format!("illuminant.spec=\"{ill}\"");
        specgraph(p.path(), &["run", "graphs/colorimetry.ron", "--set", &set]).ok();
        let table = std::fs::read_to_string(p.path().join("out/colorimetry.csv")).unwrap();
        let rows: Vec<Vec<&str>> = table
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect())
            .collect();
        let reference = reference_xyz(ill);
        assert_eq!(rows.len(), 24);
        for (row, (name, xyz)) in rows.iter().zip(&reference) {
            assert_eq!(row[0], name);
            for c in 0..3 {
                let got: f64 = row[1 + c].parse().unwrap();
                assert!(
                    (got - xyz[c]).abs() < 0.05,
                    "{ill} {name} channel {c}: {got} vs {}",
                    xyz[c]
                );
            }
        }
    }
}

#[test]
fn one_and_two_threads_give_bit_identical_outputs() {
    let p = project();
    specgraph(
        p.path(),
        &["run", "graphs/colorimetry.ron", "--no-cache", "-j", "1"],
    )
    .ok();
    let one = std::fs::read(p.path().join("out/colorimetry.csv")).unwrap();
    std::fs::remove_file(p.path().join("out/colorimetry.csv")).unwrap();
    specgraph(
        p.path(),
        &["run", "graphs/colorimetry.ron", "--no-cache", "-j", "2"],
    )
    .ok();
    let two = std::fs::read(p.path().join("out/colorimetry.csv")).unwrap();
    assert_eq!(one, two);
}

fn cache_entries(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    let v3 = dir.join("graphs/.specgraph-cache/v3");
    for d in std::fs::read_dir(&v3).unwrap().flatten() {
        // Entry folders only: not the temporary or blob folders, nor the size ledger.
        if d.file_name() == "tmp" || d.file_name() == "blobs" || !d.path().is_dir() {
            continue;
        }
        for f in std::fs::read_dir(d.path()).unwrap().flatten() {
            out.push(f.path());
        }
    }
    out.sort();
    out
}

#[test]
fn a_deleted_or_truncated_cache_entry_is_reported_recomputed_and_gives_the_same_bytes() {
    let p = project();
    specgraph(p.path(), &["run", "graphs/colorimetry.ron"]).ok();
    let table = p.path().join("out/colorimetry.csv");
    let reference = std::fs::read(&table).unwrap();
    let entries = cache_entries(p.path());
    assert_eq!(entries.len(), 5);

    // Truncate every entry: each is reported, deleted, recomputed.
    for e in &entries {
        let b = std::fs::read(e).unwrap();
        std::fs::write(e, &b[..b.len() / 2]).unwrap();
    }
    let r = specgraph(p.path(), &["run", "graphs/colorimetry.ron"]);
    r.ok();
    assert_eq!(
        r.stderr.matches("corrupt cache entry").count(),
        5,
        "{}",
        r.stderr
    );
    assert_eq!(std::fs::read(&table).unwrap(), reference);

    // Delete one entry: silently recomputed (a miss, not an error), same bytes.
    std::fs::remove_file(&cache_entries(p.path())[0]).unwrap();
    specgraph(p.path(), &["run", "graphs/colorimetry.ron"]).ok();
    assert_eq!(std::fs::read(&table).unwrap(), reference);

    // And now the cache is whole again: everything cached, nothing reported.
    let (r, st) = run_stats(p.path(), &[]);
    r.ok();
    assert!(st.iter().all(|(_, s)| s == "cached"), "{st:?}");
    assert!(!r.stderr.contains("warning"), "{}", r.stderr);
}

#[test]
fn a_sink_whose_file_was_deleted_or_changed_runs_again() {
    let p = project();
    specgraph(p.path(), &["run", "graphs/colorimetry.ron"]).ok();
    let table = p.path().join("out/colorimetry.csv");
    let reference = std::fs::read(&table).unwrap();
    std::fs::remove_file(&table).unwrap();
    let (r, st) = run_stats(p.path(), &[]);
    r.ok();
    assert_eq!(status_of(&st, "table"), "computed");
    assert_eq!(status_of(&st, "xyz"), "cached");
    assert_eq!(std::fs::read(&table).unwrap(), reference);
    std::fs::write(&table, "edited by hand").unwrap();
    let (_, st) = run_stats(p.path(), &[]);
    assert_eq!(status_of(&st, "table"), "computed");
    assert_eq!(std::fs::read(&table).unwrap(), reference);
}

#[test]
fn two_processes_sharing_one_cache_both_succeed_and_leave_it_valid() {
    let p = project();
    let cache = p.path().join("shared-cache");
    let spawn = |out: &str| {
        std::process::Command::new(bin())
            .current_dir(p.path())
            .args([
                "run",
                "graphs/colorimetry.ron",
                "--cache",
                cache.to_str().unwrap(),
                "--set",
                &format!("table.path=\"{out}\""),
            ])
            .output()
            .unwrap()
    };
    for round in 0..3 {
        let (a, b) = std::thread::scope(|s| {
            let a = s.spawn(|| spawn("../out/a.csv"));
            let b = s.spawn(|| spawn("../out/b.csv"));
            (a.join().unwrap(), b.join().unwrap())
        });
        assert!(
            a.status.success(),
            "round {round}: {}",
            String::from_utf8_lossy(&a.stderr)
        );
        assert!(
            b.status.success(),
            "round {round}: {}",
            String::from_utf8_lossy(&b.stderr)
        );
        assert!(!String::from_utf8_lossy(&a.stderr).contains("corrupt"));
        assert!(!String::from_utf8_lossy(&b.stderr).contains("corrupt"));
    }
    assert_eq!(
        std::fs::read(p.path().join("out/a.csv")).unwrap(),
        std::fs::read(p.path().join("out/b.csv")).unwrap()
    );
    let r = specgraph(
        p.path(),
        &["cache", "stats", "--cache", cache.to_str().unwrap()],
    );
    r.ok();
    // spectra, illuminant, xyz and plot are shared; each table path is its own entry.
    assert!(r.stdout.contains(": 6 entries"), "{}", r.stdout);
}

#[test]
fn a_failed_node_fails_only_its_dependents() {
    let p = project();
    std::fs::write(
        p.path().join("graphs/branches.ron"),
        r#"(
    nodes: [
        (id: "good", type: "spectra"),
        (id: "bad", type: "spectra", params: (source: "csv:missing.csv")),
        (id: "d65", type: "illuminant"),
        (id: "xyz_good", type: "to_xyz", inputs: {"spectra": "good", "illuminant": "d65"}),
        (id: "xyz_bad", type: "to_xyz", inputs: {"spectra": "bad", "illuminant": "d65"}),
        (id: "t_good", type: "write_table", params: (path: "good.csv"), inputs: {"colours": "xyz_good"}),
        (id: "t_bad", type: "write_table", params: (path: "bad.csv"), inputs: {"colours": "xyz_bad"}),
    ],
)"#,
    )
    .unwrap();
    let stats = p.path().join("s.json");
    let r = specgraph(
        p.path(),
        &[
            "run",
            "graphs/branches.ron",
            "--stats-json",
            stats.to_str().unwrap(),
        ],
    );
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("missing.csv"), "{}", r.stderr);
    let st = statuses(&stats);
    assert_eq!(status_of(&st, "bad"), "failed");
    assert_eq!(status_of(&st, "xyz_bad"), "skipped");
    assert_eq!(status_of(&st, "t_bad"), "skipped");
    assert_eq!(status_of(&st, "t_good"), "computed");
    assert!(p.path().join("graphs/good.csv").exists());
    assert!(!p.path().join("graphs/bad.csv").exists());
    // The good branch was cached despite the failure.
    let r = specgraph(
        p.path(),
        &[
            "run",
            "graphs/branches.ron",
            "--stats-json",
            stats.to_str().unwrap(),
        ],
    );
    assert_eq!(r.code, 1);
    let st = statuses(&stats);
    assert_eq!(status_of(&st, "t_good"), "cached");
    assert_eq!(status_of(&st, "xyz_good"), "cached");
}

#[test]
fn cache_clear_removes_entries() {
    let p = project();
    specgraph(p.path(), &["run", "graphs/colorimetry.ron"]).ok();
    let r = specgraph(
        p.path(),
        &[
            "cache",
            "clear",
            "--older-than",
            "1",
            "graphs/colorimetry.ron",
        ],
    );
    r.ok();
    assert!(r.stdout.contains("removed 0 entries"), "{}", r.stdout);
    let r = specgraph(p.path(), &["cache", "clear", "graphs/colorimetry.ron"]);
    r.ok();
    assert!(r.stdout.contains("removed 5 entries"), "{}", r.stdout);
    let (_, st) = run_stats(p.path(), &[]);
    assert!(st.iter().all(|(_, s)| s == "computed"));
}

/// `cache stats` of the graph's cache: (entries, bytes, cap in bytes).
fn cache_stats(dir: &Path, extra: &[&str]) -> (u64, u64, u64) {
    let mut args = vec!["cache", "stats", "graphs/colorimetry.ron"];
    args.extend_from_slice(extra);
    let r = specgraph(dir, &args);
    r.ok();
    // "<dir>: N entries, 51.1 KiB of a 10.0 GiB cap (B of C bytes), …"
    let n = r
        .stdout
        .split(": ")
        .nth(1)
        .and_then(|t| t.split(' ').next());
    let exact = r
        .stdout
        .split('(')
        .nth(1)
        .and_then(|t| t.split(" bytes)").next());
    let bc: Vec<u64> = exact
        .map(|t| t.split(" of ").filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_default();
    match (n.and_then(|n| n.parse().ok()), bc.as_slice()) {
        (Some(n), [b, c]) => (n, *b, *c),
        _ => panic!("unexpected stats line: {}", r.stdout),
    }
}

#[test]
fn a_run_over_the_cache_cap_evicts_least_recently_used_entries_and_stays_valid() {
    let p = project();
    run_stats(p.path(), &[]).0.ok();
    let (n, full, cap) = cache_stats(p.path(), &[]);
    assert_eq!(n, 5);
    assert_eq!(cap, 10 << 30, "the default cap is 10 GiB");
    // A cap of 60 % of what the run writes: it cannot keep everything.
    let cap_bytes = full * 6 / 10;
    let cap_arg = cap_bytes.to_string();
    std::fs::remove_dir_all(p.path().join("graphs/.specgraph-cache")).unwrap();
    let table = std::fs::read(p.path().join("out/colorimetry.csv")).unwrap();
    let (r, st) = run_stats(p.path(), &["--cache-size", &cap_arg]);
    r.ok();
    assert!(st.iter().all(|(_, s)| s == "computed"));
    let (n, bytes, cap) = cache_stats(p.path(), &["--cache-size", &cap_arg]);
    assert!(n < 5, "some entries were evicted");
    assert!(n >= 1, "not all: the cap holds some of them");
    assert_eq!(cap, cap_bytes);
    assert!(bytes <= cap, "{bytes} > {cap}");
    // What is left is whole: the next run reads it without a warning and gives the same table.
    // (That run has the default cap: under the small one its own first writes would evict the
    // oldest survivors before it reads them, as LRU does with a working set above its cap.)
    let (r, st) = run_stats(p.path(), &[]);
    r.ok();
    assert!(!r.stderr.contains("corrupt"), "{}", r.stderr);
    assert!(st.iter().any(|(_, s)| s == "cached"), "{st:?}");
    assert_eq!(
        std::fs::read(p.path().join("out/colorimetry.csv")).unwrap(),
        table
    );
    // Sizes with units, as sccache's; a cap that is not a size is a clear error.
    let (_, _, cap) = cache_stats(p.path(), &["--cache-size", "1.5K"]);
    assert_eq!(cap, 1536);
    let r = specgraph(
        p.path(),
        &["run", "graphs/colorimetry.ron", "--cache-size", "lots"],
    );
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("cache size `lots`"), "{}", r.stderr);
}

/// One broken graph per problem kind of the loader: exit code 2, the node id and line:column.
#[test]
fn broken_graphs_name_the_node_and_the_line_and_column() {
    let p = project();
    let cases: &[(&str, &str, &str)] = &[
        (
            "syntax",
            "(\n    nodes: [\n        (id: \"a\", type: \"spectra\"\n    ],\n)\n",
            "syntax.ron:4:",
        ),
        (
            "duplicate",
            "(\n    nodes: [\n        (id: \"a\", type: \"spectra\"),\n        (id: \"a\", type: \"illuminant\"),\n    ],\n)\n",
            "duplicate.ron:4:",
        ),
        (
            "unknown_type",
            "(\n    nodes: [\n        (id: \"a\", type: \"spectrum\"),\n    ],\n)\n",
            "unknown_type.ron:3:",
        ),
        (
            "unknown_port",
            "(\n    nodes: [\n        (id: \"s\", type: \"spectra\"),\n        (id: \"i\", type: \"illuminant\"),\n        (id: \"x\", type: \"to_xyz\", inputs: {\"spectra\": \"s\", \"illuminant\": \"i\", \"observer\": \"s\"}),\n    ],\n)\n",
            "unknown_port.ron:5:",
        ),
        (
            "missing_input",
            "(\n    nodes: [\n        (id: \"s\", type: \"spectra\"),\n        (id: \"x\", type: \"to_xyz\", inputs: {\"spectra\": \"s\"}),\n    ],\n)\n",
            "missing_input.ron:4:",
        ),
        (
            "type_mismatch",
            "(\n    nodes: [\n        (id: \"s\", type: \"spectra\"),\n        (id: \"x\", type: \"to_xyz\", inputs: {\"spectra\": \"s\", \"illuminant\": \"s\"}),\n    ],\n)\n",
            "type_mismatch.ron:4:",
        ),
        (
            "cycle",
            "(\n    nodes: [\n        (id: \"i\", type: \"illuminant\"),\n        (id: \"x\", type: \"to_xyz\", inputs: {\"spectra\": \"y\", \"illuminant\": \"i\"}),\n        (id: \"y\", type: \"to_xyz\", inputs: {\"spectra\": \"x\", \"illuminant\": \"i\"}),\n    ],\n)\n",
            "cycle.ron:",
        ),
        (
            "bad_param",
            "(\n    nodes: [\n        (id: \"i\", type: \"illuminant\", params: (spec: \"D65\", colour: 3)),\n    ],\n)\n",
            "bad_param.ron:3:",
        ),
        (
            "mistyped_param",
            "(\n    nodes: [\n        (id: \"i\", type: \"illuminant\",\n         params: (spec: 65)),\n    ],\n)\n",
            "mistyped_param.ron:4:",
        ),
    ];
    for (name, text, location) in cases {
        let file = format!("graphs/{name}.ron");
        std::fs::write(p.path().join(&file), text).unwrap();
        for cmd in ["validate", "run"] {
            let r = specgraph(p.path(), &[cmd, &file]);
            assert_eq!(r.code, 2, "{name} {cmd}: {}", r.stderr);
            assert!(
                r.stderr.contains(location),
                "{name}: want `{location}` in\n{}",
                r.stderr
            );
            assert!(!r.stderr.contains("panicked"), "{name}: {}", r.stderr);
            if *name != "syntax" {
                assert!(
                    r.stderr.contains("node `"),
                    "{name}: no node id in\n{}",
                    r.stderr
                );
            }
        }
    }
    // Several problems in one file are all reported.
    std::fs::write(
        p.path().join("graphs/many.ron"),
        "(\n    nodes: [\n        (id: \"a\", type: \"spectrum\"),\n        (id: \"b\", type: \"illuminant\", params: (spec: 1)),\n        (id: \"c\", type: \"to_xyz\", inputs: {\"spectra\": \"nowhere\"}),\n        (id: \"c\", type: \"spectra\"),\n    ],\n)\n",
    )
    .unwrap();
    let r = specgraph(p.path(), &["validate", "graphs/many.ron"]);
    assert_eq!(r.code, 2);
    for want in ["many.ron:3:", "many.ron:4:", "many.ron:5:", "many.ron:6:"] {
        assert!(r.stderr.contains(want), "want `{want}` in\n{}", r.stderr);
    }
    assert!(r.stderr.contains("did you mean `spectra`"), "{}", r.stderr);
}

#[test]
fn nodes_lists_every_builtin_with_ports_and_params() {
    let r = specgraph(&repo(), &["nodes", "--json"]);
    r.ok();
    let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    let names: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["type_name"].as_str().unwrap())
        .collect();
    for n in ["spectra", "illuminant", "to_xyz", "write_table"] {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }
    let text = specgraph(&repo(), &["nodes"]);
    text.ok();
    assert!(
        text.stdout.contains("params: (spec:\"D65\""),
        "{}",
        text.stdout
    );
}

#[test]
fn dot_draws_every_node_and_edge() {
    let r = specgraph(&repo(), &["dot", "graphs/colorimetry.ron"]);
    r.ok();
    assert!(r.stdout.starts_with("digraph"), "{}", r.stdout);
    for id in ["spectra", "illuminant", "xyz", "table", "plot"] {
        assert!(
            r.stdout.contains(&format!("label=\"{id}\\n")),
            "{id}: {}",
            r.stdout
        );
    }
    assert_eq!(r.stdout.matches("->").count(), 4, "{}", r.stdout);
}

#[test]
fn watch_reruns_only_what_a_saved_edit_changed() {
    use std::io::{BufRead, BufReader};
    let p = project();
    let graph = p.path().join("graphs/colorimetry.ron");
    let mut child = std::process::Command::new(bin())
        .current_dir(p.path())
        .args(["watch", "graphs/colorimetry.ron", "--max-runs", "2"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let mut seen = Vec::new();
    // First run: everything computed; then it waits for a save.
    for line in lines.by_ref() {
        let line = line.unwrap();
        seen.push(line.clone());
        if line.starts_with("watching") {
            break;
        }
    }
    assert!(
        seen.iter()
            .any(|l| l.starts_with("[run 1] re-ran: spectra, illuminant, xyz, table, plot")),
        "{seen:?}"
    );
    // Nothing happens while nothing changes: the watcher's own reading of the graph file must
    // not count as a save (it once did, and every run triggered the next).
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let text = std::fs::read_to_string(&graph).unwrap();
    std::fs::write(&graph, text.replace("spec: \"D65\"", "spec: \"A\"")).unwrap();
    let mut second = None;
    for line in lines.by_ref() {
        let line = line.unwrap();
        if line.starts_with("[run 2]") {
            second = Some(line);
            break;
        }
    }
    let status = child.wait().unwrap();
    assert!(status.success());
    assert_eq!(
        second.as_deref(),
        Some("[run 2] re-ran: illuminant, xyz, table, plot")
    );
}

/// graphs/paper.ron at a test size whose render (64×48, 6 bands: 73 728 bytes) is a blob.
const PAPER_SMALL: &[&str] = common::PAPER_SMALL_TRACE;
const RENDER_BYTES: u64 = 64 * 48 * 6 * 4;

fn paper(dir: &Path, extra: &[&str]) -> Run {
    let mut args = vec!["run", "graphs/paper.ron"];
    args.extend_from_slice(PAPER_SMALL);
    args.extend_from_slice(PAPER_SMALL_CAPTURE);
    args.extend_from_slice(extra);
    specgraph(dir, &args)
}

/// Every file under `dir` with extension `ext` (temporary files and `tmp/` excluded).
fn walk(dir: &Path, ext: &str) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n != "tmp") {
                out.extend(walk(&p, ext));
            }
        } else if p.extension().is_some_and(|x| x == ext) {
            out.push(p);
        }
    }
    out.sort();
    out
}

/// Check a cache folder from the outside: every entry passes its checksum and refers only to
/// blobs that are there, and every blob's content has the hash it is named by. Returns
/// (entries, blob hash → number of entries referring to it).
fn validate_cache(cache: &Path) -> (usize, std::collections::BTreeMap<String, usize>) {
    use specgraph_core::cache::{entry, Hash};
    let mut refs = std::collections::BTreeMap::new();
    for b in walk(cache, "blob") {
        let name = b.file_stem().unwrap().to_str().unwrap().to_string();
        let bytes = std::fs::read(&b).unwrap();
        assert_eq!(
            Hash::of(&bytes).hex(),
            name,
            "blob {} is corrupt",
            b.display()
        );
        refs.insert(name, 0);
    }
    let entries = walk(cache, "entry");
    for e in &entries {
        let key = Hash::from_hex(e.file_stem().unwrap().to_str().unwrap()).unwrap();
        let parsed = entry::parse(std::fs::read(e).unwrap(), &key)
            .unwrap_or_else(|why| panic!("entry {} is corrupt: {why}", e.display()));
        for r in parsed.blobs() {
            let n = refs
                .get_mut(&r.hash.hex())
                .unwrap_or_else(|| panic!("entry {} refers to a missing blob", e.display()));
            *n += 1;
        }
    }
    (entries.len(), refs)
}

fn dir_bytes(dir: &Path) -> u64 {
    walk(dir, "entry")
        .iter()
        .chain(&walk(dir, "blob"))
        .map(|p| std::fs::metadata(p).unwrap().len())
        .sum()
}

#[test]
fn the_render_is_stored_once_and_a_relight_writes_no_pixels() {
    let p = project_with("paper.ron");
    let cache = p.path().join("graphs/.specgraph-cache");
    paper(p.path(), &[]).ok();
    let (_, refs) = validate_cache(&cache);
    // The render's pixels: one blob, shared by the render and its four deferred Step B
    // outputs (wiener_estimate, illuminant_multiply, to_xyz, display compose maps onto it).
    let render: Vec<_> = walk(&cache, "blob")
        .into_iter()
        .filter(|b| std::fs::metadata(b).unwrap().len() == RENDER_BYTES)
        .collect();
    assert_eq!(render.len(), 1, "{render:?}");
    let hex = render[0].file_stem().unwrap().to_str().unwrap();
    assert_eq!(refs[hex], 5, "{refs:?}");

    // `cache stats` counts the blobs apart from the entries.
    let r = specgraph(p.path(), &["cache", "stats", "graphs/paper.ron"]);
    r.ok();
    let want = format!(
        ": {} entries, {} blobs of ",
        walk(&cache, "entry").len(),
        walk(&cache, "blob").len()
    );
    assert!(r.stdout.contains(&want), "{want} in {}", r.stdout);

    // A relight writes entries only, each far smaller than the pixels.
    let blobs_before = walk(&cache, "blob");
    let before = dir_bytes(&cache);
    let entries_before = walk(&cache, "entry");
    paper(p.path(), &["--set", "illuminant.spec=\"A\""]).ok();
    assert_eq!(walk(&cache, "blob"), blobs_before, "no blob written");
    let grown = dir_bytes(&cache) - before;
    let new: Vec<_> = walk(&cache, "entry")
        .into_iter()
        .filter(|e| !entries_before.contains(e))
        .collect();
    let new_bytes: u64 = new
        .iter()
        .map(|e| std::fs::metadata(e).unwrap().len())
        .sum();
    assert_eq!(grown, new_bytes, "only new entries");
    assert!(!new.is_empty());
    for e in &new {
        let len = std::fs::metadata(e).unwrap().len();
        assert!(len < RENDER_BYTES / 2, "{}: {len} bytes", e.display());
    }
    validate_cache(&cache);
}

#[test]
fn a_corrupt_or_missing_blob_is_reported_deleted_and_recomputed_to_the_same_bytes() {
    let q = project_with("paper.ron");
    paper(q.path(), &["--no-cache", "--set", "illuminant.spec=\"A\""]).ok();
    let want_a = std::fs::read(q.path().join("out/paper.png")).unwrap();
    paper(q.path(), &["--no-cache", "--set", "illuminant.spec=\"F2\""]).ok();
    let want_f2 = std::fs::read(q.path().join("out/paper.png")).unwrap();

    let p = project_with("paper.ron");
    let cache = p.path().join("graphs/.specgraph-cache");
    paper(p.path(), &[]).ok();
    let render = walk(&cache, "blob")
        .into_iter()
        .find(|b| std::fs::metadata(b).unwrap().len() == RENDER_BYTES)
        .unwrap();
    // Corrupt: found when a relight decodes the render, reported, deleted and recomputed.
    let mut b = std::fs::read(&render).unwrap();
    b[100] ^= 0x10;
    std::fs::write(&render, &b).unwrap();
    let r = paper(p.path(), &["--set", "illuminant.spec=\"A\""]);
    r.ok();
    assert!(r.stderr.contains("corrupt cache blob"), "{}", r.stderr);
    assert!(r.stderr.contains("deleted and recomputed"), "{}", r.stderr);
    assert_eq!(
        std::fs::read(p.path().join("out/paper.png")).unwrap(),
        want_a
    );
    validate_cache(&cache);

    // Missing: every entry that refers to it is a miss, reported and recomputed.
    std::fs::remove_file(&render).unwrap();
    let r = paper(p.path(), &["--set", "illuminant.spec=\"F2\""]);
    r.ok();
    assert!(r.stderr.contains("is missing"), "{}", r.stderr);
    assert_eq!(
        std::fs::read(p.path().join("out/paper.png")).unwrap(),
        want_f2
    );
    validate_cache(&cache);

    // Whole again: a new illuminant finds Step A cached, with nothing to report.
    let stats = p.path().join("s.json");
    let r = paper(
        p.path(),
        &[
            "--set",
            "illuminant.spec=\"A\"",
            "--stats-json",
            stats.to_str().unwrap(),
        ],
    );
    r.ok();
    assert!(!r.stderr.contains("warning"), "{}", r.stderr);
    assert_eq!(status_of(&statuses(&stats), "trace"), "cached");
    assert_eq!(
        std::fs::read(p.path().join("out/paper.png")).unwrap(),
        want_a
    );
}

#[test]
fn a_run_killed_at_random_moments_while_it_writes_blobs_leaves_a_valid_cache() {
    let p = project_with("paper.ron");
    let cache = p.path().join("graphs/.specgraph-cache");
    let q = project_with("paper.ron");
    let t = std::time::Instant::now();
    paper(q.path(), &["--no-cache"]).ok();
    let full = t.elapsed();
    let want = std::fs::read(q.path().join("out/paper.png")).unwrap();
    let mut args = vec!["run", "graphs/paper.ron"];
    args.extend_from_slice(PAPER_SMALL);
    args.extend_from_slice(PAPER_SMALL_CAPTURE);
    // Moments spread over a whole run (a fixed pseudo-random sequence, so a failure
    // reproduces), each run going on from what the killed ones left.
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut killed_running = 0;
    for round in 0..8 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let at = full.mul_f64((x % 1000) as f64 / 1000.0);
        // Every other round starts from an empty cache, so that blobs are being written.
        if round % 2 == 0 {
            let _ = std::fs::remove_dir_all(&cache);
        }
        let mut child = std::process::Command::new(bin())
            .current_dir(p.path())
            .args(&args)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(at);
        killed_running += usize::from(child.try_wait().unwrap().is_none());
        child.kill().unwrap(); // SIGKILL on Unix
        child.wait().unwrap();
        validate_cache(&cache);
    }
    assert!(
        killed_running >= 3,
        "only {killed_running} kills landed inside a run"
    );
    let r = specgraph(p.path(), &args);
    r.ok();
    assert!(!r.stderr.contains("corrupt"), "{}", r.stderr);
    assert_eq!(std::fs::read(p.path().join("out/paper.png")).unwrap(), want);
    let (entries, refs) = validate_cache(&cache);
    assert!(
        entries >= 20 && refs.values().any(|&n| n == 5),
        "{entries} {refs:?}"
    );
}
