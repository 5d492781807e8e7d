//! specgraph-nodes: the built-in nodes, one module per pipeline stage, and their data tables.
//!
//! | module | stage |
//! |---|---|
//! | [`spectral`] | shipped tables, CSV spectra, resampling; `spectra`, `illuminant` |
//! | [`capture`] | exposures, HDR merge, synthetic capture; `load_exposures`, `hdr_merge`, `synthetic_capture`, `load_image` |
//! | [`estimation`] | virtual cameras, Wiener estimation, band projection; `sensitivity`, `wiener_matrix`, `wiener_estimate`, `band_project` |
//! | [`colour`] | observers, XYZ, CIELAB, CCT, adaptation, ΔE; `to_xyz`, `illuminant_multiply`, `illuminant_cct`, `delta_e` |
//! | [`display`] | display profiles, the fused encode kernel, deferred display images, relighting files (`relight`); `display`, `chromaticity_plot` |
//! | [`trace`] | the N-band path tracer (Step A's renderer) and its denoiser; `nband_trace`, `denoise` |
//! | [`evaluation`] | the quantitative colour evaluation; `relight_delta_e`, `camera_albedo`, `rgb_relight_matrix`, `evaluation_report` |
//! | [`io`] | atomic file writing, OpenEXR (spectral layout); `write_table`, `write_image` |

pub mod capture;
pub mod colour;
pub mod display;
pub mod estimation;
pub mod evaluation;
pub mod io;
pub mod spectral;
pub mod trace;

use specgraph_core::registry::DuplicateNodeType;
use specgraph_core::Registry;

/// Add every built-in node type to `reg`.
pub fn register_builtins(reg: &mut Registry) -> Result<(), DuplicateNodeType> {
    reg.register::<spectral::spectra::Spectra>()?;
    reg.register::<spectral::illuminant::Illuminant>()?;
    reg.register::<spectral::reflectance_products::ReflectanceProducts>()?;
    reg.register::<colour::to_xyz::ToXyz>()?;
    reg.register::<colour::illuminant_multiply::IlluminantMultiply>()?;
    reg.register::<io::write_table::WriteTable>()?;
    reg.register::<io::write_image::WriteImage>()?;
    reg.register::<capture::load_exposures::LoadExposures>()?;
    reg.register::<capture::hdr_merge::HdrMerge>()?;
    reg.register::<capture::synthetic_capture::SyntheticCapture>()?;
    reg.register::<capture::load_image::LoadImage>()?;
    reg.register::<estimation::sensitivity::SensitivityNode>()?;
    reg.register::<estimation::wiener_matrix::WienerMatrixNode>()?;
    reg.register::<estimation::wiener_estimate::WienerEstimate>()?;
    reg.register::<estimation::band_project::BandProject>()?;
    reg.register::<estimation::optimise_bands::OptimiseBands>()?;
    reg.register::<trace::NBandTrace>()?;
    reg.register::<trace::Denoise>()?;
    reg.register::<colour::illuminant_cct::IlluminantCct>()?;
    reg.register::<colour::delta_e::DeltaENode>()?;
    reg.register::<display::to_display::Display>()?;
    reg.register::<display::tone_map::ToneMap>()?;
    reg.register::<display::chromaticity_plot::ChromaticityPlot>()?;
    reg.register::<evaluation::relight_delta_e::RelightDeltaE>()?;
    reg.register::<evaluation::camera_albedo::CameraAlbedo>()?;
    reg.register::<evaluation::rgb_relight_matrix::RgbRelightMatrix>()?;
    reg.register::<evaluation::evaluation_report::EvaluationReport>()?;
    Ok(())
}

/// A registry holding just the built-ins.
pub fn builtin_registry() -> Registry {
    let mut reg = Registry::new();
    // Built-in names are unique by construction; a duplicate is a programming error caught by
    // the test below, so an empty registry is never silently returned in practice.
    let _ = register_builtins(&mut reg);
    reg
}

#[cfg(test)]
mod tests {
    #[test]
    fn builtins_register_without_duplicates() {
        let mut reg = specgraph_core::Registry::new();
        super::register_builtins(&mut reg).unwrap();
        assert!(reg.get("to_xyz").is_some());
    }

    #[test]
    fn no_builtin_port_is_any_and_every_follows_names_an_input_of_its_kind() {
        // Issue 22: `Any` let a mis-wired Step B through to run time. Each built-in port says
        // which kinds it takes, and an output that carries its input's kind ([`follows`])
        // names a one-value input whose kinds are all its own, or the loader's narrowing
        // would be wrong.
        //
        // [`follows`]: specgraph_core::PortSpec::follows
        use specgraph_core::PortType;
        let reg = super::builtin_registry();
        for t in reg.iter() {
            let d = t.descriptor();
            for p in d.inputs.iter().chain(&d.outputs) {
                assert_ne!(p.ty, PortType::Any, "{}.{}", d.type_name, p.name);
            }
            for o in &d.outputs {
                let Some(name) = &o.follows else { continue };
                let i = d.input(name);
                assert!(
                    i.is_some_and(|i| !i.many && i.ty == o.ty),
                    "{}.{} follows `{name}`: {i:?}",
                    d.type_name,
                    o.name
                );
            }
        }
    }
}
