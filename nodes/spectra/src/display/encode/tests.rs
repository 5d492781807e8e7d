//! The encoding kernels' tests: every path against the scalar reference, bit for bit.

use super::*;

#[test]
fn u8_codes_equal_rounding_of_the_exact_curve() {
    // Brute-force reference: round(255 · encode(v)) with the closed-form curve, over a dense
    // sweep of linear values, for the sRGB curve and a pure 2.2 power (steep at black).
    for tr in [Transfer::Srgb, Transfer::Gamma(2.2), Transfer::Linear] {
        let enc = DisplayEncoder::new(tr.clone(), Gamut::Clip, [0.2126, 0.7152, 0.0722]);
        let mut mismatches = 0;
        for i in 0..=200_000 {
            let v = i as f32 / 200_000.0;
            let want = (tr.encode(0, v as f64) * 255.0).round() as u8;
            let got = enc.code_u8(0, v);
            if got != want {
                // Only exact ties in the encoded domain may differ, by one code.
                assert!((got as i32 - want as i32).abs() <= 1);
                mismatches += 1;
            }
        }
        assert!(mismatches <= 2, "{tr:?}: {mismatches}");
        assert_eq!(enc.code_u8(0, -1.0), 0);
        assert_eq!(enc.code_u8(0, f32::NAN), 0);
        assert_eq!(enc.code_u8(0, 7.0), 255);
    }
}

#[test]
fn preserve_hue_keeps_luminance_and_lands_in_gamut() {
    // Analytic: mixing with grey (Y, Y, Y) keeps Y = lum · rgb and the hue direction.
    let lum = [0.2126, 0.7152, 0.0722];
    let rgb = [1.3, 0.2, -0.1];
    let y: f64 = lum.iter().zip(&rgb).map(|(a, b)| a * b).sum();
    let m = map_gamut(rgb, lum, Gamut::PreserveHue);
    let y2: f64 = lum.iter().zip(&m).map(|(a, b)| a * b).sum();
    assert!((y - y2).abs() < 1e-12);
    assert!(m.iter().all(|&c| (0.0..=1.0).contains(&c)));
    // The result is on the segment from grey to the input: (m − y) ∥ (rgb − y).
    let t = (m[0] - y) / (rgb[0] - y);
    for c in 0..3 {
        assert!(((m[c] - y) - t * (rgb[c] - y)).abs() < 1e-12);
    }
    assert!(m.iter().any(|&c| c == 0.0 || (c - 1.0).abs() < 1e-12));
}

#[test]
fn kernel_is_identical_for_any_thread_count_and_checks_shapes() {
    let src: Vec<f32> = (0..3 * 50_000)
        .map(|i| ((i * 7919) % 1201) as f32 / 1000.0)
        .collect();
    let m = [3.24f32, -1.54, -0.5, -0.97, 1.88, 0.04, 0.06, -0.2, 1.06];
    let enc = DisplayEncoder::new(Transfer::Srgb, Gamut::PreserveHue, [0.2126, 0.7152, 0.0722]);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut out = vec![0u8; src.len()];
        let n = pool
            .install(|| encode_image_u8(&src, 3, &m, &enc, &mut out))
            .unwrap();
        (out, n)
    };
    assert_eq!(run(1), run(3));
    let mut out = vec![0u8; 5];
    assert!(encode_image_u8(&src, 3, &m, &enc, &mut out).is_err());
    assert!(encode_image_u8(&src, 3, &m[..6], &enc, &mut vec![0u8; src.len()]).is_err());
}

#[test]
fn the_code_table_is_exact_with_one_comparison_for_every_power_curve() {
    // Brute force, independent of the table: code(v) = #{k : v ≥ EOTF((k − ½)/255)} with the
    // closed-form EOTF in f64 (for an f32 v, v ≥ t ⟺ v ≥ the next f32 above t). Swept over
    // 2·10⁵ values spread logarithmically from 1e-12 to 1 plus a linear sweep, through the
    // full kernel (identity matrix, grey pixels).
    let curves = [
        Transfer::Srgb,
        Transfer::Gamma(2.2),
        Transfer::Gamma(563.0 / 256.0),
        Transfer::Gamma(3.0),
        Transfer::Bt1886 {
            gamma: 2.4,
            lw: 1.0,
            lb: 0.0,
        },
        Transfer::Linear,
    ];
    let mut vals: Vec<f32> = (0..100_000)
        .map(|i| 10f64.powf(-12.0 + 12.0 * i as f64 / 99_999.0) as f32)
        .collect();
    vals.extend((0..100_000).map(|i| i as f32 / 99_999.0));
    // (Not ±∞: through the matrix 0·∞ is NaN, as IEEE says, and the kernel maps NaN to 0.)
    vals.extend([0.0, -0.0, -1.0, 1.0, 2.0, 1e30, f32::NAN, f32::MIN_POSITIVE]);
    let src: Vec<f32> = vals.iter().flat_map(|&v| [v, v, v]).collect();
    let id = [1.0f32, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    for tr in curves {
        let enc = DisplayEncoder::new(tr.clone(), Gamut::Clip, [0.2126, 0.7152, 0.0722]);
        assert!(
            enc.table(0).is_single(),
            "{tr:?}: a bucket holds two thresholds"
        );
        let t: Vec<f64> = (1..256)
            .map(|k| tr.decode(0, (k as f64 - 0.5) / 255.0).max(0.0))
            .collect();
        let mut out = vec![0u8; src.len()];
        encode_image_u8(&src, 3, &id, &enc, &mut out).unwrap();
        for (i, &v) in vals.iter().enumerate() {
            let c = if v.is_nan() {
                0.0
            } else {
                (v as f64).clamp(0.0, 1.0)
            };
            let want = t.iter().filter(|&&th| c >= th).count() as u8;
            assert_eq!(out[3 * i], want, "{tr:?} at {v:e}");
            assert_eq!(out[3 * i + 2], want);
        }
    }
}

#[test]
fn specialised_kernels_equal_the_generic_one_bit_for_bit() {
    // The const-generic, blocked kernels (1..=17 channels) against the plain per-pixel
    // loop, including out-of-gamut, negative and NaN pixels, partial blocks and both gamut
    // modes; the counts against `count_out_of_gamut`.
    for gamut in [Gamut::Clip, Gamut::PreserveHue] {
        let enc = DisplayEncoder::new(Transfer::Srgb, gamut, [0.2126, 0.7152, 0.0722]);
        for c in [1usize, 2, 3, 5, 6, 7, 8, 9, 16, 17, 20] {
            let px = 1000 + c;
            let mut src: Vec<f32> = (0..px * c)
                .map(|i| (((i * 7919) % 1301) as f32 / 1000.0) - 0.1)
                .collect();
            let len = src.len();
            src[5 % len] = f32::NAN;
            let m: Vec<f32> = (0..3 * c)
                .map(|k| (((k * 37) % 11) as f32 - 3.0) / (4.0 * c as f32))
                .collect();
            let mut fast = vec![0u8; px * 3];
            let n = encode_image_u8(&src, c, &m, &enc, &mut fast).unwrap();
            let mut slow = vec![0u8; px * 3];
            let n2 = u8_chunk_dyn(&m, &src, &mut slow, c, &enc);
            assert_eq!(fast, slow, "{c} channels, {gamut:?}");
            assert_eq!(n, n2);
            assert_eq!(count_out_of_gamut(&src, c, &m).unwrap(), n);
            assert!(n > 0, "{c}: no pixel out of gamut");
            if c == 6 {
                assert!(n < px, "{c}: every pixel out of gamut");
            }
        }
    }
}
