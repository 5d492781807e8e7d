//! raster/ decodes every kind of file it reads to the pixels image 0.25 decoded it to (issue
//! 22 dropped the `image` crate from the CLI's build): image is the independent reference
//! here, through its own `ImageReader`, colour conversions and `apply_orientation`.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use image::{DynamicImage, ImageDecoder, ImageReader};
use specgraph_capture::raster::{read_codes, read_codes_oriented, Codes, Orientation};

/// Codes as the old `read_codes` made them from image's decode: grey or RGB, alpha dropped.
fn reference(path: &Path) -> Codes {
    let img = ImageReader::open(path)
        .unwrap()
        .with_guessed_format()
        .unwrap()
        .decode()
        .unwrap();
    codes_of(img)
}

fn codes_of(img: DynamicImage) -> Codes {
    use DynamicImage as D;
    let (width, height) = (img.width() as usize, img.height() as usize);
    let keep = |v: Vec<u16>, stored: usize, channels: usize| -> Vec<u16> {
        v.chunks_exact(stored)
            .flat_map(|p| p[..channels].to_vec())
            .collect()
    };
    let wide = |v: Vec<u8>| v.into_iter().map(u16::from).collect::<Vec<_>>();
    let (channels, bit_depth, data) = match img {
        D::ImageLuma8(b) => (1, 8, wide(b.into_raw())),
        D::ImageLumaA8(b) => (1, 8, keep(wide(b.into_raw()), 2, 1)),
        D::ImageRgb8(b) => (3, 8, wide(b.into_raw())),
        D::ImageRgba8(b) => (3, 8, keep(wide(b.into_raw()), 4, 3)),
        D::ImageLuma16(b) => (1, 16, b.into_raw()),
        D::ImageLumaA16(b) => (1, 16, keep(b.into_raw(), 2, 1)),
        D::ImageRgb16(b) => (3, 16, b.into_raw()),
        D::ImageRgba16(b) => (3, 16, keep(b.into_raw(), 4, 3)),
        other => panic!("not codes: {:?}", other.color()),
    };
    Codes {
        width,
        height,
        channels,
        bit_depth,
        data,
    }
}

/// Deterministic busy content (a counter hash), so every filter and DCT block is exercised.
fn noise(n: usize, seed: u32) -> Vec<u32> {
    (0..n as u32)
        .map(|i| {
            let mut x = i.wrapping_mul(0x9E37_79B9) ^ seed.wrapping_mul(0x85EB_CA6B);
            x ^= x >> 15;
            x = x.wrapping_mul(0x2C1B_3C6D);
            x ^ (x >> 12)
        })
        .collect()
}

fn bytes8(n: usize, seed: u32) -> Vec<u8> {
    noise(n, seed).into_iter().map(|v| v as u8).collect()
}

fn words16(n: usize, seed: u32) -> Vec<u16> {
    noise(n, seed).into_iter().map(|v| v as u16).collect()
}

fn save(dir: &Path, name: &str, img: &DynamicImage) -> PathBuf {
    let p = dir.join(name);
    img.save(&p).unwrap();
    p
}

fn jpeg(img: &DynamicImage, quality: u8) -> Vec<u8> {
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality)
        .encode_image(img)
        .unwrap();
    out
}

/// `jpeg` with an EXIF APP1 segment holding only `Orientation = tag`, right after SOI.
fn with_orientation(jpeg: &[u8], tag: u16) -> Vec<u8> {
    let mut app1 = vec![0xFF, 0xE1, 0, 34];
    app1.extend_from_slice(b"Exif\0\0MM\0\x2A\0\0\0\x08");
    app1.extend_from_slice(&[0, 1, 0x01, 0x12, 0, 3, 0, 0, 0, 1]);
    app1.extend_from_slice(&tag.to_be_bytes());
    app1.extend_from_slice(&[0, 0, 0, 0, 0, 0]);
    let mut out = jpeg[..2].to_vec();
    out.extend_from_slice(&app1);
    out.extend_from_slice(&jpeg[2..]);
    out
}

fn assert_same(path: &Path) {
    let ours = read_codes(path).unwrap_or_else(|e| panic!("{e}"));
    let theirs = reference(path);
    assert_eq!(
        (ours.width, ours.height, ours.channels, ours.bit_depth),
        (
            theirs.width,
            theirs.height,
            theirs.channels,
            theirs.bit_depth
        ),
        "{}",
        path.display()
    );
    assert!(
        ours.data == theirs.data,
        "{}: pixels differ",
        path.display()
    );
    // The contact sheet's 8-bit RGB of the same file.
    let rgb8 = image::open(path).unwrap().to_rgb8().into_raw();
    assert!(
        ours.to_rgb8() == rgb8,
        "{}: to_rgb8 differs",
        path.display()
    );
}

#[test]
fn png_files_decode_to_images_pixels() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let (w, h) = (37u32, 23u32);
    let n = (w * h) as usize;
    let files = [
        save(
            d,
            "rgb8.png",
            &image::RgbImage::from_raw(w, h, bytes8(3 * n, 1))
                .unwrap()
                .into(),
        ),
        save(
            d,
            "rgba8.png",
            &image::RgbaImage::from_raw(w, h, bytes8(4 * n, 2))
                .unwrap()
                .into(),
        ),
        save(
            d,
            "grey8.png",
            &image::GrayImage::from_raw(w, h, bytes8(n, 3))
                .unwrap()
                .into(),
        ),
        save(
            d,
            "rgb16.png",
            &DynamicImage::ImageRgb16(
                image::ImageBuffer::from_raw(w, h, words16(3 * n, 4)).unwrap(),
            ),
        ),
        save(
            d,
            "grey_alpha16.png",
            &DynamicImage::ImageLumaA16(
                image::ImageBuffer::from_raw(w, h, words16(2 * n, 5)).unwrap(),
            ),
        ),
        save(
            d,
            "grey16.png",
            &DynamicImage::ImageLuma16(image::ImageBuffer::from_raw(w, h, words16(n, 6)).unwrap()),
        ),
    ];
    for f in &files {
        assert_same(f);
    }
    // Layouts image never writes but decodes through `EXPAND`: a palette with transparency
    // and a 2-bit grey file, written with the png crate itself.
    let indexed = d.join("indexed.png");
    {
        let mut out = Vec::new();
        let mut e = png::Encoder::new(&mut out, w, h);
        e.set_color(png::ColorType::Indexed);
        e.set_depth(png::BitDepth::Eight);
        e.set_palette(bytes8(3 * 16, 7));
        e.set_trns(vec![255u8, 128, 0, 64]);
        let mut wr = e.write_header().unwrap();
        let idx: Vec<u8> = bytes8(n, 8).into_iter().map(|v| v % 16).collect();
        wr.write_image_data(&idx).unwrap();
        wr.finish().unwrap();
        std::fs::write(&indexed, out).unwrap();
    }
    let grey2 = d.join("grey2.png");
    {
        let mut out = Vec::new();
        let mut e = png::Encoder::new(&mut out, w, h);
        e.set_color(png::ColorType::Grayscale);
        e.set_depth(png::BitDepth::Two);
        let mut wr = e.write_header().unwrap();
        wr.write_image_data(&bytes8(h as usize * w.div_ceil(4) as usize, 9))
            .unwrap();
        wr.finish().unwrap();
        std::fs::write(&grey2, out).unwrap();
    }
    assert_same(&indexed);
    assert_same(&grey2);
}

#[test]
fn jpeg_files_decode_to_images_pixels_and_turn_as_image_turns_them() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let (w, h) = (45u32, 30u32);
    let n = (w * h) as usize;
    // Smooth-ish content (noise at low amplitude over a ramp) so chroma subsampling matters.
    let rgb: Vec<u8> = bytes8(3 * n, 10)
        .into_iter()
        .enumerate()
        .map(|(i, v)| ((i / 3) as u32 % w * 5) as u8 / 2 + v / 8)
        .collect();
    let colour: DynamicImage = image::RgbImage::from_raw(w, h, rgb).unwrap().into();
    let grey: DynamicImage = image::GrayImage::from_raw(w, h, bytes8(n, 11))
        .unwrap()
        .into();
    for (name, bytes) in [
        ("colour95.jpg", jpeg(&colour, 95)),
        ("colour60.jpg", jpeg(&colour, 60)),
        ("grey.jpg", jpeg(&grey, 90)),
    ] {
        let p = d.join(name);
        std::fs::write(&p, bytes).unwrap();
        assert_same(&p);
    }
    // EXIF-rotated: our orientation against image's own `orientation()` + `apply_orientation`.
    for tag in [3u16, 6, 8, 5] {
        let p = d.join(format!("turned{tag}.jpg"));
        std::fs::write(&p, with_orientation(&jpeg(&colour, 90), tag)).unwrap();
        let (ours, applied) = read_codes_oriented(&p, Orientation::Apply).unwrap();
        let mut decoder = ImageReader::new(Cursor::new(std::fs::read(&p).unwrap()))
            .with_guessed_format()
            .unwrap()
            .into_decoder()
            .unwrap();
        let orientation = decoder.orientation().unwrap();
        let mut img = DynamicImage::from_decoder(decoder).unwrap();
        img.apply_orientation(orientation);
        let theirs = codes_of(img);
        assert_eq!(applied, tag);
        assert_eq!(
            (ours.width, ours.height),
            (theirs.width, theirs.height),
            "tag {tag}"
        );
        assert!(ours.data == theirs.data, "tag {tag}: pixels differ");
    }
}

#[test]
fn tiff_files_decode_to_images_pixels() {
    use tiff::encoder::{colortype, Compression, DeflateLevel};
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let (w, h) = (29u32, 17u32);
    let n = (w * h) as usize;
    let mut files = vec![
        save(
            d,
            "rgb8.tif",
            &image::RgbImage::from_raw(w, h, bytes8(3 * n, 20))
                .unwrap()
                .into(),
        ),
        save(
            d,
            "rgba8.tif",
            &image::RgbaImage::from_raw(w, h, bytes8(4 * n, 21))
                .unwrap()
                .into(),
        ),
        save(
            d,
            "rgb16.tif",
            &DynamicImage::ImageRgb16(
                image::ImageBuffer::from_raw(w, h, words16(3 * n, 22)).unwrap(),
            ),
        ),
        save(
            d,
            "grey16.tif",
            &DynamicImage::ImageLuma16(image::ImageBuffer::from_raw(w, h, words16(n, 23)).unwrap()),
        ),
    ];
    // CMYK (converted to RGB by image's formula) and compressed files, with tiff itself.
    files.push(tiff_file::<colortype::CMYK8>(
        d,
        "cmyk8.tif",
        w,
        h,
        Compression::Uncompressed,
        &bytes8(4 * n, 24),
    ));
    files.push(tiff_file::<colortype::CMYK16>(
        d,
        "cmyk16.tif",
        w,
        h,
        Compression::Uncompressed,
        &words16(4 * n, 25),
    ));
    files.push(tiff_file::<colortype::Gray8>(
        d,
        "grey8_lzw.tif",
        w,
        h,
        Compression::Lzw,
        &bytes8(n, 26),
    ));
    files.push(tiff_file::<colortype::RGB16>(
        d,
        "rgb16_deflate.tif",
        w,
        h,
        Compression::Deflate(DeflateLevel::default()),
        &words16(3 * n, 27),
    ));
    for f in &files {
        assert_same(f);
    }
}

fn tiff_file<C: tiff::encoder::colortype::ColorType>(
    dir: &Path,
    name: &str,
    width: u32,
    height: u32,
    compression: tiff::encoder::Compression,
    data: &[C::Inner],
) -> PathBuf
where
    [C::Inner]: tiff::encoder::TiffValue,
{
    let mut out = Cursor::new(Vec::new());
    tiff::encoder::TiffEncoder::new(&mut out)
        .unwrap()
        .with_compression(compression)
        .write_image::<C>(width, height, data)
        .unwrap();
    let p = dir.join(name);
    std::fs::write(&p, out.into_inner()).unwrap();
    p
}
