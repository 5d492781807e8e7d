//! Step B on an image in memory: the very nodes of the graph's Step B, wired by hand.

use std::path::Path;

use specgraph_core::{
    ChannelLayout, EvalContext, Image, Inputs, LinearMap, Node, NodeError, Value,
};

use super::{RelightError, RelightOptions};
use crate::colour::illuminant_multiply::IlluminantMultiply;
use crate::colour::to_xyz::ToXyz;
use crate::display::to_display::{Display, Encoding};
use crate::estimation::wiener_estimate::WienerEstimate;
use crate::io::write_image::RECONSTRUCTION_ATTR;
use crate::spectral::illuminant::Illuminant;
use specgraph_formats::exr::SpectralKind;

/// The reconstruction the image needs: `Some(W_v)` for N bands, `None` for spectral input.
pub(crate) fn reconstruction(image: &Image) -> Result<Option<LinearMap>, String> {
    match image.logical_layout() {
        ChannelLayout::Spectral(_) => Ok(None),
        ChannelLayout::Bands(_) => {
            let json = image.attrs.get(RECONSTRUCTION_ATTR).ok_or_else(|| {
                "an N-band image without `specgraph.reconstruction` (the Wiener matrix of its \
                 virtual camera): write it with `write_image`'s `reconstruction` input"
                    .to_string()
            })?;
            let map: LinearMap = serde_json::from_str(json)
                .map_err(|e| format!("`specgraph.reconstruction` is not a LinearMap: {e}"))?;
            if !matches!(map.output, ChannelLayout::Spectral(_))
                || map.data.len() != map.rows() * map.cols()
            {
                return Err(
                    "`specgraph.reconstruction` does not map the bands to spectra".to_string(),
                );
            }
            Ok(Some(map))
        }
        other => Err(format!(
            "no specgraph relighting metadata: the file holds {} — expected N virtual bands \
             (`specgraph.layout` + `specgraph.reconstruction`) or spectral channels",
            other.describe()
        )),
    }
}

fn take(out: specgraph_core::Outputs, port: &str) -> Result<Value, RelightError> {
    let mut out = out;
    out.take(port)
        .ok_or_else(|| RelightError::Step(format!("no `{port}` output")))
}

/// Step B on an image in memory: the deferred display image (one pending 3×N map + the display
/// encoding) and the warnings the nodes raised. `base_dir` resolves `csv:`/`primaries:`/`lut:`
/// paths in the options.
pub fn relight_image(
    image: &Image,
    opts: &RelightOptions,
    base_dir: &Path,
) -> Result<(Image, Vec<String>), RelightError> {
    let (_, out, warnings) = step_b(image, opts, base_dir, false)?;
    Ok((out, warnings))
}

/// [`relight_image`]'s chain; with `keep_xyz` also the (deferred) XYZ image `to_xyz` gave.
pub(crate) fn step_b(
    image: &Image,
    opts: &RelightOptions,
    base_dir: &Path,
    keep_xyz: bool,
) -> Result<(Option<Image>, Image, Vec<String>), RelightError> {
    let recon = reconstruction(image).map_err(RelightError::Step)?;
    let grid = match (&recon, image.logical_layout()) {
        (Some(m), _) => match &m.output {
            ChannelLayout::Spectral(g) => *g,
            _ => return Err(RelightError::Step("reconstruction is not spectral".into())),
        },
        (None, ChannelLayout::Spectral(g)) => *g,
        _ => return Err(RelightError::Step("not a relightable image".into())),
    };
    let ctx = EvalContext::standalone(grid, base_dir);
    let step = |e: NodeError| RelightError::Step(e.to_string());

    let illum_node = Illuminant {
        spec: opts.illuminant.clone(),
        ..Default::default()
    };
    illum_node.check().map_err(RelightError::Illuminant)?;
    let illum = take(
        illum_node
            .evaluate(&ctx, &Inputs::new())
            .map_err(|e| RelightError::Illuminant(e.to_string()))?,
        "out",
    )?;
    let display = Display {
        profile: opts.display.clone(),
        transfer: opts.transfer.clone(),
        adaptation: opts.adaptation,
        gamut: opts.gamut,
        y_white: opts.y_white,
        encoding: Encoding::U8,
        observer: opts.observer,
    };
    display.check().map_err(RelightError::Display)?;

    let mut value = Value::Image(image.clone());
    if let Some(w) = recon {
        value = take(
            WienerEstimate {}
                .evaluate(
                    &ctx,
                    &Inputs::new()
                        .with("image", value)
                        .with("matrix", Value::LinearMap(w)),
                )
                .map_err(step)?,
            "out",
        )?;
    }
    if SpectralKind::of(&image.attrs) != SpectralKind::Emissive {
        value = take(
            IlluminantMultiply {}
                .evaluate(
                    &ctx,
                    &Inputs::new()
                        .with("image", value)
                        .with("illuminant", illum.clone()),
                )
                .map_err(step)?,
            "out",
        )?;
    }
    let xyz = take(
        ToXyz {
            observer: opts.observer,
            integration: opts.integration,
        }
        .evaluate(
            &ctx,
            &Inputs::new()
                .with("spectra", value)
                .with("illuminant", illum),
        )
        .map_err(step)?,
        "out",
    )?;
    let kept = match (&xyz, keep_xyz) {
        (Value::Image(i), true) => Some(i.clone()),
        _ => None,
    };
    let out = take(
        display
            .evaluate(&ctx, &Inputs::new().with("colours", xyz))
            .map_err(|e| RelightError::Display(e.to_string()))?,
        "out",
    )?;
    let Value::Image(out) = out else {
        return Err(RelightError::Step("display gave no image".into()));
    };
    Ok((kept, out, ctx.take_warnings()))
}
