//! CIE 1976 L*a*b* (CIE 015:2018 §8.2.1).

/// f(t) of CIELAB: cube root above (6/29)³, a linear segment below.
fn f(t: f64) -> f64 {
    const D: f64 = 6.0 / 29.0;
    if t > D * D * D {
        t.cbrt()
    } else {
        t / (3.0 * D * D) + 4.0 / 29.0
    }
}

/// XYZ → L*a*b* relative to the reference white `n` (same scale as `xyz`).
pub fn xyz_to_lab(xyz: [f64; 3], n: [f64; 3]) -> [f64; 3] {
    let fx = f(xyz[0] / n[0]);
    let fy = f(xyz[1] / n[1]);
    let fz = f(xyz[2] / n[2]);
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn white_is_l100_and_a_published_value_matches() {
        let n = [95.047, 100.0, 108.883];
        let lab = xyz_to_lab(n, n);
        assert!((lab[0] - 100.0).abs() < 1e-12 && lab[1].abs() < 1e-12 && lab[2].abs() < 1e-12);
        // Y = 18.42 % grey → L* = 50.0 (CIE: L* = 116 (0.1842)^(1/3) − 16 = 50.00).
        let g = xyz_to_lab([0.1842 * n[0], 18.42, 0.1842 * n[2]], n);
        assert!((g[0] - 50.0).abs() < 0.01, "{}", g[0]);
    }
}
