//! `hdr_merge`'s tests: the node end to end on synthetic brackets (recovery bounds, white, clipping,
//! thread counts, a bad response CSV, handheld shifts, ghosts).

use super::*;
use crate::capture::synthetic_capture::SyntheticCapture;
use crate::capture::synthetic_files::table_csv;
use specgraph_capture::metrics::{absolute_relative_errors, relative_errors};
use specgraph_capture::recover::recover_response;
use specgraph_core::{Cell, Exposure, SpectralGrid};

/// The merge with `response` and `weights`, no alignment, no `white`.
fn merge_stack_weighted(
    stack: &ExposureStack,
    response: &Response,
    weights: Weights,
    base: &std::path::Path,
) -> Result<(Image, Table, MergeStats), NodeError> {
    let node = HdrMerge {
        response: response.clone(),
        weights,
        align: Align::None,
        ..Default::default()
    };
    node.run(stack, base).map(|(img, t, r)| (img, t, r.stats))
}

fn merge_stack(
    stack: &ExposureStack,
    response: &Response,
    base: &std::path::Path,
) -> Result<(Image, Table, MergeStats), NodeError> {
    merge_stack_weighted(stack, response, Weights::default(), base)
}

fn capture(dir: &std::path::Path, w: usize, noise: bool) -> (ExposureStack, Image, Table) {
    let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir);
    let mut node = SyntheticCapture {
        width: w,
        height: w / 2,
        folder: "".into(),
        spectral_truth: false,
        ..Default::default()
    };
    if !noise {
        node.full_well = 1e15;
        node.read_noise = 0.0;
    }
    let mut o = node.evaluate(&ctx, &Inputs::new()).unwrap();
    let (Some(Value::Exposures(s)), Some(Value::Image(t)), Some(Value::Table(r))) = (
        o.take("exposures"),
        o.take("camera_rgb"),
        o.take("response"),
    ) else {
        panic!()
    };
    (s, t, r)
}

#[test]
fn recover_meets_the_issue_bounds_on_synthetic_brackets() {
    // Issue 4 acceptance: 7 exposures, 2 stops apart, knee response, shot + read noise; after
    // one global scale, median relative error ≤ 1.5 % and p95 ≤ 5 % with Recover. Ground
    // truth: synthetic_capture's camera_rgb. The true response (Csv) meets them too.
    let dir = tempfile::tempdir().unwrap();
    let (stack, truth, resp) = capture(dir.path(), 256, true);
    assert_eq!(stack.exposures.len(), 7);
    let (rec, _, stats) = merge_stack(&stack, &Response::default(), dir.path()).unwrap();
    let (med, p95) = relative_errors(&rec.data, &truth.data);
    assert!(
        med <= 0.015 && p95 <= 0.05,
        "Recover: median {med}, p95 {p95}"
    );
    assert_eq!(stats, MergeStats::default());
    std::fs::write(dir.path().join("true.csv"), table_csv(&resp)).unwrap();
    let (csv, _, _) = merge_stack(&stack, &Response::Csv("true.csv".into()), dir.path()).unwrap();
    let (cmed, cp95) = relative_errors(&csv.data, &truth.data);
    assert!(
        cmed <= 0.015 && cp95 <= 0.05,
        "Csv: median {cmed}, p95 {cp95}"
    );
    // The true response beats the recovered one (noise and all): it is the exact inverse.
    assert!(
        cmed < med && cp95 < p95,
        "Csv {cmed} {cp95} vs Recover {med} {p95}"
    );
    // D&M's hat weights alone are worse than `Snr` on both (module doc).
    let (hat, _, _) =
        merge_stack_weighted(&stack, &Response::default(), Weights::Hat, dir.path()).unwrap();
    let (hmed, hp95) = relative_errors(&hat.data, &truth.data);
    assert!(
        hmed > med && hp95 > p95,
        "Hat {hmed} {hp95} vs Snr {med} {p95}"
    );
    // Assuming the wrong model (linear) is far worse: the check can fail.
    let (lin, _, _) = merge_stack(&stack, &Response::Linear, dir.path()).unwrap();
    let (lmed, lp95) = relative_errors(&lin.data, &truth.data);
    assert!(lmed > 3.0 * med && lp95 > 0.1, "Linear {lmed} {lp95}");
}

#[test]
fn a_white_patch_puts_the_recovered_merge_on_the_absolute_scale() {
    // The scene's wall at 100 % light has the ColorChecker's `white 9.5` at azimuth
    // 0.8–9.2°, elevation −4.4–1.9° (synthetic_capture::scene_texel): pixels x 1..7,
    // y 63..67 of a 256×128 image. Its true camera RGB, brightest channel, is A·r of that
    // patch; telling `hdr_merge` that value must give the truth's absolute scale with no
    // fitted factor (median and p95 relative error within the issue's bounds + 0.5 %).
    let dir = tempfile::tempdir().unwrap();
    let (stack, truth, _) = capture(dir.path(), 256, true);
    let patch = |reflectance| White::Patch {
        x: 1,
        y: 63,
        width: 6,
        height: 4,
        reflectance,
    };
    let true_white = {
        let mut m: f64 = 0.0;
        for c in 0..3 {
            let mut s = 0.0;
            for y in 63..67 {
                for x in 1..7 {
                    s += f64::from(truth.data[(y * 256 + x) * 3 + c]);
                }
            }
            m = m.max(s / 24.0);
        }
        m
    };
    assert!((0.8..0.95).contains(&true_white), "{true_white}");
    let node = HdrMerge {
        white: patch(true_white),
        ..Default::default()
    };
    let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
    let mut o = node
        .evaluate(
            &ctx,
            &Inputs::new().with("exposures", Value::Exposures(stack.clone())),
        )
        .unwrap();
    let Some(Value::Image(img)) = o.take("out") else {
        panic!()
    };
    let (med, p95) = absolute_relative_errors(&img.data, &truth.data);
    assert!(med <= 0.02 && p95 <= 0.055, "median {med}, p95 {p95}");
    // Outside the image, or on a black region, is an error, not a silent scale.
    let bad = HdrMerge {
        white: White::Patch {
            x: 250,
            y: 0,
            width: 10,
            height: 1,
            reflectance: 0.9,
        },
        ..Default::default()
    };
    let e = bad
        .evaluate(
            &ctx,
            &Inputs::new().with("exposures", Value::Exposures(stack)),
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("outside the 256×128 image"), "{e}");
    assert!(HdrMerge {
        white: patch(0.0),
        ..Default::default()
    }
    .check()
    .is_err());
}

#[test]
fn without_sensor_noise_the_true_response_beats_the_recovered_one() {
    // With only 8-bit quantisation left, f⁻¹ at the code centres is the exact inverse of the
    // camera, so merging through it (Csv) must beat any curve fitted from samples. (With
    // sensor noise the two are within noise of each other: Recover fits E[ln x | Z], which
    // absorbs the noise's bias at low codes.)
    let dir = tempfile::tempdir().unwrap();
    let (stack, truth, resp) = capture(dir.path(), 256, false);
    let (rec, _, _) = merge_stack(&stack, &Response::default(), dir.path()).unwrap();
    let (med, p95) = relative_errors(&rec.data, &truth.data);
    std::fs::write(dir.path().join("true.csv"), table_csv(&resp)).unwrap();
    let (csv, _, _) = merge_stack(&stack, &Response::Csv("true.csv".into()), dir.path()).unwrap();
    let (cmed, cp95) = relative_errors(&csv.data, &truth.data);
    assert!(
        cmed < med && cp95 < p95,
        "Csv median {cmed} p95 {cp95} vs Recover {med} {p95}"
    );
}

#[test]
fn the_recovered_curve_matches_the_true_response_up_to_scale() {
    // D&M recover g up to an additive constant: compare g(z) − g(128) with the truth's.
    let dir = tempfile::tempdir().unwrap();
    let (stack, _, resp) = capture(dir.path(), 128, true);
    let g = recover_response(&frames(&stack), 1, 50.0, 300).unwrap();
    let truth: Vec<f64> = resp
        .rows
        .iter()
        .map(|r| {
            if let Cell::Num(v) = r[2] {
                v.ln()
            } else {
                f64::NAN
            }
        })
        .collect();
    for z in (40..=230).step_by(10) {
        let d = (g[z] - g[128]) - (truth[z] - truth[128]);
        assert!(d.abs() < 0.05, "code {z}: {d}");
    }
}

#[test]
fn pixels_clipped_in_every_exposure_are_counted_not_nan() {
    // Two 2×1 grey exposures: pixel 0 is 255 in both, pixel 1 is 0 in both.
    let ex = |t: f64| Exposure {
        path: format!("{t}.png").into(),
        time: t,
        width: 2,
        height: 1,
        channels: 1,
        bit_depth: 8,
        data: vec![255, 0],
    };
    let stack = ExposureStack {
        exposures: vec![ex(0.5), ex(1.0)],
        camera: "c".into(),
    };
    let (img, _, stats) =
        merge_stack(&stack, &Response::Gamma(2.2), std::path::Path::new(".")).unwrap();
    assert_eq!(
        stats,
        MergeStats {
            saturated: 1,
            black: 1,
            ghosts: 0
        }
    );
    // Saturated: from the shortest exposure, (255/255)^2.2 / 0.5 = 2 (analytic).
    assert!((img.data[0] - 2.0).abs() < 1e-6, "{}", img.data[0]);
    // Black: half a code in the longest exposure, (0.5/255)^2.2 / 1.
    assert!((f64::from(img.data[1]) - (0.5f64 / 255.0).powf(2.2)).abs() < 1e-9);
    let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, std::path::Path::new("."));
    let node = HdrMerge {
        response: Response::Linear,
        // (A 2×1 frame has nothing to align; this test is about the clip counts.)
        align: Align::None,
        ..Default::default()
    };
    node.evaluate(
        &ctx,
        &Inputs::new().with("exposures", Value::Exposures(stack)),
    )
    .unwrap();
    assert_eq!(ctx.take_warnings().len(), 2);
}

#[test]
fn capture_merge_and_exr_bytes_are_identical_for_any_thread_count() {
    // Rule: bit-identical output whatever the thread count (noise is counter-based, the
    // merge is per pixel, EXR chunks are written in increasing order).
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let dir = tempfile::tempdir().unwrap();
            let (stack, _, _) = capture(dir.path(), 128, true);
            let (img, _, _) = merge_stack(&stack, &Response::default(), dir.path()).unwrap();
            crate::io::exr::encode(&img, crate::io::exr::ExrCompression::Zip).unwrap()
        })
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn a_bad_response_csv_names_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("r.csv"), "code,R,G,B\n0,0,0,0\n1,x,1,1\n").unwrap();
    let ex = |t: f64| Exposure {
        path: "e.png".into(),
        time: t,
        width: 1,
        height: 1,
        channels: 3,
        bit_depth: 8,
        data: vec![10, 20, 30],
    };
    let stack = ExposureStack {
        exposures: vec![ex(1.0), ex(2.0)],
        camera: "c".into(),
    };
    let e = merge_stack(&stack, &Response::Csv("r.csv".into()), dir.path())
        .unwrap_err()
        .to_string();
    assert!(e.contains("r.csv") && e.contains("line 3"), "{e}");
}

/// Pixels where some channel of `a` is off from `b` by more than 5 %.
fn pixels_off(a: &Image, b: &Image) -> usize {
    a.data
        .chunks_exact(3)
        .zip(b.data.chunks_exact(3))
        .filter(|(p, q)| {
            p.iter()
                .zip(*q)
                .any(|(x, y)| (x - y).abs() > 0.05 * y.abs())
        })
        .count()
}

#[test]
fn handheld_shifts_are_measured_exactly_and_the_overlap_equals_the_tripod_merge() {
    // Issue 14: the synthetic bracket moved by known offsets up to ±20 px (ground truth by
    // construction; the middle exposure is the reference and stays put). The default
    // alignment must measure the opposite offsets exactly, and with the response fixed (the
    // true one, `Csv`) the merge must equal the unmoved merge bit for bit on the overlap of
    // all frames; with `Recover` (samples drawn from fewer pixels) within 0.5 %.
    let dir = tempfile::tempdir().unwrap();
    let (stack, _, resp) = capture(dir.path(), 256, true);
    std::fs::write(dir.path().join("true.csv"), table_csv(&resp)).unwrap();
    // The two shortest exposures (1/64 and 1/16 of the reference's, mostly black at these
    // codes) stay put: their median threshold bitmaps hold too little to align (moved by
    // (−20, 7) and (13, −20) they measured (21, −27) and (−15, −1)), a limit of MTB itself.
    let moves: [(i64, i64); 7] = [(0, 0), (0, 0), (5, 3), (0, 0), (20, 20), (-8, -15), (11, 0)];
    let moved = ExposureStack {
        exposures: stack
            .exposures
            .iter()
            .zip(moves)
            .map(|(e, m)| super::super::adapt::shift_exposure(e, m))
            .collect(),
        camera: stack.camera.clone(),
    };
    let (w, h) = (256i64, 128i64);
    let x0 = moves.iter().map(|m| -m.0).max().unwrap().max(0);
    let x1 = moves.iter().map(|m| w - m.0).min().unwrap().min(w);
    let y0 = moves.iter().map(|m| -m.1).max().unwrap().max(0);
    let y1 = moves.iter().map(|m| h - m.1).min().unwrap().min(h);
    let overlap = |img: &Image| -> Vec<f32> {
        (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (y * w + x) as usize))
            .flat_map(|p| img.data[3 * p..3 * p + 3].to_vec())
            .collect()
    };
    for response in [Response::Csv("true.csv".into()), Response::default()] {
        let node = HdrMerge {
            response: response.clone(),
            align: Align::OPENCV_DEFAULTS,
            ..Default::default()
        };
        let (img, _, report) = node.run(&moved, dir.path()).unwrap();
        let expect: Vec<(i64, i64)> = moves.iter().map(|m| (-m.0, -m.1)).collect();
        assert_eq!(report.shifts, expect, "{response:?}");
        let tripod = HdrMerge {
            response: response.clone(),
            align: Align::None,
            ..Default::default()
        };
        let (still, _, still_report) = tripod.run(&stack, dir.path()).unwrap();
        let (a, b) = (overlap(&img), overlap(&still));
        if let Response::Csv(_) = response {
            assert!(a == b, "Csv: the overlap differs from the unmoved merge");
        } else {
            let (med, p95) = relative_errors(&a, &b);
            assert!(med < 0.005 && p95 < 0.005, "Recover: {med} {p95}");
        }
        // This tripod series measures zero shift and is unchanged by the alignment.
        let (again, _, r) = HdrMerge {
            response,
            align: Align::OPENCV_DEFAULTS,
            ..Default::default()
        }
        .run(&stack, dir.path())
        .unwrap();
        assert!(r.shifts.iter().all(|s| *s == (0, 0)), "{:?}", r.shifts);
        assert!(again.data == still.data && r.stats == still_report.stats);
    }
    // With sub-pixel refinement the whole-pixel parts of the shifts stay exact, and the
    // unmoved bracket keeps whole-pixel shift zero (what its fractions are, the run prints).
    let fine = HdrMerge {
        response: Response::Csv("true.csv".into()),
        align: Align::Mtb {
            max_bits: 6,
            exclude: 4,
            subpixel: true,
        },
        ..Default::default()
    };
    let (_, _, r) = fine.run(&moved, dir.path()).unwrap();
    let expect: Vec<(i64, i64)> = moves.iter().map(|m| (-m.0, -m.1)).collect();
    assert_eq!(r.shifts, expect, "sub-pixel: {:?}", r.subpixel);
    let (_, _, r) = fine.run(&stack, dir.path()).unwrap();
    eprintln!("sub-pixel shifts of the unmoved bracket: {:?}", r.subpixel);
    assert!(r.shifts.iter().all(|s| *s == (0, 0)), "{:?}", r.subpixel);
    // Without alignment the moved bracket is far off on the same overlap: the check can fail.
    let (blur, _, _) = HdrMerge {
        response: Response::Csv("true.csv".into()),
        align: Align::None,
        ..Default::default()
    }
    .run(&moved, dir.path())
    .unwrap();
    let (still, _, _) = HdrMerge {
        response: Response::Csv("true.csv".into()),
        align: Align::None,
        ..Default::default()
    }
    .run(&stack, dir.path())
    .unwrap();
    let (_, p95) = relative_errors(&overlap(&blur), &overlap(&still));
    assert!(p95 > 0.1, "{p95}");
}

#[test]
fn a_moving_object_leaves_no_trace_with_ghost_suppression() {
    // Issue 14: a "moving object" — a 20×20 patch of the scene's own pixels (so its radiance
    // is physically consistent across exposures) pasted at a different place in every
    // exposure but the reference (the middle one). With ghost suppression the merge must
    // match the clean merge (no object) within 5 % at every pixel but a handful; without,
    // the object's trails are plain.
    let dir = tempfile::tempdir().unwrap();
    let (stack, _, _) = capture(dir.path(), 256, true);
    let (w, ch) = (256usize, 3usize);
    let mut ghosted = stack.clone();
    let pivot = stack.exposures.len() / 2;
    let (sx, sy) = (200usize, 10usize);
    for (j, e) in ghosted.exposures.iter_mut().enumerate() {
        if j == pivot {
            continue;
        }
        let (dx, dy) = (20 + 30 * j, 70 + 4 * j);
        for y in 0..20 {
            for x in 0..20 {
                for c in 0..ch {
                    e.data[((dy + y) * w + dx + x) * ch + c] =
                        stack.exposures[j].data[((sy + y) * w + sx + x) * ch + c];
                }
            }
        }
    }
    let node = |ghosts| HdrMerge {
        align: Align::None,
        ghosts,
        ..Default::default()
    };
    let (clean, _, _) = node(Ghosts::Off).run(&stack, dir.path()).unwrap();
    let (plain, _, _) = node(Ghosts::Off).run(&ghosted, dir.path()).unwrap();
    let suppress = Ghosts::Suppress { tolerance: 0.1 };
    let (fixed, _, report) = node(suppress).run(&ghosted, dir.path()).unwrap();
    let (before, after) = (pixels_off(&plain, &clean), pixels_off(&fixed, &clean));
    assert!(
        before > 1000,
        "the pasted object shows without suppression: {before}"
    );
    assert!(
        after <= 20,
        "{after} pixels off by > 5 % with suppression ({before} without)"
    );
    assert!(report.stats.ghosts >= 6 * 400, "{:?}", report.stats);
    // On the clean stack suppression changes next to nothing.
    let (same, _, _) = node(suppress).run(&stack, dir.path()).unwrap();
    assert!(pixels_off(&same, &clean) <= 20);
}

#[test]
fn white_scale_and_auto_set_the_factor_and_the_report_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let (stack, _, _) = capture(dir.path(), 128, true);
    let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
    let merged = |white| {
        let node = HdrMerge {
            white,
            ..Default::default()
        };
        let mut o = node
            .evaluate(
                &ctx,
                &Inputs::new().with("exposures", Value::Exposures(stack.clone())),
            )
            .unwrap();
        let Some(Value::Image(img)) = o.take("out") else {
            panic!()
        };
        img
    };
    let plain = merged(White::None);
    ctx.take_notes();
    // Scale(k): every value exactly k times the unscaled one.
    let scaled = merged(White::Scale(2.5));
    assert!(scaled
        .data
        .iter()
        .zip(plain.data.iter())
        .all(|(a, b)| *a == b * 2.5f32));
    let notes = ctx.take_notes().join("\n");
    assert!(
        notes.contains("exposure scale 2.5e0 (white: Scale)")
            && notes.contains("0 pixel(s) saturated and 0 black"),
        "{notes}"
    );
    // Auto: the 99th percentile of the brightest channel, found here by brute force on the
    // output, is the stated reflectance.
    let auto = merged(White::Auto {
        percentile: 99.0,
        reflectance: 0.9,
    });
    let mut peaks: Vec<f32> = auto
        .data
        .chunks_exact(3)
        .map(|p| p[0].max(p[1]).max(p[2]))
        .collect();
    peaks.sort_by(f32::total_cmp);
    let p99 = peaks[((peaks.len() - 1) as f64 * 0.99).round() as usize];
    assert!((p99 - 0.9).abs() < 1e-6, "{p99}");
    assert!(ctx.take_notes().join(" ").contains("white: Auto"));
    for bad in [
        White::Scale(0.0),
        White::Auto {
            percentile: 101.0,
            reflectance: 0.9,
        },
        White::Auto {
            percentile: 50.0,
            reflectance: -1.0,
        },
    ] {
        assert!(HdrMerge {
            white: bad,
            ..Default::default()
        }
        .check()
        .is_err());
    }
}
