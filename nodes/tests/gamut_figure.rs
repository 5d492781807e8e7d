//! graphs/gamut.ron evaluated node by node (the scheduler lives in core): the Fig. 7 PNG and
//! the table of in-gamut flags. Expectations: every CES99 sample lies inside the spectral locus,
//! so it is in gamut of at least Rec.2020 far more often than of sRGB (gamut areas ordered
//! sRGB < Display P3 < Rec.2020), and the table keeps the contract's header prefix.

use std::path::Path;

use specgraph_core::{EvalContext, Inputs, Node, SpectralGrid, Value};
use specgraph_nodes::colour::to_xyz::ToXyz;
use specgraph_nodes::display::chromaticity_plot::ChromaticityPlot;
use specgraph_nodes::io::write_table::WriteTable;
use specgraph_nodes::spectral::illuminant::Illuminant;
use specgraph_nodes::spectral::spectra::Spectra;

fn take(mut o: specgraph_core::Outputs) -> Value {
    o.take("out").unwrap()
}

#[test]
fn gamut_graph_draws_fig7_and_flags_out_of_gamut_samples() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = std::env::var("SPECGRAPH_FIG_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or(dir.path().to_path_buf());
    let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, &out_dir);
    let e = take(
        Illuminant::default()
            .evaluate(&ctx, &Inputs::new())
            .unwrap(),
    );
    let mut sets = Vec::new();
    for src in ["colorchecker_n_ohta", "ces99", "cqs_vs", "pmc_chart"] {
        let s = take(
            Spectra {
                source: format!("builtin:{src}"),
                ..Default::default()
            }
            .evaluate(&ctx, &Inputs::new())
            .unwrap(),
        );
        let x = take(
            ToXyz::default()
                .evaluate(
                    &ctx,
                    &Inputs::new()
                        .with("spectra", s)
                        .with("illuminant", e.clone()),
                )
                .unwrap(),
        );
        sets.push(x);
    }
    let mut inputs = Inputs::new();
    for (port, v) in ["colours", "colours_2", "colours_3", "colours_4"]
        .iter()
        .zip(&sets)
    {
        inputs = inputs.with(port, v.clone());
    }
    let plot = ChromaticityPlot {
        path: "gamut_uv.png".into(),
        title: "Reflectance sets under D65, CIE 1976 u′v′".into(),
        ..Default::default()
    };
    plot.evaluate(&ctx, &inputs).unwrap();
    let png = image::open(out_dir.join("gamut_uv.png")).unwrap();
    assert_eq!((png.width(), png.height()), (800, 800));

    let table = WriteTable {
        path: "gamut_ces99.csv".into(),
        profiles: vec![
            "srgb".into(),
            "adobe_rgb".into(),
            "display_p3".into(),
            "rec2020".into(),
        ],
        ..Default::default()
    };
    table
        .evaluate(&ctx, &Inputs::new().with("colours", sets[1].clone()))
        .unwrap();
    let text = std::fs::read_to_string(out_dir.join("gamut_ces99.csv")).unwrap();
    assert!(text.starts_with("name,X,Y,Z,x,y,L,a,b,u_prime,v_prime,srgb_R_lin"));
    let mut rdr = csv::Reader::from_reader(text.as_bytes());
    let h = rdr.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let (s, p3, r2020) = (
        col("srgb_in_gamut"),
        col("display_p3_in_gamut"),
        col("rec2020_in_gamut"),
    );
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 99);
    let count = |c: usize| rows.iter().filter(|r| &r[c] == "true").count();
    let (ns, np3, n2020) = (count(s), count(p3), count(r2020));
    eprintln!("CES99 under D65 in gamut: sRGB {ns}/99, Display P3 {np3}/99, Rec.2020 {n2020}/99");
    assert!(
        ns <= np3 && np3 <= n2020 && n2020 == 99 && ns < 99,
        "{ns} {np3} {n2020}"
    );
    let _ = Path::new(".");
}
