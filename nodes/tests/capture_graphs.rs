//! The capture-side graphs (`graphs/hdr.ron`, `graphs/estimate.ron`) run end to end on their
//! shipped data, and that data is exactly what `synthetic_capture` + `hdr_merge` produce.
//!
//! The engine's loader and scheduler are built elsewhere; this test uses a minimal sequential
//! runner (nodes in file order, typed params from the RON) so the graphs are checked now.
//! Regenerate the shipped data with `SPECGRAPH_BLESS=1 cargo test -p specgraph-nodes --test capture_graphs`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use specgraph_core::{EvalContext, Inputs, Node, SpectralGrid, Value};
use specgraph_nodes::capture::hdr_merge::{merge_stack, relative_errors, HdrMerge, Response};
use specgraph_nodes::capture::load_exposures::LoadExposures;
use specgraph_nodes::capture::load_image::LoadImage;
use specgraph_nodes::capture::synthetic_capture::SyntheticCapture;
use specgraph_nodes::estimation::camera::CameraSpec;
use specgraph_nodes::estimation::sensitivity::SensitivityNode;
use specgraph_nodes::estimation::wiener::system_matrix;
use specgraph_nodes::estimation::wiener_estimate::WienerEstimate;
use specgraph_nodes::estimation::wiener_matrix::WienerMatrixNode;
use specgraph_nodes::io::exr;
use specgraph_nodes::io::write_image::WriteImage;
use specgraph_nodes::spectral::illuminant::Illuminant;
use specgraph_nodes::spectral::illuminants::IlluminantSpec;
use specgraph_nodes::spectral::spectra::Spectra;

#[derive(Deserialize)]
struct GraphFile {
    grid: SpectralGrid,
    nodes: Vec<NodeEntry>,
}

#[derive(Deserialize)]
struct NodeEntry {
    id: String,
    #[serde(rename = "type")]
    ty: String,
    #[serde(default = "no_params")]
    params: ron::Value,
    #[serde(default)]
    inputs: BTreeMap<String, String>,
}

fn no_params() -> ron::Value {
    ron::Value::Unit
}

fn typed<N: Node>(params: &ron::Value) -> N {
    match params {
        ron::Value::Unit => N::default(),
        v => v.clone().into_rust::<N>().expect("params deserialize"),
    }
}

fn eval<N: Node>(node: N, ctx: &EvalContext, inputs: &Inputs) -> (String, specgraph_core::Outputs) {
    N::check(&node).expect("check");
    (
        N::outputs()[0].name.clone(),
        node.evaluate(ctx, inputs).expect("evaluate"),
    )
}

/// Run a graph file's nodes in order; returns every output by "id.port".
fn run_graph(path: &Path) -> BTreeMap<String, Value> {
    let text = std::fs::read_to_string(path).unwrap();
    let g: GraphFile = ron::from_str(&text).unwrap();
    let base = path.parent().unwrap();
    let mut values: BTreeMap<String, Value> = BTreeMap::new();
    let mut default_port: BTreeMap<String, String> = BTreeMap::new();
    for n in &g.nodes {
        let ctx = EvalContext::standalone(g.grid, base);
        let mut inputs = Inputs::new();
        for (port, from) in &n.inputs {
            let key = if from.contains('.') {
                from.clone()
            } else {
                format!("{from}.{}", default_port[from])
            };
            inputs = inputs.with(port, values[&key].clone());
        }
        let p = &n.params;
        let (first, out) = match n.ty.as_str() {
            "load_exposures" => eval(typed::<LoadExposures>(p), &ctx, &inputs),
            "hdr_merge" => eval(typed::<HdrMerge>(p), &ctx, &inputs),
            "write_image" => eval(typed::<WriteImage>(p), &ctx, &inputs),
            "load_image" => eval(typed::<LoadImage>(p), &ctx, &inputs),
            "sensitivity" => eval(typed::<SensitivityNode>(p), &ctx, &inputs),
            "illuminant" => eval(typed::<Illuminant>(p), &ctx, &inputs),
            "spectra" => eval(typed::<Spectra>(p), &ctx, &inputs),
            "wiener_matrix" => eval(typed::<WienerMatrixNode>(p), &ctx, &inputs),
            "wiener_estimate" => eval(typed::<WienerEstimate>(p), &ctx, &inputs),
            other => panic!("node type {other} not handled by the test runner"),
        };
        default_port.insert(n.id.clone(), first);
        for (port, v) in out.map {
            values.insert(format!("{}.{port}", n.id), v);
        }
    }
    values
}

fn graphs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../graphs")
}

/// The shipped data, regenerated: a 128×64 synthetic bracket and its merge through the true
/// response (so the HDR reads 1 for a white reflector).
fn generate(dir: &Path) -> specgraph_core::Image {
    let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir);
    let cap = SyntheticCapture {
        width: 128,
        height: 64,
        folder: "bracket".into(),
        spectral_truth: false,
        ..Default::default()
    };
    let mut out = cap.evaluate(&ctx, &Inputs::new()).unwrap();
    let Some(Value::Image(truth)) = out.take("camera_rgb") else {
        panic!()
    };
    let Some(Value::Exposures(stack)) = out.take("exposures") else {
        panic!()
    };
    let (mut hdr, _, _) =
        merge_stack(&stack, &Response::Csv("bracket/response.csv".into()), dir).unwrap();
    hdr.attrs.insert(
        "source".into(),
        "hdr_merge of graphs/data/bracket through its true response".into(),
    );
    exr::write(&dir.join("hdr.exr"), &hdr, exr::ExrCompression::Zip).unwrap();
    truth
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

#[test]
fn shipped_graph_data_is_what_synthetic_capture_makes_and_both_graphs_run() {
    let shipped = graphs_dir().join("data");
    let fresh = tempfile::tempdir().unwrap();
    let truth = generate(fresh.path());
    let files = [
        "hdr.exr",
        "bracket/exposures.csv",
        "bracket/response.csv",
        "bracket/camera_rgb.exr",
        "bracket/camera_rgb.pfm",
    ]
    .into_iter()
    .map(String::from)
    .chain((1..=7).map(|k| format!("bracket/exposure_{k:02}.png")));
    if std::env::var_os("SPECGRAPH_BLESS").is_some() {
        copy_dir(fresh.path(), &shipped);
    }
    for f in files {
        // Determinism + provenance: the committed bytes are the generator's bytes.
        let a = std::fs::read(fresh.path().join(&f)).unwrap();
        let b = std::fs::read(shipped.join(&f)).unwrap_or_else(|e| panic!("graphs/data/{f}: {e}"));
        assert!(
            a == b,
            "graphs/data/{f} differs from what synthetic_capture makes (re-bless?)"
        );
    }

    // Run both graphs in a scratch copy (they write into out/ beside themselves).
    let work = tempfile::tempdir().unwrap();
    copy_dir(&shipped, &work.path().join("data"));
    for g in ["hdr.ron", "estimate.ron"] {
        std::fs::copy(graphs_dir().join(g), work.path().join(g)).unwrap();
    }
    run_graph(&work.path().join("hdr.ron"));
    let hdr = exr::read(&work.path().join("out/hdr.exr")).unwrap();
    let (med, p95) = relative_errors(&hdr.data, &truth.data);
    assert!(med < 0.02 && p95 < 0.06, "hdr.ron: median {med}, p95 {p95}");

    let values = run_graph(&work.path().join("estimate.ron"));
    assert!(matches!(values.get("write.out"), Some(Value::Files(_))));
    let est = exr::read(&work.path().join("out/estimate.exr")).unwrap();
    assert_eq!(
        est.layout,
        specgraph_core::ChannelLayout::Spectral(SpectralGrid::DEFAULT)
    );
    // Analytic check of the estimate: at high SNR the Wiener estimate reproduces its data,
    // A r̂ ≈ c (A W → I as σ → 0), so re-imaging the spectra gives back the input RGB.
    let input = exr::read(&work.path().join("data/hdr.exr")).unwrap();
    let grid = SpectralGrid::DEFAULT;
    let s = CameraSpec::parse("builtin:nikon_d5100")
        .unwrap()
        .sensitivity("", &grid, Path::new("."))
        .unwrap();
    let e = IlluminantSpec::parse("D65")
        .unwrap()
        .spd(&grid, Path::new("."))
        .unwrap();
    let a = system_matrix(&s, Some(&e)).unwrap();
    let mut worst: f64 = 0.0;
    for p in 0..est.pixels() {
        let r = &est.data[p * 81..(p + 1) * 81];
        for c in 0..3 {
            let re: f64 = (0..81).map(|k| a[c * 81 + k] * f64::from(r[k])).sum();
            let orig = f64::from(input.data[p * 3 + c]);
            worst = worst.max((re - orig).abs() / orig.max(0.05));
        }
    }
    assert!(
        worst < 0.01,
        "re-imaged spectra differ from the input RGB by {worst}"
    );
}
