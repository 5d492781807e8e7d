//! The base spectra of `synthetic_capture`'s known scene (nodes' capture stage): what each
//! material of the scene layout (`specgraph_capture::synthetic`) reflects or emits.
//!
//! The scene (equirectangular; row 0 is the zenith): a sky whose radiance is a D-series 12000 K
//! daylight shape over E, brighter towards the horizon, a sun disc of 2.5° radius at azimuth
//! 30°, elevation 40°; four walls between −5° and 25° elevation, each a 6×4 grid of the 24
//! ColorChecker (N. Ohta) patches with grey borders, lit at 100 %, 70 %, 45 % and 25 %; a
//! checkered ground of ColorChecker `neutral 5` and `dark skin` fading to 50 % at the horizon.
//! Every pixel is a scalar times one reflectance spectrum, f_back(λ) (design.md §1: radiance
//! divided by E; above 1 for the sky and sun). Camera RGB = A f_back with A = S·diag(E) scaled so
//! a white reflector reads 1 in the brightest channel (`estimation::wiener::system_matrix`), i.e.
//! exactly what `wiener_matrix` expects.

use specgraph_types::SpectralGrid;

use crate::spectral::illuminants::daylight_spd;

/// The scene's base spectra on `grid`: 24 ColorChecker patches, the sky shape (D-series
/// 12000 K over E, 1 at 560 nm), the sun (flat).
pub fn scene_spectra(grid: &SpectralGrid, e: &[f64], sun: f64) -> Result<Vec<Vec<f64>>, String> {
    let cc = super::training::builtin_set("colorchecker_n_ohta", *grid)?;
    let mut m: Vec<Vec<f64>> = (0..24).map(|i| cc.row(i).to_vec()).collect();
    let blue = daylight_spd(12000.0, grid, false);
    let i560 = grid
        .wavelengths()
        .iter()
        .position(|&w| (w - 560.0).abs() < 1e-9)
        .unwrap_or(grid.len() / 2);
    let ratio: Vec<f64> = blue
        .iter()
        .zip(e)
        .map(|(b, e)| if *e > 0.0 { b / e } else { 0.0 })
        .collect();
    let norm = if ratio[i560] > 0.0 { ratio[i560] } else { 1.0 };
    m.push(ratio.iter().map(|r| r / norm).collect());
    m.push(vec![sun; grid.len()]);
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The construction's own definitions: 24 patches (the ColorChecker's table), the sky
    /// shape 1 at 560 nm, the sun flat at its multiple of E.
    #[test]
    fn the_scene_has_its_patches_a_sky_normalised_at_560_nm_and_a_flat_sun() {
        let grid = SpectralGrid::DEFAULT;
        let e = daylight_spd(6504.0, &grid, false);
        let m = scene_spectra(&grid, &e, 200.0).unwrap();
        assert_eq!(m.len(), 26);
        let i560 = grid.wavelengths().iter().position(|&w| w == 560.0).unwrap();
        assert!((m[24][i560] - 1.0).abs() < 1e-12);
        // A 12000 K sky over a 6504 K illuminant is bluer: more at 450 nm than at 650 nm.
        let at = |w: f64| grid.wavelengths().iter().position(|&x| x == w).unwrap();
        assert!(m[24][at(450.0)] > m[24][at(650.0)]);
        assert!(m[25].iter().all(|&v| v == 200.0));
        assert!(m[..24]
            .iter()
            .all(|r| r.iter().all(|v| (0.0..=1.0).contains(v))));
    }
}
