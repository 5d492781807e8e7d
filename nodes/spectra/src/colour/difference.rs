//! Colour differences in CIELAB: ΔE*ab (CIE76), ΔE*94 (CIE 116:1995) and ΔE00 (CIEDE2000,
//! CIE 142:2001, implemented as in Sharma, Wu & Dalal (2005) Color Res. Appl. 30(1):21–30,
//! eq. 1–21, including their notes on hue angle wrap-around and the C′ = 0 cases).

use serde::{Deserialize, Serialize};

/// Which ΔE formula. In RON a bare identifier: `formula: Ciede2000`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum DeltaE {
    Cie76,
    /// Graphic-arts weights (k_L = 1, K1 = 0.045, K2 = 0.015); the first colour is the reference.
    Cie94,
    #[default]
    Ciede2000,
}

impl DeltaE {
    pub fn name(self) -> &'static str {
        match self {
            DeltaE::Cie76 => "CIE76",
            DeltaE::Cie94 => "CIE94",
            DeltaE::Ciede2000 => "CIEDE2000",
        }
    }
    pub fn eval(self, a: [f64; 3], b: [f64; 3]) -> f64 {
        match self {
            DeltaE::Cie76 => delta_e_cie76(a, b),
            DeltaE::Cie94 => delta_e_cie94(a, b),
            DeltaE::Ciede2000 => delta_e_ciede2000(a, b),
        }
    }
}

/// Euclidean distance in L*a*b* (CIE 015:2018 eq. 8.8).
pub fn delta_e_cie76(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// CIE 116:1995 ΔE*94 with graphic-arts weights, `a` the reference.
pub fn delta_e_cie94(a: [f64; 3], b: [f64; 3]) -> f64 {
    let (k1, k2) = (0.045, 0.015);
    let c1 = a[1].hypot(a[2]);
    let c2 = b[1].hypot(b[2]);
    let dl = a[0] - b[0];
    let dc = c1 - c2;
    let dh2 = ((a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2) - dc * dc).max(0.0);
    let sc = 1.0 + k1 * c1;
    let sh = 1.0 + k2 * c1;
    (dl * dl + (dc / sc).powi(2) + dh2 / (sh * sh)).sqrt()
}

/// CIEDE2000 with k_L = k_C = k_H = 1 (Sharma et al. 2005, eq. 1–21).
pub fn delta_e_ciede2000(lab1: [f64; 3], lab2: [f64; 3]) -> f64 {
    let [l1, a1, b1] = lab1;
    let [l2, a2, b2] = lab2;
    let deg = std::f64::consts::PI / 180.0;
    let p25_7 = 25f64.powi(7);
    // eq. 2–5: a′ stretches a* near the neutral axis.
    let cb = (a1.hypot(b1) + a2.hypot(b2)) / 2.0;
    let g = 0.5 * (1.0 - (cb.powi(7) / (cb.powi(7) + p25_7)).sqrt());
    let a1p = (1.0 + g) * a1;
    let a2p = (1.0 + g) * a2;
    let c1p = a1p.hypot(b1);
    let c2p = a2p.hypot(b2);
    let hue = |b: f64, ap: f64| {
        if b == 0.0 && ap == 0.0 {
            0.0
        } else {
            let h = b.atan2(ap) / deg;
            if h < 0.0 {
                h + 360.0
            } else {
                h
            }
        }
    };
    let h1p = hue(b1, a1p);
    let h2p = hue(b2, a2p);
    // eq. 8–11
    let dlp = l2 - l1;
    let dcp = c2p - c1p;
    let dhp = if c1p * c2p == 0.0 {
        0.0
    } else {
        let d = h2p - h1p;
        if d.abs() <= 180.0 {
            d
        } else if d > 180.0 {
            d - 360.0
        } else {
            d + 360.0
        }
    };
    let dhp_big = 2.0 * (c1p * c2p).sqrt() * (dhp * deg / 2.0).sin();
    // eq. 12–21
    let lbp = (l1 + l2) / 2.0;
    let cbp = (c1p + c2p) / 2.0;
    let hbp = if c1p * c2p == 0.0 {
        h1p + h2p
    } else if (h1p - h2p).abs() <= 180.0 {
        (h1p + h2p) / 2.0
    } else if h1p + h2p < 360.0 {
        (h1p + h2p + 360.0) / 2.0
    } else {
        (h1p + h2p - 360.0) / 2.0
    };
    let t = 1.0 - 0.17 * ((hbp - 30.0) * deg).cos()
        + 0.24 * ((2.0 * hbp) * deg).cos()
        + 0.32 * ((3.0 * hbp + 6.0) * deg).cos()
        - 0.20 * ((4.0 * hbp - 63.0) * deg).cos();
    let dtheta = 30.0 * (-((hbp - 275.0) / 25.0).powi(2)).exp();
    let rc = 2.0 * (cbp.powi(7) / (cbp.powi(7) + p25_7)).sqrt();
    let sl = 1.0 + 0.015 * (lbp - 50.0).powi(2) / (20.0 + (lbp - 50.0).powi(2)).sqrt();
    let sc = 1.0 + 0.045 * cbp;
    let sh = 1.0 + 0.015 * cbp * t;
    let rt = -(2.0 * dtheta * deg).sin() * rc;
    let (x, y, z) = (dlp / sl, dcp / sc, dhp_big / sh);
    (x * x + y * y + z * z + rt * y * z).max(0.0).sqrt()
}

/// Sharma, G., Wu, W., Dalal, E. N. (2005) "The CIEDE2000 color-difference formula:
/// implementation notes, supplementary test data, and mathematical observations",
/// Color Res. Appl. 30(1):21–30, Table 1: (L1, a1, b1, L2, a2, b2, ΔE00), all 34 pairs. Public
/// so the benchmark can report the largest deviation.
pub const SHARMA_2005: [[f64; 7]; 34] = [
    [50.0000, 2.6772, -79.7751, 50.0000, 0.0000, -82.7485, 2.0425],
    [50.0000, 3.1571, -77.2803, 50.0000, 0.0000, -82.7485, 2.8615],
    [50.0000, 2.8361, -74.0200, 50.0000, 0.0000, -82.7485, 3.4412],
    [
        50.0000, -1.3802, -84.2814, 50.0000, 0.0000, -82.7485, 1.0000,
    ],
    [
        50.0000, -1.1848, -84.8006, 50.0000, 0.0000, -82.7485, 1.0000,
    ],
    [
        50.0000, -0.9009, -85.5211, 50.0000, 0.0000, -82.7485, 1.0000,
    ],
    [50.0000, 0.0000, 0.0000, 50.0000, -1.0000, 2.0000, 2.3669],
    [50.0000, -1.0000, 2.0000, 50.0000, 0.0000, 0.0000, 2.3669],
    [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0009, 7.1792],
    [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0010, 7.1792],
    [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0011, 7.2195],
    [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0012, 7.2195],
    [50.0000, -0.0010, 2.4900, 50.0000, 0.0009, -2.4900, 4.8045],
    [50.0000, -0.0010, 2.4900, 50.0000, 0.0010, -2.4900, 4.8045],
    [50.0000, -0.0010, 2.4900, 50.0000, 0.0011, -2.4900, 4.7461],
    [50.0000, 2.5000, 0.0000, 50.0000, 0.0000, -2.5000, 4.3065],
    [50.0000, 2.5000, 0.0000, 73.0000, 25.0000, -18.0000, 27.1492],
    [50.0000, 2.5000, 0.0000, 61.0000, -5.0000, 29.0000, 22.8977],
    [50.0000, 2.5000, 0.0000, 56.0000, -27.0000, -3.0000, 31.9030],
    [50.0000, 2.5000, 0.0000, 58.0000, 24.0000, 15.0000, 19.4535],
    [50.0000, 2.5000, 0.0000, 50.0000, 3.1736, 0.5854, 1.0000],
    [50.0000, 2.5000, 0.0000, 50.0000, 3.2972, 0.0000, 1.0000],
    [50.0000, 2.5000, 0.0000, 50.0000, 1.8634, 0.5757, 1.0000],
    [50.0000, 2.5000, 0.0000, 50.0000, 3.2592, 0.3350, 1.0000],
    [
        60.2574, -34.0099, 36.2677, 60.4626, -34.1751, 39.4387, 1.2644,
    ],
    [
        63.0109, -31.0961, -5.8663, 62.8187, -29.7946, -4.0864, 1.2630,
    ],
    [61.2901, 3.7196, -5.3901, 61.4292, 2.2480, -4.9620, 1.8731],
    [35.0831, -44.1164, 3.7933, 35.0232, -40.0716, 1.5901, 1.8645],
    [
        22.7233, 20.0904, -46.6940, 23.0331, 14.9730, -42.5619, 2.0373,
    ],
    [36.4612, 47.8580, 18.3852, 36.2715, 50.5065, 21.2231, 1.4146],
    [90.8027, -2.0831, 1.4410, 91.1528, -1.6435, 0.0447, 1.4441],
    [90.9257, -0.5406, -0.9208, 88.6381, -0.8985, -0.7239, 1.5381],
    [6.7747, -0.2908, -2.4247, 5.8714, -0.0985, -2.2286, 0.6377],
    [2.0776, 0.0795, -1.1350, 0.9033, -0.0636, -0.5514, 0.9082],
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ciede2000_reproduces_all_34_pairs_of_sharma_2005() {
        for (i, p) in SHARMA_2005.iter().enumerate() {
            let a = [p[0], p[1], p[2]];
            let b = [p[3], p[4], p[5]];
            let d = delta_e_ciede2000(a, b);
            assert!((d - p[6]).abs() < 1e-4, "pair {}: {d} vs {}", i + 1, p[6]);
            // The formula is symmetric (Sharma et al. §3).
            assert!((delta_e_ciede2000(b, a) - d).abs() < 1e-12);
        }
    }

    #[test]
    fn cie76_and_cie94_match_hand_computed_values() {
        // Analytic: CIE76 is the Euclidean distance (3-4-5 triangle). CIE94 of a pure
        // lightness difference is ΔL (S_L = 1); of a pure chroma difference on the a* axis from
        // C1 = 50 it is ΔC / (1 + 0.045·50).
        assert!((delta_e_cie76([50.0, 3.0, 0.0], [50.0, 0.0, 4.0]) - 5.0).abs() < 1e-12);
        assert!((delta_e_cie94([60.0, 10.0, 10.0], [50.0, 10.0, 10.0]) - 10.0).abs() < 1e-12);
        let d = delta_e_cie94([50.0, 50.0, 0.0], [50.0, 40.0, 0.0]);
        assert!((d - 10.0 / 3.25).abs() < 1e-12, "{d}");
    }
}
