//! The capture-side figures of issue 4: HDR merge errors and times on synthetic brackets,
//! Wiener estimation of the ColorChecker, the N-band table, and Wiener + band projection of a
//! 4096×2048 image. `cargo run --release -p specgraph-nodes --example capture_bench [FOLDER]`;
//! then `python3 bench/opencv_hdr.py FOLDER` compares OpenCV on the same files.

use specgraph_nodes::capture::evaluation::hdr_benchmark;
use specgraph_nodes::estimation::evaluation::{
    colorchecker_wiener_report, projection_benchmark, virtual_band_table,
};

fn main() -> Result<(), String> {
    let folder = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "target/capture-bench".into());
    let folder = std::path::PathBuf::from(folder);
    std::fs::create_dir_all(&folder).map_err(|e| e.to_string())?;
    println!(
        "HDR merge, synthetic 512×256, 7 exposures 2 stops apart ({})",
        folder.display()
    );
    println!("| response | median rel. error | p95 | ms (read + merge) |\n|---|---|---|---|");
    for r in hdr_benchmark(&folder, 512)? {
        println!(
            "| {} | {:.2} % | {:.2} % | {:.1} |",
            r.response,
            100.0 * r.median,
            100.0 * r.p95,
            r.ms
        );
    }
    println!("\n{}", colorchecker_wiener_report()?);
    println!("{}", virtual_band_table()?);
    let b = projection_benchmark(4096, 2048)?;
    println!(
        "Wiener + projection to {} bands of a {}×{} RGB image: {:.1} ms; memcpy of the {:.0} MiB output: {:.1} ms; ratio {:.2}; peak RSS {} MiB (input {:.0} MiB, output {:.0} MiB, an 81-band image would be {:.0} MiB)",
        b.bands, b.width, b.height, b.ms, b.output_mib, b.memcpy_ms, b.ratio,
        b.peak_mib.map(|p| format!("{p:.0}")).unwrap_or_else(|| "n/a".into()),
        b.input_mib, b.output_mib, b.input_mib / 3.0 * 81.0
    );
    Ok(())
}
