//! The server's whole surface: a fixed set of GET routes answered from memory.
//!
//! | route | answer |
//! |---|---|
//! | `/`, `/index.html` | the page with its tables |
//! | `/app.js` | the page's script |
//! | `/api/bands` | the upload: stored bands, interleaved little-endian f32 |
//! | `/api/plan?illuminant=&display=&exposure=` | [`relight_plan`] as JSON |
//! | `/api/png?…` (the same) | the PNG `specgraph relight` writes with those settings |
//!
//! `illuminant` and `display` are looked up in the server's [`Choices`]; nothing a request
//! says reaches the file system.

use std::borrow::Cow;

use specgraph_formats::png::png_bytes;
use specgraph_nodes::display::relight::{relight_image, relight_plan};
use specgraph_spectra::display::deferred::DisplayEncoding;

use super::choices::{excerpt, Choices};
use super::http::Reply;
use super::page::{opts, Viewer, APP_JS};

/// What the server serves: the image, its page and the choices it was started with.
pub struct Site {
    pub viewer: Viewer,
    page: String,
    /// The upload as the bytes `/api/bands` sends, made once.
    bands: Vec<u8>,
    choices: Choices,
}

impl Site {
    pub fn new(mut viewer: Viewer, choices: Choices) -> Site {
        let page = viewer.page(false);
        // The served page fetches the bands: keep them once, as bytes.
        let bands = std::mem::take(&mut viewer.bands)
            .iter()
            .flat_map(|f| f.to_le_bytes())
            .collect();
        Site {
            viewer,
            page,
            bands,
            choices,
        }
    }
}

/// The value of `key` in a query string, decoded as a form (`%xx` and `+`; invalid escapes
/// are kept as they are), by `form_urlencoded`, the decoder of the `url` crate.
pub fn query(q: &str, key: &str) -> Option<String> {
    form_urlencoded::parse(q.as_bytes())
        .find(|(k, _)| k == key)
        .map(|(_, v)| v.into_owned())
}

/// The answer to `method target` (`target` = path and query).
pub fn route<'s>(site: &'s Site, method: &str, target: &str) -> Reply<'s> {
    if method != "GET" && method != "HEAD" {
        return Reply::text(405, "only GET and HEAD");
    }
    let (path, q) = target.split_once('?').unwrap_or((target, ""));
    match path {
        "/" | "/index.html" => Reply::new(200, "text/html; charset=utf-8", site.page.as_bytes()),
        "/app.js" => Reply::new(200, "text/javascript; charset=utf-8", APP_JS.as_bytes()),
        "/api/bands" => Reply::new(
            200,
            "application/octet-stream",
            Cow::Borrowed(site.bands.as_slice()),
        ),
        "/api/plan" | "/api/png" => relit(site, path == "/api/png", q),
        _ => Reply::text(404, "not found"),
    }
}

/// `/api/plan` or `/api/png`.
fn relit<'s>(site: &'s Site, png: bool, q: &str) -> Reply<'s> {
    let choices = &site.choices;
    let requested = query(q, "illuminant").unwrap_or_else(|| "D65".into());
    let illuminant = match choices.illuminant(&requested) {
        Ok(s) => s,
        Err(e) => return Reply::text(400, e),
    };
    let display = match choices.display(&query(q, "display").unwrap_or_else(|| "srgb".into())) {
        Ok(d) => d,
        Err(e) => return Reply::text(400, e),
    };
    let mut o = opts(&illuminant, display);
    if let Some(e) = query(q, "exposure") {
        match e.trim().parse::<f64>() {
            // Exposure e stops = the Y that maps to white divided by 2^e.
            Ok(e) if e.is_finite() && e.abs() <= 20.0 => o.y_white = 100.0 / e.exp2(),
            _ => {
                return Reply::text(
                    400,
                    format!("exposure `{}` is not a number of stops in ±20", excerpt(&e)),
                )
            }
        }
    }
    let image = &site.viewer.image;
    // Relight's messages name the spec; for a file that is the private copy, so the answer
    // names what the request said instead.
    let failed = |e: String| {
        Reply::text(
            400,
            format!(
                "cannot relight under `{}`: {}",
                excerpt(&requested),
                excerpt_long(&e.replace(&illuminant, "the illuminant"))
            ),
        )
    };
    if png {
        let bytes = relight_image(image, &o, choices.base())
            .map_err(|e| e.to_string())
            .and_then(|(img, _)| {
                let enc = DisplayEncoding::of(&img)
                    .map_err(|e| e.to_string())?
                    .ok_or("display did not defer its encoding")?;
                png_bytes(&img, &enc, 0).map_err(|e| e.to_string())
            });
        match bytes {
            Ok((bytes, _)) => Reply::new(200, "image/png", bytes),
            Err(e) => failed(e),
        }
    } else {
        match relight_plan(image, &o, choices.base()) {
            Ok(mut p) => {
                // For a file, the spec is its private copy's; the request's name is the answer.
                p.illuminant = requested.clone();
                match serde_json::to_vec(&p) {
                    Ok(j) => Reply::new(200, "application/json", j),
                    Err(e) => Reply::text(500, format!("cannot serialise the plan: {e}")),
                }
            }
            Err(e) => failed(e.to_string()),
        }
    }
}

/// A relight message cut to a few lines' worth.
fn excerpt_long(s: &str) -> String {
    const MAX: usize = 300;
    let mut out: String = s.chars().take(MAX).collect();
    if s.chars().nth(MAX).is_some() {
        out.push('…');
    }
    out
}
