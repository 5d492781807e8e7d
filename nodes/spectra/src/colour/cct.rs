//! Correlated colour temperature and Duv (CIE 015:2018 §9.5): the temperature T of the
//! Planckian radiator whose chromaticity is nearest in the CIE 1960 UCS (u, v), and the signed
//! distance Duv to it (positive above the locus, towards green).
//!
//! Two methods, both directions:
//! - **Ohno (2013/2014)**, "Practical use and calculation of CCT and Duv", LEUKOS 10(1):47–55:
//!   a Planckian table cascaded down to a fine spacing, then the triangular solution (or the
//!   parabolic one when |Duv| ≥ 0.002). The locus is integrated from Planck's law
//!   (c2 = 1.4388e-2 m·K) and the CIE 1931 2° CMFs at 1 nm, 360–830 nm.
//! - **Robertson (1968)**, JOSA 58(11):1528: interpolation between the 31 isotemperature lines
//!   tabulated in Wyszecki & Stiles (1982) Table 1(3.11).

use std::sync::OnceLock;

use specgraph_types::SpectralGrid;

use super::observer::{Cmfs, Observer};
use crate::spectral::illuminants::C2;

/// CIE 1960 UCS u, v of a chromaticity x, y (CIE 015:2018 eq. 9.4).
pub fn xy_to_uv1960(x: f64, y: f64) -> (f64, f64) {
    let d = -2.0 * x + 12.0 * y + 3.0;
    (4.0 * x / d, 6.0 * y / d)
}

/// x, y of a CIE 1960 u, v.
pub fn uv1960_to_xy(u: f64, v: f64) -> (f64, f64) {
    let d = 2.0 * u - 8.0 * v + 4.0;
    (3.0 * u / d, 2.0 * v / d)
}

fn cmfs_1931() -> Option<&'static Cmfs> {
    static CMFS: OnceLock<Option<Cmfs>> = OnceLock::new();
    CMFS.get_or_init(|| {
        let g = SpectralGrid {
            start: 360.0,
            end: 830.0,
            step: 1.0,
        };
        Observer::CIE1931_2.cmfs(&g).ok()
    })
    .as_ref()
}

/// u, v of the Planckian radiator at `t` kelvin (CIE 1931 2°, 1 nm, 360–830 nm).
pub fn planck_uv(t: f64) -> (f64, f64) {
    let Some(c) = cmfs_1931() else {
        return (f64::NAN, f64::NAN);
    };
    let (mut x, mut y, mut z) = (0.0, 0.0, 0.0);
    for i in 0..c.grid.len() {
        let l = c.grid.wavelength(i) * 1e-9;
        // Planck's law up to a constant factor, which cancels in the chromaticity.
        let m = 1.0 / (l.powi(5) * ((C2 / (l * t)).exp_m1()));
        x += m * c.x[i];
        y += m * c.y[i];
        z += m * c.z[i];
    }
    let d = x + 15.0 * y + 3.0 * z;
    (4.0 * x / d, 6.0 * y / d)
}

/// Which CCT method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum CctMethod {
    #[default]
    Ohno2013,
    Robertson1968,
}

/// (CCT, Duv) of a chromaticity x, y.
pub fn xy_to_cct(x: f64, y: f64, method: CctMethod) -> (f64, f64) {
    let (u, v) = xy_to_uv1960(x, y);
    match method {
        CctMethod::Ohno2013 => uv_to_cct_ohno2013(u, v),
        CctMethod::Robertson1968 => uv_to_cct_robertson1968(u, v),
    }
}

/// x, y of a (CCT, Duv).
pub fn cct_to_xy(t: f64, duv: f64, method: CctMethod) -> (f64, f64) {
    let (u, v) = match method {
        CctMethod::Ohno2013 => cct_to_uv_ohno2013(t, duv),
        CctMethod::Robertson1968 => cct_to_uv_robertson1968(t, duv),
    };
    uv1960_to_xy(u, v)
}

/// Ohno (2014) eq. 4–12. The cascade narrows [1000 K, 100000 K] by keeping the neighbours of
/// the nearest table entry until they are 0.01 % apart, so the final three-point solution is
/// far below the method's own error (Ohno reports 1 K with 1 % spacing).
pub fn uv_to_cct_ohno2013(u: f64, v: f64) -> (f64, f64) {
    let dist = |t: f64| {
        let (pu, pv) = planck_uv(t);
        ((u - pu).powi(2) + (v - pv).powi(2)).sqrt()
    };
    let (mut lo, mut hi) = (1000.0f64, 100000.0f64);
    const N: usize = 15;
    let mut table = [(0.0, 0.0); N];
    for _ in 0..40 {
        for (k, e) in table.iter_mut().enumerate() {
            // Log spacing: CCT differences are perceptually closer to mired differences.
            let t = lo * (hi / lo).powf(k as f64 / (N - 1) as f64);
            *e = (t, dist(t));
        }
        let mut m = 0;
        for k in 1..N {
            if table[k].1 < table[m].1 {
                m = k;
            }
        }
        let m = m.clamp(1, N - 2);
        lo = table[m - 1].0;
        hi = table[m + 1].0;
        if hi / lo < 1.0001 {
            break;
        }
    }
    let tm = (lo * hi).sqrt();
    let (tp, ti, tn) = (lo, tm, hi);
    let (dp, di, dn) = (dist(tp), dist(ti), dist(tn));
    let (up, vp) = planck_uv(tp);
    let (un, vn) = planck_uv(tn);
    // Triangular solution (Ohno 2014 eq. 4–8).
    let l = ((un - up).powi(2) + (vn - vp).powi(2)).sqrt();
    let xl = (dp * dp - dn * dn + l * l) / (2.0 * l);
    let t_t = tp + (tn - tp) * (xl / l);
    let vtx = vp + (vn - vp) * (xl / l);
    let sign = if v - vtx >= 0.0 { 1.0 } else { -1.0 };
    let duv_t = (dp * dp - xl * xl).max(0.0).sqrt() * sign;
    if duv_t.abs() < 0.002 {
        return (t_t, duv_t);
    }
    // Parabolic solution (eq. 9–12) for chromaticities far from the locus.
    let x = (tn - ti) * (tp - tn) * (ti - tp);
    let a = (tp * (dn - di) + ti * (dp - dn) + tn * (di - dp)) / x;
    let b = -(tp * tp * (dn - di) + ti * ti * (dp - dn) + tn * tn * (di - dp)) / x;
    let c = -(dp * (tn - ti) * ti * tn + di * (tp - tn) * tp * tn + dn * (ti - tp) * tp * ti) / x;
    let t_p = -b / (2.0 * a);
    let duv_p = (a * t_p * t_p + b * t_p + c) * sign;
    (t_p, duv_p)
}

/// Ohno (2014) §"Calculation of (u, v) from CCT and Duv": offset the Planckian point at T by
/// Duv along the normal, estimated from the locus at T and T + 0.01 K.
pub fn cct_to_uv_ohno2013(t: f64, duv: f64) -> (f64, f64) {
    let (u0, v0) = planck_uv(t);
    let (u1, v1) = planck_uv(t + 0.01);
    let (du, dv) = (u0 - u1, v0 - v1);
    let h = du.hypot(dv);
    (u0 - duv * dv / h, v0 + duv * du / h)
}

/// Robertson (1968) isotemperature lines: (reciprocal megakelvin, u, v, slope t), Wyszecki &
/// Stiles (1982) Table 1(3.11).
const ROBERTSON: [(f64, f64, f64, f64); 31] = [
    (0.0, 0.18006, 0.26352, -0.24341),
    (10.0, 0.18066, 0.26589, -0.25479),
    (20.0, 0.18133, 0.26846, -0.26876),
    (30.0, 0.18208, 0.27119, -0.28539),
    (40.0, 0.18293, 0.27407, -0.30470),
    (50.0, 0.18388, 0.27709, -0.32675),
    (60.0, 0.18494, 0.28021, -0.35156),
    (70.0, 0.18611, 0.28342, -0.37915),
    (80.0, 0.18740, 0.28668, -0.40955),
    (90.0, 0.18880, 0.28997, -0.44278),
    (100.0, 0.19032, 0.29326, -0.47888),
    (125.0, 0.19462, 0.30141, -0.58204),
    (150.0, 0.19962, 0.30921, -0.70471),
    (175.0, 0.20525, 0.31647, -0.84901),
    (200.0, 0.21142, 0.32312, -1.0182),
    (225.0, 0.21807, 0.32909, -1.2168),
    (250.0, 0.22511, 0.33439, -1.4512),
    (275.0, 0.23247, 0.33904, -1.7298),
    (300.0, 0.24010, 0.34308, -2.0637),
    (325.0, 0.24792, 0.34655, -2.4681),
    (350.0, 0.25591, 0.34951, -2.9641),
    (375.0, 0.26400, 0.35200, -3.5814),
    (400.0, 0.27218, 0.35407, -4.3633),
    (425.0, 0.28039, 0.35577, -5.3762),
    (450.0, 0.28863, 0.35714, -6.7262),
    (475.0, 0.29685, 0.35823, -8.5955),
    (500.0, 0.30505, 0.35907, -11.324),
    (525.0, 0.31320, 0.35968, -15.628),
    (550.0, 0.32129, 0.36011, -23.325),
    (575.0, 0.32931, 0.36038, -40.770),
    (600.0, 0.33724, 0.36051, -116.45),
];

/// Unit direction of isotemperature line i.
fn robertson_dir(i: usize) -> (f64, f64) {
    let t = ROBERTSON[i].3;
    let len = 1.0f64.hypot(t);
    (1.0 / len, t / len)
}

/// Robertson (1968): the signed distances d_i of (u, v) to the isotemperature lines change sign
/// between the two lines that bracket it; T is interpolated in mired between them.
pub fn uv_to_cct_robertson1968(u: f64, v: f64) -> (f64, f64) {
    let d = |i: usize| {
        let (du, dv) = robertson_dir(i);
        -(u - ROBERTSON[i].1) * dv + (v - ROBERTSON[i].2) * du
    };
    let mut i = 30;
    for k in 1..31 {
        if d(k) <= 0.0 {
            i = k;
            break;
        }
    }
    let dt = -d(i).min(0.0);
    let dp = d(i - 1);
    let f = if i == 1 || dp + dt == 0.0 {
        0.0
    } else {
        dt / (dp + dt)
    };
    let mired = ROBERTSON[i - 1].0 * f + ROBERTSON[i].0 * (1.0 - f);
    let t = if mired > 0.0 {
        1e6 / mired
    } else {
        f64::INFINITY
    };
    let ui = ROBERTSON[i - 1].1 * f + ROBERTSON[i].1 * (1.0 - f);
    let vi = ROBERTSON[i - 1].2 * f + ROBERTSON[i].2 * (1.0 - f);
    let (a, b) = (robertson_dir(i - 1), robertson_dir(i));
    let (mut du, mut dv) = (b.0 * (1.0 - f) + a.0 * f, b.1 * (1.0 - f) + a.1 * f);
    let len = du.hypot(dv);
    du /= len;
    dv /= len;
    // The lines point below the locus for positive u steps: Duv is the negated projection.
    (t, -((u - ui) * du + (v - vi) * dv))
}

/// Inverse of [`uv_to_cct_robertson1968`].
pub fn cct_to_uv_robertson1968(t: f64, duv: f64) -> (f64, f64) {
    let r = 1e6 / t;
    let i = (0..30).find(|&k| r < ROBERTSON[k + 1].0).unwrap_or(29);
    let f = (ROBERTSON[i + 1].0 - r) / (ROBERTSON[i + 1].0 - ROBERTSON[i].0);
    let u = ROBERTSON[i].1 * f + ROBERTSON[i + 1].1 * (1.0 - f);
    let v = ROBERTSON[i].2 * f + ROBERTSON[i + 1].2 * (1.0 - f);
    let (a, b) = (robertson_dir(i), robertson_dir(i + 1));
    let (mut du, mut dv) = (a.0 * f + b.0 * (1.0 - f), a.1 * f + b.1 * (1.0 - f));
    let len = du.hypot(dv);
    du /= len;
    dv /= len;
    (u - du * duv, v - dv * duv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ohno_and_robertson_invert_each_other() {
        // Round trip: CCT, Duv → uv → CCT, Duv for each method, across the range.
        for &(t, duv) in &[
            (2000.0, 0.0),
            (2856.0, 0.01),
            (6504.0, -0.004),
            (15000.0, 0.002),
        ] {
            let (u, v) = cct_to_uv_ohno2013(t, duv);
            let (t2, d2) = uv_to_cct_ohno2013(u, v);
            assert!(
                (t2 - t).abs() < 0.05 && (d2 - duv).abs() < 1e-5,
                "{t} {duv}: {t2} {d2}"
            );
            let (u, v) = cct_to_uv_robertson1968(t, duv);
            let (t3, d3) = uv_to_cct_robertson1968(u, v);
            assert!(
                (t3 - t).abs() < 0.05 && (d3 - duv).abs() < 1e-5,
                "{t} {duv}: {t3} {d3}"
            );
        }
    }

    #[test]
    fn planckian_points_have_their_own_temperature_and_zero_duv() {
        // Analytic: a point on the Planckian locus has CCT = T and Duv = 0.
        for t in [1500.0, 2856.0, 5000.0, 9000.0, 30000.0] {
            let (u, v) = planck_uv(t);
            let (tc, duv) = uv_to_cct_ohno2013(u, v);
            assert!(
                (tc / t - 1.0).abs() < 1e-5 && duv.abs() < 1e-7,
                "{t}: {tc} {duv}"
            );
        }
    }
}
