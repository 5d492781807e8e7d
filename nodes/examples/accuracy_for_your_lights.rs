//! Issue 28's must-show: six bands optimised for eleven lights (fluorescent, LED, high-pressure
//! sodium, daylight, A) by the guarded global search, against the shipped optimum
//! (`optimise_bands` at its defaults), on measured reflectances training never saw and their
//! products, single reflections and products side by side.
//! `cargo run --release -p specgraph-nodes --example accuracy_for_your_lights [-- --write]`
//! (`--write` puts the table into docs/accuracy.md between its markers). The figures are
//! deterministic: any machine, any thread count gives the same table.

use std::time::Instant;

use specgraph_core::SpectralGrid;
use specgraph_nodes::estimation::optimise_bands::OptimiseBands;
use specgraph_spectra::estimation::accuracy::Accuracy;
use specgraph_spectra::estimation::global_search::Search;

/// The lights: daylight, A, three CIE fluorescents, four CIE LEDs, two CIE high-pressure sodium.
pub const LIGHTS: [&str; 11] = [
    "D65", "A", "FL2", "FL7", "FL11", "LED-B1", "LED-B3", "LED-RGB1", "LED-V1", "HP1", "HP2",
];

fn find<'a>(o: &'a [Accuracy], set: &str, bands: &str) -> Result<&'a Accuracy, String> {
    o.iter()
        .find(|a| a.set == set && a.bands == bands)
        .ok_or_else(|| format!("no {set} / {bands} rows"))
}

fn main() -> Result<(), String> {
    let node = OptimiseBands {
        bands: 6,
        training: vec!["ces99".into()],
        held_out: vec![
            "cqs_vs".into(),
            "cri_tcs".into(),
            "tcs15_japanese_skin".into(),
        ],
        exclude_colorchecker: false,
        illuminants: LIGHTS.map(String::from).to_vec(),
        search: Search::Global {
            starts: 8,
            seed: 28,
        },
        ..Default::default()
    };
    let t0 = Instant::now();
    let o = node
        .optimise(SpectralGrid::DEFAULT, std::path::Path::new(""), &|| false)
        .map_err(|e| e.to_string())?;
    let seconds = t0.elapsed().as_secs_f64();
    let held = find(&o.accuracy, "held-out", "optimised")?;
    let held_shipped = find(&o.accuracy, "held-out", "shipped")?;

    let mut md = String::new();
    md.push_str(&format!(
        "Held out: {} ({} samples: {} measured reflectances, then 300 products of two and 300 of \
         three); trained on: {} ({} samples). N = 6, `search: Global(starts: 8, seed: 28)`{}.\n\n",
        node.held_out.join(" + "),
        o.held_out_samples,
        o.held_out_samples - 600,
        node.training.join(" + "),
        o.training_samples,
        if o.kept_shipped {
            "; nothing beat the shipped optimum, which is returned"
        } else {
            ""
        },
    ));
    md.push_str(
        "| light | shipped: singles | shipped: products | optimised: singles | optimised: \
         products | training (all samples): shipped → optimised |\n|---|---:|---:|---:|---:|---:|\n",
    );
    for (i, (name, e)) in held.per_light.iter().enumerate() {
        let s = &held_shipped.per_light[i].1;
        md.push_str(&format!(
            "| {name} | {:.2} | {:.2} | {:.2} | {:.2} | {:.3} → {:.3} |\n",
            s.singles.mean,
            s.products.mean,
            e.singles.mean,
            e.products.mean,
            o.shipped_training[i].0,
            o.per_light[i].1
        ));
    }
    let (hm, sm) = (held.mean(), held_shipped.mean());
    md.push_str(&format!(
        "| **mean** | {:.2} | {:.2} | {:.2} | {:.2} | |\n",
        sm.singles.mean, sm.products.mean, hm.singles.mean, hm.products.mean
    ));
    println!("{md}");
    println!("optimised bands (centre/FWHM nm):");
    for (c, w) in o.centres.iter().zip(&o.fwhms) {
        print!(" {c:.1}/{w:.1}");
    }
    println!(
        "\nrun time {seconds:.1} s (the shipped optimum, then 10 local searches, 2 at a time)"
    );
    if std::env::args().any(|a| a == "--write") {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/accuracy.md");
        let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
        let (begin, end) = ("<!-- accuracy-table:begin", "<!-- accuracy-table:end -->");
        let (Some(b), Some(e)) = (text.find(begin), text.find(end)) else {
            return Err(format!("{path} has no accuracy-table markers"));
        };
        let b = b + text[b..].find('\n').map_or(0, |i| i + 1);
        let new = format!("{}{md}{}", &text[..b], &text[e..]);
        specgraph_core::atomic::write_atomic(std::path::Path::new(path), new.as_bytes())
            .map_err(|e| format!("{path}: {e}"))?;
        println!("wrote {path}");
    }
    Ok(())
}
