//! `specgraph view FILE.exr [--port P] [--no-open] [--html out.html]`: the relightable EXR in a
//! browser, relit live on the GPU (issue 11). The page is the front end in `viewer/` (built
//! assets committed in `viewer/dist/`, embedded here, so `cargo build` needs no npm).
//!
//! All colour science stays in Rust: for every shipped CIE illuminant and for daylight and
//! blackbody CCTs on a 100 K grid (2500–25000 K) the page gets the 3×C maps of
//! [`relight_plan`] (the very pending maps `specgraph relight` composes) for each display
//! profile, and the 8-bit decision thresholds of each profile's transfer curve; the shader only
//! multiplies, clips and counts thresholds. Other illuminants come from `/api/plan` (server)
//! — an `--html` file has the embedded table only.
//!
//! The server binds 127.0.0.1 only and answers a fixed set of GET routes from memory
//! ([`route`]): no part of a request reaches the file system. Ctrl-C / SIGTERM stop it.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use base64::Engine as _;
use rayon::prelude::*;
use specgraph_core::{ChannelLayout, Image, SpectralGrid};
use specgraph_formats::png::png_bytes;
use specgraph_nodes::display::relight::{relight_image, relight_plan, RelightOptions, RelightPlan};
use specgraph_spectra::colour::observer::Observer;
use specgraph_spectra::colour::xyz::uv_prime;
use specgraph_spectra::display::deferred::DisplayEncoding;
use specgraph_spectra::spectral::illuminants::table_names;

/// The page, as vite built it (`viewer/dist/`). `index.html` loads `/app.js`.
const INDEX_HTML: &str = include_str!("../../viewer/dist/index.html");
const APP_JS: &str = include_str!("../../viewer/dist/app.js");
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

/// The display profiles the page offers (the `--display` ids of `specgraph relight`).
const PROFILES: &[(&str, &str)] = &[
    ("srgb", "sRGB"),
    ("display_p3", "Display P3"),
    ("rec2020", "Rec. 2020"),
];
/// The CCT grid of the slider.
const CCT_MIN: u32 = 2500;
const CCT_MAX: u32 = 25000;
const CCT_STEP: u32 = 100;

/// Arguments of `view`.
#[derive(clap::Args, Clone, Debug)]
pub struct ViewArgs {
    /// The relightable EXR written by `write_image` (N bands + `specgraph.reconstruction`).
    pub file: PathBuf,
    /// Port on 127.0.0.1 (default: one the system picks).
    #[arg(long, value_name = "P")]
    pub port: Option<u16>,
    /// Do not open a browser; only print the URL.
    #[arg(long)]
    pub no_open: bool,
    /// Write the page as ONE self-contained HTML file (bands embedded as half floats) instead
    /// of serving it.
    #[arg(long, value_name = "OUT.html")]
    pub html: Option<PathBuf>,
}

/// Why the viewer refused to start.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error("{}: {message}", file.display())]
    Input { file: PathBuf, message: String },
    #[error("{0}")]
    Server(String),
    #[error("{}: {message}", file.display())]
    Output { file: PathBuf, message: String },
}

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

/// The illuminants of the table: every shipped CIE table column (FLn as the traditional Fn),
/// then daylight and blackbody on the CCT grid.
fn table_specs() -> Vec<(String, &'static str, Option<u32>)> {
    let mut v: Vec<(String, &'static str, Option<u32>)> = table_names()
        .into_iter()
        .map(|n| {
            let spec = match n.strip_prefix("FL") {
                Some(k) if k.parse::<u32>().is_ok() => format!("F{k}"),
                _ => n,
            };
            (spec, "cie", None)
        })
        .collect();
    for kind in ["daylight", "blackbody"] {
        for t in (CCT_MIN..=CCT_MAX).step_by(CCT_STEP as usize) {
            v.push((format!("{kind}:{t}"), kind, Some(t)));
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

fn opts(illuminant: &str, display: &str) -> RelightOptions {
    RelightOptions {
        illuminant: illuminant.into(),
        display: display.into(),
        ..Default::default()
    }
}

impl Viewer {
    /// Read, check and prepare: every error here happens before anything is served or written.
    pub fn load(file: &Path, format: &str, server: bool) -> Result<Viewer, ViewError> {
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
        if image.width == 0 || image.height == 0 {
            return Err(in_err("the image is empty".into()));
        }
        let base = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."));
        // D65 first: a file that cannot be relit fails here with relight's own message.
        relight_plan(&image, &opts("D65", "srgb"), &base).map_err(|e| in_err(e.to_string()))?;

        let profiles = PROFILES
            .iter()
            .map(|&(id, name)| {
                let p = relight_plan(&image, &opts("D65", id), &base)
                    .map_err(|e| in_err(e.to_string()))?;
                Ok(ProfileEntry {
                    id,
                    name,
                    encoding: p.encoding,
                    thresholds: p.thresholds,
                })
            })
            .collect::<Result<Vec<_>, ViewError>>()?;
        let specs = table_specs();
        let illuminants = specs
            .par_iter()
            .map(|(spec, kind, cct)| {
                let plans = PROFILES
                    .iter()
                    .map(|(id, _)| relight_plan(&image, &opts(spec, id), &base))
                    .collect::<Result<Vec<RelightPlan>, _>>()
                    .map_err(|e| in_err(format!("illuminant {spec}: {e}")))?;
                let label = match cct {
                    Some(t) => format!("{kind} {t} K"),
                    None => spec.clone(),
                };
                Ok(Entry {
                    spec: spec.clone(),
                    label,
                    kind,
                    cct: *cct,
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
    fn page(&self, inline: bool) -> String {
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

/// The value of `key` in a query string, decoded as a form (`%xx` and `+`; invalid escapes
/// are kept as they are), by `form_urlencoded`, the decoder of the `url` crate.
fn query(q: &str, key: &str) -> Option<String> {
    form_urlencoded::parse(q.as_bytes())
        .find(|(k, _)| k == key)
        .map(|(_, v)| v.into_owned())
}

/// One response: status, content type, body.
pub struct Reply {
    pub status: u16,
    pub content_type: &'static str,
    pub body: Vec<u8>,
}

fn reply(status: u16, content_type: &'static str, body: impl Into<Vec<u8>>) -> Reply {
    Reply {
        status,
        content_type,
        body: body.into(),
    }
}

/// The server's whole surface: a fixed set of routes answered from memory.
pub fn route(v: &Viewer, page: &str, method: &str, url: &str) -> Reply {
    if method != "GET" {
        return reply(405, "text/plain", "only GET");
    }
    let (path, q) = url.split_once('?').unwrap_or((url, ""));
    match path {
        "/" | "/index.html" => reply(200, "text/html; charset=utf-8", page),
        "/app.js" => reply(200, "text/javascript; charset=utf-8", APP_JS),
        "/api/bands" => reply(
            200,
            "application/octet-stream",
            v.bands
                .iter()
                .flat_map(|f| f.to_le_bytes())
                .collect::<Vec<u8>>(),
        ),
        "/api/plan" | "/api/png" => {
            let illuminant = query(q, "illuminant").unwrap_or_else(|| "D65".into());
            let display = query(q, "display").unwrap_or_else(|| "srgb".into());
            let mut o = opts(&illuminant, &display);
            if let Some(e) = query(q, "exposure") {
                match e.parse::<f64>() {
                    // Exposure e stops = the Y that maps to white divided by 2^e.
                    Ok(e) if e.is_finite() && e.abs() <= 20.0 => o.y_white = 100.0 / e.exp2(),
                    _ => return reply(400, "text/plain", format!("bad exposure `{e}`")),
                }
            }
            let base = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."));
            if path == "/api/plan" {
                match relight_plan(&v.image, &o, &base) {
                    Ok(p) => match serde_json::to_string(&p) {
                        Ok(j) => reply(200, "application/json", j),
                        Err(e) => reply(500, "text/plain", e.to_string()),
                    },
                    Err(e) => reply(400, "text/plain", e.to_string()),
                }
            } else {
                let png = relight_image(&v.image, &o, &base)
                    .map_err(|e| e.to_string())
                    .and_then(|(img, _)| {
                        let enc = DisplayEncoding::of(&img)
                            .map_err(|e| e.to_string())?
                            .ok_or("display did not defer its encoding")?;
                        png_bytes(&img, &enc, 0).map_err(|e| e.to_string())
                    });
                match png {
                    Ok((bytes, _)) => reply(200, "image/png", bytes),
                    Err(e) => reply(400, "text/plain", e),
                }
            }
        }
        _ => reply(404, "text/plain", "not found"),
    }
}

fn serve(v: &Viewer, args: &ViewArgs) -> Result<(), ViewError> {
    let addr = format!("127.0.0.1:{}", args.port.unwrap_or(0));
    let server = tiny_http::Server::http(&addr).map_err(|e| {
        ViewError::Server(format!(
            "cannot listen on {addr}: {e}{}",
            if args.port.is_some() {
                " (is the port in use? pick another with --port, or omit it)"
            } else {
                ""
            }
        ))
    })?;
    let port = server
        .server_addr()
        .to_ip()
        .map(|a| a.port())
        .ok_or_else(|| ViewError::Server("not listening on an IP address".into()))?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
            .map_err(|e| ViewError::Server(format!("cannot install the Ctrl-C handler: {e}")))?;
    }
    let url = format!("http://127.0.0.1:{port}/");
    println!("serving {} at {url} (Ctrl-C stops)", args.file.display());
    if v.upload.2 > 1 {
        println!(
            "note: {}×{} is uploaded at 1/{} ({}×{}) to fit the viewer's budget",
            v.image.width, v.image.height, v.upload.2, v.upload.0, v.upload.1
        );
    }
    // A pipe reading our stdout (a test, a script) sees the URL now.
    use std::io::Write as _;
    let _ = std::io::stdout().flush();
    if !args.no_open {
        // Best effort: a machine without a desktop just has the printed URL.
        let _ = std::process::Command::new("xdg-open")
            .arg(&url)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn();
    }
    let page = v.page(false);
    while !stop.load(Ordering::SeqCst) {
        let req = match server.recv_timeout(Duration::from_millis(100)) {
            Ok(Some(r)) => r,
            Ok(None) => continue,
            Err(e) => return Err(ViewError::Server(format!("accept failed: {e}"))),
        };
        let r = route(v, &page, req.method().as_str(), req.url());
        let header = tiny_http::Header::from_bytes("Content-Type", r.content_type)
            .map_err(|_| ViewError::Server("bad header".into()))?;
        let resp = tiny_http::Response::from_data(r.body)
            .with_status_code(r.status)
            .with_header(header);
        // A client that went away is its own problem, not the server's.
        let _ = req.respond(resp);
    }
    println!("stopped");
    Ok(())
}

fn run(args: &ViewArgs) -> Result<(), ViewError> {
    match &args.html {
        Some(out) => {
            let out_err = |message: String| ViewError::Output {
                file: out.clone(),
                message,
            };
            match out.extension().and_then(|e| e.to_str()) {
                Some(e) if e.eq_ignore_ascii_case("html") => {}
                _ => return Err(out_err("the output must be an `.html` file".into())),
            }
            let v = Viewer::load(&args.file, "f16", false)?;
            specgraph_nodes::io::write_atomic(out, v.page(true).as_bytes())
                .map_err(|e| out_err(e.to_string()))?;
            println!(
                "wrote {} ({}×{}, {} bands, self-contained)",
                out.display(),
                v.image.width,
                v.image.height,
                v.image.stored_channels()
            );
            Ok(())
        }
        None => {
            let v = Viewer::load(&args.file, "f32", true)?;
            serve(&v, args)
        }
    }
}

pub fn view(args: &ViewArgs) -> u8 {
    match run(args) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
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

    #[test]
    fn query_values_are_percent_decoded() {
        assert_eq!(
            query("illuminant=daylight%3A3000&x=1", "illuminant").unwrap(),
            "daylight:3000"
        );
        assert_eq!(query("a=b+c", "a").unwrap(), "b c");
        assert_eq!(query("a=%zz%4", "a").unwrap(), "%zz%4");
        assert_eq!(query("a=1", "b"), None);
    }
}
