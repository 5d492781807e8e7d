//! A minimal W3C WebDriver client for Debian's chromedriver + headless Chromium: the handful
//! of commands `tests/view.rs` and the benchmark's `view` section use (new session, viewport
//! metrics, navigate, execute script, find/click/type, screenshot), as JSON over HTTP/1.1 on
//! loopback. Included by both with `#[path]` so there is one copy.

#![allow(dead_code)]

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use base64::Engine as _;
use serde_json::{json, Value};

/// How long one request may take before the test fails naming it (a hung browser fails
/// instead of hanging the suite; SwiftShader's slowest step here, a 1080p readback, is ~1 s).
const REQUEST_TIMEOUT: Duration = Duration::from_secs(120);

/// One HTTP/1.1 request on loopback: (status, body).
pub fn http(addr: &str, method: &str, path: &str, body: Option<&Value>) -> (u16, Vec<u8>) {
    try_http(addr, method, path, body).unwrap_or_else(|e| panic!("{method} {path}: {e}"))
}

/// [`http`], with the failure (refused, timed out, malformed) as an error.
pub fn try_http(
    addr: &str,
    method: &str,
    path: &str,
    body: Option<&Value>,
) -> Result<(u16, Vec<u8>), String> {
    let mut s = TcpStream::connect(addr).map_err(|e| format!("connect {addr}: {e}"))?;
    s.set_read_timeout(Some(REQUEST_TIMEOUT))
        .map_err(|e| e.to_string())?;
    let body = body.map(|b| b.to_string()).unwrap_or_default();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .map_err(|e| e.to_string())?;
    // Read the answer by its own framing (Content-Length, or chunks), not to EOF: chromedriver
    // does not always close the connection after an answer even when asked to, and a client
    // that waits for the close waits forever with the answer in hand.
    let mut raw = Vec::new();
    let mut buf = [0u8; 64 * 1024];
    loop {
        if let Some(done) = framed(&raw)? {
            return Ok(done);
        }
        let n = s
            .read(&mut buf)
            .map_err(|e| format!("no answer within {REQUEST_TIMEOUT:?}: {e}"))?;
        if n == 0 {
            // Closed: an answer framed by the end of the connection, or a truncated one.
            return framed_by_close(&raw);
        }
        raw.extend_from_slice(&buf[..n]);
    }
}

/// The header of `raw`, if complete: (status, lower-cased head, body start).
fn head(raw: &[u8]) -> Result<Option<(u16, String, usize)>, String> {
    let Some(split) = raw.windows(4).position(|w| w == b"\r\n\r\n") else {
        return Ok(None);
    };
    let head = String::from_utf8_lossy(&raw[..split]).to_ascii_lowercase();
    let status = head
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .ok_or("no HTTP status")?;
    Ok(Some((status, head, split + 4)))
}

/// A complete answer in `raw`, or None if more bytes are needed.
fn framed(raw: &[u8]) -> Result<Option<(u16, Vec<u8>)>, String> {
    let Some((status, head, start)) = head(raw)? else {
        return Ok(None);
    };
    let body = &raw[start..];
    if head.contains("transfer-encoding: chunked") {
        let mut out = Vec::new();
        let mut rest = body;
        loop {
            let Some(nl) = rest.windows(2).position(|w| w == b"\r\n") else {
                return Ok(None);
            };
            let n = usize::from_str_radix(String::from_utf8_lossy(&rest[..nl]).trim(), 16)
                .map_err(|e| format!("a bad chunk size: {e}"))?;
            if n == 0 {
                return Ok(Some((status, out)));
            }
            if rest.len() < nl + 4 + n {
                return Ok(None);
            }
            out.extend_from_slice(&rest[nl + 2..nl + 2 + n]);
            rest = &rest[nl + 4 + n..];
        }
    }
    let length = head.lines().find_map(|l| {
        l.strip_prefix("content-length:")
            .and_then(|v| v.trim().parse::<usize>().ok())
    });
    match length {
        Some(n) if body.len() >= n => Ok(Some((status, body[..n].to_vec()))),
        _ => Ok(None),
    }
}

fn framed_by_close(raw: &[u8]) -> Result<(u16, Vec<u8>), String> {
    match head(raw)? {
        Some((status, head, start))
            if !head.contains("content-length:") && !head.contains("transfer-encoding") =>
        {
            Ok((status, raw[start..].to_vec()))
        }
        _ => Err(format!(
            "the connection closed mid-answer ({} bytes)",
            raw.len()
        )),
    }
}

/// A W3C WebDriver session on chromedriver: the few commands the test uses.
pub struct Driver {
    addr: String,
    session: String,
    process: Child,
    /// chromedriver's log (its last lines go into a failed command's message).
    log: std::path::PathBuf,
    /// The browser's process, for when ending the session fails (chromedriver leaves it).
    browser: Option<u64>,
}

/// A child process killed when dropped, so a failed test or benchmark leaves no server behind.
pub struct KillOnDrop(pub Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Driver {
    pub fn start(profile: &Path) -> Driver {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let log = profile.join("chromedriver.log");
        let process = Command::new("/usr/bin/chromedriver")
            .arg(format!("--port={port}"))
            .arg(format!("--log-path={}", log.display()))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("chromedriver runs");
        let addr = format!("127.0.0.1:{port}");
        let t = Instant::now();
        while TcpStream::connect(&addr).is_err() {
            assert!(
                t.elapsed() < Duration::from_secs(30),
                "chromedriver did not start"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
        let caps = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": "/usr/bin/chromium",
                "args": ["--headless", "--no-sandbox", "--use-angle=swiftshader",
                         "--enable-unsafe-swiftshader", "--disable-background-networking",
                         "--disable-component-update", "--disable-sync", "--no-first-run",
                         "--allow-file-access-from-files", "--force-device-scale-factor=1",
                         "--window-size=1400,1000",
                         format!("--user-data-dir={}", profile.display())]
            }
        }}});
        let mut d = Driver {
            addr,
            session: String::new(),
            process,
            log,
            browser: None,
        };
        let v = d.request("POST", "/session", Some(&caps));
        d.session = v["sessionId"]
            .as_str()
            .unwrap_or_else(|| panic!("new session: {v}"))
            .to_string();
        d.browser = v["capabilities"]["goog:processID"].as_u64();
        // The opening-state contract's window: a 1400 × 1000 CSS-pixel viewport, set as the
        // page's device metrics through the DevTools protocol. (Not WebDriver's window/rect:
        // headless Chromium's window bounds include a simulated browser frame, and resizing the
        // window waits on the window system; that call was seen never to return under load.)
        // Scripts may run for a while in software WebGL (a 1080p frame is ~1 s on a loaded
        // machine); the HTTP timeout above still bounds every request.
        d.cmd("POST", "timeouts", json!({"script": 80_000}));
        d.cmd(
            "POST",
            "goog/cdp/execute",
            json!({"cmd": "Emulation.setDeviceMetricsOverride",
                   "params": {"width": 1400, "height": 1000, "deviceScaleFactor": 1, "mobile": false}}),
        );
        d
    }

    /// One WebDriver request; a failure names it and shows the tail of chromedriver's log.
    fn request(&mut self, method: &str, path: &str, body: Option<&Value>) -> Value {
        match try_http(&self.addr, method, path, body) {
            Ok((200, raw)) => {
                serde_json::from_slice::<Value>(&raw).unwrap_or(Value::Null)["value"].clone()
            }
            Ok((status, raw)) => panic!(
                "WebDriver {method} {path}: HTTP {status}: {}",
                String::from_utf8_lossy(&raw)
            ),
            Err(e) => {
                let log = std::fs::read_to_string(&self.log).unwrap_or_default();
                let tail: Vec<&str> = log.lines().rev().take(25).collect();
                let tail: Vec<&str> = tail.into_iter().rev().collect();
                panic!(
                    "WebDriver {method} {path}: {e}\nchromedriver log ({}), last lines:\n{}",
                    self.log.display(),
                    tail.join("\n")
                )
            }
        }
    }

    pub fn cmd(&mut self, method: &str, what: &str, body: Value) -> Value {
        let path = format!("/session/{}/{what}", self.session);
        self.request(method, &path, (method == "POST").then_some(&body))
    }

    pub fn js(&mut self, script: &str) -> Value {
        self.cmd(
            "POST",
            "execute/sync",
            json!({"script": script, "args": []}),
        )
    }

    pub fn goto(&mut self, url: &str) {
        self.cmd("POST", "url", json!({ "url": url }));
        let t = Instant::now();
        loop {
            let r = self.js("return [document.body && document.body.dataset.ready || '', String(window.__error || '')]");
            if r[0] == "1" {
                break;
            }
            assert!(r[1] == "", "the page failed: {}", r[1]);
            assert!(
                t.elapsed() < Duration::from_secs(60),
                "the page did not get ready: {r}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    pub fn element(&mut self, xpath: &str) -> String {
        let v = self.cmd("POST", "element", json!({"using": "xpath", "value": xpath}));
        v.as_object()
            .and_then(|o| o.values().next())
            .and_then(Value::as_str)
            .unwrap_or_else(|| panic!("no element {xpath}"))
            .to_string()
    }

    pub fn click(&mut self, xpath: &str) {
        let e = self.element(xpath);
        self.cmd("POST", &format!("element/{e}/click"), json!({}));
    }

    pub fn keys(&mut self, xpath: &str, text: &str) {
        let e = self.element(xpath);
        self.cmd(
            "POST",
            &format!("element/{e}/value"),
            json!({ "text": text }),
        );
    }

    pub fn screenshot(&mut self, to: &Path) {
        let b64 = self.cmd("GET", "screenshot", json!({}));
        let png = base64::engine::general_purpose::STANDARD
            .decode(b64.as_str().unwrap())
            .unwrap();
        std::fs::write(to, png).unwrap();
    }

    /// The canvas codes (RGB, rows top to bottom) and its size.
    pub fn canvas(&mut self) -> (usize, usize, Vec<u8>) {
        let m = self.js("return window.specgraph.meta");
        let b64 = self.js("return window.specgraph.readPixels()");
        let px = base64::engine::general_purpose::STANDARD
            .decode(b64.as_str().unwrap())
            .unwrap();
        (
            m["width"].as_u64().unwrap() as usize,
            m["height"].as_u64().unwrap() as usize,
            px,
        )
    }
}

impl Drop for Driver {
    fn drop(&mut self) {
        let path = format!("/session/{}", self.session);
        let ended = matches!(try_http(&self.addr, "DELETE", &path, None), Ok((200, _)));
        let _ = self.process.kill();
        let _ = self.process.wait();
        if let (false, Some(pid)) = (ended, self.browser) {
            // Chromium outlives a killed chromedriver; its process group is its own children.
            let _ = Command::new("kill")
                .args(["-KILL", &pid.to_string()])
                .status();
        }
    }
}
