//! The training samples of the band optimiser (`optimise_bands`): base reflectances and the
//! products of two and three of them, chosen by a fixed pseudo-random sequence (splitmix64).

use specgraph_types::SampleSet;

/// Training (or held-out) spectra and products: R (T × L, true spectra) and, per sample, the
/// indices of the reflectances it multiplies.
pub(crate) struct Products {
    /// The base reflectances, row-major `count × L`.
    pub(crate) base: Vec<f64>,
    /// For each sample, 1 to 3 indices into `base`.
    pub(crate) terms: Vec<Vec<usize>>,
    /// The true product spectra, row-major `terms.len() × L`.
    pub(crate) truth: Vec<f64>,
}

/// splitmix64 (Steele, Lea & Flood 2014): a fixed, portable sequence for choosing products.
pub(crate) fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Products {
    pub(crate) fn new(set: &SampleSet, pairs: usize, triples: usize) -> Products {
        let l = set.layout.channels();
        let count = set.len();
        let mut terms: Vec<Vec<usize>> = (0..count).map(|i| vec![i]).collect();
        let mut state = 0x5eed_0016_u64;
        for (order, how_many) in [(2usize, pairs), (3, triples)] {
            if count < order {
                continue;
            }
            for _ in 0..how_many {
                let mut t: Vec<usize> = Vec::with_capacity(order);
                while t.len() < order {
                    let i = (splitmix(&mut state) % count as u64) as usize;
                    if !t.contains(&i) {
                        t.push(i);
                    }
                }
                terms.push(t);
            }
        }
        let mut truth = Vec::with_capacity(terms.len() * l);
        for t in &terms {
            for k in 0..l {
                truth.push(t.iter().map(|&i| set.data[i * l + k]).product::<f64>());
            }
        }
        Products {
            base: set.data.clone(),
            terms,
            truth,
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.terms.len()
    }

    /// Band values of every sample: B (T × N), the products of the bases' projections.
    pub(crate) fn bands(&self, s: &[f64], n: usize, l: usize) -> Vec<f64> {
        let count = self.base.len() / l;
        let mut proj = vec![0.0; count * n];
        for i in 0..count {
            let r = &self.base[i * l..(i + 1) * l];
            for b in 0..n {
                proj[i * n + b] = s[b * l..(b + 1) * l]
                    .iter()
                    .zip(r)
                    .map(|(a, x)| a * x)
                    .sum();
            }
        }
        let mut out = Vec::with_capacity(self.len() * n);
        for t in &self.terms {
            for b in 0..n {
                out.push(t.iter().map(|&i| proj[i * n + b]).product::<f64>());
            }
        }
        out
    }
}
