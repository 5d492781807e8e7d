//! The EXIF orientation of a raster file (its exposure fields: `exif_exposure.rs`), and its codes turned the way the
//! orientation tag says.

use std::path::Path;

use super::codes::Codes;
use super::error::RasterError;
use super::read::{open_bounded, read_codes};

/// Whether a loader applies the file's EXIF/TIFF `Orientation` tag.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
pub enum Orientation {
    /// Turn the pixels the way the tag says, as OpenCV's `imread`, browsers and viewers do.
    #[default]
    Apply,
    /// The pixels as stored (before issue 14).
    Ignore,
}

/// The EXIF `Orientation` of a file (1–8), if it has a valid one.
pub fn exif_orientation(path: &Path) -> Option<u16> {
    let mut buf = open_bounded(path).ok()?;
    let exif = exif::Reader::new().read_from_container(&mut buf).ok()?;
    let field = exif.get_field(exif::Tag::Orientation, exif::In::PRIMARY)?;
    let v = field.value.get_uint(0)?;
    (1..=8).contains(&v).then_some(v as u16)
}

/// The codes as displayed under EXIF orientation `tag` (TIFF 6.0 / EXIF 2.3 §4.6.4: the tag
/// says where the stored 0th row and 0th column go). 1 (or an unknown value) is unchanged;
/// 5–8 swap width and height.
pub fn orient(codes: Codes, tag: u16) -> Codes {
    if !(2..=8).contains(&tag) {
        return codes;
    }
    let (w, h, ch) = (codes.width, codes.height, codes.channels);
    let (ow, oh) = if tag >= 5 { (h, w) } else { (w, h) };
    let mut data = vec![0u16; codes.data.len()];
    for y in 0..oh {
        for x in 0..ow {
            // The stored pixel shown at display position (x, y).
            let (sx, sy) = match tag {
                2 => (w - 1 - x, y),         // mirrored left–right
                3 => (w - 1 - x, h - 1 - y), // turned 180°
                4 => (x, h - 1 - y),         // mirrored top–bottom
                5 => (y, x),                 // transposed
                6 => (y, h - 1 - x),         // turned 90° clockwise to view
                7 => (w - 1 - y, h - 1 - x), // transverse
                _ => (w - 1 - y, x),         // 8: turned 90° anticlockwise to view
            };
            let (d, s) = ((y * ow + x) * ch, (sy * w + sx) * ch);
            data[d..d + ch].copy_from_slice(&codes.data[s..s + ch]);
        }
    }
    Codes {
        width: ow,
        height: oh,
        data,
        ..codes
    }
}

/// [`read_codes`], turned per `orientation`; also returns the tag applied (1 when none).
pub fn read_codes_oriented(
    path: &Path,
    orientation: Orientation,
) -> Result<(Codes, u16), RasterError> {
    let codes = read_codes(path)?;
    let tag = match orientation {
        Orientation::Apply => exif_orientation(path).unwrap_or(1),
        Orientation::Ignore => 1,
    };
    Ok((orient(codes, tag), tag))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_orientation_puts_the_stored_corner_where_exif_says() {
        // A 2×1 grey raster [a, b]; EXIF 2.3 §4.6.4: 2 mirrors (b, a), 3 turns 180° (b, a),
        // 4 flips rows (a, b), 6 turns clockwise (1×2: a over b), 8 anticlockwise (b over a).
        let codes = Codes {
            width: 2,
            height: 1,
            channels: 1,
            bit_depth: 8,
            data: vec![10, 20],
        };
        let o = |tag| {
            let c = orient(codes.clone(), tag);
            ((c.width, c.height), c.data)
        };
        assert_eq!(o(1), ((2, 1), vec![10, 20]));
        assert_eq!(o(2), ((2, 1), vec![20, 10]));
        assert_eq!(o(3), ((2, 1), vec![20, 10]));
        assert_eq!(o(4), ((2, 1), vec![10, 20]));
        assert_eq!(o(6), ((1, 2), vec![10, 20]));
        assert_eq!(o(8), ((1, 2), vec![20, 10]));
        assert_eq!(o(9), ((2, 1), vec![10, 20]));
        assert_eq!(codes.max_code(), 255);
    }
}
