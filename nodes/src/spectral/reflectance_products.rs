//! `reflectance_products` — the products of two and three reflectances of a set (issue 28):
//! what interreflection forms in a render, light bouncing off one surface and then another
//! (r₁·r₂, r₁·r₂·r₃), and what the N-band approximation finds hardest.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `pairs` | `All` | products of two distinct samples: `All` (every combination) or `Sampled(k)` |
//! | `triples` | `All` | products of three distinct samples: `All` or `Sampled(k)` |
//! | `singles` | false | put the input samples first in the output |
//!
//! `Sampled(k)` draws k products by the fixed splitmix64 sequence `optimise_bands` uses, so
//! `pairs: Sampled(300), triples: Sampled(300), singles: true` on a set is exactly that node's
//! training (or held-out) samples for it. `All` is refused above 100 000 products of one order
//! (99 samples have 156 849 triples; use `Sampled`).
//!
//! Input `spectra`: Samples (any layout: the product is taken per channel). Output `products`:
//! Samples in the same layout, named `a*b` and `a*b*c` after their terms.

use serde::{Deserialize, Serialize};
use specgraph_core::{EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Value};
use specgraph_spectra::estimation::products::{reflectance_products, ProductCount};

pub const DOC: &str = "Products of two and three reflectances of a set (r₁·r₂, r₁·r₂·r₃: what \
interreflection forms), every combination (`All`) or `Sampled(k)` by optimise_bands' own \
sequence, named `a*b`; optionally the singles first.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReflectanceProducts {
    pub pairs: ProductCount,
    pub triples: ProductCount,
    pub singles: bool,
}

impl Default for ReflectanceProducts {
    fn default() -> Self {
        ReflectanceProducts {
            pairs: ProductCount::All,
            triples: ProductCount::All,
            singles: false,
        }
    }
}

impl Node for ReflectanceProducts {
    const TYPE: &'static str = "reflectance_products";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::input(
            "spectra",
            PortType::Samples,
            "reflectances (Samples)",
        )]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output(
            "products",
            PortType::Samples,
            "products of two and three, named a*b, a*b*c",
        )]
    }
    fn evaluate(&self, _ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let set = inputs.samples("spectra")?;
        let out = reflectance_products(set, self.pairs, self.triples, self.singles)
            .map_err(|e| NodeError::invalid(e.to_string()))?;
        Ok(Outputs::one("products", Value::Samples(out)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_read_from_ron_as_documented() {
        let p: ReflectanceProducts =
            ron::from_str("(pairs: Sampled(300), triples: All, singles: true)").unwrap();
        assert_eq!(p.pairs, ProductCount::Sampled(300));
        assert_eq!(p.triples, ProductCount::All);
        assert!(p.singles);
        assert_eq!(
            ron::from_str::<ReflectanceProducts>("()").unwrap(),
            Default::default()
        );
        assert!(ron::from_str::<ReflectanceProducts>("(pairs: Some)").is_err());
    }
}
