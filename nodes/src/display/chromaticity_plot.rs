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
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::FontStyle;
use serde::{Deserialize, Serialize};
use specgraph_core::{
    ChannelLayout, EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, SampleSet,
    SpectralGrid, Value,
};

use specgraph_spectra::colour::adaptation::mat3_vec;
use specgraph_spectra::colour::observer::Observer;
use specgraph_spectra::colour::xyz::{uv_prime, xy_to_uv_prime};
use specgraph_spectra::display::encode::{DisplayEncoder, Gamut};
use specgraph_spectra::display::profile::DisplayProfile;

pub const DOC: &str = "Draws a CIE 1976 u′v′ chromaticity diagram PNG: spectral locus, gamut \
triangles of display profiles (sRGB and Adobe RGB by default), and up to four XYZ sample sets \
in their own colours. Params: path, profiles, title, width, height, labels.";

const FONT: &[u8] = include_bytes!("../../spectra/data/fonts/DejaVuSans.ttf");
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

pub(crate) fn register_font() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .map_err(|_| "the shipped DejaVu Sans font did not load".to_string())
    })
    .clone()
}

/// Gamut triangle colours, in profile order.
const PALETTE: [RGBColor; 6] = [
    RGBColor(30, 90, 200),
    RGBColor(200, 30, 30),
    RGBColor(90, 90, 90),
    RGBColor(20, 140, 60),
    RGBColor(150, 60, 170),
    RGBColor(200, 120, 0),
];

/// The u′v′ of the spectral locus, 380–700 nm at 1 nm.
pub fn spectral_locus() -> Result<Vec<(f64, f64, f64)>, NodeError> {
    let g = SpectralGrid {
        start: 380.0,
        end: 700.0,
        step: 1.0,
    };
    let c = Observer::CIE1931_2.cmfs(&g).map_err(NodeError::invalid)?;
    Ok((0..g.len())
        .map(|i| {
            let (u, v) = uv_prime([c.x[i], c.y[i], c.z[i]]);
            (g.wavelength(i), u, v)
        })
        .collect())
}

impl ChromaticityPlot {
    /// Draw the diagram into an RGB8 buffer.
    pub fn render(
        &self,
        sets: &[(&SampleSet, String)],
        profiles: &[DisplayProfile],
    ) -> Result<Vec<u8>, String> {
        register_font()?;
        let (w, h) = (self.width, self.height);
        let mut buf = vec![255u8; w as usize * h as usize * 3];
        let srgb = DisplayProfile::builtin("srgb").map_err(|e| e.to_string())?;
        let enc = DisplayEncoder::new(srgb.transfer.clone(), Gamut::PreserveHue, srgb.luminance());
        let locus = spectral_locus().map_err(|e| e.to_string())?;
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            let e = |x: &dyn std::fmt::Display| x.to_string();
            root.fill(&WHITE).map_err(|x| e(&x))?;
            let mut chart = ChartBuilder::on(&root)
                .caption(&self.title, ("sans-serif", 22))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0f64..0.65, 0.0f64..0.62)
                .map_err(|x| e(&x))?;
            chart
                .configure_mesh()
                .x_desc("u′")
                .y_desc("v′")
                .label_style(("sans-serif", 14))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(|x| e(&x))?;
            let mut path: Vec<(f64, f64)> = locus.iter().map(|&(_, u, v)| (u, v)).collect();
            if let Some(&first) = path.first() {
                path.push(first);
            }
            chart
                .draw_series(std::iter::once(PathElement::new(
                    path,
                    BLACK.stroke_width(2),
                )))
                .map_err(|x| e(&x))?
                .label("spectral locus")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2))
                });
            for &(wl, u, v) in locus
                .iter()
                .filter(|(wl, _, _)| (460.0..=620.0).contains(wl) && (*wl as i64) % 20 == 0)
            {
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("{wl:.0}"),
                        (u + 0.006, v),
                        ("sans-serif", 12),
                    )))
                    .map_err(|x| e(&x))?;
            }
            for (k, p) in profiles.iter().enumerate() {
                let col = PALETTE[k % PALETTE.len()];
                let mut tri: Vec<(f64, f64)> = p
                    .primaries
                    .iter()
                    .map(|&(x, y)| xy_to_uv_prime(x, y))
                    .collect();
                tri.push(tri[0]);
                chart
                    .draw_series(std::iter::once(PathElement::new(tri, col.stroke_width(2))))
                    .map_err(|x| e(&x))?
                    .label(p.name.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2))
                    });
            }
            for (k, (set, label)) in sets.iter().enumerate() {
                let ChannelLayout::Xyz { white, .. } = &set.layout else {
                    continue;
                };
                let m = srgb.xyz_to_linear_rgb_matrix(
                    specgraph_spectra::colour::adaptation::Cat::None,
                    *white,
                    white[1],
                );
                let pts: Vec<((f64, f64), RGBColor)> = (0..set.len())
                    .map(|i| {
                        let r = set.row(i);
                        let xyz = [r[0], r[1], r[2]];
                        let lin = enc.map(mat3_vec(&m, xyz));
                        let c = [0, 1, 2].map(|c| enc.code_u8(c, lin[c] as f32));
                        (uv_prime(xyz), RGBColor(c[0], c[1], c[2]))
                    })
                    .collect();
                let size = 5;
                let grey = RGBColor(150, 150, 150);
                let label = label.clone();
                // One marker shape per set, a black rim drawn under the sample's colour.
                match k {
                    0 => {
                        chart
                            .draw_series(pts.iter().map(|&(p, c)| {
                                EmptyElement::at(p)
                                    + Circle::new((0, 0), size + 1, BLACK.filled())
                                    + Circle::new((0, 0), size, c.filled())
                            }))
                            .map_err(|x| e(&x))?
                            .label(label)
                            .legend(move |(x, y)| {
                                EmptyElement::at((x + 10, y))
                                    + Circle::new((0, 0), size + 1, BLACK.filled())
                                    + Circle::new((0, 0), size, grey.filled())
                            });
                    }
                    1 => {
                        chart
                            .draw_series(pts.iter().map(|&(p, c)| {
                                EmptyElement::at(p)
                                    + Rectangle::new([(-size, -size), (size, size)], BLACK.filled())
                                    + Rectangle::new(
                                        [(1 - size, 1 - size), (size - 1, size - 1)],
                                        c.filled(),
                                    )
                            }))
                            .map_err(|x| e(&x))?
                            .label(label)
                            .legend(move |(x, y)| {
                                EmptyElement::at((x + 10, y))
                                    + Rectangle::new([(-size, -size), (size, size)], BLACK.filled())
                                    + Rectangle::new(
                                        [(1 - size, 1 - size), (size - 1, size - 1)],
                                        grey.filled(),
                                    )
                            });
                    }
                    2 => {
                        chart
                            .draw_series(pts.iter().map(|&(p, c)| {
                                EmptyElement::at(p)
                                    + TriangleMarker::new((0, 0), size + 3, BLACK.filled())
                                    + TriangleMarker::new((0, 1), size + 1, c.filled())
                            }))
                            .map_err(|x| e(&x))?
                            .label(label)
                            .legend(move |(x, y)| {
                                EmptyElement::at((x + 10, y))
                                    + TriangleMarker::new((0, 0), size + 3, BLACK.filled())
                                    + TriangleMarker::new((0, 1), size + 1, grey.filled())
                            });
                    }
                    _ => {
                        chart
                            .draw_series(pts.iter().map(|&(p, c)| {
                                EmptyElement::at(p) + Cross::new((0, 0), size, c.stroke_width(3))
                            }))
                            .map_err(|x| e(&x))?
                            .label(label)
                            .legend(move |(x, y)| {
                                EmptyElement::at((x + 10, y))
                                    + Cross::new((0, 0), size, grey.stroke_width(3))
                            });
                    }
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .label_font(("sans-serif", 14))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(|x| e(&x))?;
            root.present().map_err(|x| e(&x))?;
        }
        Ok(buf)
    }
}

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
