//! The EXR encoding's tests: round trips, the spectral layout, the header attributes, bad files.

use super::*;

#[test]
fn channel_planes_deinterleave_exactly() {
    // Brute force: plane k, pixel p is data[p·c + k], for sizes around the block and task
    // boundaries.
    for (c, n) in [(1, 1), (3, 63), (81, 65), (6, 1000), (81, 4097)] {
        let data: Vec<f32> = (0..c * n).map(|v| v as f32).collect();
        let planes = channel_planes(&data, c, n);
        assert_eq!(planes.len(), c);
        for (k, plane) in planes.iter().enumerate() {
            assert_eq!(plane.len(), n);
            for (p, v) in plane.iter().enumerate() {
                assert_eq!(*v, data[p * c + k]);
            }
        }
    }
}
use specgraph_types::BandSet;

fn spectral_image(w: usize, h: usize, grid: SpectralGrid) -> Image {
    let l = grid.len();
    let data = (0..w * h * l)
        .map(|i| ((i as f32) * 0.618_034).fract() * 1.5 - 0.1)
        .collect();
    let mut img = Image::new(w, h, ChannelLayout::Spectral(grid), data);
    img.attrs.insert("source".into(), "test — ünïcode".into());
    img
}

#[test]
fn fichet_channel_names_are_spelled_as_in_the_layout() {
    // Fichet et al. 2021 reference implementation: `T.` / `S0.` + wavelength with a comma
    // decimal separator, 6 decimals, `nm`.
    assert_eq!(
        spectral_channel_name(SpectralKind::Reflective, 550.0),
        "T.550,000000nm"
    );
    assert_eq!(
        spectral_channel_name(SpectralKind::Emissive, 412.5),
        "S0.412,500000nm"
    );
    assert_eq!(parse_spectral_channel("T.550,000000nm"), Some(("T", 550.0)));
    assert_eq!(parse_spectral_channel("S0.412,5nm"), Some(("S0", 412.5)));
    assert_eq!(parse_spectral_channel("S1.550nm"), Some(("S1", 550.0)));
    // 0,55 µm = 550 nm; 545 THz = c / 545e12 m ≈ 550.08 nm.
    let (_, um) = parse_spectral_channel("T.0,55um").unwrap();
    assert!((um - 550.0).abs() < 1e-9, "{um}");
    let (_, hz) = parse_spectral_channel("T.545THz").unwrap();
    assert!((hz - 299_792_458.0 / 545e12 * 1e9).abs() < 1e-9, "{hz}");
    assert_eq!(parse_spectral_channel("R"), None);
    assert_eq!(parse_spectral_channel("B01_420nm"), None);
    assert_eq!(parse_spectral_channel("T.abcnm"), None);
}

#[test]
fn spectral_exr_round_trips_bit_exactly_with_every_compression() {
    let img = spectral_image(7, 5, SpectralGrid::DEFAULT);
    for comp in [
        ExrCompression::None,
        ExrCompression::Zip,
        ExrCompression::Piz,
    ] {
        let bytes = encode(&img, comp).unwrap();
        let back = decode(&bytes).unwrap();
        assert_eq!(back.layout, img.layout, "{comp:?}");
        assert_eq!((back.width, back.height), (7, 5));
        assert!(
            back.data
                .iter()
                .zip(img.data.iter())
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "{comp:?}: pixels differ"
        );
        assert_eq!(back.attrs.get("source"), img.attrs.get("source"));
        assert_eq!(
            back.attrs.get("spectral_kind").map(String::as_str),
            Some("reflective")
        );
        // Same image, same bytes (attribute order canonicalised).
        assert_eq!(encode(&img, comp).unwrap(), bytes);
    }
}

#[test]
fn band_images_carry_their_virtual_camera_and_reconstruction_matrix() {
    let grid = SpectralGrid::new(400.0, 700.0, 10.0).unwrap();
    let l = grid.len();
    let bands = Arc::new(BandSet {
        name: "box:3:400-700".into(),
        names: vec!["B01_450nm".into(), "B02_550nm".into(), "B03_650nm".into()],
        centres_nm: vec![450.0, 550.0, 650.0],
        grid,
        sensitivity: (0..3 * l).map(|i| (i % l) as f64 / 31.0).collect(),
    });
    let layout = ChannelLayout::Bands(bands);
    let mut img = Image::new(
        4,
        3,
        layout.clone(),
        (0..36).map(|i| i as f32 * 0.25).collect(),
    );
    img.attrs
        .insert("reconstruction".into(), "{\"rows\":1}".into());
    let back = decode(&encode(&img, ExrCompression::Zip).unwrap()).unwrap();
    assert_eq!(back.layout, layout);
    assert_eq!(back.attrs, img.attrs);
    assert_eq!(back.data, img.data);
}

#[test]
fn a_fichet_file_written_by_another_route_is_read() {
    // Written with the exr crate's own API, not ours: emissive S0 channels at 10 nm with the
    // shortest legal spelling, an RGB preview, no specgraph attributes, channels in EXR's
    // alphabetical order. The reader must find the grid and put channels in wavelength order.
    let (w, h) = (3usize, 2usize);
    let wl = [400.0, 410.0, 420.0, 430.0];
    let mut chans = Vec::new();
    for (k, nm) in wl.iter().enumerate() {
        let name = format!("S0.{}nm", *nm as i32);
        let v: Vec<f32> = (0..w * h).map(|p| p as f32 + 100.0 * k as f32).collect();
        chans.push(x::AnyChannel::new(name.as_str(), x::FlatSamples::F32(v)));
    }
    for n in ["R", "G", "B"] {
        chans.push(x::AnyChannel::new(n, x::FlatSamples::F32(vec![9.0; w * h])));
    }
    let mut attrs = x::LayerAttributes::default();
    attrs.other.insert(
        x::Text::from("spectralLayoutVersion"),
        x::AttributeValue::Text(x::Text::from("1.0")),
    );
    let layer = x::Layer::new(
        (w, h),
        attrs,
        x::Encoding::FAST_LOSSLESS,
        x::AnyChannels::sort(chans.into()),
    );
    let mut buf = Cursor::new(Vec::new());
    x::Image::from_layer(layer)
        .write()
        .to_buffered(&mut buf)
        .unwrap();
    let img = decode(buf.get_ref()).unwrap();
    assert_eq!(
        img.layout,
        ChannelLayout::Spectral(SpectralGrid::new(400.0, 430.0, 10.0).unwrap())
    );
    assert_eq!(
        img.attrs.get("spectral_kind").map(String::as_str),
        Some("emissive")
    );
    // Pixel p, wavelength k holds p + 100 k.
    for p in 0..w * h {
        for k in 0..4 {
            assert_eq!(img.data[p * 4 + k], p as f32 + 100.0 * k as f32);
        }
    }
}

#[test]
fn truncated_garbage_and_oversized_files_are_errors() {
    let img = spectral_image(16, 16, SpectralGrid::DEFAULT);
    let bytes = encode(&img, ExrCompression::Zip).unwrap();
    for cut in [10, bytes.len() / 3, bytes.len() - 5] {
        assert!(decode(&bytes[..cut]).is_err(), "truncated at {cut} decoded");
    }
    assert!(matches!(
        decode(b"not an exr at all"),
        Err(ExrError::Decode(_))
    ));
    // A header claiming 100 000 × 100 000 pixels: the data window is (xmin, ymin, xmax, ymax)
    // as i32; rewrite it in an otherwise valid file and expect TooLarge, not an allocation.
    let mut big = encode(
        &spectral_image(2, 2, SpectralGrid::DEFAULT),
        ExrCompression::None,
    )
    .unwrap();
    let pat = b"dataWindow\0box2i\0";
    let at = big.windows(pat.len()).position(|w| w == pat).unwrap() + pat.len() + 4;
    big[at + 8..at + 12].copy_from_slice(&99_999i32.to_le_bytes());
    big[at + 12..at + 16].copy_from_slice(&99_999i32.to_le_bytes());
    let pat = b"displayWindow\0box2i\0";
    let at = big.windows(pat.len()).position(|w| w == pat).unwrap() + pat.len() + 4;
    big[at + 8..at + 12].copy_from_slice(&99_999i32.to_le_bytes());
    big[at + 12..at + 16].copy_from_slice(&99_999i32.to_le_bytes());
    match decode(&big) {
        Err(ExrError::TooLarge { width, .. }) => assert_eq!(width, 100_000),
        Err(other) => panic!("expected TooLarge, got {other}"),
        Ok(_) => panic!("a 10^10-pixel header was decoded"),
    }
    let e = read(Path::new("/nonexistent/x.exr"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/x.exr"), "{e}");
}

#[test]
fn layers_sit_beside_an_unchanged_main_image_and_read_back_exactly() {
    // A 6-band image with an albedo in its bands and a 3-channel normal: the main image reads
    // back bit for bit as it does from the file without layers, each layer reads back bit for
    // bit in its own layout, and without layers the bytes are `encode`'s.
    let bands = ChannelLayout::Named((1..=6).map(|b| format!("B{b:02}")).collect());
    let (w, h) = (5, 3);
    let px =
        |c: usize, k: f32| -> Vec<f32> { (0..w * h * c).map(|i| (i as f32 * k).sin()).collect() };
    let mut main = Image::new(w, h, bands.clone(), px(6, 0.37));
    main.attrs.insert("reconstruction".into(), "{}".into());
    let albedo = Image::new(w, h, bands.clone(), px(6, 0.11));
    let xyz = ChannelLayout::Named(vec!["X".into(), "Y".into(), "Z".into()]);
    let normal = Image::new(w, h, xyz.clone(), px(3, 0.23));
    let layers = [
        AuxLayer {
            name: "albedo",
            image: &albedo,
        },
        AuxLayer {
            name: "normal",
            image: &normal,
        },
    ];
    let bytes = encode_with_layers(&main, &layers, ExrCompression::Zip).unwrap();
    let plain = encode(&main, ExrCompression::Zip).unwrap();
    assert_eq!(
        encode_with_layers(&main, &[], ExrCompression::Zip).unwrap(),
        plain
    );
    let (a, b) = (decode(&bytes).unwrap(), decode(&plain).unwrap());
    assert_eq!(a.layout, b.layout);
    assert_eq!(a.attrs, b.attrs);
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.data), bits(&main.data));
    let al = decode_layer(&bytes, "albedo").unwrap().unwrap();
    assert_eq!(al.layout, bands);
    assert_eq!(bits(&al.data), bits(&albedo.data));
    let nl = decode_layer(&bytes, "normal").unwrap().unwrap();
    assert_eq!(nl.layout, xyz);
    assert_eq!(bits(&nl.data), bits(&normal.data));
    assert!(decode_layer(&plain, "albedo").unwrap().is_none());
    // A layer of another size is refused, naming it.
    let small = Image::new(2, 2, xyz, vec![0.0; 12]);
    let e = encode_with_layers(
        &main,
        &[AuxLayer {
            name: "normal",
            image: &small,
        }],
        ExrCompression::Zip,
    )
    .unwrap_err();
    assert!(e.to_string().contains("layer `normal` is 2×2"), "{e}");
}
