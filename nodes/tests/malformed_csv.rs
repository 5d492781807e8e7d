//! Every malformed user CSV is an error that names the file, the line and the column, through
//! each node that reads one: `spectra` (csv:), `illuminant` (csv:), `display` (primaries: and
//! lut:). Expectations are hand-written from the bad files below.

use std::path::Path;

use specgraph_core::{EvalContext, Inputs, Node, SampleSet, SpectralGrid, Value};
use specgraph_nodes::display::to_display::Display;
use specgraph_nodes::spectral::illuminant::Illuminant;
use specgraph_nodes::spectral::spectra::Spectra;

const CASES: &[(&str, &str, &str)] = &[
    (
        "ragged.csv",
        "wavelength_nm,a,b,c\n380,1,2,3\n385,1,2\n",
        "ragged.csv:3:4: row has 3 fields, the header has 4",
    ),
    (
        "text.csv",
        "wavelength_nm,a,b,c\n380,1,2,3\n385,1,x,3\n",
        "text.csv:3:3: `x` is not a number",
    ),
    (
        "order.csv",
        "wavelength_nm,a,b,c\n380,1,2,3\n390,1,2,3\n385,1,2,3\n",
        "order.csv:4:1: wavelength 385 nm does not increase",
    ),
    ("empty.csv", "", "empty.csv:1:1: the file is empty"),
    (
        "far.csv",
        "wavelength_nm,a,b,c\n900,1,2,3\n905,1,2,3\n",
        "far.csv:2:1: data covers 900–905 nm, which does not overlap the grid",
    ),
];

fn err_of(node: &dyn Fn(&EvalContext) -> Result<(), String>, dir: &Path) -> String {
    let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir);
    node(&ctx).unwrap_err()
}

#[test]
fn malformed_csvs_name_file_line_and_column_in_every_reader() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text, want) in CASES {
        std::fs::write(dir.path().join(name), text).unwrap();
        let spectra = |ctx: &EvalContext| {
            Spectra {
                source: format!("csv:{name}"),
                ..Default::default()
            }
            .evaluate(ctx, &Inputs::new())
            .map(|_| ())
            .map_err(|e| e.to_string())
        };
        let illum = |ctx: &EvalContext| {
            Illuminant {
                spec: format!("csv:{name}"),
                ..Default::default()
            }
            .evaluate(ctx, &Inputs::new())
            .map(|_| ())
            .map_err(|e| e.to_string())
        };
        let xyz = SampleSet::new(
            specgraph_core::ChannelLayout::Xyz {
                observer: "CIE 1931 2°".into(),
                white: [95.047, 100.0, 108.883],
            },
            vec!["w".into()],
            vec![50.0, 50.0, 50.0],
        );
        let primaries = |ctx: &EvalContext| {
            Display {
                profile: format!("primaries:{name}"),
                ..Default::default()
            }
            .evaluate(
                ctx,
                &Inputs::new().with("colours", Value::Samples(xyz.clone())),
            )
            .map(|_| ())
            .map_err(|e| e.to_string())
        };
        for (reader, f) in [
            (
                "spectra",
                &spectra as &dyn Fn(&EvalContext) -> Result<(), String>,
            ),
            ("illuminant", &illum),
            ("display primaries", &primaries),
        ] {
            if *name == "far.csv" && reader == "display primaries" {
                continue; // emission spectra outside the CMFs' range are refused differently (no luminance)
            }
            let e = err_of(f, dir.path());
            let file = dir.path().join(name).display().to_string();
            assert!(
                e.contains(&file),
                "{reader}/{name}: `{e}` does not name the file"
            );
            let located = want.replacen(name, &file, 1);
            assert!(
                e.contains(&located),
                "{reader}/{name}: got `{e}`, want `{located}`"
            );
        }
    }
}

#[test]
fn malformed_response_luts_are_located() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "lut_order.csv",
            "input,R,G,B\n0,0,0,0\n0.5,0.2,0.2,0.2\n1,0.1,1,1\n",
            "lut_order.csv:4:2: luminance 0.1 does not increase",
        ),
        (
            "lut_range.csv",
            "input,R,G,B\n0,0,0,0\n1.5,1,1,1\n",
            "lut_range.csv:3:1: drive 1.5 is outside 0..1",
        ),
        (
            "lut_header.csv",
            "drive,R,G,B\n0,0,0,0\n1,1,1,1\n",
            "lut_header.csv:1:1: the first column must be `input`",
        ),
        (
            "lut_cols.csv",
            "input,R,G\n0,0,0\n1,1,1\n",
            "lut_cols.csv:1:2: a response LUT needs columns input,R,G,B",
        ),
    ];
    let xyz = SampleSet::new(
        specgraph_core::ChannelLayout::Xyz {
            observer: "CIE 1931 2°".into(),
            white: [95.047, 100.0, 108.883],
        },
        vec!["w".into()],
        vec![50.0, 50.0, 50.0],
    );
    for (name, text, want) in cases {
        std::fs::write(dir.path().join(name), text).unwrap();
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
        let e = Display {
            transfer: format!("lut:{name}"),
            ..Default::default()
        }
        .evaluate(
            &ctx,
            &Inputs::new().with("colours", Value::Samples(xyz.clone())),
        )
        .unwrap_err()
        .to_string();
        let located = want.replacen(name, &dir.path().join(name).display().to_string(), 1);
        assert!(e.contains(&located), "{name}: got `{e}`, want `{located}`");
    }
    // A valid LUT equal to a 2.2 power curve encodes like `gamma:2.2` to within its
    // piecewise-linear interpolation error.
    let mut lut = String::from("input,R,G,B\n");
    for k in 0..=64 {
        let d = k as f64 / 64.0;
        let l = d.powf(2.2);
        lut.push_str(&format!("{d},{l},{l},{l}\n"));
    }
    std::fs::write(dir.path().join("lut.csv"), lut).unwrap();
    let t =
        specgraph_spectra::display::profile::Transfer::parse("lut:lut.csv", dir.path()).unwrap();
    let g = specgraph_spectra::display::profile::Transfer::Gamma(2.2);
    for v in [0.05, 0.18, 0.5, 0.9] {
        assert!((t.encode(1, v) - g.encode(1, v)).abs() < 2e-3, "{v}");
    }
}
