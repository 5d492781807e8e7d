//! The maths of `relight_delta_e`: how a render's stored channels become XYZ under one
//! illuminant, and CIEDE2000 per object pixel between a test and a reference render.
//!
//! XYZ = T_E · W · b per pixel, in f64, with T_E the CIE 015 tristimulus weights of E (Y = 100
//! for the perfect diffuser) and W the image's matrix: Step B's reconstruct → × E(λ) → CMF
//! chain is linear, so it is composed into one 3×N matrix before it is applied, with no 8-bit
//! quantisation and no display clipping. CIELAB is relative to the white of E (CIE 015:2018
//! §8.2.1); ΔE00 by Sharma, Wu & Dalal (2005).

use specgraph_types::{ChannelLayout, Image, LinearMap};

use crate::colour::difference::delta_e_ciede2000;
use crate::colour::lab::xyz_to_lab;
use crate::colour::xyz::TristimulusWeights;
use crate::estimation::camera::is_identity;
use crate::estimation::wiener::is_homogeneous;

/// Why an image and its matrix do not give XYZ under the illuminant (`port` names the input).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RelightMatrixError {
    #[error(
        "input `{port}` is {layout} — not spectra on {grid} nor the `identity` virtual \
         camera's bands: connect `{port}_matrix` (its Wiener reconstruction)"
    )]
    NotSpectral {
        port: String,
        layout: String,
        grid: String,
    },
    #[error(
        "`{port}_matrix` is an affine (mean-centred) Wiener estimate; a render's values scale \
         with the light, so only a linear estimate (prior `Training(centred: false)` or \
         `Markov`) reconstructs them"
    )]
    Affine { port: String },
    #[error("`{port}_matrix` reads {reads} channels, `{port}` has {has} ({layout})")]
    Channels {
        port: String,
        reads: usize,
        has: usize,
        layout: String,
    },
    #[error(
        "`{port}_matrix` gives XYZ relative to the white {white:?}, but the illuminant's white \
         is {illuminant:?}: it was built for another illuminant"
    )]
    OtherWhite {
        port: String,
        white: [f64; 3],
        illuminant: [f64; 3],
    },
    #[error("`{port}_matrix` must give spectra on {grid} or XYZ, it gives {gives}")]
    NotColour {
        port: String,
        gives: String,
        grid: String,
    },
}

/// How the stored channels of `image` become XYZ under `tw`: a 3×C matrix on the *stored*
/// pixels (any pending map of the image is composed in, in f64, rather than materialised in f32).
pub fn xyz_matrix(
    image: &Image,
    matrix: Option<&LinearMap>,
    tw: &TristimulusWeights,
    port: &str,
) -> Result<LinearMap, RelightMatrixError> {
    let grid = tw.grid;
    let layout = image.logical_layout();
    let weights = LinearMap {
        input: ChannelLayout::Spectral(grid),
        output: ChannelLayout::Xyz {
            observer: String::new(),
            white: tw.white,
        },
        data: tw.w.clone(),
    };
    let to_xyz = match matrix {
        None => match layout {
            ChannelLayout::Spectral(g) if *g == grid => weights,
            ChannelLayout::Bands(b)
                if b.grid == grid
                    && is_identity(&specgraph_types::Sensitivity {
                        output: layout.clone(),
                        grid,
                        data: b.sensitivity.clone(),
                    }) =>
            {
                LinearMap {
                    input: layout.clone(),
                    ..weights
                }
            }
            other => {
                return Err(RelightMatrixError::NotSpectral {
                    port: port.into(),
                    layout: other.describe(),
                    grid: grid.to_string(),
                })
            }
        },
        Some(m) => {
            if is_homogeneous(m) {
                return Err(RelightMatrixError::Affine { port: port.into() });
            }
            if m.cols() != layout.channels() {
                return Err(RelightMatrixError::Channels {
                    port: port.into(),
                    reads: m.cols(),
                    has: layout.channels(),
                    layout: layout.describe(),
                });
            }
            match &m.output {
                ChannelLayout::Spectral(g) if *g == grid => weights.compose(m),
                ChannelLayout::Xyz { white, .. } => {
                    let same = white
                        .iter()
                        .zip(tw.white)
                        .all(|(a, b)| (a - b).abs() <= 1e-6 * b.abs().max(1.0));
                    if !same {
                        return Err(RelightMatrixError::OtherWhite {
                            port: port.into(),
                            white: *white,
                            illuminant: tw.white,
                        });
                    }
                    m.clone()
                }
                other => {
                    return Err(RelightMatrixError::NotColour {
                        port: port.into(),
                        gives: other.describe(),
                        grid: grid.to_string(),
                    })
                }
            }
        }
    };
    Ok(match &image.pending {
        Some(p) => to_xyz.compose(p),
        None => to_xyz,
    })
}

#[inline]
fn apply3(m: &[f64], x: &[f32]) -> [f64; 3] {
    let c = x.len();
    [0, 1, 2].map(|r| {
        m[r * c..(r + 1) * c]
            .iter()
            .zip(x)
            .map(|(a, b)| a * f64::from(*b))
            .sum()
    })
}

/// Per-pixel ΔE00 of `test` against `reference` (None outside the object), and the reference's
/// CIELAB lightness everywhere (for the heat map's context).
pub fn delta_e_image(
    reference: &Image,
    ref_xyz: &LinearMap,
    test: &Image,
    test_xyz: &LinearMap,
    mask: &[f32],
    threshold: f64,
    white: [f64; 3],
) -> (Vec<Option<f64>>, Vec<f64>) {
    use rayon::prelude::*;
    let (cr, ct) = (reference.stored_channels(), test.stored_channels());
    // One independent value per pixel, collected in pixel order: no float reduction crosses a
    // parallel split, so the result is the same for any thread count.
    let per_pixel: Vec<(Option<f64>, f64)> = (0..reference.pixels())
        .into_par_iter()
        .map(|p| {
            let lab_r = xyz_to_lab(
                apply3(&ref_xyz.data, &reference.data[p * cr..(p + 1) * cr]),
                white,
            );
            let de = (f64::from(mask[p]) >= threshold).then(|| {
                let lab_t = xyz_to_lab(
                    apply3(&test_xyz.data, &test.data[p * ct..(p + 1) * ct]),
                    white,
                );
                delta_e_ciede2000(lab_r, lab_t)
            });
            (de, lab_r[0])
        })
        .collect();
    per_pixel.into_iter().unzip()
}
