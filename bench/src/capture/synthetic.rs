//! The HDR figures on synthetic brackets: `synthetic_capture` brackets written to disk, read
//! back as files with `load_exposures`, merged by `hdr_merge` with each response model,
//! compared with the ground truth. `bench/opencv_hdr.py` runs OpenCV's Debevec calibration and
//! merge on the same files.

use std::path::Path;
use std::time::Instant;

use specgraph_core::{EvalContext, Image, Inputs, Node, SpectralGrid, Value};
use specgraph_nodes::capture::hdr_merge::{Align, HdrMerge, Refine, Response, Weights};
use specgraph_nodes::capture::load_exposures::LoadExposures;
use specgraph_nodes::capture::maths::metrics::relative_errors;
use specgraph_nodes::capture::synthetic_capture::SyntheticCapture;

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
}
