//! The HDR benchmark shared by the tests and the benchmark command: synthetic brackets written
//! to disk, read back as files, merged, compared with the ground truth. `bench/opencv_hdr.py`
//! runs OpenCV's Debevec calibration and merge on the same files.

use std::path::Path;
use std::time::Instant;

use specgraph_core::{EvalContext, Image, Inputs, Node, SpectralGrid, Value};

use super::hdr_merge::{relative_errors, Align, HdrMerge, Refine, Response, Weights};
use super::load_exposures::LoadExposures;
use super::synthetic_capture::SyntheticCapture;

/// Errors and timings of one response model.
#[derive(Clone, Debug, PartialEq)]
pub struct HdrResult {
    pub response: String,
    pub median: f64,
    pub p95: f64,
    /// Reading the PNGs + calibration + merge.
    pub ms: f64,
}

/// Write `synthetic_capture` brackets (`width`×`width/2`, defaults otherwise) into `folder`,
/// then read them back with `load_exposures` and merge with `Recover` and with the true response
/// (`Csv` of `response.csv`), with the default `Snr` weights, with `Recover` and D&M's hat,
/// and with `Recover` refined by Robertson's alternation under either weight. Errors after one
/// global scale against `camera_rgb`.
pub fn hdr_benchmark(folder: &Path, width: usize) -> Result<Vec<HdrResult>, String> {
    let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, folder);
    let cap = SyntheticCapture {
        width,
        height: width / 2,
        folder: ".".into(),
        spectral_truth: false,
        ..Default::default()
    };
    let mut out = cap
        .evaluate(&ctx, &Inputs::new())
        .map_err(|e| e.to_string())?;
    let Some(Value::Image(truth)) = out.take("camera_rgb") else {
        return Err("no ground truth".into());
    };
    let mut results = Vec::new();
    let robertson = Refine::Robertson {
        iterations: 3,
        pixels: 40000,
    };
    for (name, response, weights, refine) in [
        (
            "Recover(lambda: 50, samples: 300), weights Snr",
            Response::default(),
            Weights::Snr,
            Refine::None,
        ),
        (
            "Csv(true response), weights Snr",
            Response::Csv("response.csv".into()),
            Weights::Snr,
            Refine::None,
        ),
        (
            "Recover(lambda: 50, samples: 300), weights Hat (D&M 1997)",
            Response::default(),
            Weights::Hat,
            Refine::None,
        ),
        (
            "Recover + Robertson(iterations: 3, pixels: 40000), weights Snr",
            Response::default(),
            Weights::Snr,
            robertson,
        ),
        (
            "Recover + Robertson(iterations: 3, pixels: 40000), weights Hat",
            Response::default(),
            Weights::Hat,
            robertson,
        ),
    ] {
        let t = Instant::now();
        let load = LoadExposures {
            paths: vec!["exposure_*.png".into()],
            times: cap.times.clone(),
            camera: "nikon_d5100".into(),
            ..Default::default()
        };
        let mut o = load
            .evaluate(&ctx, &Inputs::new())
            .map_err(|e| e.to_string())?;
        let Some(Value::Exposures(stack)) = o.take("out") else {
            return Err("no stack".into());
        };
        let node = HdrMerge {
            response,
            weights,
            refine,
            align: Align::None,
            ..Default::default()
        };
        let (img, _, _): (Image, _, _) = node.run(&stack, folder).map_err(|e| e.to_string())?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let (median, p95) = relative_errors(&img.data, &truth.data);
        results.push(HdrResult {
            response: name.into(),
            median,
            p95,
            ms,
        });
    }
    Ok(results)
}

/// Leave-one-out score of a merge (issue 14), needing no ground truth: predict a held-out
/// exposure's 8-bit codes from a radiance map `radiance` (merged from the other exposures)
/// through the response `ln_response[c][z]` (ln relative exposure per code, 256 codes), with
/// one global scale per channel fitted as the median of g(Z) − ln(E·Δt) over the scored pixels,
/// and return the mean absolute code error over every channel of the pixels whose held-out code
/// is in 10..=245 (`margin` pixels from each border left out: alignment's shifted-in borders).
/// The predicted code is the response's inverse, linear between codes, on its running maximum
/// (a fitted curve need not be monotone at its ends).
pub fn loo_code_error(
    held: &[u16],
    radiance: &[f32],
    ln_response: &[Vec<f64>],
    time: f64,
    (width, height): (usize, usize),
    margin: usize,
) -> Result<f64, String> {
    let ch = ln_response.len();
    if ch == 0 || held.len() != width * height * ch || radiance.len() != held.len() {
        return Err(format!(
            "sizes differ: {} codes, {} radiance values, {width}×{height}×{ch}",
            held.len(),
            radiance.len()
        ));
    }
    let (mut sum, mut count) = (0.0f64, 0usize);
    for (c, g) in ln_response.iter().enumerate() {
        if g.len() != 256 {
            return Err(format!("the response has {} codes, not 256", g.len()));
        }
        let mut running = f64::NEG_INFINITY;
        let mono: Vec<f64> = g
            .iter()
            .map(|&v| {
                running = running.max(v);
                running
            })
            .collect();
        let scored = |p: usize| {
            let (x, y) = (p % width, p / width);
            let z = held[p * ch + c];
            let e = radiance[p * ch + c];
            (margin..width.saturating_sub(margin)).contains(&x)
                && (margin..height.saturating_sub(margin)).contains(&y)
                && (10..=245).contains(&z)
                && e.is_finite()
                && e > 0.0
        };
        let mut offsets: Vec<f64> = (0..width * height)
            .filter(|&p| scored(p))
            .map(|p| {
                g[usize::from(held[p * ch + c])] - (f64::from(radiance[p * ch + c]) * time).ln()
            })
            .collect();
        if offsets.is_empty() {
            continue;
        }
        offsets.sort_by(f64::total_cmp);
        let ln_s = offsets[offsets.len() / 2];
        for p in (0..width * height).filter(|&p| scored(p)) {
            let x = (f64::from(radiance[p * ch + c]) * time).ln() + ln_s;
            let pred = if x <= mono[0] {
                0.0
            } else if x >= mono[255] {
                255.0
            } else {
                // The last code whose value is ≤ x, then linear to the next.
                let z = mono.partition_point(|&v| v <= x) - 1;
                let step = mono[z + 1] - mono[z];
                z as f64
                    + if step > 0.0 {
                        (x - mono[z]) / step
                    } else {
                        0.0
                    }
            };
            sum += (pred - f64::from(held[p * ch + c])).abs();
            count += 1;
        }
    }
    if count == 0 {
        return Err("no pixel of the held-out exposure has codes in 10..=245".into());
    }
    Ok(sum / count as f64)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_benchmark_reads_its_own_files_and_meets_the_bounds() {
        // Same bounds as the in-memory test, now through PNG files and load_exposures.
        let dir = tempfile::tempdir().unwrap();
        let r = super::hdr_benchmark(dir.path(), 128).unwrap();
        // The default, the true response and D&M's hat (the Robertson rows are options the
        // benchmark measures).
        assert_eq!(r.len(), 5);
        for x in &r[..3] {
            assert!(x.median <= 0.015 && x.p95 <= 0.05, "{x:?}");
        }
        assert!(dir.path().join("camera_rgb.pfm").exists());
    }

    #[test]
    fn leave_one_out_is_small_with_the_true_response_and_large_with_a_wrong_one() {
        // The score's own check, on brackets with known truth (no sensor noise, 8-bit codes):
        // merging the others through the true response and predicting the middle exposure
        // must reproduce its codes to well under a code (quantisation of a uniform error is
        // ~0.25 codes mean); `Linear` (the wrong model) must be many codes off.
        use super::super::hdr_merge::{merge_stack, Response};
        use super::super::synthetic_capture::{table_csv, SyntheticCapture};
        use specgraph_core::{Cell, EvalContext, Inputs, Node, SpectralGrid, Value};
        let dir = tempfile::tempdir().unwrap();
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
        let node = SyntheticCapture {
            width: 128,
            height: 64,
            folder: "".into(),
            spectral_truth: false,
            full_well: 1e15,
            read_noise: 0.0,
            ..Default::default()
        };
        let mut o = node.evaluate(&ctx, &Inputs::new()).unwrap();
        let (Some(Value::Exposures(stack)), Some(Value::Table(resp))) =
            (o.take("exposures"), o.take("response"))
        else {
            panic!()
        };
        std::fs::write(dir.path().join("true.csv"), table_csv(&resp)).unwrap();
        let k = stack.exposures.len() / 2;
        let mut others = stack.clone();
        let held = others.exposures.remove(k);
        let score = |response: &Response| {
            let (img, table, _) = merge_stack(&others, response, dir.path()).unwrap();
            let g: Vec<Vec<f64>> = (1..4)
                .map(|c| {
                    table
                        .rows
                        .iter()
                        .map(|r| match r[c] {
                            Cell::Num(v) => v.ln(),
                            _ => f64::NAN,
                        })
                        .collect()
                })
                .collect();
            super::loo_code_error(&held.data, &img.data, &g, held.time, (128, 64), 0).unwrap()
        };
        let truth = score(&Response::Csv("true.csv".into()));
        let linear = score(&Response::Linear);
        assert!(truth < 0.6, "true response: {truth} codes");
        assert!(linear > 5.0, "Linear: {linear} codes");
        assert!(score(&Response::default()) < 1.5);
    }
}
