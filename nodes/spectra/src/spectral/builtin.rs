//! Names of the shipped spectral sets: `builtin:<name>` in a `spectra` node, and the measured
//! cameras of `sensitivity`.

/// `(name, file, description)` of every shipped reflectance set.
pub const REFLECTANCE_SETS: &[(&str, &str, &str)] = &[
    (
        "colorchecker_n_ohta",
        "reflectance_colorchecker_n_ohta_380_780_5nm.csv",
        "ColorChecker Classic, 24 patches (N. Ohta 1997; = ISO 17321-1)",
    ),
    (
        "colorchecker_babelcolor",
        "reflectance_colorchecker_babelcolor_average_380_730_10nm.csv",
        "ColorChecker Classic, BabelColor average of 30 charts (380–730 nm, 10 nm)",
    ),
    (
        "ces99",
        "reflectance_cfi2017_ces99_380_780_5nm.csv",
        "CIE 224:2017 colour evaluation samples CES01–CES99 (5 nm)",
    ),
    (
        "ces99_1nm",
        "reflectance_cfi2017_ces99_380_780_1nm.csv",
        "CIE 224:2017 colour evaluation samples CES01–CES99 (1 nm)",
    ),
    (
        "cri_tcs",
        "reflectance_cri_tcs01_14_cie1995_360_830_5nm.csv",
        "CIE 13.3-1995 test colour samples TCS01–TCS14",
    ),
    (
        "tcs15_japanese_skin",
        "reflectance_cri_tcs15_japanese_skin_cie2024_380_780_5nm.csv",
        "CIE 2024 TCS15, Japanese skin complexion",
    ),
    (
        "cqs_vs",
        "reflectance_cqs_vs1_15_nist_9_0_360_830_5nm.csv",
        "NIST CQS 9.0 test samples VS1–VS15",
    ),
    (
        "pmc_chart",
        "reflectance_pmc_chart_luo2024_400_700_10nm.csv",
        "Luo 2024 preferred memory colour chart, 30 patches (400–700 nm)",
    ),
    (
        "rawtoaces_190",
        "reflectance_rawtoaces_190_patches_380_780_5nm.csv",
        "RAW to ACES training set, 190 patches (AMPAS)",
    ),
];

/// `(name, file, description)` of the shipped measured cameras.
pub const CAMERAS: &[(&str, &str, &str)] = &[
    (
        "nikon_d5100",
        "camera_nikon_d5100_npl_380_780_5nm.csv",
        "Nikon D5100, NPL monochromator measurement (Darrodi et al. 2015)",
    ),
    (
        "canon_5d_mark_ii",
        "camera_canon_eos_5d_mark_ii_rawtoaces_380_780_5nm.csv",
        "Canon EOS 5D Mark II (RAW to ACES)",
    ),
    (
        "sigma_sd_merrill",
        "camera_sigma_sd_merrill_npl_400_680_10nm.csv",
        "Sigma SD Merrill, NPL measurement (400–680 nm)",
    ),
];

/// Aliases accepted for convenience.
pub fn canonical_set_name(name: &str) -> &str {
    match name {
        "colorchecker" | "colorchecker_ohta" => "colorchecker_n_ohta",
        "ces" | "cfi2017" => "ces99",
        other => other,
    }
}

pub fn reflectance_file(name: &str) -> Option<&'static str> {
    let name = canonical_set_name(name);
    REFLECTANCE_SETS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, f, _)| *f)
}

pub fn camera_file(name: &str) -> Option<&'static str> {
    CAMERAS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, f, _)| *f)
}
