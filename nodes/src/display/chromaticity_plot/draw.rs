//! Drawing the diagram: the font, the palette, the spectral locus, the gamut triangles and the
//! samples in their own display colours, with plotters into an RGB8 buffer.

use plotters::prelude::*;
use specgraph_core::{ChannelLayout, NodeError, SampleSet, SpectralGrid};

use specgraph_spectra::colour::adaptation::mat3_vec;
use specgraph_spectra::colour::observer::Observer;
use specgraph_spectra::colour::xyz::{uv_prime, xy_to_uv_prime};
use specgraph_spectra::display::encode::{DisplayEncoder, Gamut};
use specgraph_spectra::display::profile::DisplayProfile;

use super::ChromaticityPlot;
use specgraph_formats::font::register_font;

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
