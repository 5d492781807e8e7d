//! `hdr_merge`'s `response` param: how code values relate to exposure, as the model the maths
//! takes (reading `Csv(path)` with `response_csv.rs`), and the `response` output table.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use specgraph_capture::curves::Model;
use specgraph_capture::robertson::Refine;
use specgraph_capture::weights::LEVELS;
use specgraph_core::{Cell, NodeError, Table};

use super::response_csv::read_response_csv;

/// How code values relate to exposure.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Response {
    /// Solve for g = ln f⁻¹ (D&M eq. 3) with smoothness weight `lambda` on `samples` pixels.
    Recover { lambda: f64, samples: usize },
    /// A table `code,<channel>…` of relative exposure per code (linear, not log).
    Csv(PathBuf),
    /// exposure = (Z / Zmax)^γ.
    Gamma(f64),
    /// exposure = Z / Zmax.
    Linear,
}

impl Default for Response {
    fn default() -> Self {
        Response::Recover {
            lambda: 50.0,
            samples: 300,
        }
    }
}

impl Response {
    /// The maths' model of this response for a stack of `channels` channels with codes
    /// 0..=max (`refine` and `monotone` apply to `Recover`); `Csv` paths resolve against
    /// `base`.
    pub fn model(
        &self,
        refine: Refine,
        monotone: bool,
        channels: usize,
        max: usize,
        base: &std::path::Path,
    ) -> Result<Model, NodeError> {
        Ok(match self {
            Response::Recover { lambda, samples } => Model::Recover {
                lambda: *lambda,
                samples: *samples,
                refine,
                monotone,
            },
            Response::Csv(p) => Model::Given(read_response_csv(
                &specgraph_core::files::resolve(base, p),
                channels,
                max,
            )?),
            Response::Gamma(g) => Model::Power(*g),
            Response::Linear => Model::Power(1.0),
        })
    }
}

/// The `response` output: `code,R,G,B` (grey: `code,Y`) of e^g per level's first code.
pub fn response_table(g: &[Vec<f64>], ch: usize, max: usize) -> Table {
    let names: Vec<String> = if ch == 3 {
        vec!["R".into(), "G".into(), "B".into()]
    } else {
        vec!["Y".into()]
    };
    let step = (max + 1) / LEVELS;
    Table {
        columns: std::iter::once("code".to_string()).chain(names).collect(),
        rows: (0..LEVELS)
            .map(|lv| {
                let z = lv * step;
                std::iter::once(Cell::Num(z as f64))
                    .chain((0..ch).map(|c| Cell::Num(g[c][z].exp())))
                    .collect()
            })
            .collect(),
    }
}
