//! The data tables shipped with specgraph (copied from the project's reference data, exported
//! from colour-science 0.4.7; provenance in `nodes/spectra/data/README.md` and `manifest.csv`). They are
//! embedded in the binary, so a run never depends on files outside the repository.

use std::sync::OnceLock;

use super::table::{SpectralTable, TableError};

/// Every embedded CSV, by file name.
pub const FILES: &[(&str, &str)] = &[
    (
        "camera_aces_ricd_360_830_1nm.csv",
        include_str!("../../data/camera_aces_ricd_360_830_1nm.csv"),
    ),
    (
        "camera_canon_eos_5d_mark_ii_rawtoaces_380_780_5nm.csv",
        include_str!("../../data/camera_canon_eos_5d_mark_ii_rawtoaces_380_780_5nm.csv"),
    ),
    (
        "camera_nikon_d5100_npl_380_780_5nm.csv",
        include_str!("../../data/camera_nikon_d5100_npl_380_780_5nm.csv"),
    ),
    (
        "camera_sigma_sd_merrill_npl_400_680_10nm.csv",
        include_str!("../../data/camera_sigma_sd_merrill_npl_400_680_10nm.csv"),
    ),
    (
        "cie_daylight_components_S0_S1_S2_300_830_5nm.csv",
        include_str!("../../data/cie_daylight_components_S0_S1_S2_300_830_5nm.csv"),
    ),
    (
        "cmfs_cie1931_2deg_360_830_1nm.csv",
        include_str!("../../data/cmfs_cie1931_2deg_360_830_1nm.csv"),
    ),
    (
        "cmfs_cie1964_10deg_360_830_1nm.csv",
        include_str!("../../data/cmfs_cie1964_10deg_360_830_1nm.csv"),
    ),
    (
        "cmfs_cie2015_10deg_390_830_1nm.csv",
        include_str!("../../data/cmfs_cie2015_10deg_390_830_1nm.csv"),
    ),
    (
        "cmfs_cie2015_2deg_390_830_1nm.csv",
        include_str!("../../data/cmfs_cie2015_2deg_390_830_1nm.csv"),
    ),
    (
        "colorchecker_chromaticities_xyY.csv",
        include_str!("../../data/colorchecker_chromaticities_xyY.csv"),
    ),
    (
        "computed_illuminant_A_formula_300_830_1nm.csv",
        include_str!("../../data/computed_illuminant_A_formula_300_830_1nm.csv"),
    ),
    (
        "display_colourspaces.csv",
        include_str!("../../data/display_colourspaces.csv"),
    ),
    (
        "display_spd_apple_studio_display_380_780_5nm.csv",
        include_str!("../../data/display_spd_apple_studio_display_380_780_5nm.csv"),
    ),
    (
        "display_spd_typical_crt_brainard1997_380_780_5nm.csv",
        include_str!("../../data/display_spd_typical_crt_brainard1997_380_780_5nm.csv"),
    ),
    (
        "illuminant_whitepoints_xy.csv",
        include_str!("../../data/illuminant_whitepoints_xy.csv"),
    ),
    (
        "illuminants_cie_A_C_D_ID_300_780_5nm.csv",
        include_str!("../../data/illuminants_cie_A_C_D_ID_300_780_5nm.csv"),
    ),
    (
        "illuminants_cie_FL_380_780_5nm.csv",
        include_str!("../../data/illuminants_cie_FL_380_780_5nm.csv"),
    ),
    (
        "illuminants_cie_HP_380_780_5nm.csv",
        include_str!("../../data/illuminants_cie_HP_380_780_5nm.csv"),
    ),
    (
        "illuminants_cie_LED_380_780_5nm.csv",
        include_str!("../../data/illuminants_cie_LED_380_780_5nm.csv"),
    ),
    (
        "illuminants_iso7589_350_690_10nm.csv",
        include_str!("../../data/illuminants_iso7589_350_690_10nm.csv"),
    ),
    (
        "light_sources_nist_cqs_led_380_780_5nm.csv",
        include_str!("../../data/light_sources_nist_cqs_led_380_780_5nm.csv"),
    ),
    (
        "light_sources_nist_cqs_philips_380_780_5nm.csv",
        include_str!("../../data/light_sources_nist_cqs_philips_380_780_5nm.csv"),
    ),
    (
        "light_sources_nist_cqs_traditional_380_780_5nm.csv",
        include_str!("../../data/light_sources_nist_cqs_traditional_380_780_5nm.csv"),
    ),
    (
        "light_sources_rit_pointer_380_780_5nm.csv",
        include_str!("../../data/light_sources_rit_pointer_380_780_5nm.csv"),
    ),
    ("manifest.csv", include_str!("../../data/manifest.csv")),
    (
        "recovery_basis_mallett2019_srgb_380_780_5nm.csv",
        include_str!("../../data/recovery_basis_mallett2019_srgb_380_780_5nm.csv"),
    ),
    (
        "recovery_basis_smits1999_380_720_irregular.csv",
        include_str!("../../data/recovery_basis_smits1999_380_720_irregular.csv"),
    ),
    (
        "reflectance_cfi2017_ces99_380_780_1nm.csv",
        include_str!("../../data/reflectance_cfi2017_ces99_380_780_1nm.csv"),
    ),
    (
        "reflectance_cfi2017_ces99_380_780_5nm.csv",
        include_str!("../../data/reflectance_cfi2017_ces99_380_780_5nm.csv"),
    ),
    (
        "reflectance_colorchecker_babelcolor_average_380_730_10nm.csv",
        include_str!("../../data/reflectance_colorchecker_babelcolor_average_380_730_10nm.csv"),
    ),
    (
        "reflectance_colorchecker_iso17321_1_380_780_5nm.csv",
        include_str!("../../data/reflectance_colorchecker_iso17321_1_380_780_5nm.csv"),
    ),
    (
        "reflectance_colorchecker_n_ohta_380_780_5nm.csv",
        include_str!("../../data/reflectance_colorchecker_n_ohta_380_780_5nm.csv"),
    ),
    (
        "reflectance_cqs_vs1_15_nist_7_4_380_830_5nm.csv",
        include_str!("../../data/reflectance_cqs_vs1_15_nist_7_4_380_830_5nm.csv"),
    ),
    (
        "reflectance_cqs_vs1_15_nist_9_0_360_830_5nm.csv",
        include_str!("../../data/reflectance_cqs_vs1_15_nist_9_0_360_830_5nm.csv"),
    ),
    (
        "reflectance_cri_tcs01_14_cie1995_360_830_5nm.csv",
        include_str!("../../data/reflectance_cri_tcs01_14_cie1995_360_830_5nm.csv"),
    ),
    (
        "reflectance_cri_tcs15_japanese_skin_cie2024_380_780_5nm.csv",
        include_str!("../../data/reflectance_cri_tcs15_japanese_skin_cie2024_380_780_5nm.csv"),
    ),
    (
        "reflectance_pmc_chart_luo2024_400_700_10nm.csv",
        include_str!("../../data/reflectance_pmc_chart_luo2024_400_700_10nm.csv"),
    ),
    (
        "reflectance_rawtoaces_190_patches_380_780_5nm.csv",
        include_str!("../../data/reflectance_rawtoaces_190_patches_380_780_5nm.csv"),
    ),
];

/// The text of an embedded file.
pub fn text(file: &str) -> Option<&'static str> {
    FILES.iter().find(|(f, _)| *f == file).map(|(_, t)| *t)
}

/// Parse an embedded spectral table (cached: each file is parsed once per process).
pub fn table(file: &str) -> Result<&'static SpectralTable, TableError> {
    static CACHE: OnceLock<std::sync::Mutex<Vec<(&'static str, &'static SpectralTable)>>> =
        OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    let mut guard = cache.lock().unwrap_or_else(|p| p.into_inner());
    if let Some((_, t)) = guard.iter().find(|(f, _)| *f == file) {
        return Ok(t);
    }
    let (name, body) = FILES
        .iter()
        .find(|(f, _)| *f == file)
        .ok_or_else(|| TableError::Io {
            file: format!("builtin:{file}"),
            message: "no such embedded table".into(),
        })?;
    let t: &'static SpectralTable = Box::leak(Box::new(SpectralTable::parse(
        body,
        &format!("builtin:{name}"),
    )?));
    guard.push((name, t));
    Ok(t)
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_spectral_table_parses() {
        for (name, _) in super::FILES {
            if name.contains("chromaticities")
                || name.contains("colourspaces")
                || name.contains("whitepoints")
                || *name == "manifest.csv"
            {
                continue;
            }
            let t = super::table(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(!t.wavelengths.is_empty(), "{name}");
        }
    }
}
