//! The page's data: the loaded image and every table the page needs, built once before
//! anything is served or written.
//!
//! All colour science stays in Rust: for every shipped CIE illuminant, every `--illuminant`
//! file and daylight and blackbody CCTs on a 100 K grid (2500–25000 K) the page gets the 3×C
//! maps of [`relight_plan`] (the very pending maps `specgraph relight` composes) for each
//! display profile, and the 8-bit decision thresholds of each profile's transfer curve; the
//! shader only multiplies, clips and counts thresholds.

use std::path::Path;

use base64::Engine as _;
use rayon::prelude::*;
use specgraph_core::{ChannelLayout, Image, SpectralGrid};
use specgraph_nodes::display::relight::{relight_plan, RelightOptions, RelightPlan};
use specgraph_spectra::colour::observer::Observer;
use specgraph_spectra::colour::xyz::uv_prime;
use specgraph_spectra::display::deferred::DisplayEncoding;
use specgraph_spectra::spectral::illuminants::table_names;

use super::choices::{Choices, PROFILES};
use super::error::ViewError;

/// The page, as vite built it (`viewer/dist/`). `index.html` loads `/app.js`.
const INDEX_HTML: &str = include_str!("../../../viewer/dist/index.html");
pub const APP_JS: &str = include_str!("../../../viewer/dist/app.js");
/// Where the page's data goes (the built index.html holds this comment once).
const DATA_SLOT: &str = "<!--specgraph-data-->";
const SCRIPT_TAG: &str = r#"<script type="module" crossorigin src="/app.js"></script>"#;

/// Largest image the viewer takes: 4096 × 4096 pixels, 16 stored channels.
pub const MAX_SIDE: usize = 4096;
pub const MAX_CHANNELS: usize = 16;
/// Band values uploaded at full resolution at most (2²⁶: 256 MiB of f32, 128 MiB of halves);
/// a larger image is box-filtered by an integer factor for the upload (a linear average of the
/// stored bands, which commutes with every linear map of the relight) and the page says so.
pub const UPLOAD_BUDGET: usize = 1 << 26;

/// The CCT grid of the slider.
const CCT_MIN: u32 = 2500;
const CCT_MAX: u32 = 25000;
const CCT_STEP: u32 = 100;

/// The loaded image and everything the page needs, built once before anything is served.
pub struct Viewer {
    pub image: Image,
    /// The page's JSON (dimensions, the tables).
    pub meta: String,
    /// Upload resolution and the box factor used for it.
    pub upload: (usize, usize, usize),
    /// The upload: stored bands, interleaved, f32.
    pub bands: Vec<f32>,
}

/// One illuminant entry of the table.
#[derive(serde::Serialize)]
struct Entry {
    spec: String,
    label: String,
    kind: &'static str,
    cct: Option<u32>,
    xyz: Vec<f64>,
    white: [f64; 3],
    /// Per profile (in [`PROFILES`] order), row-major 3 × cols.
    rgb: Vec<Vec<f32>>,
}

#[derive(serde::Serialize)]
struct ProfileEntry {
    id: &'static str,
    name: &'static str,
    encoding: DisplayEncoding,
    thresholds: [Vec<f32>; 3],
}

#[derive(serde::Serialize)]
struct Meta<'a> {
    file: String,
    /// The observer of every XYZ map (relight's default) and its spectral locus in u′v′.
    observer: &'static str,
    locus: Vec<[f64; 3]>,
    width: usize,
    height: usize,
    upload_width: usize,
    upload_height: usize,
    downscale: usize,
    channels: usize,
    cols: usize,
    band_names: Vec<String>,
    /// "f32" (served) or "f16" (embedded in --html).
    format: &'a str,
    /// Whether `/api/plan` and `/api/png` exist (served, not --html).
    server: bool,
    defaults: (&'a str, &'a str),
    profiles: Vec<ProfileEntry>,
    illuminants: Vec<Entry>,
}

/// One illuminant of the table: what the page and requests call it, the relight spec, where
/// it came from (a `--illuminant` file), its kind and CCT.
struct TableSpec<'c> {
    spec: String,
    relight: String,
    file: Option<&'c Path>,
    kind: &'static str,
    cct: Option<u32>,
}

/// The illuminants of the table: every shipped CIE table column (FLn as the traditional Fn),
/// the server's files, then daylight and blackbody on the CCT grid.
fn table_specs(choices: &Choices) -> Vec<TableSpec<'_>> {
    let mut v: Vec<TableSpec> = table_names()
        .into_iter()
        .map(|n| {
            let spec = match n.strip_prefix("FL") {
                Some(k) if k.parse::<u32>().is_ok() => format!("F{k}"),
                _ => n,
            };
            TableSpec {
                relight: spec.clone(),
                spec,
                file: None,
                kind: "cie",
                cct: None,
            }
        })
        .collect();
    v.extend(choices.files().iter().map(|f| TableSpec {
        spec: f.name.clone(),
        relight: f.spec.clone(),
        file: Some(&f.source),
        kind: "file",
        cct: None,
    }));
    for kind in ["daylight", "blackbody"] {
        for t in (CCT_MIN..=CCT_MAX).step_by(CCT_STEP as usize) {
            v.push(TableSpec {
                spec: format!("{kind}:{t}"),
                relight: format!("{kind}:{t}"),
                file: None,
                kind,
                cct: Some(t),
            });
        }
    }
    v
}

/// The spectral locus of `observer` for the page's u′v′ diagram: (λ, u′, v′) of the CMFs at
/// 1 nm over 380–700 nm (CIE 015:2018 eq. 8.12 on x̄, ȳ, z̄). Beyond 700 nm the CIE 1931
/// locus stays on one point to four decimals while the CMFs fall towards the table's rounding,
/// so the purple line is drawn from 700 nm.
fn locus(observer: Observer) -> Result<Vec<[f64; 3]>, String> {
    let grid = SpectralGrid::new(380.0, 700.0, 1.0).map_err(|e| e.to_string())?;
    let c = observer.cmfs(&grid).map_err(|e| e.to_string())?;
    Ok((0..grid.len())
        .map(|i| {
            let (u, v) = uv_prime([c.x[i], c.y[i], c.z[i]]);
            [grid.wavelength(i), u, v]
        })
        .collect())
}

pub fn opts(illuminant: &str, display: &str) -> RelightOptions {
    RelightOptions {
        illuminant: illuminant.into(),
        display: display.into(),
        ..Default::default()
    }
}

impl Viewer {
    /// Read, check and prepare: every error here happens before anything is served or written.
    pub fn load(
        file: &Path,
        format: &str,
        server: bool,
        choices: &Choices,
    ) -> Result<Viewer, ViewError> {
        let in_err = |message: String| ViewError::Input {
            file: file.to_path_buf(),
            message,
        };
        let image = specgraph_formats::exr::read(file).map_err(|e| in_err(e.message))?;
        let n = image.stored_channels();
        if image.width > MAX_SIDE || image.height > MAX_SIDE || n > MAX_CHANNELS {
            return Err(in_err(format!(
                "{}×{} pixels × {n} channels is larger than the viewer takes \
                 ({MAX_SIDE}×{MAX_SIDE} × {MAX_CHANNELS}); relight it with `specgraph relight`",
                image.width, image.height
            )));
        }
        Viewer::new(image, file, format, server, choices)
    }

    /// [`Viewer::load`] of an image in memory; `file` names it in errors and on the page.
    pub fn new(
        image: Image,
        file: &Path,
        format: &str,
        server: bool,
        choices: &Choices,
    ) -> Result<Viewer, ViewError> {
        let in_err = |message: String| ViewError::Input {
            file: file.to_path_buf(),
            message,
        };
        let n = image.stored_channels();
        if image.width == 0 || image.height == 0 {
            return Err(in_err("the image is empty".into()));
        }
        let base = choices.base();
        // D65 first: a file that cannot be relit fails here with relight's own message.
        relight_plan(&image, &opts("D65", "srgb"), base).map_err(|e| in_err(e.to_string()))?;

        let profiles = PROFILES
            .iter()
            .map(|&(id, name)| {
                let p = relight_plan(&image, &opts("D65", id), base)
                    .map_err(|e| in_err(e.to_string()))?;
                Ok(ProfileEntry {
                    id,
                    name,
                    encoding: p.encoding,
                    thresholds: p.thresholds,
                })
            })
            .collect::<Result<Vec<_>, ViewError>>()?;
        let specs = table_specs(choices);
        let illuminants = specs
            .par_iter()
            .map(|t| {
                let plans = PROFILES
                    .iter()
                    .map(|(id, _)| relight_plan(&image, &opts(&t.relight, id), base))
                    .collect::<Result<Vec<RelightPlan>, _>>()
                    .map_err(|e| match t.file {
                        // The message names the private copy: say which file it is instead.
                        Some(source) => ViewError::Input {
                            file: source.to_path_buf(),
                            message: format!(
                                "cannot relight {} under it: {}",
                                file.display(),
                                e.to_string()
                                    .replace(&base.display().to_string(), "…")
                                    .replace(&t.relight, "the file")
                            ),
                        },
                        None => in_err(format!("illuminant {}: {e}", t.spec)),
                    })?;
                let label = match t.cct {
                    Some(c) => format!("{} {c} K", t.kind),
                    None => t.spec.clone(),
                };
                Ok(Entry {
                    spec: t.spec.clone(),
                    label,
                    kind: t.kind,
                    cct: t.cct,
                    xyz: plans[0].xyz.clone(),
                    white: plans[0].white,
                    rgb: plans.into_iter().map(|p| p.rgb).collect(),
                })
            })
            .collect::<Result<Vec<_>, ViewError>>()?;
        let cols = illuminants.first().map_or(n, |e| e.xyz.len() / 3);

        let (bands, upload) = downscale(&image);
        let band_names = match image.logical_layout() {
            ChannelLayout::Bands(b) => b.names.clone(),
            other => other.channel_names(),
        };
        let observer = RelightOptions::default().observer;
        let meta = Meta {
            file: file.display().to_string(),
            observer: observer.name(),
            locus: locus(observer)
                .map_err(|e| ViewError::Server(format!("the spectral locus: {e}")))?,
            width: image.width,
            height: image.height,
            upload_width: upload.0,
            upload_height: upload.1,
            downscale: upload.2,
            channels: n,
            cols,
            band_names,
            format,
            server,
            defaults: ("D65", "srgb"),
            profiles,
            illuminants,
        };
        let meta = serde_json::to_string(&meta)
            .map_err(|e| ViewError::Server(format!("cannot serialise the tables: {e}")))?;
        Ok(Viewer {
            image,
            meta,
            upload,
            bands,
        })
    }

    /// The page with its data: `bands` = None (served: the page fetches `/api/bands`) or the
    /// base64 of the half-float upload (self-contained), and the script inlined or linked.
    pub fn page(&self, inline: bool) -> String {
        // `</` cannot end a <script> early once escaped; JSON allows `\/`.
        let meta = self.meta.replace("</", "<\\/");
        let mut data =
            format!(r#"<script type="application/json" id="specgraph-meta">{meta}</script>"#);
        if inline {
            let halves: Vec<u8> = self
                .bands
                .iter()
                .flat_map(|&v| half::f16::from_f32(v).to_le_bytes())
                .collect();
            let b64 = base64::engine::general_purpose::STANDARD.encode(halves);
            data.push_str(&format!(
                r#"<script type="application/octet-stream" id="specgraph-bands">{b64}</script>"#
            ));
        }
        let page = INDEX_HTML.replacen(DATA_SLOT, &data, 1);
        if inline {
            // The module inline: `</script` inside the bundle would end the tag.
            let js = APP_JS.replace("</script", "<\\/script");
            page.replacen(
                SCRIPT_TAG,
                &format!("<script type=\"module\">{js}</script>"),
                1,
            )
        } else {
            page
        }
    }
}

/// Integer box filter of the stored bands down to [`UPLOAD_BUDGET`] values (factor 1: a copy).
fn downscale(image: &Image) -> (Vec<f32>, (usize, usize, usize)) {
    let n = image.stored_channels();
    let mut f = 1;
    while image.width.div_ceil(f) * image.height.div_ceil(f) * n > UPLOAD_BUDGET {
        f += 1;
    }
    if f == 1 {
        return (image.data.to_vec(), (image.width, image.height, 1));
    }
    let (w, h) = (image.width.div_ceil(f), image.height.div_ceil(f));
    let mut out = vec![0.0f32; w * h * n];
    for (y, row) in out.chunks_exact_mut(w * n).enumerate() {
        for (x, px) in row.chunks_exact_mut(n).enumerate() {
            let mut count = 0.0f32;
            for sy in y * f..((y + 1) * f).min(image.height) {
                for sx in x * f..((x + 1) * f).min(image.width) {
                    let s = &image.data[(sy * image.width + sx) * n..][..n];
                    for (o, v) in px.iter_mut().zip(s) {
                        *o += v;
                    }
                    count += 1.0;
                }
            }
            px.iter_mut().for_each(|v| *v /= count);
        }
    }
    (out, (w, h, f))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_locus_passes_through_cie_1931_published_chromaticities() {
        // CIE 015:2018 Table 12 (chromaticity of the CIE 1931 spectral locus): x, y at 460,
        // 520 and 600 nm, in u′v′ (eq. 8.12).
        let l = locus(Observer::CIE1931_2).unwrap();
        assert_eq!(l.len(), 321);
        for (nm, x, y) in [
            (460.0, 0.14396, 0.02970),
            (520.0, 0.07430, 0.83380),
            (600.0, 0.62704, 0.37249),
        ] {
            let p = l.iter().find(|p| p[0] == nm).unwrap();
            let (u, v) = specgraph_spectra::colour::xyz::xy_to_uv_prime(x, y);
            assert!(
                (p[1] - u).abs() < 1e-4 && (p[2] - v).abs() < 1e-4,
                "{nm} nm: {p:?} vs ({u}, {v})"
            );
        }
    }
}
