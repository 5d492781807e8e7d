//! Piecewise-constant 1D and 2D distributions (pbrt-v4 §A.1 `PiecewiseConstant1D/2D`), used to
//! importance-sample the environment by its band sum × sin θ.

/// A piecewise-constant density on [0, 1) with `func.len()` equal cells.
pub struct Distribution1D {
    func: Vec<f32>,
    /// cdf[0] = 0, cdf[n] = 1; built in f64 so a 4k-wide row does not drift.
    cdf: Vec<f32>,
    /// ∫ func over [0, 1).
    pub integral: f64,
    /// The guide table of the cutpoint method (Chen & Asau 1974; Devroye 1986 §III.2.4):
    /// `guide[j]` = how many cdf entries are ≤ j/n (j = 0..=n), so the inversion of a u in
    /// [j/n, (j+1)/n) searches only `cdf[guide[j]..guide[j+1]]`, about one entry on average,
    /// instead of the whole row. It finds the same cell as a search of the whole cdf.
    guide: Vec<u32>,
}

impl Distribution1D {
    /// `func` must be non-negative and finite. A row that is zero everywhere samples uniformly
    /// (pbrt's convention), so its pdf stays well defined.
    pub fn new(func: Vec<f32>) -> Self {
        let n = func.len().max(1);
        let mut cdf = Vec::with_capacity(n + 1);
        let mut acc = 0.0f64;
        cdf.push(0.0f32);
        let mut sums = Vec::with_capacity(n);
        for &f in &func {
            acc += f.max(0.0) as f64 / n as f64;
            sums.push(acc);
        }
        let integral = acc;
        if integral > 0.0 {
            cdf.extend(sums.iter().map(|&s| (s / integral) as f32));
        } else {
            cdf.extend((1..=n).map(|i| i as f32 / n as f32));
        }
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        let guide = (0..=n)
            .map(|j| cdf.partition_point(|&c| c <= guide_point(j, n)) as u32)
            .collect();
        Distribution1D {
            func,
            cdf,
            integral,
            guide,
        }
    }

    pub fn len(&self) -> usize {
        self.func.len()
    }

    pub fn is_empty(&self) -> bool {
        self.func.is_empty()
    }

    /// Invert the CDF: returns (x ∈ [0, 1), pdf(x), cell index).
    pub fn sample(&self, u: f32) -> (f32, f32, usize) {
        let n = self.func.len();
        // The last cell i with cdf[i] ≤ u: the count of cdf entries ≤ u, less one. The guide
        // brackets that count between guide[j] (every entry ≤ j/n ≤ u) and guide[j + 1] (every
        // later entry > (j+1)/n > u), with j found so that both comparisons hold in f32.
        let mut j = ((u * n as f32) as usize).min(n - 1);
        while j > 0 && guide_point(j, n) > u {
            j -= 1;
        }
        while j + 1 < n && guide_point(j + 1, n) <= u {
            j += 1;
        }
        let lo = self.guide[j] as usize;
        let hi = if guide_point(j + 1, n) > u {
            self.guide[j + 1] as usize
        } else {
            self.cdf.len()
        };
        let i = (lo + self.cdf[lo..hi].partition_point(|&c| c <= u))
            .saturating_sub(1)
            .min(n - 1);
        let (c0, c1) = (self.cdf[i], self.cdf[i + 1]);
        let du = if c1 > c0 { (u - c0) / (c1 - c0) } else { 0.5 };
        let x = ((i as f32 + du.clamp(0.0, 1.0)) / n as f32).min(1.0 - f32::EPSILON);
        (x, self.pdf_cell(i), i)
    }

    /// The density of cell `i` with respect to x ∈ [0, 1).
    #[inline]
    pub fn pdf_cell(&self, i: usize) -> f32 {
        if self.integral > 0.0 {
            (self.func[i].max(0.0) as f64 / self.integral) as f32
        } else {
            1.0
        }
    }
}

/// The guide table's j-th threshold, j/n in f32 (computed one way everywhere, so the
/// bracketing comparisons in [`Distribution1D::sample`] are exact).
#[inline]
fn guide_point(j: usize, n: usize) -> f32 {
    j as f32 / n as f32
}

/// p(u, v) = p(v) p(u | v) over [0, 1)², one conditional per row v.
pub struct Distribution2D {
    rows: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// `func` is row-major `height × width`.
    pub fn new(func: &[f32], width: usize, height: usize) -> Self {
        let rows: Vec<Distribution1D> = (0..height)
            .map(|y| Distribution1D::new(func[y * width..(y + 1) * width].to_vec()))
            .collect();
        let marginal = Distribution1D::new(rows.iter().map(|r| r.integral as f32).collect());
        Distribution2D { rows, marginal }
    }

    /// ∫∫ func: zero means there is nothing to sample.
    pub fn integral(&self) -> f64 {
        self.marginal.integral
    }

    /// Returns ((u, v), pdf(u, v)) with respect to area on [0, 1)².
    pub fn sample(&self, u: [f32; 2]) -> ([f32; 2], f32) {
        let (v, pdf_v, row) = self.marginal.sample(u[1]);
        let (x, pdf_u, _) = self.rows[row].sample(u[0]);
        ([x, v], pdf_v * pdf_u)
    }

    pub fn pdf(&self, uv: [f32; 2]) -> f32 {
        let h = self.rows.len();
        let row = ((uv[1] * h as f32) as usize).min(h - 1);
        let w = self.rows[row].len();
        let col = ((uv[0] * w as f32) as usize).min(w - 1);
        self.marginal.pdf_cell(row) * self.rows[row].pdf_cell(col)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_follow_the_function_and_pdf_matches_it() {
        // func = [1, 3, 0, 4] → pdf = func / mean(func) = [0.5, 1.5, 0, 2].
        let d = Distribution1D::new(vec![1.0, 3.0, 0.0, 4.0]);
        assert!((d.integral - 2.0).abs() < 1e-12);
        let expect = [0.5, 1.5, 0.0, 2.0];
        for (i, e) in expect.iter().enumerate() {
            assert!((d.pdf_cell(i) - e).abs() < 1e-6);
        }
        // Inverting the CDF at a uniform grid of u must fill each cell in proportion to func.
        let mut counts = [0usize; 4];
        let m = 8000;
        for k in 0..m {
            let (x, _, i) = d.sample((k as f32 + 0.5) / m as f32);
            assert_eq!(i, (x * 4.0) as usize);
            counts[i] += 1;
        }
        assert_eq!(counts, [1000, 3000, 0, 4000]);
    }

    #[test]
    fn two_d_pdf_integrates_to_one() {
        // Independent check: midpoint sum of the pdf over the grid cells is 1.
        let (w, h) = (5, 3);
        let f: Vec<f32> = (0..w * h).map(|i| (i % 4) as f32 + 0.25).collect();
        let d = Distribution2D::new(&f, w, h);
        let mut s = 0.0f64;
        for y in 0..h {
            for x in 0..w {
                let uv = [(x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32];
                s += d.pdf(uv) as f64 / (w * h) as f64;
            }
        }
        assert!((s - 1.0).abs() < 1e-5, "{s}");
        let (uv, p) = d.sample([0.3, 0.7]);
        assert!((p - d.pdf(uv)).abs() < 1e-5);
    }

    #[test]
    fn guided_inversion_finds_the_cell_a_full_search_finds() {
        // Brute-force reference: the last cell whose cdf entry is ≤ u, by a linear scan of the
        // whole cdf. Rows with a sharp peak (a sun), long zero runs (flat cdf stretches many
        // cells inside one guide bin) and a uniform row; u on a fine grid, at every cdf entry
        // and just below each.
        let mut peaked = vec![0.01f32; 300];
        peaked[137] = 4000.0;
        let mut gaps = vec![0.0f32; 97];
        gaps[3] = 1.0;
        gaps[90] = 2.0;
        for func in [peaked, gaps, vec![1.0; 64], vec![0.0; 5], vec![2.0]] {
            let d = Distribution1D::new(func);
            let n = d.len();
            let mut us: Vec<f32> = (0..10_000).map(|k| k as f32 / 10_000.0).collect();
            for &c in &d.cdf {
                us.push(c);
                us.push(f32::from_bits(c.to_bits().saturating_sub(1)));
            }
            for u in us.into_iter().filter(|u| (0.0..1.0).contains(u)) {
                let want = d
                    .cdf
                    .iter()
                    .filter(|&&c| c <= u)
                    .count()
                    .saturating_sub(1)
                    .min(n - 1);
                assert_eq!(d.sample(u).2, want, "n = {n}, u = {u}");
            }
        }
    }
}
