//! Piecewise-constant 1D and 2D distributions (pbrt-v4 §A.1 `PiecewiseConstant1D/2D`), used to
//! importance-sample the environment by its band sum × sin θ. Drawn by inverting the CDF (the
//! default) or, as [`EnvironmentSampling::AliasTable`] chooses, by alias tables (`alias.rs`) of
//! the same density.

use super::alias::AliasTable;

/// How [`Distribution2D::sample`] turns its two uniforms into a point: the same density and
/// pdf either way, a different map from uniforms to cells (so other image bits).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EnvironmentSampling {
    /// Invert the CDF (guide table + a short search; the images of every release so far).
    #[default]
    Inversion,
    /// Walker's alias method, O(1) per sample (issue 25), row by u[1], column by u[0] as the
    /// inversion does.
    AliasTable,
}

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
    /// `pdf_cell` of every cell, computed once (the same f64 quotient, so the same bits).
    pdf: Vec<f32>,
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
        let pdf = (0..func.len())
            .map(|i| {
                if integral > 0.0 {
                    (func[i].max(0.0) as f64 / integral) as f32
                } else {
                    1.0
                }
            })
            .collect();
        Distribution1D {
            func,
            cdf,
            integral,
            guide,
            pdf,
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
        self.pdf.get(i).copied().unwrap_or(1.0)
    }

    /// Cell `i`'s unnormalised weight, as the CDF summed it.
    pub fn weight(&self, i: usize) -> f64 {
        self.func.get(i).map_or(0.0, |&f| f.max(0.0) as f64)
    }
}

/// `d`'s density as an alias table, with `d`'s own pdf per cell.
fn alias_table(d: &Distribution1D) -> AliasTable {
    let n = d.len().max(1);
    let weights: Vec<f64> = (0..n).map(|i| d.weight(i)).collect();
    AliasTable::new(&weights, (0..n).map(|i| d.pdf_cell(i)).collect())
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
    /// With [`EnvironmentSampling::AliasTable`]: the marginal's and each row's alias table.
    alias: Option<(AliasTable, Vec<AliasTable>)>,
}

impl Distribution2D {
    /// `func` is row-major `height × width`; sampled by inversion.
    pub fn new(func: &[f32], width: usize, height: usize) -> Self {
        let rows: Vec<Distribution1D> = (0..height)
            .map(|y| Distribution1D::new(func[y * width..(y + 1) * width].to_vec()))
            .collect();
        let marginal = Distribution1D::new(rows.iter().map(|r| r.integral as f32).collect());
        Distribution2D {
            rows,
            marginal,
            alias: None,
        }
    }

    /// [`Distribution2D::new`] sampled by `method`.
    pub fn with_sampling(
        func: &[f32],
        width: usize,
        height: usize,
        method: EnvironmentSampling,
    ) -> Self {
        let mut d = Self::new(func, width, height);
        d.set_sampling(method);
        d
    }

    /// Switch how samples are drawn (the density and pdf stay as they are).
    pub fn set_sampling(&mut self, method: EnvironmentSampling) {
        self.alias = match method {
            EnvironmentSampling::Inversion => None,
            EnvironmentSampling::AliasTable => Some((
                alias_table(&self.marginal),
                self.rows.iter().map(alias_table).collect(),
            )),
        };
    }

    pub fn sampling(&self) -> EnvironmentSampling {
        if self.alias.is_some() {
            EnvironmentSampling::AliasTable
        } else {
            EnvironmentSampling::Inversion
        }
    }

    /// ∫∫ func: zero means there is nothing to sample.
    pub fn integral(&self) -> f64 {
        self.marginal.integral
    }

    /// Returns ((u, v), pdf(u, v)) with respect to area on [0, 1)².
    pub fn sample(&self, u: [f32; 2]) -> ([f32; 2], f32) {
        if let Some((marginal, rows)) = &self.alias {
            let (v, pdf_v, row) = marginal.sample(u[1]);
            let (x, pdf_u, _) = rows[row].sample(u[0]);
            return ([x, v], pdf_v * pdf_u);
        }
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
    fn both_samplers_draw_the_density_pdf_reports() {
        // The pdf a sample carries is the pdf() of the point it returns, bit for bit (so MIS
        // weighs a light sample and a BSDF sample of the same direction alike), and the cells
        // of a fine grid of (u0, u1) are filled in proportion to that pdf.
        let (w, h) = (7, 5);
        let mut f: Vec<f32> = (0..w * h).map(|i| ((i * 37) % 11) as f32 * 0.3).collect();
        f[17] = 40.0;
        f[3] = 0.0;
        for method in [
            EnvironmentSampling::Inversion,
            EnvironmentSampling::AliasTable,
        ] {
            let d = Distribution2D::with_sampling(&f, w, h, method);
            assert_eq!(d.sampling(), method);
            let m = 512;
            let mut counts = vec![0usize; w * h];
            for a in 0..m {
                for b in 0..m {
                    let u = [(a as f32 + 0.5) / m as f32, (b as f32 + 0.5) / m as f32];
                    let (uv, pdf) = d.sample(u);
                    assert_eq!(pdf.to_bits(), d.pdf(uv).to_bits(), "{method:?} at {u:?}");
                    let cell = ((uv[1] * h as f32) as usize) * w + (uv[0] * w as f32) as usize;
                    counts[cell] += 1;
                }
            }
            // Expected m² · f / Σf; a grid of m points per axis misses each piece of a cell's
            // u-range by at most one point, and an alias row splits a cell into ≤ w + 1
            // pieces: the count is exact up to (w + 1)·m·(p_row + p_col | row) + 2.
            let total: f64 = f.iter().map(|&x| x as f64).sum();
            for (c, &n) in counts.iter().enumerate() {
                let row_sum: f64 = f[c / w * w..(c / w + 1) * w]
                    .iter()
                    .map(|&x| x as f64)
                    .sum();
                let (p_row, p_col) = (row_sum / total, f[c] as f64 / row_sum);
                let want = f[c] as f64 / total * (m * m) as f64;
                let tol = (w + 1) as f64 * m as f64 * (p_row + p_col) + 2.0;
                assert!(
                    (n as f64 - want).abs() <= tol,
                    "{method:?}: cell {c}: {n} draws, {want:.1} expected (± {tol:.0})"
                );
                if f[c] == 0.0 {
                    assert_eq!(n, 0, "{method:?}: a zero cell was drawn");
                }
            }
        }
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
