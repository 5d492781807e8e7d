//! Colour-science figures (issue 3), each beside its tolerance or the naive method it beats,
//! measured in this run against the independent references the tests use (colour-science
//! fixtures in `nodes/tests/fixtures`, Sharma et al.'s published ΔE00 pairs, the CIE's
//! published chromaticities):
//! - the ColorChecker (N. Ohta) XYZ under D65, A, D50, FL11 at 1, 5 and 10 nm: max |ΔXYZ| from
//!   colour-science's 1 nm CIE 015 computation (Y = 100), tolerance 0.01;
//! - FL11 at 10 nm: max ΔE00 of the `Fine` integration vs the naive 10 nm sum (`Grid`);
//! - the default integration (`Auto`) at 5 nm vs colour-science's 5 nm CIE 015 sum (issue 14,
//!   tolerance 1e-4), and which route `Auto` takes at 10 nm;
//! - the chart under A adapted to D65 by each CAT, linear sRGB vs colour-science (issue 15,
//!   tolerance 1e-3);
//! - CIEDE2000 on the 34 pairs of Sharma, Wu & Dalal (2005): max |error|, tolerance 1e-4;
//! - CCT of D65 from its SPD and from the CIE's published chromaticities (Ohno 2013, Robertson);
//! - sRGB 8-bit codes of the ColorChecker under D65 vs colour-science: max |Δcode|, tolerance 1.
//!
//! The encode benchmark of issue 3 (XYZ → display of 1920×1080 vs memcpy) is measured with the
//! Step B relight figures, not here.

use std::path::Path;

use specgraph_core::{
    ChannelLayout, EvalContext, Illuminant, Inputs, Node, SampleSet, SpectralGrid, Value,
};
use specgraph_nodes::colour::illuminant_cct::illuminant_cct;
use specgraph_nodes::colour::to_xyz::ToXyz;
use specgraph_nodes::display::to_display::Display;
use specgraph_nodes::spectral::illuminant::Illuminant as IlluminantNode;
use specgraph_nodes::spectral::spectra::Spectra;
use specgraph_spectra::colour::adaptation::{mat3_vec, Cat};
use specgraph_spectra::colour::cct::{xy_to_cct, CctMethod};
use specgraph_spectra::colour::difference::{delta_e_ciede2000, SHARMA_2005};
use specgraph_spectra::colour::lab::xyz_to_lab;
use specgraph_spectra::colour::observer::Observer;
use specgraph_spectra::colour::xyz::{chromaticity, Integration, TristimulusWeights};
use specgraph_spectra::display::profile::DisplayProfile;
use specgraph_spectra::spectral::illuminants::daylight_xy;

const XYZ_FIXTURE: &str =
    include_str!("../../nodes/tests/fixtures/colorchecker_xyz_colour_science.csv");
const SRGB_FIXTURE: &str =
    include_str!("../../nodes/tests/fixtures/colorchecker_srgb_colour_science.csv");
const MISC_FIXTURE: &str = include_str!("../../nodes/tests/fixtures/misc_colour_science.csv");
const ADAPTED_FIXTURE: &str =
    include_str!("../../nodes/tests/fixtures/colorchecker_adapted_colour_science.csv");

fn records(text: &str) -> Result<Vec<csv::StringRecord>, String> {
    csv::Reader::from_reader(text.as_bytes())
        .records()
        .map(|r| r.map_err(|e| e.to_string()))
        .collect()
}

fn ctx(step: f64) -> Result<EvalContext, String> {
    let g = SpectralGrid::new(380.0, 780.0, step).map_err(|e| e.to_string())?;
    Ok(EvalContext::standalone(g, Path::new(".")))
}

fn illuminant(spec: &str, step: f64) -> Result<Illuminant, String> {
    let node = IlluminantNode {
        spec: spec.into(),
        ..Default::default()
    };
    match node
        .evaluate(&ctx(step)?, &Inputs::new())
        .map_err(|e| e.to_string())?
        .take("out")
    {
        Some(Value::Illuminant(i)) => Ok(i),
        _ => Err("no illuminant".into()),
    }
}

fn xyz(spec: &str, step: f64, integration: Integration) -> Result<SampleSet, String> {
    let c = ctx(step)?;
    let chart = match Spectra::default()
        .evaluate(&c, &Inputs::new())
        .map_err(|e| e.to_string())?
        .take("out")
    {
        Some(Value::Samples(s)) => s,
        _ => return Err("no spectra".into()),
    };
    let node = ToXyz {
        integration,
        ..Default::default()
    };
    let inputs = Inputs::new()
        .with("spectra", Value::Samples(chart))
        .with("illuminant", Value::Illuminant(illuminant(spec, step)?));
    match node
        .evaluate(&c, &inputs)
        .map_err(|e| e.to_string())?
        .take("out")
    {
        Some(Value::Samples(s)) => Ok(s),
        _ => Err("no XYZ".into()),
    }
}

/// (max |ΔXYZ|, max ΔE00) of `got` against the fixture rows for (illuminant, method).
fn deviation(got: &SampleSet, illum: &str, method: &str) -> Result<(f64, f64), String> {
    let ChannelLayout::Xyz { white, .. } = &got.layout else {
        return Err("not XYZ".into());
    };
    let want: Vec<[f64; 3]> = records(XYZ_FIXTURE)?
        .iter()
        .filter(|r| &r[0] == illum && &r[1] == method)
        .map(|r| [3, 4, 5].map(|i| r[i].parse().unwrap_or(f64::NAN)))
        .collect();
    if want.len() != got.len() {
        return Err(format!(
            "{} fixture rows for {} patches",
            want.len(),
            got.len()
        ));
    }
    let (mut dxyz, mut de) = (0.0f64, 0.0f64);
    for (i, w) in want.iter().enumerate() {
        let r = got.row(i);
        for c in 0..3 {
            dxyz = dxyz.max((r[c] - w[c]).abs());
        }
        de = de.max(delta_e_ciede2000(
            xyz_to_lab([r[0], r[1], r[2]], *white),
            xyz_to_lab(*w, *white),
        ));
    }
    Ok((dxyz, de))
}

fn run_inner() -> Result<(), String> {
    println!("ColorChecker (N. Ohta) XYZ, Fine integration, vs colour-science CIE 015 1 nm (Y = 100; tolerance 0.01):");
    println!("| illuminant | 1 nm max abs dXYZ | 5 nm | 10 nm | worst / tolerance (1 and 5 nm) |\n|---|---|---|---|---|");
    for illum in ["D65", "A", "D50", "FL11"] {
        let d: Vec<f64> = [1.0, 5.0, 10.0]
            .iter()
            .map(|s| deviation(&xyz(illum, *s, Integration::Fine)?, illum, "fine_1nm").map(|x| x.0))
            .collect::<Result<_, _>>()?;
        println!(
            "| {illum} | {:.5} | {:.5} | {:.4} | {:.2} |",
            d[0],
            d[1],
            d[2],
            d[0].max(d[1]) / 0.01
        );
    }
    let (fine_xyz, fine_de) =
        deviation(&xyz("FL11", 10.0, Integration::Fine)?, "FL11", "fine_1nm")?;
    let (_, naive_de) = deviation(&xyz("FL11", 10.0, Integration::Grid)?, "FL11", "fine_1nm")?;
    println!(
        "FL11 at 10 nm vs the 1 nm reference: Fine max |dXYZ| {fine_xyz:.4}, max ΔE00 {fine_de:.3}; \
         naive 10 nm sum (Grid) max ΔE00 {naive_de:.2}; ratio Fine/naive {:.3}",
        fine_de / naive_de
    );

    // Issue 14: the default (`Auto`) is the CIE 015 sum where the grid samples the data.
    println!("Default integration (`Auto`) vs colour-science's CIE 015 5 nm sum (sd_to_XYZ, method Integration), tolerance 1e-4:");
    println!("| illuminant | 5 nm Auto max abs dXYZ | 5 nm Fine max abs dXYZ | Auto at 10 nm is |\n|---|---|---|---|");
    for illum in ["D65", "A", "D50", "FL11"] {
        let auto = deviation(&xyz(illum, 5.0, Integration::default())?, illum, "sum_5nm")?.0;
        let fine = deviation(&xyz(illum, 5.0, Integration::Fine)?, illum, "sum_5nm")?.0;
        let at10 = if xyz(illum, 10.0, Integration::default())?.data
            == xyz(illum, 10.0, Integration::Fine)?.data
        {
            "Fine"
        } else {
            "Grid"
        };
        println!("| {illum} | {auto:.1e} | {fine:.4} | {at10} |");
    }

    // Issue 15: chromatic adaptation A → D65 (sRGB white) against colour-science.
    let adapted = records(ADAPTED_FIXTURE)?;
    let a_xyz = xyz("A", 5.0, Integration::default())?;
    println!("ColorChecker under A adapted to D65, linear sRGB vs colour-science chromatic_adaptation_VonKries + XYZ_to_RGB (tolerance 1e-3):");
    println!("| CAT | max abs dRGB |\n|---|---|");
    for (cat, name) in [
        (Cat::VonKries, "VonKries"),
        (Cat::Bradford, "Bradford"),
        (Cat::Cat02, "Cat02"),
        (Cat::Cat16, "Cat16"),
    ] {
        let ChannelLayout::Xyz { white, .. } = &a_xyz.layout else {
            return Err("not XYZ".into());
        };
        let m = DisplayProfile::builtin("srgb")
            .map_err(|e| e.to_string())?
            .xyz_to_linear_rgb_matrix(cat, *white, 100.0);
        let mut worst = 0.0f64;
        for (i, r) in adapted.iter().filter(|r| &r[0] == name).enumerate() {
            let x = a_xyz.row(i);
            let lin = mat3_vec(&m, [x[0], x[1], x[2]]);
            for c in 0..3 {
                let w: f64 = r[2 + c].parse().map_err(|_| "bad fixture".to_string())?;
                worst = worst.max((lin[c] - w).abs());
            }
        }
        println!("| {name} | {worst:.1e} |");
    }

    let worst = SHARMA_2005
        .iter()
        .map(|p| (delta_e_ciede2000([p[0], p[1], p[2]], [p[3], p[4], p[5]]) - p[6]).abs())
        .fold(0.0, f64::max);
    println!(
        "CIEDE2000 on the 34 Sharma, Wu & Dalal (2005) pairs: max |error| {worst:.2e} (tolerance 1e-4, ratio {:.2}; the table has 4 decimals, so 5e-5 is rounding)",
        worst / 1e-4
    );

    // CCT of D65: which chromaticity gives which temperature.
    let misc: std::collections::HashMap<String, f64> = records(MISC_FIXTURE)?
        .iter()
        .filter_map(|r| Some((r[0].to_string(), r[1].parse().ok()?)))
        .collect();
    let d65 = illuminant("D65", 5.0)?;
    let w5 = TristimulusWeights::for_illuminant(
        Observer::CIE1931_2,
        &d65,
        Path::new("."),
        Integration::Grid,
    )
    .map_err(|e| e.to_string())?;
    let (x5, y5) = chromaticity(w5.white);
    let (xd, yd) = daylight_xy(6504.0);
    let wide = {
        let g = SpectralGrid::new(360.0, 780.0, 5.0).map_err(|e| e.to_string())?;
        let c = EvalContext::standalone(g, Path::new("."));
        let node = IlluminantNode {
            spec: "D65".into(),
            ..Default::default()
        };
        let e = match node
            .evaluate(&c, &Inputs::new())
            .map_err(|e| e.to_string())?
            .take("out")
        {
            Some(Value::Illuminant(i)) => i,
            _ => return Err("no illuminant".into()),
        };
        let w = TristimulusWeights::for_illuminant(
            Observer::CIE1931_2,
            &e,
            Path::new("."),
            Integration::Grid,
        )
        .map_err(|e| e.to_string())?;
        chromaticity(w.white)
    };
    let (_, _, t_fine, _) =
        illuminant_cct(&d65, Path::new("."), CctMethod::Ohno2013).map_err(|e| e.to_string())?;
    let w1 = TristimulusWeights::for_illuminant(
        Observer::CIE1931_2,
        &d65,
        Path::new("."),
        Integration::Fine,
    )
    .map_err(|e| e.to_string())?;
    let (x1, y1) = chromaticity(w1.white);
    println!("CCT of D65 (nominal 6504 K = 6500 K × 1.4388/1.4380, the revised c2):");
    println!("| chromaticity | x | y | Ohno 2013 (K) | Robertson 1968 (K) | colour-science Ohno (K) |\n|---|---|---|---|---|---|");
    for (name, x, y, cs) in [
        (
            "D65 SPD 380–780 nm, 5 nm sum, CIE 1931 2°",
            x5,
            y5,
            misc.get("d65_cct_ohno2013").map(|v| format!("{v:.2}")),
        ),
        (
            "D65 SPD 380–780 nm, 1 nm sum (SPD linear), `illuminant_cct` default",
            x1,
            y1,
            None,
        ),
        ("D65 SPD 360–780 nm, 5 nm sum", wide.0, wide.1, None),
        (
            "CIE 015:2018 published (0.3127, 0.3290)",
            0.3127,
            0.3290,
            None,
        ),
        (
            "CIE 015 5-decimal (0.31271, 0.32902)",
            0.31271,
            0.32902,
            None,
        ),
        ("D-series formula at 6504 K (eq. 4.7–4.8)", xd, yd, None),
    ] {
        let (o, _) = xy_to_cct(x, y, CctMethod::Ohno2013);
        let (r, _) = xy_to_cct(x, y, CctMethod::Robertson1968);
        println!(
            "| {name} | {x:.5} | {y:.5} | {o:.2} | {r:.2} | {} |",
            cs.unwrap_or_else(|| "".into())
        );
    }
    println!(
        "6504 ± 1 K holds for the published xy and the 360–780 nm SPD; the 380–780 nm run-grid sums give {:.2} K (5 nm) and {t_fine:.2} K (1 nm), {:.2} and {:.2} K from 6504",
        xy_to_cct(x5, y5, CctMethod::Ohno2013).0,
        6504.0 - xy_to_cct(x5, y5, CctMethod::Ohno2013).0,
        6504.0 - t_fine
    );

    let want = records(SRGB_FIXTURE)?;
    let samples = xyz("D65", 5.0, Integration::Fine)?;
    let rgb = match Display::default()
        .evaluate(
            &ctx(5.0)?,
            &Inputs::new().with("colours", Value::Samples(samples)),
        )
        .map_err(|e| e.to_string())?
        .take("out")
    {
        Some(Value::Samples(s)) => s,
        _ => return Err("no display RGB".into()),
    };
    let mut worst = 0i64;
    for (i, r) in want.iter().enumerate() {
        for c in 0..3 {
            let code = (rgb.row(i)[c] * 255.0).round() as i64;
            let w: i64 = r[1 + c]
                .parse()
                .map_err(|_| "bad sRGB fixture".to_string())?;
            worst = worst.max((code - w).abs());
        }
    }
    println!("sRGB 8-bit codes of the ColorChecker under D65 vs colour-science XYZ_to_sRGB: max |dcode| {worst} (tolerance 1)");
    Ok(())
}

pub fn run() {
    println!("== colour ==");
    if let Err(e) = run_inner() {
        println!("colour section failed: {e}");
    }
}
