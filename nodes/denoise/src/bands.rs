//! N bands through a three-channel denoiser: the bands in groups of three, each group with the
//! same bands of the albedo and the same normal.
//!
//! The groups are consecutive bands (0 1 2, 3 4 5, …); when N is not a multiple of 3 the last
//! group is its one or two bands padded by repeating its last band (N = 4: 0 1 2, 3 3 3; N = 5:
//! 0 1 2, 3 4 4). A band's result is the mean of the outputs of every slot it fills, so a
//! padded band is the mean of its copies and every other band is its one output. Why not
//! overlap the last group with earlier bands: that would denoise those bands twice and change
//! them with N, while padding leaves every full group's bands exactly as a multiple-of-3 image
//! would give them.

use crate::error::DenoiseError;
use crate::filter::DenoiseTriple;

/// An N-band image and its optional features, pixel-interleaved, as the node hands them over.
#[derive(Clone, Copy)]
pub struct BandImages<'a> {
    pub width: usize,
    pub height: usize,
    pub bands: usize,
    /// width·height·bands values.
    pub colour: &'a [f32],
    /// First-hit albedo in the same bands: width·height·bands values.
    pub albedo: Option<&'a [f32]>,
    /// World-space normal in [-1, 1]: width·height·3 values.
    pub normal: Option<&'a [f32]>,
}

/// The default grouping of `bands` bands (see the module's doc).
pub fn band_groups(bands: usize) -> Vec<[usize; 3]> {
    (0..bands.div_ceil(3))
        .map(|g| {
            let last = (3 * g + 2).min(bands - 1);
            [3 * g, (3 * g + 1).min(last), last]
        })
        .collect()
}

/// Checks that the images fit each other, before anything is allocated: sizes (with no
/// overflow), the normal's three channels, `normal` only with `albedo` (OIDN's rule), and no
/// NaN or infinity anywhere (OIDN would spread one over its whole neighbourhood).
pub fn check(images: &BandImages) -> Result<(), DenoiseError> {
    let input = |port, message: String| DenoiseError::Input { port, message };
    if images.bands == 0 || images.width == 0 || images.height == 0 {
        return Err(input("image", "the image is empty".into()));
    }
    let expected = |channels: usize| {
        images
            .width
            .checked_mul(images.height)
            .and_then(|p| p.checked_mul(channels))
    };
    let sizes = [
        ("image", Some(images.colour), images.bands),
        ("albedo", images.albedo, images.bands),
        ("normal", images.normal, 3),
    ];
    for (port, data, channels) in sizes {
        let Some(data) = data else { continue };
        if expected(channels) != Some(data.len()) {
            return Err(input(
                port,
                format!(
                    "{} values, but a {}×{} image of {channels} channels needs {}",
                    data.len(),
                    images.width,
                    images.height,
                    expected(channels).map_or("more than memory holds".into(), |n| n.to_string())
                ),
            ));
        }
    }
    if images.normal.is_some() && images.albedo.is_none() {
        return Err(input(
            "normal",
            "Open Image Denoise uses a normal only together with an albedo: connect `albedo` too"
                .into(),
        ));
    }
    for (port, data, channels) in sizes {
        let Some(data) = data else { continue };
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            let pixel = i / channels;
            return Err(input(
                port,
                format!(
                    "pixel ({}, {}) channel {} is {}: the denoiser takes finite values only",
                    pixel % images.width,
                    pixel / images.width,
                    i % channels,
                    data[i]
                ),
            ));
        }
    }
    Ok(())
}

/// How many values of `data` are below 0, and the least. OIDN's HDR mode takes them as 0 (a
/// bias the caller may want to warn about).
pub fn negatives(data: &[f32]) -> (usize, f32) {
    data.iter()
        .filter(|v| **v < 0.0)
        .fold((0, 0.0f32), |(n, least), &v| (n + 1, least.min(v)))
}

/// Denoises every band, in `groups` of three (each band in at least one group), through
/// `denoiser`; the result has the colour's layout. Checks the images first ([`check`]).
pub fn denoise_bands(
    images: &BandImages,
    groups: &[[usize; 3]],
    denoiser: &mut dyn DenoiseTriple,
) -> Result<Vec<f32>, DenoiseError> {
    check(images)?;
    let n = images.bands;
    let mut slots = vec![0u32; n];
    for &b in groups.iter().flatten() {
        if b >= n {
            return Err(DenoiseError::Input {
                port: "image",
                message: format!("a band group names band {b} of {n}"),
            });
        }
        slots[b] += 1;
    }
    if let Some(b) = slots.iter().position(|&s| s == 0) {
        return Err(DenoiseError::Input {
            port: "image",
            message: format!("no band group holds band {b}"),
        });
    }
    let pixels = images.width * images.height;
    let gather = |data: &[f32], group: &[usize; 3]| -> Vec<f32> {
        let mut out = Vec::with_capacity(pixels * 3);
        for px in data.chunks_exact(n) {
            out.extend(group.iter().map(|&b| px[b]));
        }
        out
    };
    let mut sum = vec![0.0f64; pixels * n];
    for group in groups {
        let colour = gather(images.colour, group);
        let albedo = images.albedo.map(|a| gather(a, group));
        let out = denoiser.denoise(
            images.width,
            images.height,
            &colour,
            albedo.as_deref(),
            images.normal,
        )?;
        for (acc, px) in sum.chunks_exact_mut(n).zip(out.chunks_exact(3)) {
            for (&b, &v) in group.iter().zip(px) {
                acc[b] += f64::from(v);
            }
        }
    }
    Ok(sum
        .chunks_exact(n)
        .flat_map(|px| {
            px.iter()
                .zip(&slots)
                .map(|(&s, &c)| (s / f64::from(c)) as f32)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stand-in denoiser: each output channel is 10·(slot + 1) + the input, so the test sees
    /// which slot every band went through; it records the albedo it was given.
    struct Marking(Vec<Vec<f32>>);

    impl DenoiseTriple for Marking {
        fn denoise(
            &mut self,
            _w: usize,
            _h: usize,
            colour: &[f32],
            albedo: Option<&[f32]>,
            _normal: Option<&[f32]>,
        ) -> Result<Vec<f32>, DenoiseError> {
            self.0.push(albedo.unwrap_or_default().to_vec());
            Ok(colour
                .iter()
                .enumerate()
                .map(|(i, v)| v + 10.0 * (i % 3 + 1) as f32)
                .collect())
        }
    }

    #[test]
    fn groups_are_consecutive_and_the_remainder_is_padded_with_its_last_band() {
        assert_eq!(band_groups(1), vec![[0, 0, 0]]);
        assert_eq!(band_groups(3), vec![[0, 1, 2]]);
        assert_eq!(band_groups(4), vec![[0, 1, 2], [3, 3, 3]]);
        assert_eq!(band_groups(5), vec![[0, 1, 2], [3, 4, 4]]);
        assert_eq!(band_groups(6), vec![[0, 1, 2], [3, 4, 5]]);
    }

    #[test]
    fn every_band_comes_back_in_place_and_padded_bands_are_the_mean_of_their_copies() {
        // 2 pixels × 5 bands: band b of pixel p holds 100·p + b.
        let colour: Vec<f32> = (0..2)
            .flat_map(|p| (0..5).map(move |b| (100 * p + b) as f32))
            .collect();
        let albedo: Vec<f32> = colour.iter().map(|v| v / 1000.0).collect();
        let images = BandImages {
            width: 2,
            height: 1,
            bands: 5,
            colour: &colour,
            albedo: Some(&albedo),
            normal: None,
        };
        let mut d = Marking(Vec::new());
        let out = denoise_bands(&images, &band_groups(5), &mut d).unwrap();
        // Bands 0 1 2 in slots 1 2 3; band 3 in slot 1; band 4 in slots 2 and 3 → mean 25.
        let marks = [10.0, 20.0, 30.0, 10.0, 25.0];
        for (i, v) in out.iter().enumerate() {
            assert_eq!(*v, colour[i] + marks[i % 5], "value {i}");
        }
        // The albedo went through the same grouping as the colour.
        assert_eq!(d.0[1], vec![0.003, 0.004, 0.004, 0.103, 0.104, 0.104]);
    }

    #[test]
    fn bad_sizes_name_the_port_and_a_normal_needs_an_albedo() {
        let colour = vec![0.5f32; 4 * 6];
        let short = vec![0.5f32; 4 * 6 - 1];
        let normal = vec![0.0f32; 4 * 3];
        let base = BandImages {
            width: 2,
            height: 2,
            bands: 6,
            colour: &colour,
            albedo: None,
            normal: None,
        };
        let e = check(&BandImages {
            albedo: Some(&short),
            ..base
        })
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("input `albedo`: 23 values"), "{e}");
        let e = check(&BandImages {
            normal: Some(&colour),
            albedo: Some(&colour),
            ..base
        })
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("input `normal`: 24 values"), "{e}");
        let e = check(&BandImages {
            normal: Some(&normal),
            ..base
        })
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("`normal`") && e.contains("connect `albedo`"),
            "{e}"
        );
        // An overflowing size is an error, not an allocation.
        let e = check(&BandImages {
            width: usize::MAX,
            ..base
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("more than memory holds"), "{e}");
    }

    #[test]
    fn a_nan_or_infinity_is_refused_with_its_pixel() {
        let mut colour = vec![0.5f32; 2 * 2 * 4];
        colour[3 * 4 + 2] = f32::NAN;
        let images = BandImages {
            width: 2,
            height: 2,
            bands: 4,
            colour: &colour,
            albedo: None,
            normal: None,
        };
        let e = check(&images).unwrap_err().to_string();
        assert_eq!(
            e,
            "input `image`: pixel (1, 1) channel 2 is NaN: the denoiser takes finite values only"
        );
        let mut albedo = vec![0.5f32; 2 * 2 * 4];
        albedo[1] = f32::INFINITY;
        let e = check(&BandImages {
            albedo: Some(&albedo),
            colour: &[0.5; 16],
            ..images
        })
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("input `albedo`: pixel (0, 0) channel 1 is inf"),
            "{e}"
        );
    }
}
