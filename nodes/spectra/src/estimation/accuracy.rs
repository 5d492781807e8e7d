//! ΔE00 of a band set split by case (issue 28): single reflections apart from products of two
//! and three reflectances (what interreflection in the render forms), per light, on the training
//! and held-out sets — the `accuracy` table of `optimise_bands`.

use rayon::prelude::*;
use specgraph_types::{Cell, Table};

use super::bands_model::{each_delta_e, Light};
use super::products::Products;

/// Mean and max ΔE00 of one case under one light (NaN when the case has no sample).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaseError {
    pub mean: f64,
    pub max: f64,
}

/// One light's errors, single reflections and products apart.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ByCase {
    pub singles: CaseError,
    pub products: CaseError,
}

/// Per light, the ΔE00 of reconstructing `products` with bands `s` (N × L) and `w` (L × N),
/// singles (one term) and products (two or three terms) apart.
pub(crate) fn errors_by_case(
    products: &Products,
    lights: &[Light],
    s: &[f64],
    w: &[f64],
    n: usize,
    l: usize,
) -> Vec<ByCase> {
    let b = products.bands(s, n, l);
    lights
        .par_iter()
        .map(|light| {
            // [singles, products]: (sum, max, count).
            let mut acc = [(0.0, 0.0f64, 0usize); 2];
            each_delta_e(light, &b, w, n, l, |i, de| {
                let a = &mut acc[usize::from(products.terms[i].len() > 1)];
                a.0 += de;
                a.1 = a.1.max(de);
                a.2 += 1;
            });
            let case = |(sum, max, count): (f64, f64, usize)| {
                if count == 0 {
                    CaseError {
                        mean: f64::NAN,
                        max: f64::NAN,
                    }
                } else {
                    CaseError {
                        mean: sum / count as f64,
                        max,
                    }
                }
            };
            ByCase {
                singles: case(acc[0]),
                products: case(acc[1]),
            }
        })
        .collect()
}

/// The errors of one band set on one sample set, per light.
#[derive(Clone, Debug, PartialEq)]
pub struct Accuracy {
    /// `training` or `held-out`.
    pub set: String,
    /// `optimised` or `shipped` (the shipped optimum: `optimise_bands` at its defaults).
    pub bands: String,
    /// (illuminant, errors), in the order of the `illuminants` param.
    pub per_light: Vec<(String, ByCase)>,
}

impl Accuracy {
    /// Mean over the lights of the per-light means (NaN when a case is empty).
    pub fn mean(&self) -> ByCase {
        let k = self.per_light.len().max(1) as f64;
        let sum = |f: &dyn Fn(&ByCase) -> CaseError| CaseError {
            mean: self.per_light.iter().map(|(_, e)| f(e).mean).sum::<f64>() / k,
            max: self
                .per_light
                .iter()
                .map(|(_, e)| f(e).max)
                .fold(f64::NEG_INFINITY, f64::max),
        };
        ByCase {
            singles: sum(&|e| e.singles),
            products: sum(&|e| e.products),
        }
    }
}

/// The `accuracy` table: `set, bands, illuminant, singles mean de00, singles max de00, products
/// mean de00, products max de00`, one row per light and one `all` row (the mean of the lights'
/// means, the max of their maxima) per set and band set.
pub fn accuracy_table(rows: &[Accuracy]) -> Table {
    let mut out = Vec::new();
    for a in rows {
        let all = a.mean();
        for (name, e) in a
            .per_light
            .iter()
            .map(|(n, e)| (n.as_str(), *e))
            .chain([("all", all)])
        {
            out.push(vec![
                Cell::Text(a.set.clone()),
                Cell::Text(a.bands.clone()),
                Cell::Text(name.into()),
                Cell::Num(e.singles.mean),
                Cell::Num(e.singles.max),
                Cell::Num(e.products.mean),
                Cell::Num(e.products.max),
            ]);
        }
    }
    Table {
        columns: [
            "set",
            "bands",
            "illuminant",
            "singles mean de00",
            "singles max de00",
            "products mean de00",
            "products max de00",
        ]
        .map(String::from)
        .to_vec(),
        rows: out,
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use specgraph_types::SpectralGrid;

    use super::super::bands_model::{errors, lights};
    use super::super::camera::gaussian_bands;
    use super::super::products::Products;
    use super::super::training::training_set;
    use super::*;

    #[test]
    fn singles_and_products_recombine_into_the_objectives_mean() {
        // Independent expectation: the objective's per-light mean over every sample (its own
        // sum) equals the two cases' means weighted by their counts; the max is the larger.
        let grid = SpectralGrid::DEFAULT;
        let l = grid.len();
        let set = training_set(&["cri_tcs"], grid, Path::new("")).unwrap();
        let p = Products::new(&set, 30, 20);
        let ls = lights(&["A".into(), "FL11".into()], &grid, &p).unwrap();
        let s = gaussian_bands("t", &grid, &[450.0, 530.0, 610.0], &[60.0, 60.0, 60.0])
            .unwrap()
            .data;
        let b = p.bands(&s, 3, l);
        let w = super::super::bands_model::reconstruction(&p, &b, 3, l, 1e-6).unwrap();
        let all = errors(&p, &ls, &s, &w, 3, l);
        let split = errors_by_case(&p, &ls, &s, &w, 3, l);
        for (a, c) in all.iter().zip(&split) {
            let mixed = (c.singles.mean * 14.0 + c.products.mean * 50.0) / 64.0;
            assert!((a.0 - mixed).abs() < 1e-12, "{a:?} vs {c:?}");
            assert_eq!(a.1, c.singles.max.max(c.products.max));
            // Products are harder than single reflections for three broad bands.
            assert!(c.products.mean > c.singles.mean, "{c:?}");
        }
        // No products: the products case is empty (NaN), not zero.
        let singles = Products::new(&set, 0, 0);
        let ls = lights(&["A".into()], &grid, &singles).unwrap();
        let b = singles.bands(&s, 3, l);
        let w = super::super::bands_model::reconstruction(&singles, &b, 3, l, 1e-6).unwrap();
        let e = errors_by_case(&singles, &ls, &s, &w, 3, l);
        assert!(e[0].products.mean.is_nan() && e[0].singles.mean > 0.0);
    }
}
