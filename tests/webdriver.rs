//! A minimal W3C WebDriver client for Debian's chromedriver + headless Chromium: the handful
//! of commands `tests/view.rs` and the benchmark's `view` section use (new session, window
//! size, navigate, execute script, find/click/type, screenshot), as JSON over HTTP/1.1 on
//! loopback. Included by both with `#[path]` so there is one copy.

#![allow(dead_code)]

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use base64::Engine as _;
use serde_json::{json, Value};

/// One HTTP/1.1 request on loopback: (status, body).
pub fn http(addr: &str, method: &str, path: &str, body: Option<&Value>) -> (u16, Vec<u8>) {
    let mut s = TcpStream::connect(addr).unwrap_or_else(|e| panic!("connect {addr}: {e}"));
    s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
    let body = body.map(|b| b.to_string()).unwrap_or_default();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).unwrap();
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("a header");
    let head = String::from_utf8_lossy(&raw[..split]).to_string();
    let status = head
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .expect("a status");
    let mut payload = raw[split + 4..].to_vec();
    if head
        .to_ascii_lowercase()
        .contains("transfer-encoding: chunked")
    {
        let mut out = Vec::new();
        let mut rest = &payload[..];
        loop {
            let nl = rest.windows(2).position(|w| w == b"\r\n").unwrap();
            let n = usize::from_str_radix(String::from_utf8_lossy(&rest[..nl]).trim(), 16).unwrap();
            if n == 0 {
                break;
            }
            out.extend_from_slice(&rest[nl + 2..nl + 2 + n]);
            rest = &rest[nl + 4 + n..];
        }
        payload = out;
    }
    (status, payload)
}

/// A W3C WebDriver session on chromedriver: the few commands the test uses.
pub struct Driver {
    addr: String,
    session: String,
    process: Child,
}

impl Driver {
    pub fn start(profile: &Path) -> Driver {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let process = Command::new("/usr/bin/chromedriver")
            .arg(format!("--port={port}"))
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
                         format!("--user-data-dir={}", profile.display())]
            }
        }}});
        let (status, body) = http(&addr, "POST", "/session", Some(&caps));
        let v: Value = serde_json::from_slice(&body).unwrap();
        assert_eq!(status, 200, "new session: {v}");
        let session = v["value"]["sessionId"].as_str().unwrap().to_string();
        let mut d = Driver {
            addr,
            session,
            process,
        };
        // The opening-state contract's window: 1400 × 1000 CSS pixels of viewport.
        d.cmd(
            "POST",
            "window/rect",
            json!({"width": 1400, "height": 1000, "x": 0, "y": 0}),
        );
        let (iw, ih) = (
            d.js("return window.innerWidth").as_f64().unwrap(),
            d.js("return window.innerHeight").as_f64().unwrap(),
        );
        d.cmd(
            "POST",
            "window/rect",
            json!({"width": (2800.0 - iw) as i64, "height": (2000.0 - ih) as i64}),
        );
        d
    }

    pub fn cmd(&mut self, method: &str, what: &str, body: Value) -> Value {
        let path = format!("/session/{}/{what}", self.session);
        let (status, raw) = http(
            &self.addr,
            method,
            &path,
            (method == "POST").then_some(&body),
        );
        let v: Value = serde_json::from_slice(&raw).unwrap_or(Value::Null);
        assert_eq!(status, 200, "{what}: {v}");
        v["value"].clone()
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
        let _ = TcpStream::connect(&self.addr).map(|_| http(&self.addr, "DELETE", &path, None));
        let _ = self.process.kill();
        let _ = self.process.wait();
    }
}
