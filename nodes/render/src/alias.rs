//! The alias method (Walker 1977; Vose 1991's stable construction) for a piecewise-constant
//! 1D density: O(1) per sample — one bucket read, one comparison — where inverting the CDF
//! searches for the cell. The optional environment sampler of `distribution.rs`
//! ([`super::distribution::EnvironmentSampling::AliasTable`]).
//!
//! One uniform u picks bucket i = ⌊u·n⌋; its fraction f = u·n − i chooses between the bucket's
//! own cell (f < threshold) and its alias, and, rescaled to [0, 1), the point inside the chosen
//! cell. Cell k is chosen with probability (its own bucket's threshold + the spare of every
//! bucket aliased to it) / n = func[k] / Σ func: exactly the density `Distribution1D` reports,
//! whose pdf this table is given and returns bit for bit. u·n and f are computed in f64, where they
//! are exact for any f32 u and n < 2²⁹, so the thresholds are resolved as finely as u allows.
//! A different u → cell map than the inversion's: the same sample stream draws other cells.

#[derive(Clone, Copy, Debug)]
struct Bucket {
    /// P(own cell | this bucket), in [0, 1].
    threshold: f32,
    /// The cell taken otherwise.
    alias: u32,
}

pub struct AliasTable {
    buckets: Vec<Bucket>,
    /// The density of each cell with respect to x ∈ [0, 1), as `Distribution1D::pdf_cell`.
    pdf: Vec<f32>,
}

impl AliasTable {
    /// The table drawing cell k with probability `weights[k]` / Σ weights (zero cells never;
    /// all zero: uniformly), whose samples carry `pdf[k]`, the caller's density of that cell
    /// (the same length, at least 1).
    pub fn new(weights: &[f64], pdf: Vec<f32>) -> Self {
        let n = weights.len().max(1);
        let weights: Vec<f64> = (0..n)
            .map(|i| weights.get(i).copied().unwrap_or(0.0))
            .collect();
        let pdf: Vec<f32> = (0..n).map(|i| pdf.get(i).copied().unwrap_or(1.0)).collect();
        let total: f64 = weights.iter().sum();
        // Each cell's mass in units of one bucket (1/n of the total).
        let mut scaled: Vec<f64> = if total > 0.0 {
            weights.iter().map(|&w| w * n as f64 / total).collect()
        } else {
            vec![1.0; n]
        };
        let mut buckets = vec![
            Bucket {
                threshold: 1.0,
                alias: 0
            };
            n
        ];
        for (i, b) in buckets.iter_mut().enumerate() {
            b.alias = i as u32;
        }
        let (mut small, mut large): (Vec<usize>, Vec<usize>) =
            (0..n).partition(|&i| scaled[i] < 1.0);
        while let (Some(&s), Some(&l)) = (small.last(), large.last()) {
            small.pop();
            buckets[s] = Bucket {
                threshold: scaled[s] as f32,
                alias: l as u32,
            };
            scaled[l] -= 1.0 - scaled[s];
            if scaled[l] < 1.0 {
                large.pop();
                small.push(l);
            }
        }
        // What is left is 1 up to rounding: a full bucket of its own cell. A zero cell can
        // only be left if rounding lost a whole bucket, which f64 does not; keep it undrawn
        // all the same by sending its bucket to the heaviest cell.
        let heaviest = (0..n)
            .max_by(|&a, &b| weights[a].total_cmp(&weights[b]))
            .unwrap_or(0);
        for i in small.into_iter().chain(large) {
            buckets[i] = if total > 0.0 && weights[i] == 0.0 {
                Bucket {
                    threshold: 0.0,
                    alias: heaviest as u32,
                }
            } else {
                Bucket {
                    threshold: 1.0,
                    alias: i as u32,
                }
            };
        }
        AliasTable { buckets, pdf }
    }

    pub fn len(&self) -> usize {
        self.buckets.len()
    }

    pub fn is_empty(&self) -> bool {
        self.buckets.is_empty()
    }

    /// (x ∈ [0, 1), pdf(x), cell index) for u ∈ [0, 1).
    #[inline]
    pub fn sample(&self, u: f32) -> (f32, f32, usize) {
        let n = self.buckets.len();
        let s = u as f64 * n as f64;
        let i = (s as usize).min(n - 1);
        let f = (s - i as f64).clamp(0.0, 1.0 - f64::EPSILON);
        let b = self.buckets[i];
        let t = b.threshold as f64;
        let (cell, within) = if f < t {
            (i, f / t)
        } else {
            (b.alias as usize, (f - t) / (1.0 - t))
        };
        let mut x = ((cell as f64 + within.clamp(0.0, 1.0)) / n as f64) as f32;
        x = x.min(1.0 - f32::EPSILON);
        // Callers find the cell of x as ⌊x·n⌋ in f32 (the texel, `Distribution2D::pdf`); the
        // rounding to f32 may put x on a neighbour's edge, so step it back inside by ulps.
        let cell_of = |x: f32| ((x * n as f32) as usize).min(n - 1);
        while cell_of(x) > cell && x > 0.0 {
            x = f32::from_bits(x.to_bits() - 1);
        }
        while cell_of(x) < cell && x < 1.0 {
            x = f32::from_bits(x.to_bits() + 1);
        }
        (x, self.pdf[cell], cell)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distribution::Distribution1D;

    fn table_of(d: &Distribution1D) -> AliasTable {
        let n = d.len().max(1);
        AliasTable::new(
            &(0..n).map(|i| d.weight(i)).collect::<Vec<_>>(),
            (0..n).map(|i| d.pdf_cell(i)).collect(),
        )
    }

    /// The exact probability the table gives cell k: Σ over buckets of the mass it sends to k.
    fn exact_probabilities(t: &AliasTable) -> Vec<f64> {
        let n = t.len();
        let mut p = vec![0.0f64; n];
        for (i, b) in t.buckets.iter().enumerate() {
            p[i] += b.threshold as f64 / n as f64;
            p[b.alias as usize] += (1.0 - b.threshold as f64) / n as f64;
        }
        p
    }

    fn rows() -> Vec<Vec<f32>> {
        let mut sun = vec![0.01f32; 300];
        sun[137] = 4000.0;
        let mut gaps = vec![0.0f32; 97];
        gaps[3] = 1.0;
        gaps[90] = 2.0;
        let ramp: Vec<f32> = (0..512)
            .map(|i| (i as f32 * 0.37).sin().abs() + 1e-4)
            .collect();
        vec![
            sun,
            gaps,
            ramp,
            vec![1.0, 3.0, 0.0, 4.0],
            vec![0.0; 5],
            vec![2.0],
        ]
    }

    #[test]
    fn each_cell_is_drawn_with_the_probability_its_pdf_states() {
        // Independent expectation: func[k] / Σ func (uniform when the row is zero), against
        // the table's exact per-cell probability (its buckets' masses) and its pdf.
        for func in rows() {
            let n = func.len();
            let d = Distribution1D::new(func.clone());
            let t = table_of(&d);
            let total: f64 = func.iter().map(|&f| f as f64).sum();
            let p = exact_probabilities(&t);
            for k in 0..n {
                let want = if total > 0.0 {
                    func[k] as f64 / total
                } else {
                    1.0 / n as f64
                };
                assert!(
                    (p[k] - want).abs() <= 1e-6 * want.max(1.0 / n as f64),
                    "n = {n}, cell {k}: {} vs {want}",
                    p[k]
                );
                assert_eq!(t.pdf[k], d.pdf_cell(k), "pdf of cell {k}");
                assert!(((t.pdf[k] as f64 / n as f64) - want).abs() < 1e-6 * want.max(1e-3));
                if func[k] == 0.0 && total > 0.0 {
                    assert_eq!(p[k], 0.0, "a zero cell is drawn");
                }
            }
        }
    }

    #[test]
    fn a_uniform_grid_of_u_fills_the_cells_in_proportion_and_uniformly_inside() {
        // Chi-square over cells of a deterministic grid of u (stratified, so the statistic is
        // far below its 99.9 % quantile), and each cell's points spread evenly over its halves.
        for func in rows() {
            let n = func.len();
            let d = Distribution1D::new(func.clone());
            let t = table_of(&d);
            let m = 1 << 20;
            let mut counts = vec![0f64; n];
            let mut left_half = vec![0f64; n];
            for k in 0..m {
                let u = (k as f32 + 0.5) / m as f32;
                let (x, pdf, cell) = t.sample(u);
                assert!((0.0..1.0).contains(&x));
                assert_eq!(cell, ((x * n as f32) as usize).min(n - 1), "x in its cell");
                assert_eq!(pdf, d.pdf_cell(cell));
                assert!(pdf > 0.0, "drew a zero cell");
                counts[cell] += 1.0;
                if x * (n as f32) - (cell as f32) < 0.5 {
                    left_half[cell] += 1.0;
                }
            }
            let mut chi2 = 0.0;
            let mut dof = 0;
            for k in 0..n {
                let e = d.pdf_cell(k) as f64 / n as f64 * m as f64;
                if e > 0.0 {
                    chi2 += (counts[k] - e).powi(2) / e;
                    dof += 1;
                }
                if counts[k] > 1000.0 {
                    let share = left_half[k] / counts[k];
                    assert!(
                        (share - 0.5).abs() < 0.02,
                        "cell {k}: {share} in its left half"
                    );
                }
            }
            // The 99.9 % quantile of χ²(dof) is below dof + 5√(2 dof) + 10.
            let bound = dof as f64 + 5.0 * (2.0 * dof as f64).sqrt() + 10.0;
            assert!(chi2 < bound, "n = {n}: χ² = {chi2} over {dof} cells");
        }
    }
}
