//! End-to-end tests of what the CLI leaves behind (issues 14 and 15): every command ends
//! quietly when its reader goes away (`specgraph nodes | head -1`), and every file a run
//! writes — outputs and cache entries — has the mode the user's umask gives a new file.

#![cfg(unix)]

mod common;

use std::io::{BufRead, BufReader};
use std::os::unix::fs::PermissionsExt;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use common::*;

/// The commands that print to stdout, run in a project holding `graphs/colorimetry.ron` (run
/// once first, so `cache stats` has a cache). `relight` of a missing file is an error case:
/// its stdout is empty and it must keep its own exit code.
fn commands() -> Vec<Vec<&'static str>> {
    vec![
        vec!["nodes"],
        vec!["nodes", "--json"],
        vec!["--help"],
        vec!["dot", "graphs/colorimetry.ron"],
        vec!["validate", "graphs/colorimetry.ron"],
        vec!["run", "graphs/colorimetry.ron"],
        vec!["run", "graphs/colorimetry.ron", "--no-cache"],
        vec!["cache", "stats", "graphs/colorimetry.ron"],
        vec![
            "relight",
            "missing.exr",
            "--illuminant",
            "D65",
            "-o",
            "x.png",
        ],
    ]
}

/// Run `args` with stdout connected to a pipe: the reader reads one line and closes its end
/// (what `head -1` does) when `read_one`, else the read end is closed before the command starts
/// (so every write fails: the deterministic worst case). Returns the status and stderr.
fn run_into_closed_pipe(
    dir: &Path,
    args: &[&str],
    read_one: bool,
) -> (std::process::ExitStatus, String) {
    let mut cmd = Command::new(bin());
    cmd.current_dir(dir).args(args).stderr(Stdio::piped());
    let mut child = if read_one {
        cmd.stdout(Stdio::piped()).spawn().unwrap()
    } else {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        cmd.stdout(writer).spawn().unwrap()
    };
    if let Some(out) = child.stdout.take() {
        let mut line = String::new();
        let _ = BufReader::new(out).read_line(&mut line);
        // Dropping the reader closes the pipe's read end.
    }
    let out = child.wait_with_output().unwrap();
    (
        out.status,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn every_command_piped_into_head_ends_quietly() {
    let p = project();
    specgraph(p.path(), &["run", "graphs/colorimetry.ron"]).ok();
    for args in commands() {
        // The exit code with a reader that stays: what a closed pipe must not change, except
        // into SIGPIPE's (141 in a shell).
        let normal = specgraph(p.path(), &args).code;
        for read_one in [false, true] {
            let (status, stderr) = run_into_closed_pipe(p.path(), &args, read_one);
            let quiet = status.code() == Some(normal) || status.signal() == Some(13);
            assert!(
                quiet,
                "`specgraph {}` (read_one {read_one}): {status:?}, normally {normal}\n{stderr}",
                args.join(" ")
            );
            for bad in ["panicked", "backtrace", "Broken pipe"] {
                assert!(
                    !stderr.contains(bad),
                    "`specgraph {}`: {bad}\n{stderr}",
                    args.join(" ")
                );
            }
        }
    }
}

/// Under umask 022 and 027 every output and cache entry gets 0644 and 0640: the mode
/// `0o666 & !umask` that `touch` (and `cp`, image tools) give a new file, not the temporary
/// file's 0600.
#[test]
fn every_written_output_and_cache_entry_has_the_umasks_mode() {
    for (umask, mode) in [("022", 0o644), ("027", 0o640)] {
        let p = project();
        let before = files_under(p.path());
        let script = format!(
            "umask {umask} && exec \"$0\" run graphs/colorimetry.ron --stats-json stats.json"
        );
        let st = Command::new("sh")
            .current_dir(p.path())
            .args(["-c", &script])
            .arg(bin())
            .status()
            .unwrap();
        assert!(st.success());
        let written: Vec<PathBuf> = files_under(p.path())
            .into_iter()
            .filter(|f| !before.contains(f))
            .collect();
        let entries = written
            .iter()
            .filter(|f| f.extension().is_some_and(|e| e == "entry"))
            .count();
        assert!(entries >= 5, "the run cached its nodes: {written:?}");
        assert!(written.iter().any(|f| f.ends_with("out/colorimetry.csv")));
        assert!(written.iter().any(|f| f.ends_with("stats.json")));
        for f in &written {
            let got = std::fs::metadata(f).unwrap().permissions().mode() & 0o777;
            assert_eq!(got, mode, "{}: {got:o} under umask {umask}", f.display());
        }
    }
}

/// `validate` checks the files params name without running anything: a missing CSV and a glob
/// matching nothing are located errors (line:col of the string naming them), exit 2; once the
/// files exist the same graph validates.
#[test]
fn validate_reports_missing_files_at_the_param_that_names_them() {
    let d = tempfile::tempdir().unwrap();
    let graph = "(\n    nodes: [\n        (id: \"paint\", type: \"spectra\", params: (source: \"csv:paint.csv\")),\n        (id: \"shots\", type: \"load_exposures\", params: (paths: [\"shots/*.jpg\"])),\n    ],\n)\n";
    std::fs::write(d.path().join("g.ron"), graph).unwrap();
    let r = specgraph(d.path(), &["validate", "g.ron"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    // Column of `"csv:paint.csv"` on line 3, and of `"shots/*.jpg"` on line 4 (1-based).
    let c3 = graph.lines().nth(2).unwrap().find("\"csv:").unwrap() + 1;
    // (`"shots` first appears as the node id: the pattern is the one after `[`.)
    let c4 = graph.lines().nth(3).unwrap().find("[\"shots").unwrap() + 2;
    assert!(
        r.stderr.contains(&format!(
            "g.ron:3:{c3}: error[missing-file]: node `paint`: cannot read"
        )),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr.contains(&format!(
            "g.ron:4:{c4}: error[missing-file]: node `shots`: cannot read"
        )) && r.stderr.contains("no file matches this pattern; ")
            && r.stderr.contains("shots does not exist"),
        "{}",
        r.stderr
    );
    assert_eq!(r.stderr.matches("cannot read").count(), 2, "{}", r.stderr);
    // With the files there, the graph validates (a spectral CSV must also parse, issue 28; an
    // image's contents are the run's business).
    std::fs::write(
        d.path().join("paint.csv"),
        "wavelength_nm,a\n380,0.5\n780,0.5\n",
    )
    .unwrap();
    std::fs::create_dir_all(d.path().join("shots")).unwrap();
    std::fs::write(d.path().join("shots/a.jpg"), b"x").unwrap();
    specgraph(d.path(), &["validate", "g.ron"]).ok();
    // Issue 24: a reflectance table in percent parses but is refused, before the run, with
    // the remedy; the exit code is the validation failure's.
    std::fs::write(
        d.path().join("paint.csv"),
        "wavelength_nm,a\n380,50\n780,40\n",
    )
    .unwrap();
    let r = specgraph(d.path(), &["validate", "g.ron"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("error[bad-file]")
            && r.stderr.contains("paint.csv:2: sample `a` is 50")
            && r.stderr.contains("scale: 0.01"),
        "{}",
        r.stderr
    );
}

/// Issue 28: `optimise_bands` trains and validates on a user's spectra (`csv:`), and
/// `validate` refuses, before anything runs, a set that does not exist, a file that does not
/// parse as a spectral CSV, and a shipped name that does not exist (with the nearest name).
#[test]
fn validate_refuses_bad_optimise_bands_sets_before_the_run() {
    let d = tempfile::tempdir().unwrap();
    let graph = |training: &str, held_out: &str| {
        format!(
            "(nodes: [(id: \"bands\", type: \"optimise_bands\", params: (bands: 3, \
             training: [\"{training}\"], held_out: [\"{held_out}\"], pairs: 10, triples: 10, \
             max_iters: 20, restarts: 0, exclude_colorchecker: false))])\n"
        )
    };
    let validate = |g: String| {
        std::fs::write(d.path().join("g.ron"), g).unwrap();
        specgraph(d.path(), &["validate", "g.ron"])
    };
    let r = validate(graph("csv:mine.csv", "cri_tcs"));
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("error[missing-file]") && r.stderr.contains("mine.csv"),
        "{}",
        r.stderr
    );
    std::fs::write(d.path().join("mine.csv"), "not,a\nspectral table\n").unwrap();
    let r = validate(graph("csv:mine.csv", "cri_tcs"));
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("error[bad-file]") && r.stderr.contains("mine.csv"),
        "{}",
        r.stderr
    );
    let r = validate(graph("cri_tcs", "ces98"));
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("held_out `ces98`") && r.stderr.contains("ces99"),
        "{}",
        r.stderr
    );
    // A good CSV of the user's own validates and runs: its spectra are what the report
    // counts (four samples, no products drawn from a set this small beyond the asked ones).
    std::fs::write(
        d.path().join("mine.csv"),
        "wavelength_nm,a,b,c,d\n380,0.1,0.8,0.3,0.5\n580,0.5,0.2,0.6,0.5\n780,0.9,0.1,0.2,0.5\n",
    )
    .unwrap();
    validate(graph("csv:mine.csv", "csv:mine.csv")).ok();
    specgraph(d.path(), &["run", "g.ron", "--no-cache"]).ok();
}
