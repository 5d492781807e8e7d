//! Chromatic adaptation transforms (CATs): the von Kries scaling in a cone-like space,
//! `M⁻¹ · diag(ρ_d/ρ_s, γ_d/γ_s, β_d/β_s) · M`, with complete adaptation (D = 1).
//!
//! | `Cat` | M | source |
//! |---|---|---|
//! | `None` | — | colorimetric: XYZ passes unchanged (a tungsten scene looks orange on a D65 display) |
//! | `VonKries` | Hunt–Pointer–Estévez (equal-energy normalised) | Fairchild, *Color Appearance Models* 3rd ed. eq. 9.3 |
//! | `Bradford` | Lam (1985) linearised Bradford | Lindbloom; ICC.1:2010 Annex E |
//! | `Cat02` | CIECAM02 M_CAT02 | CIE 159:2004 |
//! | `Cat16` | CAM16 M_16 | Li et al. (2017) Color Res. Appl. 42(6):703 |

use serde::{Deserialize, Serialize};

/// A chromatic adaptation transform. In RON a bare identifier: `adaptation: Bradford`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Cat {
    #[default]
    None,
    VonKries,
    Bradford,
    Cat02,
    Cat16,
}

pub type Mat3 = [[f64; 3]; 3];

pub const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

impl Cat {
    /// XYZ → cone-like response matrix M, `None` for the colorimetric (no) adaptation.
    pub fn cone_matrix(self) -> Option<Mat3> {
        match self {
            Cat::None => None,
            Cat::VonKries => Some([
                [0.40024, 0.70760, -0.08081],
                [-0.22630, 1.16532, 0.04570],
                [0.0, 0.0, 0.91822],
            ]),
            Cat::Bradford => Some([
                [0.8951, 0.2664, -0.1614],
                [-0.7502, 1.7135, 0.0367],
                [0.0389, -0.0685, 1.0296],
            ]),
            Cat::Cat02 => Some([
                [0.7328, 0.4296, -0.1624],
                [-0.7036, 1.6975, 0.0061],
                [0.0030, 0.0136, 0.9834],
            ]),
            Cat::Cat16 => Some([
                [0.401288, 0.650173, -0.051461],
                [-0.250268, 1.204414, 0.045854],
                [-0.002079, 0.048952, 0.953127],
            ]),
        }
    }
}

/// The 3×3 matrix taking XYZ seen under `src_white` to corresponding XYZ under `dst_white`,
/// with complete adaptation (D = 1).
///
/// The two whites are normalised alike (Y = 1) before the cone gains are taken, so only their
/// chromaticities matter and the matrix preserves luminance: the source white maps to the
/// destination white's chromaticity at the source white's Y. This is the textbook von Kries
/// transform (Fairchild eq. 9.1–9.4; colour-science's `chromatic_adaptation_VonKries` with
/// `XYZ_w`, `XYZ_wr` on one scale). Without the normalisation a Y = 100 tristimulus white
/// adapted to a Y = 1 display white would carry a 1/100 scale into every pixel.
pub fn adaptation_matrix(cat: Cat, src_white: [f64; 3], dst_white: [f64; 3]) -> Mat3 {
    let Some(m) = cat.cone_matrix() else {
        return IDENTITY;
    };
    let Some(mi) = mat3_inverse(&m) else {
        return IDENTITY;
    };
    let unit_y = |w: [f64; 3]| {
        if w[1].is_finite() && w[1] > 0.0 {
            w.map(|v| v / w[1])
        } else {
            w
        }
    };
    let s = mat3_vec(&m, unit_y(src_white));
    let d = mat3_vec(&m, unit_y(dst_white));
    let mut gain = IDENTITY;
    for k in 0..3 {
        gain[k][k] = if s[k] != 0.0 { d[k] / s[k] } else { 1.0 };
    }
    mat3_mul(&mi, &mat3_mul(&gain, &m))
}

pub fn mat3_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut o = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            o[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    o
}

pub fn mat3_vec(a: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

/// Inverse by the adjugate; `None` when singular.
pub fn mat3_inverse(m: &Mat3) -> Option<Mat3> {
    let c =
        |r0: usize, r1: usize, c0: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    let det = m[0][0] * c(1, 2, 1, 2) - m[0][1] * c(1, 2, 0, 2) + m[0][2] * c(1, 2, 0, 1);
    if !det.is_finite() || det.abs() < 1e-300 {
        return None;
    }
    let adj = [
        [c(1, 2, 1, 2), -c(0, 2, 1, 2), c(0, 1, 1, 2)],
        [-c(1, 2, 0, 2), c(0, 2, 0, 2), -c(0, 1, 0, 2)],
        [c(1, 2, 0, 1), -c(0, 2, 0, 1), c(0, 1, 0, 1)],
    ];
    Some(adj.map(|r| r.map(|v| v / det)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_cat_maps_the_source_white_to_the_destination_white() {
        // Analytic: a von Kries transform maps src_white exactly onto dst_white.
        let a = [109.850, 100.0, 35.585];
        let d65 = [95.047, 100.0, 108.883];
        for cat in [Cat::VonKries, Cat::Bradford, Cat::Cat02, Cat::Cat16] {
            let m = adaptation_matrix(cat, a, d65);
            let w = mat3_vec(&m, a);
            for k in 0..3 {
                assert!((w[k] - d65[k]).abs() < 1e-9, "{cat:?}");
            }
        }
        assert_eq!(adaptation_matrix(Cat::None, a, d65), IDENTITY);
    }

    #[test]
    fn whites_on_different_scales_adapt_alike() {
        // Regression (issue 15): a Y = 100 source white against a Y = 1 display white must give
        // the same matrix as both on Y = 100, not one scaled by 1/100; and adapting a white to
        // itself is the identity whatever the scales.
        let a = [109.850, 100.0, 35.585];
        let d65 = [95.047, 100.0, 108.883];
        let d65_unit = d65.map(|v| v / 100.0);
        for cat in [Cat::VonKries, Cat::Bradford, Cat::Cat02, Cat::Cat16] {
            let same = adaptation_matrix(cat, a, d65);
            let mixed = adaptation_matrix(cat, a, d65_unit);
            let own = adaptation_matrix(cat, d65, d65_unit);
            for i in 0..3 {
                for j in 0..3 {
                    assert!((same[i][j] - mixed[i][j]).abs() < 1e-12, "{cat:?}");
                    assert!((own[i][j] - IDENTITY[i][j]).abs() < 1e-12, "{cat:?}");
                }
            }
        }
    }

    #[test]
    fn bradford_d50_to_d65_matches_lindbloom() {
        // Published: Lindbloom's Bradford D50 → D65 matrix (brucelindbloom.com, "Chromatic
        // Adaptation"), whites X,Z = 0.96422, 0.82521 and 0.95047, 1.08883.
        let m = adaptation_matrix(
            Cat::Bradford,
            [0.96422, 1.0, 0.82521],
            [0.95047, 1.0, 1.08883],
        );
        let want = [
            [0.9555766, -0.0230393, 0.0631636],
            [-0.0282895, 1.0099416, 0.0210077],
            [0.0122982, -0.0204830, 1.3299098],
        ];
        for i in 0..3 {
            for j in 0..3 {
                assert!((m[i][j] - want[i][j]).abs() < 2e-7, "{i}{j}: {}", m[i][j]);
            }
        }
    }
}
