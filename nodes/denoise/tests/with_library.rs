//! The denoiser with the real Open Image Denoise. Without the library these tests skip loudly
//! on a developer machine and fail under CI=true (`.ci/setup-oidn.sh` installs it there).
//!
//! The expectations are independent of OIDN: a smooth image the test makes is the truth, and
//! noise of known size is added to it.

use specgraph_denoise::{
    band_groups, denoise_bands, open_from_environment, BandImages, DenoiseError, Oidn, OidnDenoiser,
};

/// The library, or a loud skip (never under CI=true).
fn library() -> Option<&'static Oidn> {
    match open_from_environment() {
        Ok(oidn) => Some(oidn),
        Err(e @ DenoiseError::NotFound { .. }) => {
            assert!(
                std::env::var("CI").as_deref() != Ok("true"),
                "CI=true but {e} (.ci/setup-oidn.sh installs it)"
            );
            eprintln!(
                "\n!!!!!!!!!! SKIPPED: the denoiser tests need the library: {e} !!!!!!!!!!\n"
            );
            None
        }
        Err(e) => panic!("{e}"),
    }
}

const W: usize = 96;
const H: usize = 64;

/// A smooth N-band image: each band a different slow wave over a gradient, all positive.
fn clean(bands: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(W * H * bands);
    for y in 0..H {
        for x in 0..W {
            let (u, v) = (x as f32 / W as f32, y as f32 / H as f32);
            for b in 0..bands {
                let phase = b as f32 * 0.7;
                out.push(0.3 + 0.5 * u + 0.2 * (6.0 * v + phase).sin().abs() + 0.05 * b as f32);
            }
        }
    }
    out
}

/// Splitmix64 → a uniform in (0, 1).
fn uniform(state: &mut u64) -> f32 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    ((z >> 40) as f32 + 0.5) / (1u64 << 24) as f32
}

/// A Monte Carlo-like estimate of `clean`: the mean of 4 samples, each the value times an
/// exponential weight of mean 1 (unbiased, positive, heavy on the bright side).
fn noisy(clean: &[f32], seed: u64) -> Vec<f32> {
    let mut s = seed;
    clean
        .iter()
        .map(|&c| {
            let sum: f32 = (0..4).map(|_| -uniform(&mut s).ln()).sum();
            c * sum / 4.0
        })
        .collect()
}

/// relMSE: mean of (x − r)² / (r² + 0.01).
fn rel_mse(x: &[f32], reference: &[f32]) -> f64 {
    let sum: f64 = x
        .iter()
        .zip(reference)
        .map(|(&a, &r)| {
            let d = f64::from(a - r);
            d * d / (f64::from(r) * f64::from(r) + 0.01)
        })
        .sum();
    sum / x.len() as f64
}

fn mean_square(a: &[f32], b: &[f32]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| f64::from(x - y).powi(2))
        .sum::<f64>()
        / a.len() as f64
}

fn denoise(oidn: &Oidn, images: &BandImages, groups: &[[usize; 3]]) -> Vec<f32> {
    let mut d = OidnDenoiser::new(oidn, false).unwrap();
    denoise_bands(images, groups, &mut d).unwrap()
}

#[test]
fn denoising_a_noisy_smooth_image_lowers_its_rel_mse_by_a_clear_factor() {
    let Some(oidn) = library() else { return };
    eprintln!(
        "Open Image Denoise {} at {}",
        oidn.version_string(),
        oidn.path.display()
    );
    for bands in [3, 4, 6] {
        let truth = clean(bands);
        let noisy = noisy(&truth, 7);
        let albedo = vec![0.6f32; W * H * bands];
        let normal: Vec<f32> = (0..W * H).flat_map(|_| [0.0f32, 0.0, 1.0]).collect();
        let plain = BandImages {
            width: W,
            height: H,
            bands,
            colour: &noisy,
            albedo: None,
            normal: None,
        };
        let guided = BandImages {
            albedo: Some(&albedo),
            normal: Some(&normal),
            ..plain
        };
        let before = rel_mse(&noisy, &truth);
        for (what, images) in [("colour only", plain), ("albedo + normal", guided)] {
            let out = denoise(oidn, &images, &band_groups(bands));
            let after = rel_mse(&out, &truth);
            eprintln!(
                "{bands} bands, {what}: relMSE {before:.5} noisy → {after:.5} denoised ({:.1}×)",
                before / after
            );
            assert!(
                after * 5.0 < before,
                "{bands} bands, {what}: {before} → {after}"
            );
        }
    }
}

#[test]
fn the_result_depends_on_the_grouping_far_less_than_on_the_noise_it_removes() {
    // Two groupings of the same bands: consecutive (the default) and interleaved / shifted.
    // Their difference is the grouping's own effect; noisy − denoised is what denoising
    // removes. The first must be a small fraction of the second.
    let Some(oidn) = library() else { return };
    let cases: [(usize, Vec<[usize; 3]>); 2] = [
        (6, vec![[0, 2, 4], [1, 3, 5]]),
        (4, vec![[1, 2, 3], [0, 0, 0]]),
    ];
    for (bands, other) in cases {
        let truth = clean(bands);
        let noisy = noisy(&truth, 11);
        let images = BandImages {
            width: W,
            height: H,
            bands,
            colour: &noisy,
            albedo: None,
            normal: None,
        };
        let default = denoise(oidn, &images, &band_groups(bands));
        let alternative = denoise(oidn, &images, &other);
        let grouping = mean_square(&default, &alternative);
        let removed = mean_square(&noisy, &default);
        eprintln!(
            "{bands} bands: mean square of default − {other:?} = {grouping:.3e}; of noisy − \
             denoised = {removed:.3e} (ratio {:.4})",
            grouping / removed
        );
        assert!(
            grouping < 0.1 * removed,
            "{bands} bands: {grouping} vs {removed}"
        );
    }
}

#[test]
fn the_same_input_gives_the_same_bits() {
    // The cache keys a denoised image by its inputs: the denoiser must be a function of them.
    let Some(oidn) = library() else { return };
    let truth = clean(6);
    let noisy = noisy(&truth, 3);
    let images = BandImages {
        width: W,
        height: H,
        bands: 6,
        colour: &noisy,
        albedo: None,
        normal: None,
    };
    let a = denoise(oidn, &images, &band_groups(6));
    let b = denoise(oidn, &images, &band_groups(6));
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
}

#[test]
fn the_bits_do_not_depend_on_oidns_thread_count() {
    // The project's results are bit-identical for any thread count; OIDN runs its own threads.
    let Some(oidn) = library() else { return };
    let truth = clean(4);
    let noisy = noisy(&truth, 5);
    let images = BandImages {
        width: W,
        height: H,
        bands: 4,
        colour: &noisy,
        albedo: None,
        normal: None,
    };
    let run = |threads| {
        let mut d = OidnDenoiser::with_threads(oidn, false, threads).unwrap();
        denoise_bands(&images, &band_groups(4), &mut d).unwrap()
    };
    let (one, two, default) = (run(Some(1)), run(Some(2)), run(None));
    let same = |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
    assert!(same(&one, &two) && same(&two, &default));
}

#[test]
fn negative_values_are_taken_as_zero_as_the_node_documents() {
    // What the node's doc (and its warning) says of negative input, checked: half the image
    // shifted below zero comes out non-negative, and its mean rises towards that of
    // max(x, 0) — the values were clipped, not kept.
    let Some(oidn) = library() else { return };
    let mut colour = noisy(&clean(3), 9);
    for (i, v) in colour.iter_mut().enumerate() {
        if (i / 3) % W < W / 2 {
            *v -= 0.5;
        }
    }
    assert!(specgraph_denoise::negatives(&colour).0 > 1000);
    let images = BandImages {
        width: W,
        height: H,
        bands: 3,
        colour: &colour,
        albedo: None,
        normal: None,
    };
    let out = denoise(oidn, &images, &band_groups(3));
    assert!(out.iter().all(|&v| v >= 0.0), "a negative value came out");
    let left = |d: &[f32], f: fn(f32) -> f32| {
        let v: Vec<f32> = d
            .iter()
            .enumerate()
            .filter(|(i, _)| (i / 3) % W < W / 2)
            .map(|(_, &v)| f(v))
            .collect();
        v.iter().map(|&x| f64::from(x)).sum::<f64>() / v.len() as f64
    };
    let (kept, clipped, got) = (
        left(&colour, |v| v),
        left(&colour, |v| v.max(0.0)),
        left(&out, |v| v),
    );
    eprintln!("left half: mean in {kept:.4}, of max(in, 0) {clipped:.4}, out {got:.4}");
    assert!((got - clipped).abs() < (got - kept).abs());
}
