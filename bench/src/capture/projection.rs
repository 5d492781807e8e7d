//! Wiener + band projection of a large RGB image, timed against a memcpy of the output bytes,
//! and the peak memory it takes (the L-band image must never exist).

use std::path::Path;

use specgraph_core::{ChannelLayout, Image, SpectralGrid};
use specgraph_spectra::estimation::camera::CameraSpec;
use specgraph_spectra::estimation::wiener::{apply_to_image, solve, Prior};
use specgraph_spectra::evaluation::estimation::{BAND_CAMERAS, REPORT_NOISE};
use specgraph_spectra::spectral::illuminants::IlluminantSpec;

/// Timing of Wiener + band projection on a large RGB image.
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectionBench {
    pub width: usize,
    pub height: usize,
    pub bands: usize,
    /// Composing the maps and materialising the N-band result.
    pub ms: f64,
    /// memcpy of as many bytes as the N-band output.
    pub memcpy_ms: f64,
    pub ratio: f64,
    /// Peak resident memory during the run (VmHWM after a reset), MiB; `None` off Linux.
    pub peak_mib: Option<f64>,
    pub output_mib: f64,
    pub input_mib: f64,
}

fn reset_peak_rss() {
    // Linux ≥ 4.0: writing 5 to clear_refs resets VmHWM to the current RSS.
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// Wiener (Nikon D5100 under D65, Markov prior) + projection to `gaussian:6:420-670:50` of a
/// `width`×`height` RGB image, materialised once; compared with a memcpy of the output bytes.
/// The L-band image is never allocated: the peak memory stays near input + output.
pub fn projection_benchmark(width: usize, height: usize) -> Result<ProjectionBench, String> {
    let grid = SpectralGrid::DEFAULT;
    let cam = CameraSpec::parse("builtin:nikon_d5100")?.sensitivity(
        "builtin:nikon_d5100",
        &grid,
        Path::new("."),
    )?;
    let e = IlluminantSpec::parse("D65")
        .and_then(|x| x.spd(&grid, Path::new(".")))
        .map_err(|e| e.to_string())?;
    let w = solve(
        &cam,
        Some(&e),
        &Prior::Markov { rho: 0.98 },
        None,
        REPORT_NOISE,
    )
    .map_err(|e| e.to_string())?;
    let v =
        CameraSpec::parse(BAND_CAMERAS[0])?.sensitivity(BAND_CAMERAS[0], &grid, Path::new("."))?;
    let project = specgraph_core::LinearMap {
        input: ChannelLayout::Spectral(grid),
        output: v.output.clone(),
        data: v.data.clone(),
    };
    let n_px = width * height;
    let rgb: Vec<f32> = (0..n_px * 3)
        .map(|i| ((i * 2654435761) % 1000) as f32 / 1000.0)
        .collect();
    let img = Image::new(width, height, cam.output.clone(), rgb);
    let input_mib = (n_px * 3 * 4) as f64 / 1048576.0;
    let output_mib = (n_px * v.channels() * 4) as f64 / 1048576.0;

    reset_peak_rss();
    let t = std::time::Instant::now();
    let estimated = apply_to_image(&w.to_linear_map(), &img);
    let banded = estimated.then_linear(&project).materialize();
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let peak_mib = peak_rss_mib();
    if banded.stored_channels() != v.channels() {
        return Err("projection produced the wrong channel count".into());
    }
    drop(banded);

    let src = vec![1u8; n_px * v.channels() * 4];
    let mut dst = vec![0u8; src.len()];
    let t = std::time::Instant::now();
    dst.copy_from_slice(&src);
    let memcpy_ms = t.elapsed().as_secs_f64() * 1e3;
    std::hint::black_box(&dst);
    Ok(ProjectionBench {
        width,
        height,
        bands: v.channels(),
        ms,
        memcpy_ms,
        ratio: ms / memcpy_ms.max(1e-9),
        peak_mib,
        output_mib,
        input_mib,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_projection_benchmark_materialises_six_bands() {
        let b = projection_benchmark(256, 128).unwrap();
        assert_eq!(b.bands, 6);
        assert!(b.ms > 0.0 && b.memcpy_ms >= 0.0);
    }
}
