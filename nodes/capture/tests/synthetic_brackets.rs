//! The capture maths end to end on brackets of the synthetic camera (`synthetic.rs`): the test
//! scene's layout with one fixed RGB per material (no spectra: those are specgraph-nodes'
//! `synthetic_capture`), shot at 7 times 2 stops apart through the knee response with shot and
//! read noise. Ground truth by construction: the scene's RGB is the radiance, the sensor's
//! `KneeResponse::code_table` the response.

use specgraph_capture::align::{measure, shift_codes, Align};
use specgraph_capture::curves::{log_table, Model};
use specgraph_capture::hdr::merge_shifted;
use specgraph_capture::merge::Ghosts;
use specgraph_capture::metrics::relative_errors;
use specgraph_capture::robertson::Refine;
use specgraph_capture::synthetic::{scene_texel, KneeResponse, Sensor, MATERIALS, SKY, SUN};
use specgraph_capture::weights::Weights;
use specgraph_capture::Frame;

const W: usize = 256;
const H: usize = 128;

/// One RGB per material: patches spread over 0.05..0.95 per channel, a bluish sky, the sun
/// 200 times a white.
fn material_rgb(m: usize) -> [f64; 3] {
    match m {
        SKY => [0.6, 0.75, 1.0],
        SUN => [200.0; 3],
        _ => [0.618, 0.382, 0.7].map(|k| 0.05 + 0.9 * (m as f64 * k + 0.3).fract()),
    }
}

/// The scene's true radiance (interleaved RGB).
fn truth() -> Vec<f32> {
    assert_eq!(MATERIALS, 26);
    (0..W * H)
        .flat_map(|p| {
            let t = scene_texel(p % W, p / W, W, H);
            material_rgb(t.material).map(|v| (v * t.scale) as f32)
        })
        .collect()
}

fn sensor() -> Sensor {
    Sensor {
        response: KneeResponse {
            gamma: 2.2,
            knee: 0.8,
        },
        full_well: 50000.0,
        read_noise: 0.0002,
        seed: 1,
    }
}

/// The bracket's times and codes (`synthetic_capture`'s default times).
fn bracket(rgb: &[f32]) -> Vec<(f64, Vec<u16>)> {
    (0..7)
        .map(|k| {
            let t = f64::powi(4.0, k) / 512.0;
            (t, sensor().shoot(rgb, W, t, k as u64))
        })
        .collect()
}

fn frames(shots: &[(f64, Vec<u16>)]) -> Vec<Frame<'_>> {
    shots
        .iter()
        .map(|(time, codes)| Frame {
            time: *time,
            width: W,
            height: H,
            channels: 3,
            bit_depth: 8,
            codes,
        })
        .collect()
}

/// The true response as the merge takes it: ln f⁻¹ at each code, every channel.
fn true_curves() -> Vec<Vec<f64>> {
    vec![log_table(&sensor().response.code_table()); 3]
}

fn recover() -> Model {
    Model::Recover {
        lambda: 50.0,
        samples: 300,
        refine: Refine::None,
        monotone: false,
    }
}

#[test]
fn the_knee_response_is_recovered_and_the_merge_meets_the_issue_bounds() {
    let rgb = truth();
    let shots = bracket(&rgb);
    let f = frames(&shots);
    let none = vec![(0.0, 0.0); f.len()];
    let m = merge_shifted(&f, &none, recover(), Weights::Snr, Ghosts::Off).unwrap();
    // D&M recover g up to an additive constant: compare g(z) − g(128) with the truth's (the
    // bound of specgraph-nodes' test of the same camera on the ColorChecker scene).
    let g_true = &true_curves()[0];
    for c in 0..3 {
        for z in (40..=230).step_by(10) {
            let d = (m.g[c][z] - m.g[c][128]) - (g_true[z] - g_true[128]);
            assert!(d.abs() < 0.05, "channel {c} code {z}: {d}");
        }
    }
    // Issue 4's bounds after one global scale: median ≤ 1.5 %, p95 ≤ 5 %; and the true
    // response through the same merge meets them too and does better.
    let (med, p95) = relative_errors(&m.data, &rgb);
    assert!(med <= 0.015 && p95 <= 0.05, "Recover: {med} {p95}");
    let t = merge_shifted(
        &f,
        &none,
        Model::Given(true_curves()),
        Weights::Snr,
        Ghosts::Off,
    )
    .unwrap();
    let (tmed, tp95) = relative_errors(&t.data, &rgb);
    assert!(
        tmed <= med && tp95 <= p95,
        "true {tmed} {tp95} vs {med} {p95}"
    );
    // The wrong model (linear) is far off: the check can fail.
    let lin = merge_shifted(&f, &none, Model::Power(1.0), Weights::Snr, Ghosts::Off).unwrap();
    let (lmed, _) = relative_errors(&lin.data, &rgb);
    assert!(lmed > 3.0 * med, "Linear {lmed}");
}

#[test]
fn known_moves_are_measured_and_the_overlap_merges_as_the_tripod_bracket() {
    // The bracket's frames moved by known offsets (the two shortest, nearly black, the
    // longest, clipped on most of this scene at 8 s, and the middle one, the reference, stay
    // put: moved by (11, 0) the 8 s frame measured (−11, 1), a pixel off, as MTB is on frames
    // with little structure left): MTB must measure the opposite offsets, and with
    // the true response the merge of the moved bracket, shifted back, must equal the unmoved
    // merge bit for bit on the overlap of all frames (the codes are moved, never resampled).
    let rgb = truth();
    let shots = bracket(&rgb);
    let moves: [(i64, i64); 7] = [(0, 0), (0, 0), (5, 3), (0, 0), (20, 20), (-8, -15), (0, 0)];
    let moved: Vec<(f64, Vec<u16>)> = shots
        .iter()
        .zip(frames(&shots))
        .zip(moves)
        .map(|((s, f), m)| (s.0, shift_codes(&f, m).into_owned()))
        .collect();
    let measured = measure(&frames(&moved), Align::OPENCV_DEFAULTS);
    let expect: Vec<(f64, f64)> = moves.iter().map(|m| (-m.0 as f64, -m.1 as f64)).collect();
    assert_eq!(measured.totals, expect);
    // The two shortest frames are too dark to carry a shift (`align::alignable`): kept in place.
    assert_eq!(measured.unaligned, vec![0, 1]);
    let still = merge_shifted(
        &frames(&shots),
        &[(0.0, 0.0); 7],
        Model::Given(true_curves()),
        Weights::Snr,
        Ghosts::Off,
    )
    .unwrap();
    let back = merge_shifted(
        &frames(&moved),
        &measured.totals,
        Model::Given(true_curves()),
        Weights::Snr,
        Ghosts::Off,
    )
    .unwrap();
    let (w, h) = (W as i64, H as i64);
    let x0 = moves.iter().map(|m| -m.0).max().unwrap().max(0);
    let x1 = moves.iter().map(|m| w - m.0).min().unwrap().min(w);
    let y0 = moves.iter().map(|m| -m.1).max().unwrap().max(0);
    let y1 = moves.iter().map(|m| h - m.1).min().unwrap().min(h);
    let overlap = |d: &[f32]| -> Vec<f32> {
        (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (y * w + x) as usize))
            .flat_map(|p| d[3 * p..3 * p + 3].to_vec())
            .collect()
    };
    assert!(overlap(&back.data) == overlap(&still.data));
    // Unaligned, the moved bracket is far off on the same overlap: the check can fail.
    let blur = merge_shifted(
        &frames(&moved),
        &[(0.0, 0.0); 7],
        Model::Given(true_curves()),
        Weights::Snr,
        Ghosts::Off,
    )
    .unwrap();
    let (_, p95) = relative_errors(&overlap(&blur.data), &overlap(&still.data));
    assert!(p95 > 0.1, "{p95}");
}
