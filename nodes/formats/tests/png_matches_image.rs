//! `encode_png` writes the bytes image 0.25's `PngEncoder` wrote (issue 22 dropped `image`
//! from the CLI's build; tests/golden_outputs.rs holds such bytes too): image is the
//! reference here, with the two settings specgraph used (`new`, and `Fast` + `Sub`).

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ExtendedColorType, ImageEncoder};
use specgraph_formats::png::{encode_png, PngChannels, PngFilter, PngSamples};

fn noise(n: usize, seed: u32) -> Vec<u32> {
    (0..n as u32)
        .map(|i| {
            let mut x = i.wrapping_mul(0x9E37_79B9) ^ seed.wrapping_mul(0x85EB_CA6B);
            x ^= x >> 15;
            x = x.wrapping_mul(0x2C1B_3C6D);
            // Smooth runs with noise on top, so the filters and deflate have work to do.
            (i / 7).wrapping_add((x ^ (x >> 12)) % 9)
        })
        .collect()
}

fn image_png(data: &[u8], w: u32, h: u32, colour: ExtendedColorType, filter: PngFilter) -> Vec<u8> {
    let mut out = Vec::new();
    let encoder = match filter {
        PngFilter::Adaptive => PngEncoder::new(&mut out),
        PngFilter::Sub => {
            PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Sub)
        }
    };
    encoder.write_image(data, w, h, colour).unwrap();
    out
}

#[test]
fn every_layout_and_filter_gives_images_bytes() {
    let (w, h) = (61u32, 19u32);
    let n = (w * h) as usize;
    for filter in [PngFilter::Adaptive, PngFilter::Sub] {
        for (channels, eight, sixteen) in [
            (
                PngChannels::Grey,
                ExtendedColorType::L8,
                ExtendedColorType::L16,
            ),
            (
                PngChannels::Rgb,
                ExtendedColorType::Rgb8,
                ExtendedColorType::Rgb16,
            ),
            (
                PngChannels::Rgba,
                ExtendedColorType::Rgba8,
                ExtendedColorType::Rgba16,
            ),
        ] {
            let count = n * channels.count();
            let bytes: Vec<u8> = noise(count, 1).into_iter().map(|v| v as u8).collect();
            let ours = encode_png(w, h, channels, PngSamples::Eight(&bytes), filter).unwrap();
            assert!(
                ours == image_png(&bytes, w, h, eight, filter),
                "{channels:?} 8-bit {filter:?}"
            );
            let words: Vec<u16> = noise(count, 2)
                .into_iter()
                .map(|v| (v as u16).wrapping_mul(257))
                .collect();
            let native: Vec<u8> = words.iter().flat_map(|v| v.to_ne_bytes()).collect();
            let ours = encode_png(w, h, channels, PngSamples::Sixteen(&words), filter).unwrap();
            assert!(
                ours == image_png(&native, w, h, sixteen, filter),
                "{channels:?} 16-bit {filter:?}"
            );
        }
    }
}

#[test]
fn a_sample_count_that_does_not_fit_the_size_is_an_error_not_a_panic() {
    let e = encode_png(
        4,
        4,
        PngChannels::Rgb,
        PngSamples::Eight(&[0; 47]),
        PngFilter::Sub,
    )
    .unwrap_err();
    assert_eq!(e.to_string(), "47 samples for a 4×4 image of 3 channels");
}
