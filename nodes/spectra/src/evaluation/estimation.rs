//! Quantitative checks of the estimation stage, shared by the tests and the benchmark command:
//! Wiener estimation of the ColorChecker from simulated camera RGB and the N-band table. (The
//! speed of Wiener + band projection on a large image is the benchmark's own:
//! `bench/src/capture/projection.rs`.)
//!
//! ΔE00 is `colour::difference::delta_e_ciede2000` (tested there on all 34 pairs of Sharma, Wu &
//! Dalal 2005).

use std::path::Path;

use specgraph_types::{ChannelLayout, SampleSet, SpectralGrid};

use crate::colour::difference::delta_e_ciede2000;
use crate::colour::lab::xyz_to_lab;
use crate::colour::observer::Observer;
use crate::colour::xyz::TristimulusWeights;
use crate::estimation::camera::CameraSpec;
use crate::estimation::optimise::OptimiseSpec;
use crate::estimation::training::rms;
pub use crate::estimation::training::{
    builtin_set, colorchecker_free_training, training_set, without_colorchecker, EXCLUSION_RMS,
    TRAINING,
};
use crate::estimation::wiener::{apply_to_samples, solve, system_matrix, Noise, Prior};
use crate::spectral::illuminants::IlluminantSpec;

/// Spectral RMSE and ΔE00 statistics of estimated spectra against the truth.
#[derive(Clone, Debug, PartialEq)]
pub struct ColourErrors {
    pub rmse: f64,
    pub mean_de00: f64,
    pub max_de00: f64,
}

/// Errors of `est` against `truth` (same names, same spectral grid), ΔE00 in CIELAB under the
/// illuminant `spec` with the CIE 1931 2° observer, relative to that illuminant's white.
pub fn colour_errors(
    truth: &SampleSet,
    est: &SampleSet,
    spec: &str,
) -> Result<ColourErrors, String> {
    let ChannelLayout::Spectral(grid) = truth.layout else {
        return Err("truth is not spectral".into());
    };
    if est.layout != truth.layout || est.len() != truth.len() {
        return Err("estimate and truth differ in layout or count".into());
    }
    let e = IlluminantSpec::parse(spec)
        .and_then(|s| s.spd(&grid, Path::new(".")))
        .map_err(|e| e.to_string())?;
    let cmfs = Observer::CIE1931_2.cmfs(&grid).map_err(|e| e.to_string())?;
    let tw = TristimulusWeights::new(&cmfs, &e);
    let (mut se, mut n, mut sum_de, mut max_de) = (0.0, 0usize, 0.0, 0.0f64);
    for i in 0..truth.len() {
        let (t, r) = (truth.row(i), est.row(i));
        se += t.iter().zip(r).map(|(a, b)| (a - b) * (a - b)).sum::<f64>();
        n += t.len();
        let de = delta_e_ciede2000(
            xyz_to_lab(tw.xyz(t), tw.white),
            xyz_to_lab(tw.xyz(r), tw.white),
        );
        sum_de += de;
        max_de = max_de.max(de);
    }
    Ok(ColourErrors {
        rmse: (se / n as f64).sqrt(),
        mean_de00: sum_de / truth.len() as f64,
        max_de00: max_de,
    })
}

/// Camera RGB of a set under an illuminant: c = A r with A from [`system_matrix`].
pub fn simulate_camera(
    camera: &str,
    illuminant: &str,
    set: &SampleSet,
) -> Result<(specgraph_types::Sensitivity, Vec<f64>, SampleSet), String> {
    let ChannelLayout::Spectral(grid) = set.layout else {
        return Err("not spectral".into());
    };
    let s = CameraSpec::parse(camera)?.sensitivity(camera, &grid, Path::new("."))?;
    let e = IlluminantSpec::parse(illuminant)
        .and_then(|x| x.spd(&grid, Path::new(".")))
        .map_err(|e| e.to_string())?;
    let a = system_matrix(&s, Some(&e)).map_err(|e| e.to_string())?;
    let (c, l) = (s.channels(), grid.len());
    let data: Vec<f64> = (0..set.len())
        .flat_map(|i| {
            let r = set.row(i);
            let a = &a;
            (0..c).map(move |ch| (0..l).map(|k| a[ch * l + k] * r[k]).sum::<f64>())
        })
        .collect();
    let rgb = SampleSet::new(s.output.clone(), set.names.clone(), data);
    Ok((s, e, rgb))
}

/// One row of the Wiener report.
#[derive(Clone, Debug, PartialEq)]
pub struct WienerRow {
    pub prior: String,
    pub illuminant: String,
    pub errors: ColourErrors,
}

/// Wiener estimation of the 24 ColorChecker spectra (N. Ohta 1997) from simulated Nikon D5100
/// RGB under D65, priors: [`TRAINING`] (correlation and mean-centred) and Markov(0.98); ΔE00
/// under D65 and A.
pub fn colorchecker_wiener(noise: Noise) -> Result<Vec<WienerRow>, String> {
    let grid = SpectralGrid::DEFAULT;
    let cc = builtin_set("colorchecker_n_ohta", grid)?;
    let (training, _) = colorchecker_free_training(grid)?;
    let (s, e, rgb) = simulate_camera("builtin:nikon_d5100", "D65", &cc)?;
    let mut rows = Vec::new();
    for (label, prior) in [
        ("Training (correlation)", Prior::Training { centred: false }),
        ("Training (mean-centred)", Prior::Training { centred: true }),
        ("Markov(0.98)", Prior::Markov { rho: 0.98 }),
    ] {
        let w = solve(&s, Some(&e), &prior, Some(&training), noise).map_err(|e| e.to_string())?;
        let est = apply_to_samples(&w.to_linear_map(), &rgb);
        for ill in ["D65", "A"] {
            rows.push(WienerRow {
                prior: label.into(),
                illuminant: ill.into(),
                errors: colour_errors(&cc, &est, ill)?,
            });
        }
    }
    Ok(rows)
}

/// The default noise of the reports: 50 dB, about the quantisation noise of a 16-bit HDR value.
pub const REPORT_NOISE: Noise = Noise::Snr(50.0);

/// The Wiener report as a Markdown table (plus the nearest-training-spectrum check).
pub fn colorchecker_wiener_report() -> Result<String, String> {
    let rows = colorchecker_wiener(REPORT_NOISE)?;
    let mut s = String::from(
        "Wiener estimation of the ColorChecker (Ohta) from simulated Nikon D5100 RGB under D65, \
         ColorChecker-free training set (below), noise SNR 50 dB\n\n\
         | prior | ΔE00 under | spectral RMSE | mean ΔE00 | max ΔE00 |\n|---|---|---|---|---|\n",
    );
    for r in &rows {
        s.push_str(&format!(
            "| {} | {} | {:.4} | {:.2} | {:.2} |\n",
            r.prior, r.illuminant, r.errors.rmse, r.errors.mean_de00, r.errors.max_de00
        ));
    }
    let grid = SpectralGrid::DEFAULT;
    let cc = builtin_set("colorchecker_n_ohta", grid)?;
    let (training, removed) = colorchecker_free_training(grid)?;
    let nearest = (0..cc.len())
        .map(|i| {
            (0..training.len())
                .map(|j| rms(cc.row(i), training.row(j)))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(f64::INFINITY, f64::min);
    s.push_str(&format!(
        "\nTraining: {} spectra of CES99 + TCS01-14 + RAW to ACES 190 after removing {removed} within \
         {EXCLUSION_RMS} RMS of a ColorChecker patch; nearest remaining: {nearest:.4} RMS.\n",
        training.len()
    ));
    Ok(s)
}

/// The virtual cameras of the N-band table.
pub const BAND_CAMERAS: &[&str] = &[
    "gaussian:6:420-670:50",
    "gaussian:9:410-690:35",
    "gaussian:12:405-695:27",
];

/// ΔE00 of the ColorChecker after b = S_v r and r̂ = W_v b (W_v: flat illuminant, prior
/// [`TRAINING`], correlation form, noise `noise`) under D65, A and FL11.
pub fn virtual_band_errors(noise: Noise) -> Result<Vec<(String, String, ColourErrors)>, String> {
    let grid = SpectralGrid::DEFAULT;
    let cc = builtin_set("colorchecker_n_ohta", grid)?;
    let (training, _) = colorchecker_free_training(grid)?;
    let mut out = Vec::new();
    for cam in BAND_CAMERAS {
        let s = CameraSpec::parse(cam)?.sensitivity(cam, &grid, Path::new("."))?;
        let project = specgraph_types::LinearMap {
            input: ChannelLayout::Spectral(grid),
            output: s.output.clone(),
            data: s.data.clone(),
        };
        let bands = apply_to_samples(&project, &cc);
        let w = solve(
            &s,
            None,
            &Prior::Training { centred: false },
            Some(&training),
            noise,
        )
        .map_err(|e| e.to_string())?;
        let est = apply_to_samples(&w.to_linear_map(), &bands);
        for ill in ["D65", "A", "FL11"] {
            out.push((
                cam.to_string(),
                ill.to_string(),
                colour_errors(&cc, &est, ill)?,
            ));
        }
    }
    Ok(out)
}

/// The optimised virtual cameras of the N-band table (issue 16): `optimise_bands` at its
/// defaults (trained on CES99 minus the ColorChecker) with these N.
pub const OPTIMISED_BANDS: &[usize] = &[4, 6, 8];

/// ΔE00 of the ColorChecker after b = S r and r̂ = W b with the bands S and reconstruction W of
/// `optimise_bands` (N in [`OPTIMISED_BANDS`]), under D65, A and FL11: the same measurement
/// as [`virtual_band_errors`], and the same projection cost in Step A (an N×L matrix).
pub fn optimised_band_errors() -> Result<Vec<(String, String, ColourErrors)>, String> {
    let grid = SpectralGrid::DEFAULT;
    let cc = builtin_set("colorchecker_n_ohta", grid)?;
    let mut out = Vec::new();
    for &n in OPTIMISED_BANDS {
        let spec = OptimiseSpec {
            bands: n,
            ..Default::default()
        };
        let o = spec.optimise(grid, &|| false).map_err(|e| e.to_string())?;
        let project = specgraph_types::LinearMap {
            input: ChannelLayout::Spectral(grid),
            output: o.sensitivity.output.clone(),
            data: o.sensitivity.data.clone(),
        };
        let est = apply_to_samples(&o.reconstruction, &apply_to_samples(&project, &cc));
        for ill in ["D65", "A", "FL11"] {
            out.push((
                format!("optimise_bands(bands: {n})"),
                ill.to_string(),
                colour_errors(&cc, &est, ill)?,
            ));
        }
    }
    Ok(out)
}

/// The N-band table (Markdown), as the README shows it.
pub fn virtual_band_table() -> Result<String, String> {
    let mut rows = virtual_band_errors(REPORT_NOISE)?;
    rows.extend(optimised_band_errors()?);
    let mut s = String::from(
        "ColorChecker (Ohta) projected onto N Gaussian bands and reconstructed by Wiener \
         (ColorChecker-free training set, SNR 50 dB); `optimise_bands` rows: its Gaussian bands \
         and reconstruction W_v, trained on CES99 minus the ColorChecker with products of two and \
         three reflectances under D50, D65, A, FL2, FL11 and LED-B3\n\n\
         | virtual camera | illuminant | spectral RMSE | mean ΔE00 | max ΔE00 |\n|---|---|---|---|---|\n",
    );
    for (cam, ill, e) in &rows {
        s.push_str(&format!(
            "| `{cam}` | {ill} | {:.4} | {:.2} | {:.2} |\n",
            e.rmse, e.mean_de00, e.max_de00
        ));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimation::wiener::apply_to_image;
    use specgraph_types::Image;

    #[test]
    fn wiener_estimation_of_the_colorchecker_from_nikon_rgb_meets_1_2_de00_under_d65() {
        // Issue 4 acceptance: mean ΔE00 under D65 ≤ 1.2 with a prior that excludes the
        // ColorChecker (colorchecker_free_training). The Markov prior is reported beside it;
        // knowing nothing about real reflectances, its *spectral* error must be larger (its ΔE00
        // under the capture illuminant can be close or even lower: colorimetric error there is
        // dominated by the camera's departure from the Luther condition, not by the prior).
        let rows = colorchecker_wiener(REPORT_NOISE).unwrap();
        let get = |p: &str, i: &str| {
            rows.iter()
                .find(|r| r.prior == p && r.illuminant == i)
                .unwrap()
                .errors
                .clone()
        };
        let train = get("Training (correlation)", "D65");
        assert!(
            train.mean_de00 <= 1.2,
            "mean ΔE00 under D65 = {}",
            train.mean_de00
        );
        let markov = get("Markov(0.98)", "D65");
        assert!(markov.rmse > train.rmse, "{markov:?} vs {train:?}");
        let centred = get("Training (mean-centred)", "D65");
        assert!(centred.mean_de00 <= 1.5, "{centred:?}");
        // Under A the camera's metamerism shows more; still bounded.
        assert!(get("Training (correlation)", "A").mean_de00 < 3.0);
        println!("{}", colorchecker_wiener_report().unwrap());
    }

    #[test]
    fn more_virtual_bands_reconstruct_the_colorchecker_better() {
        // Expectation from sampling theory: 12 bands sample reflectances (band-limited to about
        // 1/50 nm⁻¹, Maloney 1986) more finely than 6, so the error falls with N.
        let rows = virtual_band_errors(REPORT_NOISE).unwrap();
        let mean = |cam: &str, ill: &str| {
            rows.iter()
                .find(|r| r.0 == cam && r.1 == ill)
                .unwrap()
                .2
                .mean_de00
        };
        for ill in ["D65", "A", "FL11"] {
            let (n6, n12) = (mean(BAND_CAMERAS[0], ill), mean(BAND_CAMERAS[2], ill));
            assert!(n12 < n6, "{ill}: 12 bands {n12} vs 6 bands {n6}");
        }
        assert!(mean(BAND_CAMERAS[0], "D65") < 1.0);
    }

    #[test]
    fn wiener_then_band_projection_is_one_6x3_map_on_the_shared_rgb_pixels() {
        // design.md §3.3: the chain composes; the stored pixels are the input's own buffer
        // (pointer-equal Arc) and the pending map is N×C = 6×3, so no 81-band image exists.
        let grid = SpectralGrid::DEFAULT;
        let cam = CameraSpec::parse("builtin:nikon_d5100")
            .unwrap()
            .sensitivity("", &grid, Path::new("."))
            .unwrap();
        let w = solve(&cam, None, &Prior::Markov { rho: 0.98 }, None, REPORT_NOISE).unwrap();
        let v = CameraSpec::parse(BAND_CAMERAS[0])
            .unwrap()
            .sensitivity("", &grid, Path::new("."))
            .unwrap();
        let project = specgraph_types::LinearMap {
            input: ChannelLayout::Spectral(grid),
            output: v.output.clone(),
            data: v.data.clone(),
        };
        let img = Image::new(64, 32, cam.output.clone(), vec![0.25; 64 * 32 * 3]);
        let out = apply_to_image(&w.to_linear_map(), &img).then_linear(&project);
        assert!(std::sync::Arc::ptr_eq(&out.data, &img.data));
        let p = out.pending.as_ref().unwrap();
        assert_eq!((p.rows(), p.cols()), (6, 3));
        // And the fused result equals projecting the materialised spectra (round trip).
        let fused = out.materialize();
        let stepwise = apply_to_image(&w.to_linear_map(), &img)
            .materialize()
            .then_linear(&project)
            .materialize();
        for (a, b) in fused.data.iter().zip(stepwise.data.iter()) {
            assert!((a - b).abs() < 1e-5);
        }
    }
}
