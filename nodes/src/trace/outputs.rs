//! A render's buffers as `nband_trace`'s output images: `image` (with `env`'s layout and
//! attributes, and the render's own `nband_trace.*` attributes), `mask`, `spp`, and the
//! denoiser's features `albedo` (in `env`'s bands) and `normal` (X, Y, Z).

use specgraph_core::{ChannelLayout, Image, Outputs, Value};
use specgraph_render::integrator::Rendered;

use super::assemble::mean_spp;
use super::firefly_report;

/// The params the outputs' attributes quote.
pub struct RenderParams {
    pub width: u32,
    pub spp: u32,
    pub max_depth: u32,
    pub crn: bool,
    pub clamp_indirect: Option<f64>,
    pub regularise: Option<f64>,
    /// Whether `albedo` and `normal` are filled (else 0×0).
    pub features: bool,
}

/// The layout of the `normal` output: world-space X, Y, Z.
pub fn normal_layout() -> ChannelLayout {
    ChannelLayout::Named(vec!["X".into(), "Y".into(), "Z".into()])
}

/// The output images of `rendered`, a render lit by `env`; with firefly control, also the
/// sentence for the run report.
pub fn render_outputs(
    rendered: Rendered,
    env: &Image,
    p: &RenderParams,
) -> (Outputs, Option<String>) {
    let w = p.width as usize;
    let h = rendered.mask.len() / w.max(1);
    let layout = env.logical_layout().clone();
    let mut image = Image::new(w, h, layout.clone(), rendered.image);
    image.attrs = env.attrs.clone();
    let (fw, fh) = if p.features { (w, h) } else { (0, 0) };
    let keep = |v: Vec<f32>| if p.features { v } else { Vec::new() };
    let mut albedo = Image::new(fw, fh, layout, keep(rendered.albedo));
    albedo.attrs = env.attrs.clone();
    let attrs = &mut image.attrs;
    attrs.insert("nband_trace.spp".into(), p.spp.to_string());
    attrs.insert("nband_trace.max_depth".into(), p.max_depth.to_string());
    let spp: Vec<f32> = rendered.spp.iter().map(|&s| s as f32).collect();
    attrs.insert("nband_trace.mean_spp".into(), mean_spp(&spp));
    attrs.insert("nband_trace.passes".into(), rendered.passes.to_string());
    if p.crn {
        attrs.insert("nband_trace.crn".into(), "true".into());
    }
    // Only with a control on, so a default render's attributes are what they always were.
    let note = (p.clamp_indirect.is_some() || p.regularise.is_some()).then(|| {
        firefly_report::record(attrs, &rendered.firefly, p.clamp_indirect, p.regularise);
        firefly_report::summary(&rendered.firefly, p.clamp_indirect, p.regularise)
    });
    let mask = Image::new(w, h, ChannelLayout::Mask, rendered.mask);
    let spp = Image::new(w, h, ChannelLayout::Named(vec!["spp".into()]), spp);
    let normal = Image::new(fw, fh, normal_layout(), keep(rendered.normal));
    let out = Outputs::one("image", Value::Image(image))
        .with("mask", Value::Image(mask))
        .with("spp", Value::Image(spp))
        .with("albedo", Value::Image(albedo))
        .with("normal", Value::Image(normal));
    (out, note)
}
