//! XYZ → sRGB 8-bit encode of a 1920×1080 image, as a ratio to memcpy of the same source bytes,
//! both measured in this run (best of 10). `cargo run --release -p specgraph-nodes --example encode_bench`
fn main() {
    let (enc, copy) = specgraph_spectra::display::encode::bench_encode_vs_memcpy(1920, 1080, 10);
    println!(
        "encode 1920x1080 XYZ f32 -> sRGB u8: {enc:.2} ms; memcpy of the same {} MB: {copy:.2} ms; ratio {:.1}x (threads: {})",
        1920 * 1080 * 12 / 1_000_000,
        enc / copy,
        rayon::current_num_threads()
    );
}
