//! Colorimetry against independent references.
//!
//! The fixtures in `tests/fixtures/*_colour_science.csv` were computed by
//! `bench/reference/colour_reference.py` with colour-science 0.4.7 (its own data objects,
//! interpolators and `sd_to_XYZ(method="Integration")`), never by this code. Published values
//! (standards' matrices, BabelColor's chart chromaticities) are typed in with their source.

// Matrices are indexed [i][j] as in the standards that publish them.
#![allow(clippy::needless_range_loop)]

use std::path::Path;

use specgraph_core::{
    ChannelLayout, EvalContext, Illuminant, Image, Inputs, Node, SampleSet, SpectralGrid, Value,
};
use specgraph_nodes::colour::to_xyz::ToXyz;
use specgraph_nodes::display::to_display::Display;
use specgraph_nodes::spectral::illuminant::Illuminant as IlluminantNode;
use specgraph_nodes::spectral::spectra::Spectra;
use specgraph_spectra::colour::difference::delta_e_ciede2000;
use specgraph_spectra::colour::lab::xyz_to_lab;
use specgraph_spectra::colour::xyz::Integration;
use specgraph_spectra::display::deferred;
use specgraph_spectra::display::profile::{DisplayProfile, Transfer};

fn fixture(name: &str) -> Vec<csv::StringRecord> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    let mut r = csv::Reader::from_path(&path).unwrap();
    r.records().map(|x| x.unwrap()).collect()
}

fn grid(step: f64) -> SpectralGrid {
    SpectralGrid::new(380.0, 780.0, step).unwrap()
}

fn ctx(step: f64) -> EvalContext {
    EvalContext::standalone(grid(step), Path::new("."))
}

fn illuminant(spec: &str, step: f64) -> Illuminant {
    let mut out = IlluminantNode {
        spec: spec.into(),
        ..Default::default()
    }
    .evaluate(&ctx(step), &Inputs::new())
    .unwrap();
    match out.take("out") {
        Some(Value::Illuminant(i)) => i,
        _ => panic!("no illuminant"),
    }
}

fn chart(step: f64) -> SampleSet {
    let mut out = Spectra::default()
        .evaluate(&ctx(step), &Inputs::new())
        .unwrap();
    match out.take("out") {
        Some(Value::Samples(s)) => s,
        _ => panic!("no spectra"),
    }
}

fn xyz(spec: &str, step: f64, integration: Integration) -> SampleSet {
    let node = ToXyz {
        integration,
        ..Default::default()
    };
    let inputs = Inputs::new()
        .with("spectra", Value::Samples(chart(step)))
        .with("illuminant", Value::Illuminant(illuminant(spec, step)));
    match node.evaluate(&ctx(step), &inputs).unwrap().take("out") {
        Some(Value::Samples(s)) => s,
        _ => panic!("no xyz"),
    }
}

/// Expected XYZ per patch for (illuminant, method) from the colour-science fixture.
fn expected(illum: &str, method: &str) -> Vec<(String, [f64; 3])> {
    fixture("colorchecker_xyz_colour_science.csv")
        .iter()
        .filter(|r| &r[0] == illum && &r[1] == method)
        .map(|r| (r[2].to_string(), [3, 4, 5].map(|i| r[i].parse().unwrap())))
        .collect()
}

fn max_abs_diff(got: &SampleSet, want: &[(String, [f64; 3])]) -> f64 {
    assert_eq!(got.len(), want.len());
    let mut m = 0.0f64;
    for (i, (name, w)) in want.iter().enumerate() {
        assert_eq!(&got.names[i], name);
        for c in 0..3 {
            m = m.max((got.row(i)[c] - w[c]).abs());
        }
    }
    m
}

fn max_de00(got: &SampleSet, want: &[(String, [f64; 3])]) -> f64 {
    let ChannelLayout::Xyz { white, .. } = &got.layout else {
        panic!()
    };
    want.iter()
        .enumerate()
        .map(|(i, (_, w))| {
            let r = got.row(i);
            delta_e_ciede2000(
                xyz_to_lab([r[0], r[1], r[2]], *white),
                xyz_to_lab(*w, *white),
            )
        })
        .fold(0.0, f64::max)
}

#[test]
fn colorchecker_xyz_at_1_and_5_nm_matches_colour_science_within_0_01() {
    // CIE 015:2018 §7: 1 nm summation with the reflectance Sprague-interpolated (CIE 167) and
    // the SPD linearly. The 5 nm run reaches the same numbers because `Fine` integration goes
    // to 1 nm whatever the grid; `Grid` at 5 nm reproduces the plain 5 nm summation.
    for illum in ["D65", "A", "D50", "FL11"] {
        let want = expected(illum, "fine_1nm");
        for step in [1.0, 5.0] {
            let d = max_abs_diff(&xyz(illum, step, Integration::Fine), &want);
            assert!(d < 0.01, "{illum} at {step} nm: max |ΔXYZ| = {d}");
        }
        let d = max_abs_diff(
            &xyz(illum, 5.0, Integration::Grid),
            &expected(illum, "sum_5nm"),
        );
        assert!(d < 0.01, "{illum} 5 nm plain sum: max |ΔXYZ| = {d}");
    }
}

#[test]
fn default_integration_is_the_cie_015_sum_on_the_5_nm_grid() {
    // Issue 14: with default settings (`Auto`) a 5 nm run of tables tabulated at 5 nm is the
    // CIE 015 5 nm sum, colour-science's `sd_to_XYZ(method="Integration")` on the same data
    // (fixture rows `sum_5nm`), to 1e-4 — FL11 included, where `Fine` differs by ~0.08.
    for illum in ["D65", "A", "D50", "FL11"] {
        let got = xyz(illum, 5.0, Integration::default());
        let d = max_abs_diff(&got, &expected(illum, "sum_5nm"));
        eprintln!(
            "{illum} at 5 nm, default integration: max |ΔXYZ| vs colour-science 5 nm = {d:.2e}"
        );
        assert!(d < 1e-4, "{illum}: {d}");
    }
    // On 10 nm FL11's 5 nm data fall between the samples: `Auto` is `Fine` there, bit for bit.
    let auto = xyz("FL11", 10.0, Integration::default());
    let fine = xyz("FL11", 10.0, Integration::Fine);
    assert_eq!(auto.data, fine.data);
}

#[test]
fn fl11_at_10_nm_is_not_fooled_by_its_lines() {
    // FL11's lines (e.g. 545 nm) fall between 10 nm samples. `Fine` integration takes the SPD at
    // its 5 nm source resolution, so the 10 nm result stays close to the 1 nm reference; the
    // remaining error is the reflectance known only every 10 nm. The naive 10 nm sum is several
    // ΔE00 off (the data README reports up to about 4).
    let want = expected("FL11", "fine_1nm");
    let fine = xyz("FL11", 10.0, Integration::Fine);
    let naive = xyz("FL11", 10.0, Integration::Grid);
    let (d_fine, e_fine) = (max_abs_diff(&fine, &want), max_de00(&fine, &want));
    let e_naive = max_de00(&naive, &want);
    eprintln!("FL11 at 10 nm: Fine max |ΔXYZ| = {d_fine:.4}, max ΔE00 = {e_fine:.3}; Grid max ΔE00 = {e_naive:.2}");
    assert!(e_fine < 0.5, "fine 10 nm: {e_fine}");
    assert!(
        e_naive > 2.0,
        "naive 10 nm should be badly off, got {e_naive}"
    );
}

#[test]
fn d_series_and_planck_match_the_cie_formulas() {
    // colour-science's sd_CIE_illuminant_D_series (CIE 015:2018 eq. 4.7–4.11, with and without
    // M1/M2 rounding) and sd_blackbody (c2 = 1.4388e-2 m·K) normalised to 100 at 560 nm.
    let rows = fixture("illuminant_spd_colour_science.csv");
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/illuminant_spd_colour_science.csv");
    let header: Vec<String> = csv::Reader::from_path(path)
        .unwrap()
        .headers()
        .unwrap()
        .iter()
        .map(String::from)
        .collect();
    for (col, name) in header.iter().enumerate().skip(1) {
        let spec = if let Some(t) = name.strip_prefix('D') {
            match t.strip_suffix("_unrounded") {
                Some(k) => format!("daylight:{k}:unrounded"),
                None => format!("daylight:{t}"),
            }
        } else {
            "blackbody:2856".to_string()
        };
        let e = illuminant(&spec, 5.0);
        for (i, r) in rows.iter().enumerate() {
            let want: f64 = r[col].parse().unwrap();
            assert!(
                (e.values[i] - want).abs() < 1e-6 * want.abs().max(1.0),
                "{spec} at {} nm: {} vs {want}",
                &r[0],
                e.values[i]
            );
        }
    }
}

#[test]
fn cct_of_d65() {
    // Reference: colour-science uv_to_CCT_Ohno2013 / _Robertson1968 of the D65 table's
    // chromaticity (5 nm, CIE 1931 2°): 6502.97 K and 6502.36 K. The nominal 6504 K is the
    // CCT of the published rounded chromaticity (0.3127, 0.3290) (CIE 015:2018 Table 11.3).
    use specgraph_nodes::colour::illuminant_cct::illuminant_cct;
    use specgraph_spectra::colour::cct::{xy_to_cct, CctMethod};
    let misc: std::collections::HashMap<String, f64> = fixture("misc_colour_science.csv")
        .iter()
        .map(|r| (r[0].to_string(), r[1].parse().unwrap()))
        .collect();
    // Like for like: the chromaticity by the same 5 nm summation as the fixture.
    let w = specgraph_spectra::colour::xyz::TristimulusWeights::for_illuminant(
        specgraph_spectra::colour::observer::Observer::CIE1931_2,
        &illuminant("D65", 5.0),
        Path::new("."),
        Integration::Grid,
    )
    .unwrap();
    let (x, y) = specgraph_spectra::colour::xyz::chromaticity(w.white);
    assert!(
        (x - misc["d65_x"]).abs() < 1e-9 && (y - misc["d65_y"]).abs() < 1e-9,
        "{x} {y}"
    );
    let (t, duv) = xy_to_cct(x, y, CctMethod::Ohno2013);
    assert!((t - misc["d65_cct_ohno2013"]).abs() < 0.5, "Ohno: {t}");
    assert!(
        (duv - misc["d65_duv_ohno2013"]).abs() < 2e-5,
        "Ohno Duv: {duv}"
    );
    let (tr, dr) = xy_to_cct(x, y, CctMethod::Robertson1968);
    assert!(
        (tr - misc["d65_cct_robertson1968"]).abs() < 0.5
            && (dr - misc["d65_duv_robertson1968"]).abs() < 2e-5,
        "{tr} {dr}"
    );
    let (t_pub, _) = xy_to_cct(0.3127, 0.3290, CctMethod::Ohno2013);
    assert!((t_pub - 6504.0).abs() <= 1.0, "published D65 xy: {t_pub}");
    // The node integrates at 1 nm (the table linearly interpolated), a slightly different xy.
    let (_, _, t_node, _) =
        illuminant_cct(&illuminant("D65", 5.0), Path::new("."), CctMethod::Ohno2013).unwrap();
    assert!((t_node - t).abs() < 3.0, "{t_node}");
    eprintln!("CCT of D65: {t:.2} K from its SPD at 5 nm (Duv {duv:.5}), {t_node:.2} K at 1 nm, {t_pub:.2} K from (0.3127, 0.3290)");
}

#[test]
fn cct_to_uv_matches_colour_science() {
    use specgraph_spectra::colour::cct::{cct_to_uv_ohno2013, cct_to_uv_robertson1968};
    let misc: std::collections::HashMap<String, f64> = fixture("misc_colour_science.csv")
        .iter()
        .map(|r| (r[0].to_string(), r[1].parse().unwrap()))
        .collect();
    for (t, d, key) in [
        (2856.0, 0.0, "2856_0.0"),
        (6504.0, 0.003, "6504_0.003"),
        (4000.0, -0.01, "4000_-0.01"),
    ] {
        let (u, v) = cct_to_uv_ohno2013(t, d);
        assert!(
            (u - misc[&format!("uv_ohno2013_{key}_u")]).abs() < 2e-6
                && (v - misc[&format!("uv_ohno2013_{key}_v")]).abs() < 2e-6,
            "Ohno {key}: {u} {v}"
        );
        let (u, v) = cct_to_uv_robertson1968(t, d);
        assert!(
            (u - misc[&format!("uv_robertson1968_{key}_u")]).abs() < 1e-9
                && (v - misc[&format!("uv_robertson1968_{key}_v")]).abs() < 1e-9,
            "Robertson {key}: {u} {v}"
        );
    }
}

#[test]
fn srgb_of_the_colorchecker_under_d65_within_one_code_value() {
    // Reference: colour-science XYZ_to_sRGB of the same Ohta spectra (the 1 nm XYZ above),
    // IEC 61966-2-1. Published sRGB tables of physical charts (X-Rite, BabelColor) describe
    // other batches and differ from these spectra by several codes, so the same-spectra
    // computation is the like-for-like expectation.
    let want = fixture("colorchecker_srgb_colour_science.csv");
    let samples = xyz("D65", 5.0, Integration::Fine);
    let out = Display::default()
        .evaluate(
            &ctx(5.0),
            &Inputs::new().with("colours", Value::Samples(samples)),
        )
        .unwrap();
    let mut out = out;
    let Some(Value::Samples(rgb)) = out.take("out") else {
        panic!()
    };
    let mut worst = 0i32;
    for (i, r) in want.iter().enumerate() {
        assert_eq!(&rgb.names[i], &r[0]);
        for c in 0..3 {
            let code = (rgb.row(i)[c] * 255.0).round() as i32;
            let w: i32 = r[1 + c].parse().unwrap();
            worst = worst.max((code - w).abs());
        }
    }
    assert!(worst <= 1, "worst sRGB code difference {worst}");
}

#[test]
fn adapted_colorchecker_under_a_matches_colour_science_in_write_table_and_display() {
    // Issue 15: the Ohta chart under A (5 nm, default integration), adapted to the sRGB white
    // (D65) by each von Kries-type CAT, as linear sRGB: `write_table`'s `srgb_*_lin` columns and
    // `display` (encoding Linear) against colour-science's chromatic_adaptation_VonKries +
    // XYZ_to_RGB (fixture colorchecker_adapted_colour_science.csv), to 1e-3.
    use specgraph_nodes::io::write_table::WriteTable;
    use specgraph_spectra::colour::adaptation::Cat;
    use specgraph_spectra::display::deferred::Encoding;
    let want = fixture("colorchecker_adapted_colour_science.csv");
    let samples = xyz("A", 5.0, Integration::default());
    let dir = tempfile::tempdir().unwrap();
    let tctx = EvalContext::standalone(grid(5.0), dir.path());
    for (cat, name) in [
        (Cat::VonKries, "VonKries"),
        (Cat::Bradford, "Bradford"),
        (Cat::Cat02, "Cat02"),
        (Cat::Cat16, "Cat16"),
    ] {
        let rows: Vec<&csv::StringRecord> = want.iter().filter(|r| &r[0] == name).collect();
        assert_eq!(rows.len(), 24, "{name}");
        WriteTable {
            path: "t.csv".into(),
            adaptation: cat,
            ..Default::default()
        }
        .evaluate(
            &tctx,
            &Inputs::new().with("colours", Value::Samples(samples.clone())),
        )
        .unwrap();
        let mut rdr = csv::Reader::from_path(dir.path().join("t.csv")).unwrap();
        let header = rdr.headers().unwrap().clone();
        let col = |n: &str| header.iter().position(|h| h == n).unwrap();
        let cols = [col("srgb_R_lin"), col("srgb_G_lin"), col("srgb_B_lin")];
        let table: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
        let Some(Value::Samples(lin)) = Display {
            adaptation: cat,
            encoding: Encoding::Linear,
            gamut: specgraph_spectra::display::encode::Gamut::Clip,
            ..Default::default()
        }
        .evaluate(
            &ctx(5.0),
            &Inputs::new().with("colours", Value::Samples(samples.clone())),
        )
        .unwrap()
        .take("out") else {
            panic!()
        };
        let mut worst = 0.0f64;
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(&table[i][0], &r[1]);
            for c in 0..3 {
                let w: f64 = r[2 + c].parse().unwrap();
                let t: f64 = table[i][cols[c]].parse().unwrap();
                worst = worst.max((t - w).abs());
                // `display` clips to the gamut; compare where the reference is inside it.
                if (0.0..=1.0).contains(&w) {
                    worst = worst.max((lin.row(i)[c] - w).abs());
                }
            }
        }
        eprintln!("{name}: A → D65, max |Δ linear sRGB| vs colour-science = {worst:.2e}");
        assert!(worst < 1e-3, "{name}: {worst}");
    }
}

#[test]
fn babelcolor_chart_agrees_with_its_published_chromaticities() {
    // Published: BabelColor's xyY of its average chart under D50 (colorchecker_chromaticities_xyY.csv,
    // from colour.CCS_COLOURCHECKERS["BabelColor Average"]) vs XYZ computed here from the
    // BabelColor spectra under D50 (10 nm data, 380–730 nm, end values held to 780 nm).
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("spectra/data/colorchecker_chromaticities_xyY.csv"),
    )
    .unwrap();
    let mut rdr = csv::Reader::from_reader(text.as_bytes());
    let published: Vec<(f64, f64, f64)> = rdr
        .records()
        .map(|r| r.unwrap())
        .filter(|r| &r[0] == "BabelColor Average")
        .map(|r| {
            (
                r[3].parse().unwrap(),
                r[4].parse().unwrap(),
                r[5].parse().unwrap(),
            )
        })
        .collect();
    assert_eq!(published.len(), 24);
    let spectra = Spectra {
        source: "builtin:colorchecker_babelcolor".into(),
        ..Default::default()
    };
    let mut s = spectra.evaluate(&ctx(5.0), &Inputs::new()).unwrap();
    let Some(Value::Samples(s)) = s.take("out") else {
        panic!()
    };
    let inputs = Inputs::new()
        .with("spectra", Value::Samples(s))
        .with("illuminant", Value::Illuminant(illuminant("D50", 5.0)));
    let Some(Value::Samples(x)) = ToXyz::default()
        .evaluate(&ctx(5.0), &inputs)
        .unwrap()
        .take("out")
    else {
        panic!()
    };
    for (i, (px, py, pyy)) in published.iter().enumerate() {
        let r = x.row(i);
        let s = r[0] + r[1] + r[2];
        assert!(
            (r[0] / s - px).abs() < 0.002 && (r[1] / s - py).abs() < 0.002,
            "patch {i}: {} {} vs {px} {py}",
            r[0] / s,
            r[1] / s
        );
        assert!(
            (r[1] / 100.0 - pyy).abs() < 0.005,
            "patch {i}: Y {} vs {pyy}",
            r[1] / 100.0
        );
    }
}

#[test]
fn xyz_to_rgb_matrices_match_the_standards() {
    // Published XYZ → RGB matrices: IEC 61966-2-1:1999 eq. (F.7) (4 decimals) and Adobe RGB (1998)
    // Color Image Encoding v2005-05 §4.3.4.1 (5 decimals). Both standards derived them from
    // rounded values, hence 5e-4. The RGB → Y rows are the luma coefficients ITU-R BT.709-6
    // item 3.2 (0.2126, 0.7152, 0.0722) and BT.2020-2 Table 4 (0.2627, 0.6780, 0.0593). Display
    // P3 and BT.2020 full matrices are checked against colour-science's derivation.
    let srgb = [
        [3.2406, -1.5372, -0.4986],
        [-0.9689, 1.8758, 0.0415],
        [0.0557, -0.2040, 1.0570],
    ];
    let adobe = [
        [2.04159, -0.56501, -0.34473],
        [-0.96924, 1.87597, 0.04156],
        [0.01344, -0.11836, 1.01517],
    ];
    for (id, want) in [("srgb", srgb), ("adobe_rgb", adobe)] {
        let p = DisplayProfile::builtin(id).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                assert!(
                    (p.xyz_to_rgb[i][j] - want[i][j]).abs() < 5e-4,
                    "{id} {i}{j}: {}",
                    p.xyz_to_rgb[i][j]
                );
            }
        }
    }
    for (id, luma) in [
        ("srgb", [0.2126, 0.7152, 0.0722]),
        ("rec2020", [0.2627, 0.6780, 0.0593]),
    ] {
        let y = DisplayProfile::builtin(id).unwrap().luminance();
        for c in 0..3 {
            assert!((y[c] - luma[c]).abs() < 5e-5, "{id}: {y:?}");
        }
    }
    let misc: std::collections::HashMap<String, f64> = fixture("misc_colour_science.csv")
        .iter()
        .map(|r| (r[0].to_string(), r[1].parse().unwrap()))
        .collect();
    for id in ["srgb", "adobe_rgb", "display_p3", "rec2020"] {
        let p = DisplayProfile::builtin(id).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let w = misc[&format!("{id}_rgb_to_xyz_{i}{j}")];
                // colour-science rounds sRGB's and Adobe's to the published 4–5 decimals.
                assert!(
                    (p.rgb_to_xyz[i][j] - w).abs() < 6e-5,
                    "{id} {i}{j}: {} vs {w}",
                    p.rgb_to_xyz[i][j]
                );
            }
        }
    }
}

#[test]
fn profile_from_primary_spectra_round_trips_through_chromaticities() {
    // Round trip: the matrix from the Apple Studio Display's measured primary SPDs equals the
    // matrix rebuilt from those primaries' chromaticities and their sum's white (RP 177).
    let t = specgraph_spectra::spectral::data::table(
        "display_spd_apple_studio_display_380_780_5nm.csv",
    )
    .unwrap();
    let a = DisplayProfile::from_primary_spectra(
        "apple",
        t,
        specgraph_spectra::colour::observer::Observer::CIE1931_2,
        Transfer::Srgb,
    )
    .unwrap();
    let b =
        DisplayProfile::from_chromaticities("apple", "apple", a.primaries, a.white, Transfer::Srgb)
            .unwrap();
    for i in 0..3 {
        for j in 0..3 {
            assert!((a.rgb_to_xyz[i][j] - b.rgb_to_xyz[i][j]).abs() < 1e-12);
        }
    }
    assert!((a.white_xyz()[1] - 1.0).abs() < 1e-12);
}

#[test]
fn sprague_matches_colour_science() {
    // colour-science SpragueInterpolator of two Ohta patches, 5 nm → 1 nm.
    use specgraph_spectra::spectral::resample::{resample, Interpolation};
    let t =
        specgraph_spectra::spectral::data::table("reflectance_colorchecker_n_ohta_380_780_5nm.csv")
            .unwrap();
    let rows = fixture("sprague_colour_science.csv");
    for (k, name) in ["dark skin", "blue"].iter().enumerate() {
        let got = resample(
            &t.wavelengths,
            t.column(name).unwrap(),
            &grid(1.0),
            Interpolation::Sprague,
        );
        for (i, r) in rows.iter().enumerate() {
            let w: f64 = r[1 + k].parse().unwrap();
            assert!(
                (got[i] - w).abs() < 1e-10,
                "{name} {} nm: {} vs {w}",
                &r[0],
                got[i]
            );
        }
    }
}

#[test]
fn display_of_an_image_with_a_pending_map_equals_the_samples_path() {
    // Consistency: a 24-pixel reflectance image whose Sprague-free identity "pending map" is
    // composed by the display node gives the codes of the per-sample path.
    let step = 5.0;
    let s = chart(step);
    let e = illuminant("D65", step);
    let l = s.channels();
    let data: Vec<f32> = s.data.iter().map(|&v| v as f32).collect();
    let img = Image::new(6, 4, ChannelLayout::Spectral(grid(step)), data);
    let ident = specgraph_core::LinearMap {
        input: ChannelLayout::Spectral(grid(step)),
        output: ChannelLayout::Spectral(grid(step)),
        data: (0..l * l)
            .map(|k| if k / l == k % l { 1.0 } else { 0.0 })
            .collect(),
    };
    let img = img.then_linear(&ident);
    let node = Display::default();
    let Some(Value::Image(out)) = node
        .evaluate(
            &ctx(step),
            &Inputs::new()
                .with("colours", Value::Image(img))
                .with("illuminant", Value::Illuminant(e.clone())),
        )
        .unwrap()
        .take("out")
    else {
        panic!()
    };
    let Some(Value::Samples(want)) = node
        .evaluate(
            &ctx(step),
            &Inputs::new()
                .with("colours", Value::Samples(s))
                .with("illuminant", Value::Illuminant(e)),
        )
        .unwrap()
        .take("out")
    else {
        panic!()
    };
    // On images `display` defers its encoding to the writer (display/deferred.rs): encode the
    // pending map + transfer curve the way write_image does, then compare codes.
    let enc = deferred::DisplayEncoding::of(&out)
        .unwrap()
        .expect("a display image carries its encoding");
    let out = deferred::encoded_image(&out, &enc).unwrap();
    assert_eq!(out.data.len(), want.data.len());
    for (a, b) in out.data.iter().zip(&want.data) {
        assert!(((*a as f64 - b) * 255.0).abs() <= 1.0 + 1e-6, "{a} vs {b}");
    }
}

#[test]
fn srgb_iec_reproduces_colour_science_linear_srgb_where_srgb_differs_by_its_rounding() {
    // colour-science's XYZ_to_RGB(XYZ, "sRGB") multiplies by IEC 61966-2-1's printed 4-digit
    // matrix. Applied to colour-science's own XYZ (the fixture's, so only the matrix differs),
    // `srgb_iec` must give its linear values to the fixture's 10 digits; `srgb`, derived from the
    // primaries at full precision, differs by the standard's rounding (up to ~1.7e-4).
    let want = fixture("colorchecker_srgb_colour_science.csv");
    let xyz: std::collections::HashMap<String, [f64; 3]> =
        expected("D65", "fine_1nm").into_iter().collect();
    let worst = |id: &str| {
        let p = DisplayProfile::builtin(id).unwrap();
        let mut worst = 0.0f64;
        for r in &want {
            let x = xyz[&r[0]].map(|v| v / 100.0);
            for c in 0..3 {
                let lin: f64 = (0..3).map(|k| p.xyz_to_rgb[c][k] * x[k]).sum();
                let w: f64 = r[4 + c].parse().unwrap();
                worst = worst.max((lin - w).abs());
            }
        }
        worst
    };
    let (iec, derived) = (worst("srgb_iec"), worst("srgb"));
    eprintln!("max |Δ linear sRGB| vs colour-science: srgb_iec {iec:.2e}, srgb {derived:.2e}");
    assert!(iec < 1e-9, "srgb_iec: {iec:.2e}");
    assert!(derived > 1e-5 && derived < 3e-4, "srgb: {derived:.2e}");
}
