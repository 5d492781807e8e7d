//! The viewer's request handling without sockets: the Host check and head parsing, and the
//! property test over [`route`] (issue 23): random paths and query strings never read outside
//! the server's data, never panic, always answer.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use proptest::prelude::*;
use specgraph_core::{ChannelLayout, Image, SpectralGrid};

use super::choices::{Choices, PROFILES};
use super::http::{host_is_ours, parse_head};
use super::page::Viewer;
use super::routes::{query, route, Site};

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

#[test]
fn only_the_served_loopback_address_is_a_host() {
    for ok in [
        "127.0.0.1:8080",
        "localhost:8080",
        "LocalHost:8080",
        "[::1]:8080",
    ] {
        assert!(host_is_ours(ok, 8080), "{ok}");
    }
    for bad in [
        "127.0.0.1",
        "127.0.0.1:8081",
        "127.0.0.1:08080",
        "evil.example:8080",
        "localhost.evil.example:8080",
        "127.0.0.2:8080",
        "[::1]",
        "",
        ":8080",
        "0.0.0.0:8080",
    ] {
        assert!(!host_is_ours(bad, 8080), "{bad}");
    }
}

#[test]
fn request_heads_are_checked_before_any_route() {
    fn status(head: &str) -> Result<super::http::Request<'_>, u16> {
        parse_head(head.as_bytes(), 9).map_err(|r| r.status)
    }
    let ok = status("GET /api/plan?illuminant=A HTTP/1.1\r\nHost: 127.0.0.1:9").unwrap();
    assert_eq!((ok.method, ok.target), ("GET", "/api/plan?illuminant=A"));
    assert!(status("HEAD / HTTP/1.0\r\nhost: localhost:9\r\nContent-Length: 0").is_ok());
    for (head, want) in [
        ("GET / HTTP/1.1", 400),
        ("GET / HTTP/1.1\r\nHost: rebind.example:9", 403),
        ("GET / HTTP/1.1\r\nHost: 127.0.0.1:9\r\nHost: evil:9", 400),
        ("POST / HTTP/1.1\r\nHost: 127.0.0.1:9", 405),
        (
            "GET / HTTP/1.1\r\nHost: 127.0.0.1:9\r\nContent-Length: 5",
            413,
        ),
        (
            "GET / HTTP/1.1\r\nHost: 127.0.0.1:9\r\nTransfer-Encoding: chunked",
            413,
        ),
        ("GET / HTTP/2.0\r\nHost: 127.0.0.1:9", 505),
        ("GET  / HTTP/1.1\r\nHost: 127.0.0.1:9", 400),
        ("GET http://127.0.0.1:9/ HTTP/1.1\r\nHost: 127.0.0.1:9", 400),
        ("GET / HTTP/1.1\r\nHost : 127.0.0.1:9", 400),
        ("GET / HTTP/1.1\r\nHost: 127.0.0.1:9\r\n folded", 400),
        ("\u{0}", 400),
    ] {
        assert_eq!(status(head).err(), Some(want), "{head:?}");
    }
    assert_eq!(
        parse_head(b"GET /\xff HTTP/1.1\r\nHost: 127.0.0.1:9", 9)
            .err()
            .map(|r| r.status),
        Some(400)
    );
}

/// The fuzz's world: a site serving a small spectral image, started with one illuminant file,
/// and canary files beside it whose content no answer may ever hold.
struct World {
    site: Site,
    canary: PathBuf,
    /// One whose first line is the canary: an error that quotes the file would show it.
    canary_bad: PathBuf,
    /// The canary as a path relative to the folder relights resolve against.
    canary_rel: String,
    _dirs: tempfile::TempDir,
}

const CANARY: &str = "canary-3f1e9c0b7d";

fn world() -> &'static World {
    static W: OnceLock<World> = OnceLock::new();
    W.get_or_init(|| {
        let dirs = tempfile::tempdir().unwrap();
        let canary = dirs.path().join("canary.csv");
        // Well-formed CSVs, so that a read would succeed and put them in an answer.
        std::fs::write(&canary, format!("wavelength_nm,{CANARY}\n380,1\n780,1\n")).unwrap();
        let canary_bad = dirs.path().join("canary_bad.csv");
        std::fs::write(&canary_bad, format!("{CANARY},x\n380,1\n")).unwrap();
        let lamp = dirs.path().join("lamp.csv");
        std::fs::write(&lamp, "wavelength_nm,lamp\n380,50\n560,100\n780,120\n").unwrap();
        let choices = Choices::load(&[lamp]).unwrap();
        let canary_rel = relative(choices.base(), &canary);
        let grid = SpectralGrid::new(400.0, 700.0, 25.0).unwrap();
        let n = grid.len();
        let data = (0..4 * 3 * n).map(|i| 0.1 + (i % 7) as f32 * 0.1).collect();
        let image = Image::new(4, 3, ChannelLayout::Spectral(grid), data);
        let viewer = Viewer::new(image, Path::new("fuzz.exr"), "f32", true, &choices).unwrap();
        World {
            site: Site::new(viewer, choices),
            canary,
            canary_bad,
            canary_rel,
            _dirs: dirs,
        }
    })
}

/// `target` relative to the folder `base` (both absolute): `../../tmp/x/canary.csv`.
fn relative(base: &Path, target: &Path) -> String {
    let ups = base.components().count() - 1;
    format!(
        "{}{}",
        "../".repeat(ups),
        target.strip_prefix("/").unwrap().display()
    )
}

fn percent_encode(s: &str, all: bool) -> String {
    s.bytes()
        .map(|b| {
            if !all && (b.is_ascii_alphanumeric() || b"-._~:/".contains(&b)) {
                (b as char).to_string()
            } else {
                format!("%{b:02X}")
            }
        })
        .collect()
}

/// A value a hostile request might send for `illuminant`, `display` or `exposure`.
fn hostile_value() -> impl Strategy<Value = String> {
    let w = world();
    let canary = w.canary.display().to_string();
    let rel = w.canary_rel.clone();
    let bad = w.canary_bad.display().to_string();
    let named = prop::sample::select(vec![
        "D65".to_string(),
        "a".into(),
        "F11".into(),
        "FL3.1".into(),
        "LED-B3".into(),
        "E".into(),
        "lamp".into(),
        "daylight:3000".into(),
        "daylight:2400".into(),
        "blackbody:3210".into(),
        "blackbody:1e9".into(),
        "srgb".into(),
        "display_p3".into(),
        "adobe_rgb".into(),
        "0".into(),
        "-1.5".into(),
        "NaN".into(),
        "inf".into(),
        "1e400".into(),
        format!("csv:{canary}"),
        format!("csv:{rel}"),
        format!("csv:{canary}#{CANARY}"),
        format!("primaries:{canary}"),
        format!("primaries:{rel}"),
        format!("lut:{canary}"),
        format!("csv:{bad}"),
        format!("primaries:{bad}"),
        format!(" csv:{canary}"),
        "csv:/dev/zero".into(),
        "csv:/proc/self/environ".into(),
        "csv:/etc/passwd".into(),
        "primaries:/proc/self/environ".into(),
        "csv:0.csv".into(),
        "csv:".into(),
        "..".into(),
        "../../../../etc/passwd".into(),
        "/etc/passwd".into(),
        canary.clone(),
        "\0".into(),
        "csv:\0/etc/passwd".into(),
    ]);
    let long = (1usize..20_000).prop_map(|n| "csv:/".to_string() + &"a/".repeat(n / 2));
    let random = ".{0,80}";
    prop_oneof![
        6 => named,
        1 => long,
        2 => random,
        1 => (1u32..30_000).prop_map(|k| format!("daylight:{k}")),
        1 => (0u32..200_000).prop_map(|k| format!("blackbody:{k}")),
    ]
}

fn hostile_target() -> impl Strategy<Value = String> {
    let w = world();
    let paths = prop::sample::select(vec![
        "/".to_string(),
        "/index.html".into(),
        "/app.js".into(),
        "/api/bands".into(),
        "/api/plan".into(),
        "/api/png".into(),
        "/api/plan/".into(),
        "/API/PLAN".into(),
        "/../../etc/passwd".into(),
        "/%2e%2e/%2e%2e/etc/passwd".into(),
        "//etc/passwd".into(),
        w.canary.display().to_string(),
        format!("/{}", w.canary_rel),
        "/fuzz.exr".into(),
        "/0.csv".into(),
        "".into(),
        "*".into(),
    ]);
    let keys = prop::sample::select(vec!["illuminant", "display", "exposure", "x", ""]);
    let pair = (keys, hostile_value(), 0u8..3).prop_map(|(k, v, enc)| {
        let v = match enc {
            0 => v,
            1 => percent_encode(&v, false),
            _ => percent_encode(&v, true),
        };
        format!("{k}={v}")
    });
    (
        prop_oneof![8 => paths, 1 => "/[^?]{0,40}"],
        prop::collection::vec(pair, 0..4),
        any::<bool>(),
    )
        .prop_map(|(p, pairs, q)| {
            if pairs.is_empty() && !q {
                p
            } else {
                format!("{p}?{}", pairs.join("&"))
            }
        })
}

/// What every answer must be, whatever was asked.
fn check_answer(method: &str, target: &str, status: u16, content_type: &str, body: &[u8]) {
    let said = || format!("{method} {:.200}", target);
    assert!(
        matches!(status, 200 | 400 | 404 | 405),
        "{}: status {status}",
        said()
    );
    // The canary is read by no route: its content is in no answer (the page and the script
    // are built-in; searched as bytes, so the PNG and the bands count too).
    let token = CANARY.as_bytes();
    assert!(
        !body.windows(token.len()).any(|w| w == token),
        "{}: the answer holds the canary file's content",
        said()
    );
    if status != 200 {
        assert!(content_type.starts_with("text/plain"), "{}", said());
        let text = std::str::from_utf8(body).unwrap_or_else(|_| panic!("{}: not text", said()));
        // Error text quotes no file and at most a short cut of the request.
        assert!(
            text.len() <= 600,
            "{}: {} bytes of error",
            said(),
            text.len()
        );
        assert!(!text.contains("PATH="), "{}: {text}", said());
        assert!(!text.contains("root:"), "{}: {text}", said());
    }
}

fn decoded_illuminant(target: &str) -> Option<String> {
    target
        .split_once('?')
        .and_then(|(_, q)| query(q, "illuminant"))
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 10_000,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn no_request_reads_outside_the_servers_data(
        method in prop::sample::select(vec!["GET", "GET", "GET", "HEAD", "POST", "get", "DELETE"]),
        target in hostile_target(),
    ) {
        let w = world();
        let t0 = Instant::now();
        let r = route(&w.site, method, &target);
        prop_assert!(t0.elapsed() < Duration::from_secs(5), "{method} {target:.200}: {:?}", t0.elapsed());
        check_answer(method, &target, r.status, r.content_type, &r.body);
        let relit = matches!(target.split('?').next(), Some("/api/plan" | "/api/png"));
        if r.status == 200 && relit {
            // Only what the server offers is relit: never a CSV, never a named profile it
            // does not list.
            if let Some(ill) = decoded_illuminant(&target) {
                prop_assert!(!ill.trim().starts_with("csv:"), "{target:.200} relit");
            }
            if let Some(d) = target.split_once('?').and_then(|(_, q)| query(q, "display")) {
                prop_assert!(PROFILES.iter().any(|(id, _)| *id == d), "{target:.200} relit");
            }
        }
    }
}

#[test]
fn the_offered_illuminants_are_relit_and_files_only_by_name() {
    let w = world();
    for ok in [
        "/api/plan?illuminant=lamp",
        "/api/plan?illuminant=LAMP&display=rec2020",
        "/api/plan?illuminant=daylight%3A3000&exposure=-1",
        "/api/png?illuminant=F11",
        "/api/plan",
    ] {
        let r = route(&w.site, "GET", ok);
        assert_eq!(r.status, 200, "{ok}: {}", String::from_utf8_lossy(&r.body));
    }
    let plan: serde_json::Value =
        serde_json::from_slice(&route(&w.site, "GET", "/api/plan?illuminant=lamp").body).unwrap();
    assert_eq!(
        plan["illuminant"], "lamp",
        "the private copy's spec is not shown"
    );
    let copy = route(&w.site, "GET", "/api/plan?illuminant=csv%3A0.csv");
    assert_eq!(
        copy.status, 400,
        "the private copy is not reachable by its spec"
    );
    let long = format!("/api/plan?illuminant=csv:{}", w.canary.display());
    let r = route(&w.site, "GET", &long);
    let text = String::from_utf8_lossy(&r.body);
    assert_eq!(r.status, 400);
    assert!(
        !text.contains(&w.canary.display().to_string()),
        "the path is cut: {text}"
    );
    assert!(text.contains("not one this viewer offers"), "{text}");
}
