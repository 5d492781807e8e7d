//! Issue 24: exposure from the EXIF as photographers compute it. The shipped bracket
//! (`graphs/data/bracket`, 7 frames two stops apart) is written twice with the same pixels: once
//! with EXIF exposure times alone (ISO 100, f/4 throughout), once as if shot with a changing ISO
//! and aperture — each frame's time chosen so that t · ISO / N² is the first series' exposure.
//! Expectation, from the definition of photographic exposure (ISO 12232): both merge to the
//! same HDR image (to f32 rounding, since the relative exposures agree to a few ulps), and the
//! run report names the mixed settings. Merged on time alone (the code before this issue), the
//! second series' frames would be off by −2 to +3 stops each, and the images would differ by far
//! more than the tolerance.

mod common;

use std::path::Path;

use common::{repo, specgraph};
use specgraph_formats::exr;

/// CRC-32 (ISO 3309, as PNG's chunks use), bit by bit.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A TIFF-structured EXIF block (kamadak-exif's writer) with ExposureTime, ISO and FNumber.
fn exif_block(time: (u32, u32), iso: u16, f_number: (u32, u32)) -> Vec<u8> {
    use exif::{Field, In, Rational, Tag, Value};
    let fields = [
        Field {
            tag: Tag::ExposureTime,
            ifd_num: In::PRIMARY,
            value: Value::Rational(vec![Rational::from(time)]),
        },
        Field {
            tag: Tag::PhotographicSensitivity,
            ifd_num: In::PRIMARY,
            value: Value::Short(vec![iso]),
        },
        Field {
            tag: Tag::FNumber,
            ifd_num: In::PRIMARY,
            value: Value::Rational(vec![Rational::from(f_number)]),
        },
    ];
    let mut w = exif::experimental::Writer::new();
    for f in &fields {
        w.push_field(f);
    }
    let mut out = std::io::Cursor::new(Vec::new());
    w.write(&mut out, false).unwrap();
    out.into_inner()
}

/// `png` with an `eXIf` chunk (PNG 1.5 extension) right after IHDR.
fn with_exif(png: &[u8], exif: &[u8]) -> Vec<u8> {
    let ihdr_end = 8 + 4 + 4 + 13 + 4;
    let mut chunk = Vec::new();
    chunk.extend_from_slice(&(exif.len() as u32).to_be_bytes());
    let mut body = b"eXIf".to_vec();
    body.extend_from_slice(exif);
    chunk.extend_from_slice(&body);
    chunk.extend_from_slice(&crc32(&body).to_be_bytes());
    [&png[..ihdr_end], &chunk, &png[ihdr_end..]].concat()
}

const GRAPH: &str = r#"(nodes: [
    (id: "exposures", type: "load_exposures", params: (paths: ["shots/*.png"])),
    (id: "merge", type: "hdr_merge", inputs: {"exposures": "exposures"}),
    (id: "write", type: "write_image", params: (path: "out/hdr.exr"), inputs: {"image": "merge"}),
])"#;

/// One frame's EXIF: exposure time and f-number as fractions, ISO.
type Frame = ((u32, u32), u16, (u32, u32));

fn merge(dir: &Path, frames: &[Frame]) -> (Vec<f32>, String) {
    std::fs::create_dir_all(dir.join("shots")).unwrap();
    for (k, &(t, iso, n)) in frames.iter().enumerate() {
        let name = format!("exposure_{:02}.png", k + 1);
        let png = std::fs::read(repo().join("graphs/data/bracket").join(&name)).unwrap();
        std::fs::write(
            dir.join("shots").join(name),
            with_exif(&png, &exif_block(t, iso, n)),
        )
        .unwrap();
    }
    std::fs::write(dir.join("g.ron"), GRAPH).unwrap();
    let r = specgraph(dir, &["run", "g.ron", "--no-cache"]);
    r.ok();
    let img = exr::read(&dir.join("out/hdr.exr")).unwrap();
    (img.data.to_vec(), format!("{}{}", r.stdout, r.stderr))
}

#[test]
fn iso_and_aperture_at_equal_t_iso_over_n_squared_merge_like_time_alone() {
    // The shipped bracket's times: 2^-9 … 2^3 s, two stops apart.
    let times: Vec<(u32, u32)> = (0..7i32)
        .map(|k| {
            let e = 2 * k - 9;
            if e < 0 {
                (1, 1u32 << -e)
            } else {
                (1u32 << e, 1)
            }
        })
        .collect();
    let by_time: Vec<_> = times.iter().map(|&t| (t, 100u16, (4, 1))).collect();
    // (ISO, f-number as a fraction) per frame; frame 0 is the reference (ISO 100, f/4).
    let settings: [(u16, (u32, u32)); 7] = [
        (100, (4, 1)),
        (400, (4, 1)),
        (100, (8, 1)),
        (800, (56, 10)),
        (200, (28, 10)),
        (1600, (11, 1)),
        (100, (4, 1)),
    ];
    // t' = t · (100 / ISO) · (N / 4)², as an exact fraction.
    let mixed: Vec<_> = times
        .iter()
        .zip(settings)
        .map(|(&(tn, td), (iso, (nn, nd)))| {
            let num = u64::from(tn) * 100 * u64::from(nn * nn);
            let den = u64::from(td) * u64::from(iso) * 16 * u64::from(nd * nd);
            let g = gcd(num, den);
            (((num / g) as u32, (den / g) as u32), iso, (nn, nd))
        })
        .collect();
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (plain, report_plain) = merge(a.path(), &by_time);
    let (settled, report) = merge(b.path(), &mixed);
    assert!(
        !report_plain.contains("mixed exposure settings"),
        "{report_plain}"
    );
    assert!(
        report.contains("mixed exposure settings (ISO 100–1600, f/2.8–f/11)")
            && report.contains("t·ISO/N²"),
        "{report}"
    );
    assert_eq!(plain.len(), settled.len());
    let worst = plain
        .iter()
        .zip(&settled)
        .map(|(&p, &s)| ((p - s).abs() / p.abs().max(1e-6)) as f64)
        .fold(0.0, f64::max);
    assert!(worst < 1e-4, "largest relative difference {worst:.2e}");
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}
