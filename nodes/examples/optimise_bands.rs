//! The optimised virtual cameras of issue 16 on their own: `optimise_bands` at its defaults for
//! N = 4, 6, 8 (bands, training and held-out ΔE00, time), then the ColorChecker N-band table
//! with the optimised rows (what `specgraph-bench capture` writes to docs/capture_tables.md).
//! `cargo run --release -p specgraph-nodes --example optimise_bands`

use std::time::Instant;

use specgraph_core::SpectralGrid;
use specgraph_nodes::estimation::optimise_bands::OptimiseBands;
use specgraph_spectra::evaluation::estimation::virtual_band_table;

fn main() -> Result<(), String> {
    for n in [4, 6, 8] {
        let t0 = Instant::now();
        let node = OptimiseBands {
            bands: n,
            ..Default::default()
        };
        let o = node
            .optimise(SpectralGrid::DEFAULT, std::path::Path::new(""), &|| false)
            .map_err(|e| e.to_string())?;
        println!(
            "N = {n}: {:.1} s; training mean ΔE00 {:.3} (start {:.3}), held-out {:.3}",
            t0.elapsed().as_secs_f64(),
            o.training_mean,
            o.start_mean,
            o.held_out_mean
        );
        for (c, w) in o.centres.iter().zip(&o.fwhms) {
            print!(" {c:.1}/{w:.1}");
        }
        println!();
        for (ill, tm, tx, hm, hx, sm) in &o.per_light {
            println!("  {ill}: training {tm:.3} (max {tx:.2}), held-out {hm:.3} (max {hx:.2}), start {sm:.3}");
        }
    }
    let t0 = Instant::now();
    println!("{}", virtual_band_table()?);
    println!("(table: {:.1} s)", t0.elapsed().as_secs_f64());
    Ok(())
}
