//! End-to-end tests of the engine (issue: the engine): graphs run through the real CLI.
//! Each cache behaviour is asserted as a "which nodes re-ran" log, salsa-style. This file:
//! what runs and what it gives (re-runs, early cut-off, the stats JSON, thread counts, a
//! failed node); `engine_cache.rs` the disk cache seen from outside; `engine_commands.rs`
//! the other commands.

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
