//! `chromaticity_plot` — a CIE 1976 u′v′ chromaticity diagram (the seed paper's Fig. 7).
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `path` | `"out/chromaticity.png"` | the PNG to write |
//! | `profiles` | `["srgb", "adobe_rgb"]` | display profiles whose gamut triangles are drawn |
//! | `title` | `"CIE 1976 u′v′"` | caption |
//! | `width`, `height` | `800`, `800` | image size in pixels (at most 8192) |
//! | `labels` | `[]` | legend names of `colours`, `colours_2`, …; a missing one is the set's `source` |
//!
//! Inputs: `colours` (XYZ Samples) and optionally `colours_2`…`colours_4`, each set drawn
//! with its own marker and named in the legend by `labels` or else its `source` attribute. Each sample is
//! filled with its own sRGB colour (hue-preserving gamut mapping, no adaptation). The spectral
//! locus is the CIE 1931 2° observer's, 380–700 nm, closed by the purple line. Which samples
//! lie outside which gamut goes to `write_table`'s `<profile>_in_gamut` columns. The font is
//! DejaVu Sans (shipped in `nodes/spectra/data/fonts`, Bitstream Vera licence).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use specgraph_core::{
    ChannelLayout, EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, Value,
};

use specgraph_spectra::display::profile::DisplayProfile;

pub const DOC: &str = "Draws a CIE 1976 u′v′ chromaticity diagram PNG: spectral locus, gamut \
triangles of display profiles (sRGB and Adobe RGB by default), and up to four XYZ sample sets \
in their own colours. Params: path, profiles, title, width, height, labels.";

const SET_PORTS: [&str; 4] = ["colours", "colours_2", "colours_3", "colours_4"];

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ChromaticityPlot {
    pub path: PathBuf,
    pub profiles: Vec<String>,
    pub title: String,
    pub width: u32,
    pub height: u32,
    pub labels: Vec<String>,
}

impl Default for ChromaticityPlot {
    fn default() -> Self {
        ChromaticityPlot {
            path: "out/chromaticity.png".into(),
            profiles: vec!["srgb".into(), "adobe_rgb".into()],
            title: "CIE 1976 u′v′".into(),
            width: 800,
            height: 800,
            labels: Vec::new(),
        }
    }
}

mod draw;

pub use draw::spectral_locus;
pub(crate) use specgraph_formats::font::register_font;

impl Node for ChromaticityPlot {
    const TYPE: &'static str = "chromaticity_plot";
    const VERSION: u32 = 1;
    const DOC: &'static str = DOC;
    const SINK: bool = true;

    fn inputs() -> Vec<PortSpec> {
        vec![
            PortSpec::input("colours", PortType::Samples, "XYZ samples"),
            PortSpec::optional("colours_2", PortType::Samples, "a second XYZ set"),
            PortSpec::optional("colours_3", PortType::Samples, "a third XYZ set"),
            PortSpec::optional("colours_4", PortType::Samples, "a fourth XYZ set"),
        ]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output("out", PortType::Files, "the written PNG")]
    }
    fn check(&self) -> Result<(), String> {
        if self.path.as_os_str().is_empty() {
            return Err("`path` is empty".into());
        }
        if !(64..=8192).contains(&self.width) || !(64..=8192).contains(&self.height) {
            return Err(format!(
                "image size {}×{} must be within 64–8192",
                self.width, self.height
            ));
        }
        for p in &self.profiles {
            DisplayProfile::check_spec(p, "").map_err(|e| e.to_string())?;
        }
        Ok(())
    }
    fn files(&self, base_dir: &std::path::Path) -> Vec<PathBuf> {
        self.profiles
            .iter()
            .flat_map(|p| DisplayProfile::files(p, "", base_dir))
            .collect()
    }

    fn evaluate(&self, ctx: &EvalContext, inputs: &Inputs) -> Result<Outputs, NodeError> {
        let mut sets = Vec::new();
        for port in SET_PORTS {
            if let Some(s) = inputs.samples_opt(port)? {
                if !matches!(s.layout, ChannelLayout::Xyz { .. }) {
                    return Err(NodeError::invalid(format!(
                        "input `{port}` must be XYZ, got {}",
                        s.layout.describe()
                    )));
                }
                let label = s
                    .attrs
                    .get("source")
                    .cloned()
                    .unwrap_or_else(|| port.to_string());
                let label = label.strip_prefix("builtin:").unwrap_or(&label).to_string();
                let label = self.labels.get(sets.len()).cloned().unwrap_or(label);
                sets.push((s, label));
            }
        }
        if sets.is_empty() {
            return Err(NodeError::MissingInput {
                port: "colours".into(),
            });
        }
        let profiles: Vec<DisplayProfile> = self
            .profiles
            .iter()
            .map(|p| DisplayProfile::parse(p, "", &ctx.base_dir))
            .collect::<Result<_, _>>()
            .map_err(NodeError::invalid)?;
        let path = ctx.resolve(&self.path);
        let buf = self
            .render(&sets, &profiles)
            .map_err(|e| NodeError::file(&path, e))?;
        let png = specgraph_formats::png::rgb8_png(self.width as usize, self.height as usize, &buf)
            .map_err(|e| NodeError::file(&path, e))?;
        let rec = crate::io::write_atomic(&path, &png)?;
        Ok(Outputs::one("out", Value::Files(vec![rec])))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::{SampleSet, SpectralGrid};
    use specgraph_spectra::colour::adaptation::mat3_vec;
    use specgraph_spectra::display::encode::{DisplayEncoder, Gamut};

    #[test]
    fn plot_is_written_and_shows_the_samples_in_their_colours() {
        // Independent expectation: the sRGB code of each sample (from the display kernel) must
        // appear as filled marker pixels in the PNG read back from disk.
        let dir = tempfile::tempdir().unwrap();
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
        let white = [95.047, 100.0, 108.883];
        let layout = ChannelLayout::Xyz {
            observer: "CIE 1931 2°".into(),
            white,
        };
        // Roughly the ColorChecker's red, green and blue patches (XYZ, Y = 100 scale).
        let set = SampleSet::new(
            layout,
            vec!["red".into(), "green".into(), "blue".into()],
            vec![21.0, 12.0, 5.0, 15.0, 23.0, 10.0, 8.0, 6.0, 28.0],
        );
        let node = ChromaticityPlot {
            path: "fig7.png".into(),
            width: 400,
            height: 400,
            ..Default::default()
        };
        let out = node
            .evaluate(
                &ctx,
                &Inputs::new().with("colours", Value::Samples(set.clone())),
            )
            .unwrap();
        assert!(matches!(out.map.get("out"), Some(Value::Files(f)) if f.len() == 1));
        let png = image::open(dir.path().join("fig7.png")).unwrap().to_rgb8();
        assert_eq!(png.dimensions(), (400, 400));
        let srgb = DisplayProfile::builtin("srgb").unwrap();
        let enc = DisplayEncoder::new(srgb.transfer.clone(), Gamut::PreserveHue, srgb.luminance());
        let m = srgb.xyz_to_linear_rgb_matrix(
            specgraph_spectra::colour::adaptation::Cat::None,
            white,
            100.0,
        );
        for i in 0..set.len() {
            let r = set.row(i);
            let lin = enc.map(mat3_vec(&m, [r[0], r[1], r[2]]));
            let c = [0, 1, 2].map(|k| enc.code_u8(k, lin[k] as f32));
            let n = png.pixels().filter(|p| p.0 == c).count();
            assert!(n >= 20, "{}: {n} pixels of {c:?}", set.names[i]);
        }
    }
}
