//! The training samples of the band optimiser (`optimise_bands`): base reflectances and the
//! products of two and three of them, chosen by a fixed pseudo-random sequence (splitmix64).

use serde::{Deserialize, Serialize};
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

/// The first state of the products' sequence.
const SEED: u64 = 0x5eed_0016;

/// `how_many` products of `order` distinct indices below `count`, drawn from `state` (none if
/// `count < order`).
fn sampled_terms(state: &mut u64, count: usize, order: usize, how_many: usize) -> Vec<Vec<usize>> {
    if count < order {
        return Vec::new();
    }
    (0..how_many)
        .map(|_| {
            let mut t: Vec<usize> = Vec::with_capacity(order);
            while t.len() < order {
                let i = (splitmix(state) % count as u64) as usize;
                if !t.contains(&i) {
                    t.push(i);
                }
            }
            t
        })
        .collect()
}

/// Every product of `order` (2 or 3) distinct indices below `count`, i < j (< k), in
/// lexicographic order.
fn all_terms(count: usize, order: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    for i in 0..count {
        for j in i + 1..count {
            if order == 2 {
                out.push(vec![i, j]);
            } else {
                out.extend((j + 1..count).map(|k| vec![i, j, k]));
            }
        }
    }
    out
}

/// How many products of one order `reflectance_products` forms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ProductCount {
    /// Every combination of distinct samples.
    All,
    /// This many, drawn by the optimiser's own sequence (so with both orders sampled they are
    /// exactly the products `optimise_bands` trains on).
    Sampled(usize),
}

/// Largest number of products of one order the node forms.
pub const MAX_NODE_PRODUCTS: usize = 100_000;

/// Why a set of products cannot be formed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ProductsError {
    #[error(
        "{what}: All of {count} samples would be {n} products, more than {MAX_NODE_PRODUCTS}; \
         use Sampled(k)"
    )]
    TooManyCombinations {
        what: &'static str,
        count: usize,
        n: u128,
    },
    #[error("{what}: Sampled({k}) is more than {MAX_NODE_PRODUCTS}")]
    TooManySampled { what: &'static str, k: usize },
    #[error("{what} need at least {order} samples, the set has {count}")]
    TooFew {
        what: &'static str,
        order: usize,
        count: usize,
    },
}

/// Products of two and three samples of `set` (and the samples themselves first if `singles`),
/// each the element-wise product of its terms, named `a*b` / `a*b*c`: the spectra that
/// interreflection between surfaces of these reflectances forms (one bounce off each).
pub fn reflectance_products(
    set: &SampleSet,
    pairs: ProductCount,
    triples: ProductCount,
    singles: bool,
) -> Result<SampleSet, ProductsError> {
    let count = set.len();
    let l = set.layout.channels();
    let mut terms: Vec<Vec<usize>> = if singles {
        (0..count).map(|i| vec![i]).collect()
    } else {
        Vec::new()
    };
    let mut state = SEED;
    for (what, order, how) in [("pairs", 2usize, pairs), ("triples", 3, triples)] {
        match how {
            ProductCount::All => {
                let c = count as u128;
                let n = match order {
                    2 => c * c.saturating_sub(1) / 2,
                    _ => c * c.saturating_sub(1) * c.saturating_sub(2) / 6,
                };
                if n > MAX_NODE_PRODUCTS as u128 {
                    return Err(ProductsError::TooManyCombinations { what, count, n });
                }
                terms.extend(all_terms(count, order));
            }
            ProductCount::Sampled(k) => {
                if k > MAX_NODE_PRODUCTS {
                    return Err(ProductsError::TooManySampled { what, k });
                }
                if k > 0 && count < order {
                    return Err(ProductsError::TooFew { what, order, count });
                }
                terms.extend(sampled_terms(&mut state, count, order, k));
            }
        }
    }
    let mut data = Vec::with_capacity(terms.len() * l);
    let mut names = Vec::with_capacity(terms.len());
    for t in &terms {
        for k in 0..l {
            data.push(t.iter().map(|&i| set.data[i * l + k]).product::<f64>());
        }
        let parts: Vec<&str> = t.iter().map(|&i| set.names[i].as_str()).collect();
        names.push(parts.join("*"));
    }
    let mut out = SampleSet::new(set.layout.clone(), names, data);
    out.attrs = set.attrs.clone();
    Ok(out)
}

impl Products {
    pub(crate) fn new(set: &SampleSet, pairs: usize, triples: usize) -> Products {
        let l = set.layout.channels();
        let count = set.len();
        let mut terms: Vec<Vec<usize>> = (0..count).map(|i| vec![i]).collect();
        let mut state = SEED;
        for (order, how_many) in [(2usize, pairs), (3, triples)] {
            terms.extend(sampled_terms(&mut state, count, order, how_many));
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

#[cfg(test)]
mod tests {
    use std::path::Path;

    use specgraph_types::SpectralGrid;

    use super::super::training::training_set;
    use super::*;

    #[test]
    fn all_products_are_every_combination_and_sampled_ones_are_the_optimisers() {
        let grid = SpectralGrid::DEFAULT;
        let set = training_set(&["cri_tcs"], grid, Path::new("")).unwrap();
        let l = grid.len();
        // Independent counts: C(14, 2) = 91 pairs, C(14, 3) = 364 triples.
        let all = reflectance_products(&set, ProductCount::All, ProductCount::All, false).unwrap();
        assert_eq!(all.len(), 91 + 364);
        assert_eq!(all.names[0], format!("{}*{}", set.names[0], set.names[1]));
        let last = format!("{}*{}*{}", set.names[11], set.names[12], set.names[13]);
        assert_eq!(all.names[all.len() - 1], last);
        for k in [0, 40, 80] {
            assert_eq!(all.row(0)[k], set.row(0)[k] * set.row(1)[k]);
            let want = set.row(11)[k] * set.row(12)[k] * set.row(13)[k];
            assert_eq!(all.row(all.len() - 1)[k], want);
        }
        // Sampled: the very spectra the optimiser trains on, singles first.
        let sampled = reflectance_products(
            &set,
            ProductCount::Sampled(25),
            ProductCount::Sampled(30),
            true,
        )
        .unwrap();
        let p = Products::new(&set, 25, 30);
        assert_eq!(sampled.data, p.truth);
        assert_eq!(sampled.len(), 14 + 55);
        assert_eq!(sampled.data.len(), sampled.len() * l);
        // Too many, too few: errors that say what to do.
        let ces = training_set(&["ces99"], grid, Path::new("")).unwrap();
        let e = reflectance_products(&ces, ProductCount::All, ProductCount::All, false)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("156849") && e.contains("Sampled(k)"), "{e}");
        let one = SampleSet::new(set.layout.clone(), vec!["x".into()], set.row(0).to_vec());
        let e = reflectance_products(&one, ProductCount::Sampled(3), ProductCount::All, false)
            .unwrap_err();
        assert_eq!(
            e,
            ProductsError::TooFew {
                what: "pairs",
                order: 2,
                count: 1
            }
        );
    }
}
